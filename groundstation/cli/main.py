"""``quadgs``: the ground station's command line.

Each subcommand lives in its own module with ``register(subparsers)``; heavy imports happen inside
the command so that ``quadgs --help`` and argument errors stay fast.  Every failure a user can cause
(bad arguments, unreadable or invalid files, a peer that never answers) ends as one line on stderr
and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from protocol.errors import QuadstackError

#: Subcommand modules, in the order ``--help`` lists them.
COMMAND_MODULES = (
    "groundstation.cli.fly",
    "groundstation.cli.sim",
    "groundstation.cli.design",
    "groundstation.cli.decode",
    "groundstation.cli.bench",
)

EXIT_USAGE = 2


class UsageError(QuadstackError):
    """A command line that cannot be acted on."""


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are a single line, as the CLI contract asks."""

    def error(self, message: str):  # noqa: D401 - argparse hook
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> OneLineParser:
    parser = OneLineParser(
        prog="quadgs",
        description="quadstack ground station. Without a command: fly the embedded simulated "
                    "drone in the TUI (same as 'quadgs fly').",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND",
                                       parser_class=OneLineParser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue  # a command not built yet
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        parser = build_parser()
        if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
            argv = ["fly", *argv]
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            parser.print_help()
            return EXIT_USAGE
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_USAGE
    except QuadstackError as exc:
        print(f"quadgs: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # the reader went away (quadgs ... | head): not an error; silence the final flush
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        print(f"quadgs: error: {exc.strerror or exc}"
              + (f": {exc.filename}" if exc.filename else ""), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
