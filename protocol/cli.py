"""What both command lines share: one-line argument errors, checked numbers, the exit rule.

``quadgs`` and ``quadsim`` may share only :mod:`protocol` (DESIGN §2), so the pieces of their
contract (DESIGN §5: "every command exits non-zero with a one-line message, no traceback") live
here.  Nothing here reads or writes anything but the one line on stderr :func:`run_cli` prints.

The exit rule of :func:`run_cli`:

=====================  ===============================================  ======
what ends the command  on stderr                                        status
=====================  ===============================================  ======
returns N              (whatever the command printed)                   N
UsageError             its message (it names the program itself)        2
other QuadstackError   ``PROG: error: MESSAGE``                         2
BrokenPipeError        nothing (the reader went away: not an error)     0
other OSError          ``PROG: error: STRERROR[: FILENAME]``            2
KeyboardInterrupt      what the program's ``interrupted`` hook says     hook's
=====================  ===============================================  ======
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable

from protocol.errors import QuadstackError

#: Exit status of a command line that cannot be acted on (argparse's own).
EXIT_USAGE = 2


class UsageError(QuadstackError):
    """A command line that cannot be acted on; the message starts with the program's name."""


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are a single line (a :class:`UsageError`), not a
    usage block and ``SystemExit``."""

    def error(self, message: str):  # noqa: D401 - argparse hook
        raise UsageError(f"{self.prog}: {message}")


def number_arg(kind: type, *, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False, what: str = "a number"):
    """An argparse ``type=`` that parses ``kind`` and checks ``lo <= value <= hi`` (``lo <``
    with ``lo_open``); its error names the bound, so the CLI's one-line message says why.

    Parameters
    ----------
    kind : type
        ``int`` or ``float``; a float must also be finite.
    lo, hi : float, optional
        Bounds (none when None).
    lo_open : bool
        Exclude ``lo`` itself.
    what : str
        What the text must look like, for the message when ``kind`` cannot parse it.
    """

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        too_low = lo is not None and (value <= lo if lo_open else value < lo)
        if too_low or (hi is not None and value > hi):
            low = "" if lo is None else (f"> {_num(lo)}" if lo_open else f">= {_num(lo)}")
            high = "" if hi is None else f"<= {_num(hi)}"
            raise argparse.ArgumentTypeError(
                f"must be {' and '.join(b for b in (low, high) if b)}, got {text!r}")
        return value

    return parse


def _num(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else f"{value:g}"


positive_float = number_arg(float, lo=0.0, lo_open=True)
nonneg_float = number_arg(float, lo=0.0)
#: counts and seeds (numpy's SeedSequence takes no negative entropy)
nonneg_int = number_arg(int, lo=0, what="an integer")
probability = number_arg(float, lo=0.0, hi=1.0)
#: 8N1 rates a USB-serial adapter can do
baud_rate = number_arg(int, lo=300, hi=4_000_000, what="an integer")
#: a TCP/UDP port; 0 lets the OS choose
port = number_arg(int, lo=0, hi=65535, what="a port number")


def run_cli(prog: str, main_fn: Callable[[], int], *,
            interrupted: Callable[[], int] = lambda: 130,
            broken_pipe: Callable[[], object] | None = None) -> int:
    """Run ``main_fn()`` and turn how it ended into an exit status (module docstring).

    Parameters
    ----------
    prog : str
        The program's name, the prefix of its error lines.
    main_fn : callable
        The command; returns its exit status (None counts as 0).
    interrupted : callable
        Called on KeyboardInterrupt (Ctrl+C, or a signal handler that raises it); returns the
        exit status (128 + SIGINT by default, no message).
    broken_pipe : callable, optional
        Called on BrokenPipeError before exiting 0, e.g. to point stdout at /dev/null so the
        interpreter's last flush cannot fail again.
    """
    try:
        return int(main_fn() or 0)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_USAGE
    except QuadstackError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        if broken_pipe is not None:
            broken_pipe()
        return 0
    except OSError as exc:                 # a file, pty, port or socket the OS refused
        print(f"{prog}: error: {exc.strerror or exc}"
              + (f": {exc.filename}" if exc.filename else ""), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return interrupted()
