"""``python -m tools.fuzz``: fuzz every decoder and file reader (``make fuzz``).

    python -m tools.fuzz [--seconds 60] [--target NAME ...] [--runs N]
                         [--engine auto|atheris|random]
                         [--seed 0] [--nice N]
    python -m tools.fuzz --list
    python -m tools.fuzz --write-seeds

``--seconds`` is the time box of the whole run, shared equally by the targets (those a spent
box leaves out are named); ``--runs N``
runs each target for N inputs instead (``--runs 1000000`` is the acceptance run).  The engine
is atheris (coverage-guided, one child process per target) when it is installed, else the
seeded random mutator (say so on the first line).  One line per target: inputs, rate and
wall time, rate per CPU second and CPU time, coverage
(atheris: libFuzzer's edges ``cov`` and features ``ft``, the corpus size), verdict; a violation
prints the input and the traceback.  Exit status 0 when every target kept the invariant, 1
otherwise, 2 on bad arguments.
"""

from __future__ import annotations

import sys
import time

from protocol.cli import OneLineParser, nonneg_int, positive_float, run_cli

from . import all_harnesses, harness_named
from .engines import atheris_available, run_atheris, run_random
from .harness import write_seeds


def build_parser() -> OneLineParser:
    p = OneLineParser(prog="fuzz", description="Fuzz every decoder and file reader.")
    p.add_argument("--seconds", type=positive_float, default=60.0,
                   help="time box of the whole run, shared by the targets (default 60)")
    p.add_argument("--runs", type=nonneg_int, default=None,
                   help="inputs per target instead of a time box")
    p.add_argument("--target", action="append", default=None, metavar="NAME",
                   help="only this target (repeatable; --list names them)")
    p.add_argument("--engine", choices=("auto", "atheris", "random"), default="auto")
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--nice", type=nonneg_int, default=0,
                   help="run the atheris children at this niceness")
    p.add_argument("--list", action="store_true", help="list the targets and exit")
    p.add_argument("--write-seeds", action="store_true",
                   help="write each target's seed corpus into tools/fuzz/corpus and exit")
    return p


def main(argv: list[str] | None = None) -> int:
    from protocol.cli import UsageError

    args = build_parser().parse_args(argv)
    try:
        targets = ([harness_named(n) for n in args.target] if args.target
                   else all_harnesses())
    except KeyError as exc:
        raise UsageError(f"fuzz: {exc.args[0]}") from None
    if args.list:
        for h in targets:
            print(f"{h.name:22s} {h.what}")
        return 0
    if args.write_seeds:
        for h in targets:
            print(f"{h.name:22s} {write_seeds(h)} seeds -> {h.corpus_dir}")
        return 0
    engine = args.engine
    if engine == "auto":
        engine = "atheris" if atheris_available() else "random"
        if engine == "random":
            print("fuzz: atheris is not installed (pip install atheris): the random mutator "
                  "of tools/fuzz_codecs.py runs instead, without coverage guidance")
    elif engine == "atheris" and not atheris_available():
        raise UsageError("fuzz: --engine atheris, but atheris is not installed "
                         "(pip install atheris)")
    # the time box is the whole run's: each target gets an equal share of what is left, and
    # once it is spent (a child's start-up counts) the rest are not started
    deadline = None if args.runs is not None else time.monotonic() + args.seconds
    failed = ran = 0
    for i, h in enumerate(targets):
        share = None
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0:
                print(f"fuzz: the {args.seconds:g} s are spent: {len(targets) - i} targets "
                      f"not run ({', '.join(t.name for t in targets[i:])})")
                break
            share = left / (len(targets) - i)
        if engine == "atheris":
            report = run_atheris(h, runs=args.runs, seconds=share, seed=args.seed,
                                 nice=args.nice)
        else:
            report = run_random(h, cases=args.runs, seconds=share, seed=args.seed)
        ran += 1
        print(report.line(), flush=True)
        if report.violation:
            failed += 1
            print(report.violation, flush=True)
    print(f"fuzz: {ran - failed} of {ran} targets run kept the invariant ({engine})")
    return 1 if failed else 0

if __name__ == "__main__":
    sys.exit(run_cli("fuzz", main))
