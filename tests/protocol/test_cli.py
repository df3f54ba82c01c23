"""The exit rule both programs share (protocol.cli.run_cli), one test per rule, and the
argument checks."""

import argparse
import errno

import pytest

from protocol.cli import OneLineParser, UsageError, nonneg_int, number_arg, run_cli
from protocol.errors import ConfigError


def raising(exc):
    def command():
        raise exc
    return command


def test_a_command_s_own_status_is_the_exit_status(capsys):
    assert run_cli("prog", lambda: 3) == 3
    assert run_cli("prog", lambda: None) == 0
    assert capsys.readouterr().err == ""


def test_a_usage_error_is_its_own_line_and_status_2(capsys):
    assert run_cli("prog", raising(UsageError("prog: --x needs --y"))) == 2
    assert capsys.readouterr().err == "prog: --x needs --y\n"


def test_any_other_quadstack_error_is_prefixed_with_the_program(capsys):
    assert run_cli("prog", raising(ConfigError("bad value", source="f.toml"))) == 2
    assert capsys.readouterr().err == "prog: error: f.toml: bad value\n"


def test_an_os_error_is_one_line_with_the_file(capsys):
    exc = FileNotFoundError(errno.ENOENT, "No such file or directory", "/no/such")
    assert run_cli("prog", raising(exc)) == 2
    assert capsys.readouterr().err == "prog: error: No such file or directory: /no/such\n"


def test_a_broken_pipe_is_not_an_error(capsys):
    called = []
    assert run_cli("prog", raising(BrokenPipeError()), broken_pipe=lambda: called.append(1)) == 0
    assert called == [1] and capsys.readouterr().err == ""


def test_an_interrupt_ends_as_the_program_says(capsys):
    assert run_cli("prog", raising(KeyboardInterrupt())) == 130
    assert run_cli("prog", raising(KeyboardInterrupt()), interrupted=lambda: 0) == 0
    assert capsys.readouterr().err == ""


def test_anything_else_is_a_bug_and_keeps_its_traceback():
    with pytest.raises(ZeroDivisionError):
        run_cli("prog", lambda: 1 / 0)


def test_a_parser_error_is_a_usage_error_naming_the_program():
    parser = OneLineParser(prog="prog")
    parser.add_argument("--seed", type=nonneg_int)
    with pytest.raises(UsageError, match=r"^prog: argument --seed: must be >= 0, got '-1'$"):
        parser.parse_args(["--seed", "-1"])


@pytest.mark.parametrize("text, message", [
    ("x", "not a number: 'x'"), ("nan", "must be finite"), ("0", "must be > 0 and <= 5"),
    ("5.5", "must be > 0 and <= 5"),
])
def test_number_arguments_name_the_bound_they_miss(text, message):
    check = number_arg(float, lo=0.0, hi=5.0, lo_open=True)
    with pytest.raises(argparse.ArgumentTypeError, match=message):
        check(text)
    assert check("5") == 5.0

