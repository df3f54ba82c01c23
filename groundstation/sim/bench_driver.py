"""The bench's measurements of one source tree, run as a script in a child process.

``python bench_driver.py MEASUREMENT [ARG=VALUE ...]`` prints one JSON object.  The bench runs
it twice per figure, sequentially: once on this tree and once on the baseline tree (the code as
it was before the speed work, see :mod:`.baseline`), each with its tree first on ``PYTHONPATH``,
so both are measured by the same code in the same kind of process.  It therefore uses only
interfaces both trees have: ``run_scenario``/``SimOptions``, ``load_preset``,
``prepare_batch``/``run_batch``/``open_executor``.

Measurements
------------
``hover link=ideal|nrf24 estimator=truth|kf seconds=S repeats=N``
    The best real-time factor of N lockstep hovers of S simulated seconds (warm: one short
    flight first), the same on the process's CPU time (steadier on a shared machine), and the
    flight's figures (the two trees must agree on every one both report).
``race link=... trials=N workers=W``
    Trials per second of N race trials (AE353, seven gates) on W worker processes (W = 0: a
    Dask LocalCluster of two worker processes), and how many finished.
``stages link=... estimator=... seconds=S``
    Where a hover's wall time goes, per 10 ms cycle and stage of the stack
    (:mod:`.stage_profile`, loaded from this driver's own directory, so the baseline tree is
    profiled by today's profiler): µs per stage, events, Python calls and constructions.
``where``
    Where ``groundstation`` was imported from (a check that the tree asked for is the one run).
"""

from __future__ import annotations

import json
import os
import sys
import time


def _args(argv: list[str]) -> dict[str, str]:
    return dict(a.split("=", 1) for a in argv)


def hover(link: str = "ideal", estimator: str = "truth", seconds: str = "10",
          repeats: str = "3") -> dict:
    from groundstation.sim.runner import SimOptions, run_scenario
    from protocol.preset import load_preset

    params = load_preset("kth")
    run_scenario(params, SimOptions("hover", duration_s=0.2, link=link, estimator=estimator))
    best, best_cpu, figures = 0.0, 0.0, None
    for _ in range(int(repeats)):
        cpu0 = time.process_time()
        result = run_scenario(params, SimOptions("hover", duration_s=float(seconds), link=link,
                                                 estimator=estimator))
        cpu_s = time.process_time() - cpu0
        best = max(best, result.pop("sim_rtf"))
        best_cpu = max(best_cpu, result["duration_s"] / cpu_s)
        figures = json.loads(json.dumps(result, sort_keys=True))
    # the CPU-time factor: what the flight costs this process, whatever else runs on the machine
    return {"rtf": best, "cpu_rtf": best_cpu, "figures": figures}


def race(link: str = "ideal", trials: str = "100", workers: str = "1") -> dict:
    from groundstation.missions import prepare_batch
    from groundstation.missions.montecarlo import open_executor, run_batch

    n, w = int(trials), int(workers)
    batch = prepare_batch("race", course="ae353-seven-gates", trials=n, seed=0, link=link)
    run_batch(batch.specs[:1])          # warm this process (a forked pool inherits it)
    if w > 0:
        t0 = time.perf_counter()
        with open_executor(w) as executor:
            results = run_batch(batch.specs, executor)
        wall_s = time.perf_counter() - t0
    else:
        from distributed import LocalCluster

        os.environ["OPENBLAS_NUM_THREADS"] = "1"   # the workers' own processes inherit it
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, silence_logs=40) as cluster:
            with open_executor(scheduler=cluster.scheduler_address) as executor:
                run_batch(batch.specs[:2], executor)          # the workers' imports, warm
                t0 = time.perf_counter()
                results = run_batch(batch.specs, executor)
                wall_s = time.perf_counter() - t0
    return {"trials_per_s": n / wall_s, "wall_s": wall_s,
            "finished": sum(bool(r.get("finished")) for r in results)}


def stages(link: str = "nrf24", estimator: str = "truth", seconds: str = "5") -> dict:
    import importlib.util

    from groundstation.sim.runner import ScenarioRun, SimOptions
    from groundstation.sim.scenarios import build_scenario
    from protocol.preset import load_preset

    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "stage_profile.py")
    spec = importlib.util.spec_from_file_location("_bench_stage_profile", path)
    profiler = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = profiler              # dataclasses look their module up
    spec.loader.exec_module(profiler)
    params = load_preset("kth")
    duration_s = float(seconds)
    options = SimOptions("hover", duration_s=duration_s, link=link, estimator=estimator)
    scenario = build_scenario("hover", params, duration_s=duration_s)

    def make():
        return ScenarioRun(params, scenario, options)

    make().run()                                  # warm: imports, kernels, designs
    prof = profiler.profile_flight(
        make, lambda run: run.run(),
        cycles=lambda run: round(duration_s * params.rates.control_hz),
        events=lambda run: run.flight.clock.scheduler.stats.events)
    return {"wall_us_per_cycle": prof.wall_us_per_cycle, "stage_us": prof.stage_us,
            "events_per_cycle": prof.events_per_cycle, "calls_per_cycle": prof.calls_per_cycle,
            "calls_per_event": prof.calls_per_event,
            "allocations_per_cycle": prof.allocations_per_cycle}


def where() -> dict:
    import groundstation

    return {"groundstation": os.path.dirname(groundstation.__file__)}


MEASUREMENTS = {"hover": hover, "race": race, "stages": stages, "where": where}


def main(argv: list[str]) -> int:
    print(json.dumps(MEASUREMENTS[argv[0]](**_args(argv[1:]))))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
