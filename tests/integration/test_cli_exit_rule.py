"""quadsim and quadgs end the same way on the same kind of failure (protocol.cli.run_cli)."""

import pytest

from firmware_sim import cli as quadsim
from groundstation.cli import main as quadgs

#: a command line of each program that would run, but for what the test appends
COMMANDS = {
    "quadsim": (quadsim.main, ["--lockstep", "--duration", "0.1"]),
    "quadgs sim": (quadgs.main, ["sim", "hover", "--duration", "0.1"]),
    "quadgs fly": (quadgs.main, ["fly", "--headless", "--keys", "t"]),
}


@pytest.mark.parametrize("command", COMMANDS)
def test_a_negative_seed_is_a_one_line_usage_error(command, capsys):
    main, argv = COMMANDS[command]
    assert main([*argv, "--seed", "-1"]) == 2
    err = capsys.readouterr().err
    assert err == f"{command}: argument --seed: must be >= 0, got '-1'\n"


@pytest.mark.parametrize("command", ["quadsim", "quadgs sim"])
def test_a_missing_preset_is_prog_error_and_status_2(command, capsys):
    main, argv = COMMANDS[command]
    assert main([*argv, "--preset", "no-such-preset"]) == 2
    err = capsys.readouterr().err
    program = command.split()[0]
    assert err.startswith(f"{program}: error: ") and "no such preset" in err
    assert err.count("\n") == 1


def test_an_interrupt_before_the_run_is_quiet_in_quadgs_and_said_in_quadsim(monkeypatch,
                                                                            capsys):
    def interrupt(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(quadgs, "build_parser", interrupt)
    assert quadgs.main(["sim", "hover"]) == 130
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(quadsim, "build_parser", interrupt)
    assert quadsim.main([]) == 0
    assert capsys.readouterr().err == "quadsim: stopped before the run started\n"
