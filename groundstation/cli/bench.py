"""``quadgs bench``: print one figure per line (``name value unit``) and write them as JSON."""

from __future__ import annotations

import argparse

from .common import write_json


def register(subparsers) -> None:
    p = subparsers.add_parser("bench", help="measure speeds (real-time factors, rates)",
                              description="Measure rates and ratios against baselines run in "
                                          "the same process. Reports only; never fails.")
    p.add_argument("--json", metavar="OUT", help="write the figures as JSON ('-': stdout)")
    p.add_argument("--only", action="append", metavar="SECTION",
                   help="run only this section (repeatable)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..sim.bench import SECTIONS, run_bench

    if args.only:
        unknown = sorted(set(args.only) - set(SECTIONS))
        if unknown:
            from protocol.errors import ConfigError
            raise ConfigError(f"unknown bench section {unknown[0]!r} "
                              f"(sections: {', '.join(SECTIONS)})", key="--only")
    figures = {}
    for name, value, unit in run_bench(args.only):
        figures[name] = {"value": value, "unit": unit}
        if args.json != "-":
            print(f"{name} {value:.4g} {unit}", flush=True)
    write_json(figures, args.json)
    return 0
