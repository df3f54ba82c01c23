"""``quadgs sim`` and ``quadgs design`` from the command line: JSON contract and errors."""

import json

import pytest

from groundstation.cli.main import main

REQUIRED = ("preset", "scenario", "duration_s", "settle_time_s", "final_pos_err_m", "rmse_m",
            "max_tilt_deg", "pwm_us_min", "pwm_us_max", "sim_rtf")


def test_sim_json_to_stdout_has_the_contract_keys(capsys):
    assert main(["sim", "hover", "--preset", "kth", "--duration", "3", "--seed", "1",
                 "--json", "-"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in REQUIRED:
        assert key in result
    assert result["preset"] == "kth" and result["scenario"] == "hover"
    assert result["duration_s"] == 3.0


def test_sim_json_to_file_and_a_summary_line(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["sim", "step", "--axis", "z", "--duration", "4", "--json", str(out)]) == 0
    assert "overshoot" in capsys.readouterr().out
    assert json.loads(out.read_text())["overshoot_m"] >= 0.0


@pytest.mark.parametrize("argv, needle", [
    (["sim", "hover", "--preset", "nope"], "no such preset"),
    (["sim", "hover", "--duration", "-1"], "--duration"),
    (["sim", "orbit"], "invalid choice"),
    (["design", "--rate", "abc"], "--rate"),
])
def test_bad_arguments_are_one_line_and_exit_2(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_bad_preset_file_names_file_and_key(tmp_path, capsys):
    bad = tmp_path / "neg.toml"
    from importlib import resources
    text = (resources.files("protocol") / "presets" / "kth.toml").read_text()
    bad.write_text(text.replace("mass_kg = 1.0", "mass_kg = -2.0"))
    assert main(["sim", "hover", "--preset", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "body.mass_kg" in err and err.count("\n") == 1


def test_design_prints_gain_poles_and_weights(capsys):
    assert main(["design", "--preset", "leuven"]) == 0
    out = capsys.readouterr().out
    assert "Q diag" in out and "R diag" in out and "closed-loop poles" in out
    assert "dt = 50.0 ms" in out  # leuven's Ts = 0.05 s


def test_design_json_is_stable_poles_inside_unit_circle(capsys):
    assert main(["design", "--controller", "lqr-i", "--json", "-"]) == 0
    d = json.loads(capsys.readouterr().out)
    # kth: 12 states, the 4 applied-wrench (motor lag) states, 3 integrators
    assert len(d["K"]) == 4 and len(d["K"][0]) == 19 == len(d["states"])
    assert max((re**2 + im**2) ** 0.5 for re, im in d["poles"]) < 1.0


def test_a_wrench_input_preset_hovers_over_the_emulated_link(capsys):
    # the ESC channels carry the wrench (1000 µs = no thrust, 1500 µs = no torque)
    assert main(["sim", "hover", "--preset", "ae353", "--link", "nrf24", "--duration", "3",
                 "--json", "-"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["final_pos_err_m"] < 0.01
    assert 1000 <= result["pwm_us_min"] < result["pwm_us_max"] <= 2000
