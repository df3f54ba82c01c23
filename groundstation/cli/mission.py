"""``quadgs mission race|checkpoints|capture``: many seeded trials of a mission, JSON and plots.

Each trial is a lockstep flight of the embedded vehicle (ideal or emulated nRF24 link) with the
mission's pilot and referee; trials run in this process (``--workers 1``), a process pool, or
on a Dask cluster (``--scheduler tcp://HOST:PORT``, the ``cluster`` extra).  The same seed
gives the same results, apart from the ``timing`` fields, whatever runs them.
"""

from __future__ import annotations

import argparse
import time

from .common import nonneg_float, nonneg_int, positive_float, write_json

#: The course each mission flies when none is given.
DEFAULT_COURSES = {"race": "ae353-seven-gates", "checkpoints": "leuven-group14",
                   "capture": "wpi-capture"}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "mission", help="fly a mission many times with seeds (race, checkpoints, capture)",
        description="Fly a mission's trials in lockstep against the embedded vehicle; "
                    "summaries as JSON (DESIGN.md 7), plots as PNG.")
    p.add_argument("mission", choices=tuple(DEFAULT_COURSES))
    p.add_argument("--course", default=None, metavar="FILE",
                   help="a course TOML file or a shipped course (ae353-seven-gates, "
                        "leuven-group14, wpi-capture, example-gates); 'random' or 'random:N' "
                        "flies a course of N gates generated from each trial's seed")
    p.add_argument("--trials", type=nonneg_int, default=1, metavar="N")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="S")
    p.add_argument("--workers", type=nonneg_int, default=1, metavar="W",
                   help="processes to run the trials on (default 1: this one)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="run the trials on this Dask scheduler (needs quadstack[cluster])")
    p.add_argument("--preset", default=None,
                   help="vehicle preset (default: ae353 for race, leuven for checkpoints, wpi "
                        "for capture)")
    p.add_argument("--controller", choices=("lqr", "lqr-i", "lqg"), default=None,
                   help="lqr, lqr-i (integral action) or lqg (lqr-i on the observer); "
                        "default lqg for race, lqr for the others")
    p.add_argument("--sensors", choices=("auto", "state", "markers", "outputs"),
                   default="auto",
                   help="what the controller is fed: the link's full state, or the preset's "
                        "sensors through the observer (auto: the observer for lqg)")
    p.add_argument("--observer", dest="predictor", choices=("rigid-body", "hover"),
                   default="rigid-body",
                   help="the observer's prediction between measurements (default rigid-body)")
    p.add_argument("--unrotated-markers", action="store_true",
                   help="the course simulator's quirk: mocap markers that do not turn with "
                        "the body")
    p.add_argument("--controller-module", default=None, metavar="FILE.py",
                   help="fly your own controller (AE353 template: make_controller(), reset(), "
                        "run(**kwargs) -> [tau_x, tau_y, tau_z, f_z])")
    p.add_argument("--link", choices=("ideal", "nrf24"), default="ideal")
    p.add_argument("--payload-kg", type=nonneg_float, default=0.0, metavar="KG")
    p.add_argument("--payload-at-s", type=nonneg_float, default=0.0, metavar="S")
    p.add_argument("--speed", type=positive_float, default=None, metavar="M_S",
                   help="the planner's speed limit (default per mission)")
    p.add_argument("--accel", type=positive_float, default=None, metavar="M_S2")
    p.add_argument("--jerk", type=positive_float, default=None, metavar="M_S3")
    for name, n in (("q-diag", 12), ("r-diag", 4), ("q-int-diag", 3)):
        p.add_argument(f"--{name}", type=_weights(n), default=None, metavar=",".join(["W"] * 2),
                       help=f"LQR weights instead of the preset's ({n} comma-separated "
                            "numbers)")
    p.add_argument("--max-tilt", type=positive_float, default=80.0, metavar="DEG",
                   help="more tilt than this is a crash (default 80)")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON ('-' for stdout)")
    p.add_argument("--plot", metavar="DIR", help="write PNG figures into DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from protocol.errors import ConfigError

    from ..missions import prepare_batch
    from ..missions.montecarlo import ProgressBar, open_executor, run_batch
    from ..missions.results import batch_result

    if args.trials < 1:
        raise ConfigError("--trials must be at least 1", key="--trials")
    batch = prepare_batch(args.mission, course=args.course or DEFAULT_COURSES[args.mission],
                          trials=args.trials, seed=args.seed, preset=args.preset,
                          controller=args.controller, sensors=args.sensors,
                          link=args.link, predictor=args.predictor,
                          rotate_markers=not args.unrotated_markers,
                          controller_module=args.controller_module,
                          payload_kg=args.payload_kg, payload_at_s=args.payload_at_s,
                          speed_m_s=args.speed, accel_m_s2=args.accel, jerk_m_s3=args.jerk,
                          max_tilt_deg=args.max_tilt, keep_series=5 if args.plot else 0,
                          q_diag=args.q_diag, r_diag=args.r_diag, q_int_diag=args.q_int_diag)
    progress = None if args.quiet else ProgressBar(args.trials)
    workers = max(1, args.workers)
    t0 = time.perf_counter()
    with open_executor(workers, args.scheduler) as executor:
        per_trial = run_batch(batch.specs, executor, progress=progress)
    wall_s = time.perf_counter() - t0
    result = batch_result(batch.mission, batch.course, batch.options, seed=args.seed,
                          per_trial=per_trial, wall_s=wall_s, workers=workers,
                          executor="dask" if args.scheduler else (
                              "process-pool" if workers > 1 else "in-process"))
    if args.plot:
        from ..missions.plots import write_plots

        result["plots"] = write_plots(args.plot, batch, result, per_trial)
    write_json(result, args.json)
    if args.json != "-":
        print(summary_line(result))
    return 0


def _weights(n: int):
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {n} numbers: {text!r}") from None
        if len(values) != n or not all(v >= 0 and v == v and v != float("inf")
                                       for v in values):
            raise argparse.ArgumentTypeError(f"needs {n} finite non-negative numbers, got "
                                             f"{text!r}")
        return values

    return parse


def _block(result: dict, key: str, unit: str, digits: int = 2) -> str:
    block = result.get(key)
    if not isinstance(block, dict):
        return f"{key} -"
    return (f"{key} {block['mean']:.{digits}f} {unit} (p95 {block['p95']:.{digits}f}, "
            f"max {block['max']:.{digits}f})")


def summary_line(r: dict) -> str:
    parts = [f"{r['mission']} {r['course']} ({r['preset']}, {r['controller']}, {r['link']}): "
             f"{r['finished']}/{r['trials']} finished"]
    mission_keys = {"race": [("lap_time_s", "s", 2), ("lap_time_per_m_s", "s/m", 3),
                             ("rmse_est_m", "m", 3), ("rmse_des_m", "m", 3)],
                    "checkpoints": [("mean_checkpoint_time_s", "s", 2), ("reached", "", 1),
                                    ("max_input", "", 2), ("rmse_est_m", "m", 3)],
                    "capture": [("capture_time_s", "s", 1), ("return_time_s", "s", 1),
                                ("min_distance_m", "m", 2)]}
    for key, unit, digits in mission_keys.get(r["mission"], []):
        parts.append(_block(r, key, unit, digits))
    reasons = ", ".join(f"{k} {v}" for k, v in r["crash_reasons"].items())
    parts.append(f"crashes {sum(r['crash_reasons'].values())}" + (f" ({reasons})"
                                                                 if reasons else ""))
    t = r["timing"]
    parts.append(f"{t['wall_s']:.1f} s wall ({t['trials_per_s']:.1f} trials/s, "
                 f"{t['executor']})")
    return "; ".join(parts)
