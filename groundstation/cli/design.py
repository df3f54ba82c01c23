"""``quadgs design``: the LQR a preset gets, its closed-loop poles and the weights behind it."""

from __future__ import annotations

import argparse

import numpy as np

from .common import add_preset_option, positive_float, write_json


def register(subparsers) -> None:
    p = subparsers.add_parser("design", help="print the LQR design of a preset",
                              description="Design the hover LQR for a preset and print the "
                                          "gain K, the closed-loop poles and the Q/R used.")
    add_preset_option(p)
    p.add_argument("--controller", choices=("lqr", "lqr-i", "lqr-c"), default="lqr",
                   help="discrete LQR at the loop rate (default), with integral action on "
                        "x, y, z, or the continuous design")
    p.add_argument("--rate", type=positive_float, default=None, metavar="HZ",
                   help="loop rate of the discrete design (default: the preset's)")
    p.add_argument("--json", metavar="OUT", help="also write the design as JSON ('-': stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from protocol.preset import load_preset
    from protocol.state_vector import STATE_NAMES

    from ..control.linearise import (
        controllability_rank,
        hover_model,
        observability_rank,
        output_matrix,
    )
    from ..control.lqr import design_lqr

    params = load_preset(args.preset)
    design = design_lqr(params, integral=args.controller == "lqr-i",
                        discrete=args.controller != "lqr-c", rate_hz=args.rate)
    names = (list(STATE_NAMES) + ["fz_act", "tx_act", "ty_act", "tz_act"][
        :design.model.n_actuator_states] + (["int_x", "int_y", "int_z"] if design.integral else []))
    poles_s = design.continuous_poles()
    result = {
        "preset": params.name,
        "controller": args.controller,
        "discrete": design.discrete,
        "dt_s": design.dt_s,
        "states": names,
        "inputs": ["fz_n", "tau_x_nm", "tau_y_nm", "tau_z_nm"],
        "Q_diag": np.diag(design.Q).tolist(),
        "R_diag": np.diag(design.R).tolist(),
        "K": design.K.tolist(),
        # reference input (Leuven §4.1) for constant x, y, z, yaw targets: x_ss = Nx r and
        # u_ss = u_eq + Nu r; the loop uses flat-output references, which reduce to these
        "Nx": design.Nx.tolist(), "Nu": design.Nu.tolist(),
        "poles": [[float(z.real), float(z.imag)] for z in design.poles],
        "poles_s": [[float(s.real), float(s.imag)] for s in poles_s],
        "actuator_tau_s": design.model.actuator_tau_s,
        "model_states": design.model.n_states,
        "controllability_rank": controllability_rank(design.model),
        "observability_rank_xyz_yaw": observability_rank(
            hover_model(params), output_matrix(("x", "y", "z", "yaw"))),
    }
    if args.json != "-":
        print(format_design(result))
    write_json(result, args.json)
    return 0


def format_design(r: dict) -> str:
    lines = [f"LQR design for preset {r['preset']} ({r['controller']}, "
             + (f"discrete, dt = {r['dt_s'] * 1e3:.1f} ms" if r["discrete"] else "continuous")
             + ")",
             f"controllability rank {r['controllability_rank']}/{r['model_states']}, "
             f"observability rank from x, y, z, yaw {r['observability_rank_xyz_yaw']}/12"
             + (f"; motor lag {r['actuator_tau_s'] * 1e3:.0f} ms modelled (states *_act: the "
                "applied wrench, rebuilt from the commands sent)" if r["actuator_tau_s"] else ""),
             "",
             "Q diag: " + "  ".join(f"{n}={q:g}" for n, q in zip(r["states"], r["Q_diag"],
                                                                strict=True)),
             "R diag: " + "  ".join(f"{n}={v:g}" for n, v in zip(r["inputs"], r["R_diag"],
                                                                strict=True)),
             "", "K (rows: inputs, columns: states)",
             "        " + "".join(f"{n:>10}" for n in r["states"])]
    k_max = max(abs(k) for row in r["K"] for k in row)
    for name, row in zip(r["inputs"], r["K"], strict=True):
        # round-off of a decoupled design (1e-14) only hides the structure: print it as 0
        lines.append(f"{name:>8}" + "".join(
            f"{(k if abs(k) > 1e-9 * k_max else 0.0):>10.3g}" for k in row))
    lines += ["", "closed-loop poles" + (" (z-plane | s-plane)" if r["discrete"] else "")]
    for z, s in zip(r["poles"], r["poles_s"], strict=True):
        z_txt = f"{z[0]:+.4f}{z[1]:+.4f}j"
        lines.append(f"  {z_txt}" + (f"  |  {s[0]:+8.3f}{s[1]:+8.3f}j" if r["discrete"] else ""))
    return "\n".join(lines)
