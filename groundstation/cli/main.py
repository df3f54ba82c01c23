"""``quadgs``: the ground station's command line.

Each subcommand lives in its own module with ``register(subparsers)``; heavy imports happen inside
the command so that ``quadgs --help`` and argument errors stay fast.  Every failure a user can cause
(bad arguments, unreadable or invalid files, a peer that never answers) ends as one line on stderr
and exit status 2, never a traceback: the exit rule of :func:`protocol.cli.run_cli`, which quadsim
follows too.
"""

from __future__ import annotations

import importlib
import os
import sys

from protocol.blas_threads import one_blas_thread
from protocol.cli import EXIT_USAGE, OneLineParser, UsageError, run_cli

#: Subcommand modules, in the order ``--help`` lists them.
COMMAND_MODULES = (
    "groundstation.cli.fly",
    "groundstation.cli.follow",
    "groundstation.cli.sim",
    "groundstation.cli.design",
    "groundstation.cli.decode",
    "groundstation.cli.bench",
    "groundstation.cli.mission",
)

__all__ = ["EXIT_USAGE", "OneLineParser", "UsageError", "build_parser", "main"]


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


def _silence_stdout() -> None:
    # the reader went away (quadgs ... | head): the interpreter's final flush must not fail too
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def main(argv: list[str] | None = None) -> int:
    one_blas_thread()     # before scipy loads its own OpenBLAS, and for every child process
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0].startswith("-") and argv[0] not in ("-h", "--help"):
        argv = ["fly", *argv]

    def command() -> int:
        parser = build_parser()
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            parser.print_help()
            return EXIT_USAGE
        return int(args.func(args) or 0)

    return run_cli("quadgs", command, broken_pipe=_silence_stdout)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
