"""Where a lockstep hover's wall time goes: a table per stage, per 10 ms control cycle.

    .venv/bin/python tools/profile_flight.py --link nrf24 --estimator kf --duration 10
    .venv/bin/python tools/profile_flight.py --link ideal --top 25   # and the costliest calls

Both sides of the link run in this one process (the embedded vehicle), so one profile covers the
drone MCU, the air, the ground MCU, the serial line and the ground station.  For a sampling view
without the profiler's overhead: ``py-spy record --native -o flight.svg -- .venv/bin/python
tools/profile_flight.py --no-profile``.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys

from groundstation.sim.runner import ScenarioRun, SimOptions
from groundstation.sim.scenarios import build_scenario
from groundstation.sim.stage_profile import profile_flight
from protocol.preset import load_preset


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--link", choices=("ideal", "nrf24"), default="nrf24")
    p.add_argument("--estimator", choices=("truth", "kf", "kth-kf"), default="truth")
    p.add_argument("--duration", type=float, default=10.0, metavar="S")
    p.add_argument("--top", type=int, default=0, metavar="N",
                   help="also print the N functions with the most own time")
    p.add_argument("--no-profile", action="store_true",
                   help="just fly (for an outside profiler such as py-spy)")
    args = p.parse_args(argv)
    params = load_preset("kth")
    options = SimOptions("hover", duration_s=args.duration, link=args.link,
                         estimator=args.estimator)
    scenario = build_scenario("hover", params, duration_s=args.duration)

    def make():
        return ScenarioRun(params, scenario, options)

    make().run()                            # imports, kernels and designs warm
    if args.no_profile:
        make().run()
        return 0
    prof = profile_flight(make, lambda run: run.run(),
                          cycles=lambda run: round(args.duration * params.rates.control_hz),
                          events=lambda run: run.flight.clock.scheduler.stats.events)
    period_us = params.rates.control_period_us
    print(f"hover {args.duration:g} s, link {args.link}, estimator {args.estimator}: "
          f"{period_us / prof.wall_us_per_cycle:.0f}x real time (CPU)")
    print(prof.table())
    if args.top:
        profiler = cProfile.Profile()
        run = make()
        profiler.runcall(run.run)
        pstats.Stats(profiler, stream=sys.stdout).sort_stats("tottime").print_stats(args.top)
    return 0


if __name__ == "__main__":
    sys.exit(main())
