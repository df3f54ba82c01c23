"""``quadgs sim``: headless lockstep flights of the embedded vehicle, results as JSON."""

from __future__ import annotations

import argparse

from .common import add_preset_option, nonneg_int, positive_float, write_json


def register(subparsers) -> None:
    p = subparsers.add_parser("sim", help="fly a headless scenario in lockstep",
                              description="Fly a scenario against the embedded simulated "
                                          "vehicle in lockstep (deterministic for a seed).")
    p.add_argument("scenario", choices=("hover", "step", "ellipse"))
    add_preset_option(p)
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="simulated seconds (default: per scenario)")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="N")
    p.add_argument("--controller", choices=("lqr", "lqr-i", "lqr-c"), default="lqr",
                   help="discrete LQR (default), with integral action, or continuous design")
    p.add_argument("--link", choices=("ideal",), default="ideal")
    p.add_argument("--format", dest="fmt", choices=("binary", "ascii"), default="binary")
    p.add_argument("--axis", dest="step_axis", choices=("x", "y", "z"), default="x",
                   help="axis of the step scenario (z climbs)")
    p.add_argument("--step-m", type=positive_float, default=2.0, metavar="M")
    p.add_argument("--speed", type=positive_float, default=2.0, metavar="M_S",
                   help="ellipse cruise speed")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON ('-' for stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from protocol.preset import load_preset

    from ..sim.runner import SimOptions, run_scenario

    params = load_preset(args.preset)
    options = SimOptions(scenario=args.scenario, duration_s=args.duration, seed=args.seed,
                         controller=args.controller, link=args.link, fmt=args.fmt,
                         step_axis=args.step_axis, step_m=args.step_m, speed_m_s=args.speed)
    result = run_scenario(params, options)
    write_json(result, args.json)
    if args.json != "-":
        print(summary_line(result))
    return 0


def summary_line(r: dict) -> str:
    settle = "never" if r["settle_time_s"] is None else f"{r['settle_time_s']:.2f} s"
    line = (f"{r['preset']} {r['scenario']}: {r['duration_s']:.1f} s, settle {settle}, "
            f"final error {r['final_pos_err_m']:.3f} m, RMSE {r['rmse_m']:.3f} m, "
            f"max tilt {r['max_tilt_deg']:.1f} deg, PWM {r['pwm_us_min']}-{r['pwm_us_max']} us")
    if "overshoot_m" in r:
        line += f", overshoot {r['overshoot_m']:.3f} m ({r['overshoot_pct']:.1f} %)"
    return line + f", {r['sim_rtf']:.0f}x real time"
