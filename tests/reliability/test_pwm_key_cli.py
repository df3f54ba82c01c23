"""``--pwm-key FILE`` on the command lines: authenticated commands end to end in ``quadgs sim``
and ``quadgs fly`` (the embedded drone given the same key), and a key file refused in one line
with exit status 2 before anything starts."""

import json

import pytest

from groundstation.cli.main import main

from .rig import write_key


def run_json(argv, capsys):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_quadgs_sim_flies_on_signed_commands(tmp_path, capsys):
    key = write_key(tmp_path / "pwm.key")
    r = run_json(["sim", "hover", "--link", "nrf24", "--duration", "4", "--pwm-key", str(key),
                  "--json", "-"], capsys)
    assert r["link"]["pwm_auth"] is True and r["drone"]["failsafe_events"] == 0
    assert r["settle_time_s"] is not None
    counter = int((tmp_path / "pwm.key.counter").read_text())
    assert counter >= r["link"]["sent"]  # the file is ahead of every counter used


def test_quadgs_fly_headless_takes_off_and_lands_on_signed_commands(tmp_path, capsys):
    key = write_key(tmp_path / "pwm.key")
    r = run_json(["fly", "--headless", "--keys", "t,wait:2,l", "--pwm-key", str(key),
                  "--json", "-"], capsys)
    assert r["link"]["pwm_auth"] is True and r["max_alt_m"] > 0.8
    assert r["final_mode"] in ("LANDED", "DISARMED")


@pytest.mark.parametrize("argv", [["sim", "hover", "--link", "nrf24", "--duration", "1"],
                                  ["fly", "--headless", "--keys", "t"]])
@pytest.mark.parametrize("problem, message", [("missing", "no such file"),
                                              ("open", "chmod 600")])
def test_a_missing_or_world_readable_key_is_refused_in_one_line(tmp_path, capsys, argv,
                                                                 problem, message):
    key = tmp_path / "pwm.key"
    if problem == "open":
        write_key(key).chmod(0o644)
    assert main([*argv, "--pwm-key", str(key)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("argv, message", [
    (["sim", "hover", "--duration", "1"], "ideal link has no radio"),
    (["fly", "--headless", "--keys", "t", "--link", "pixhawk"], "--signing-key"),
    (["sim", "hover", "--link", "nrf24", "--format", "ascii", "--duration", "1"], "binary")])
def test_a_key_where_commands_cannot_be_signed_is_refused(tmp_path, capsys, argv, message):
    key = write_key(tmp_path / "pwm.key")
    assert main([*argv, "--pwm-key", str(key)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
