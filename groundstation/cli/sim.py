"""``quadgs sim``: headless lockstep flights of the embedded vehicle, results as JSON."""

from __future__ import annotations

import argparse
from pathlib import Path

from protocol.wire_format import WireFormat

from .common import add_preset_option, nonneg_int, positive_float, probability, write_json

#: The tuning rig's free axes (the plant's ``RIG_FREE_STATES``).
RIG_AXES = ("roll", "pitch", "yaw", "z")


def register(subparsers) -> None:
    p = subparsers.add_parser("sim", help="fly a headless scenario in lockstep",
                              description="Fly a scenario against the embedded simulated "
                                          "vehicle in lockstep (deterministic for a seed).")
    p.add_argument("scenario", choices=("hover", "step", "ellipse", "endurance"))
    add_preset_option(p)
    p.add_argument("--setup", default=None, metavar="N",
                   help="fly the preset's power-train setup N (BLDC motors on a LiPo that "
                        "sags); endurance: a comma-separated list, default every setup")
    p.add_argument("--rig", choices=RIG_AXES, default=None,
                   help="on the tuning rig with only this axis free (step: a step of that "
                        "axis beside the linear model's response)")
    p.add_argument("--spikes", default=None, metavar="SPEC",
                   help="motor-current spikes rate_hz=R,amp_a=A,dur_ms=D (needs --setup)")
    p.add_argument("--plot", metavar="DIR", help="endurance: write the power and energy "
                                                 "figures (the thesis's Fig. 14-15) here")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="simulated seconds (default: per scenario)")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="N")
    p.add_argument("--controller", choices=("lqr", "lqr-i", "lqr-c"), default="lqr",
                   help="discrete LQR (default), with integral action, or continuous design")
    p.add_argument("--link", choices=("ideal", "nrf24"), default="ideal",
                   help="ideal (bytes cross at once) or the full emulated nRF24 + serial link")
    p.add_argument("--format", dest="fmt", choices=[fmt.value for fmt in WireFormat],
                   default=WireFormat.BINARY.value)
    p.add_argument("--data-rate", choices=("250k", "1M", "2M"), default="1M",
                   help="nRF24 air data rate")
    p.add_argument("--loss", default="none", metavar="MODEL",
                   help="nRF24 loss model: none, iid:p=0.1, ber:1e-4 or "
                        "ge:p_good=0.01,p_bad=0.95,bad_ms=50,good_ms=450[,ber=1e-5]")
    p.add_argument("--cut-link-at", type=positive_float, default=None, metavar="S",
                   help="cut the radio link for good at this time")
    p.add_argument("--failsafe-timeout", type=positive_float, default=0.5, metavar="S",
                   help="drone failsafe: motors off after this long without valid PWM")
    p.add_argument("--serial-garble", type=probability, default=0.0, metavar="P",
                   help="probability that a serial byte is replaced by garbage")
    p.add_argument("--no-latency-comp", dest="latency_comp", action="store_false",
                   help="do not predict the state over the ACK-payload delay")
    p.add_argument("--estimator", choices=("truth", "kf", "kth-kf"), default="truth",
                   help="what the drone reports: the plant's true state, our Kalman filter or "
                        "the thesis's (BNO055 + BMP280 + GNSS); kf and kth-kf need --link nrf24 "
                        "(default truth)")
    p.add_argument("--rate-cutoff", dest="rate_cutoff_hz", type=positive_float, default=None,
                   metavar="HZ", help="the estimator's Butterworth rate-filter cut-off "
                                      "(default 30; the thesis's 10 costs phase margin)")
    p.add_argument("--axis", dest="step_axis", choices=("x", "y", "z"), default="x",
                   help="axis of the step scenario (z climbs)")
    p.add_argument("--step-m", type=positive_float, default=None, metavar="M",
                   help="step size (default 2 m; on the rig 0.5 m, or 30 degrees of yaw "
                        "given in radians)")
    p.add_argument("--speed", type=positive_float, default=2.0, metavar="M_S",
                   help="ellipse cruise speed")
    p.add_argument("--pwm-key", type=Path, default=None, metavar="FILE",
                   help="--link nrf24: authenticated motor commands, the drone given the same "
                        "key (64 hex characters, mode 0600; counter in FILE.counter)")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON ('-' for stdout)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from protocol.errors import ConfigError
    from protocol.preset import load_preset

    if args.scenario == "endurance":
        return _endurance(args)
    if args.plot is not None:
        raise ConfigError("--plot draws the endurance figures", key="--plot")
    params = load_preset(args.preset, setup=args.setup)
    if args.rig is not None:
        return _rig_step(args, params)
    from ..sim.runner import run_scenario

    options = _options(args)
    if args.link == "ideal" and (args.loss != "none" or args.cut_link_at is not None
                                 or args.serial_garble):
        raise ConfigError("--loss, --cut-link-at and --serial-garble need --link nrf24")
    result = run_scenario(params, options)
    write_json(result, args.json)
    if args.json != "-":
        print(summary_line(result))
    return 0


def _options(args: argparse.Namespace):
    from ..sim.runner import SimOptions

    extra = {} if args.rate_cutoff_hz is None else {"rate_cutoff_hz": args.rate_cutoff_hz}
    return SimOptions(scenario=args.scenario, duration_s=args.duration, seed=args.seed,
                      controller=args.controller, link=args.link, fmt=args.fmt,
                      step_axis=args.step_axis,
                      step_m=2.0 if args.step_m is None else args.step_m,
                      speed_m_s=args.speed, data_rate=args.data_rate, loss=args.loss,
                      cut_link_at_s=args.cut_link_at, failsafe_timeout_s=args.failsafe_timeout,
                      serial_garble=args.serial_garble, latency_comp=args.latency_comp,
                      estimator=args.estimator, spikes=args.spikes, pwm_key=args.pwm_key,
                      **extra)


def _endurance(args: argparse.Namespace) -> int:
    from protocol.preset import load_preset, preset_setups

    from ..sim.endurance import run_endurance

    names = (tuple(n.strip() for n in args.setup.split(",")) if args.setup
             else preset_setups(args.preset))
    if not names:
        from protocol.errors import ConfigError
        raise ConfigError(f"preset {args.preset} has no power-train setups", key="--setup")
    params = {name: load_preset(args.preset, setup=name) for name in names}
    result, series = run_endurance(params, speed_m_s=args.speed, seed=args.seed)
    if args.plot is not None:
        from ..sim.endurance_plots import write_endurance_plots
        result["plots"] = write_endurance_plots(args.plot, result, series)
    write_json(result, args.json)
    if args.json != "-":
        for name, r in result["setups"].items():
            print(endurance_line(name, r))
    return 0


def endurance_line(name: str, r: dict) -> str:
    line = _endurance_figures(name, r)
    rep = r["reported"]
    if rep is not None:
        line += (f"\n  reported: {rep['flight_time_min']:.0f} min, {rep['max_current_a']:.0f} A, "
                 f"{rep['max_voltage_v']:.0f} V, {rep['rated_power_w']:.0f} W")
    return line


def _endurance_figures(name: str, r: dict) -> str:
    spent = "" if r["spent"] else " (pack not spent: time limit)"
    crossed = r["energy_threshold_time_s"]
    energy = "" if crossed is None else f" (energy threshold at {crossed / 60.0:.1f} min)"
    return (f"setup {name}: flight time {r['flight_time_s'] / 60.0:.1f} min{spent}{energy}, "
            f"{r['laps']:.0f} laps, max motor current {r['max_current_a']:.1f} A (cruise "
            f"{r['cruise_current_a']:.1f}), max motor voltage {r['max_voltage_v']:.1f} V (cruise "
            f"{r['cruise_voltage_v']:.1f}), mean power {r['rated_power_w']:.0f} W, peak "
            f"{r['peak_power_w']:.0f} W, pack {r['min_pack_voltage_v']:.2f} V at the end, "
            f"{r['sim_rtf']:.0f}x real time")


def _rig_step(args: argparse.Namespace, params) -> int:
    from protocol.errors import ConfigError

    from ..sim.rig_test import RIG_DURATION_S, run_rig_step

    if args.scenario not in ("step", "hover"):
        raise ConfigError("--rig runs a step or a hold (quadgs sim step|hover --rig AXIS)",
                          key="--rig")
    step = 0.0 if args.scenario == "hover" else args.step_m
    result = run_rig_step(params, args.rig, _options(args), step=step,
                          duration_s=args.duration or RIG_DURATION_S)
    write_json(result, args.json)
    if args.json != "-":
        nl, lin = result["nonlinear"], result["linear"]
        # angles in degrees on the screen (the JSON keeps SI), height in metres
        k, unit = (1.0, "m") if result["state"] == "z" else (57.29577951308232, "deg")
        rate = result["rate"]
        print(f"{result['preset']} rig {result['rig']} ({result['state']} free): final "
              f"{nl['final'] * k:.3f} {unit} (linear {lin['final'] * k:.3f}), overshoot "
              f"{nl['overshoot_pct']:.1f} % (linear {lin['overshoot_pct']:.1f} %), rise "
              f"{_rise(nl)} (linear {_rise(lin)}), max difference "
              f"{result['max_abs_difference'] * k:.3f} {unit}; {rate['state']} RMS "
              f"{rate['rms_true']:.2f} {rate['unit']} (seen {rate['rms_seen']:.2f}), "
              f"{result['spike_count']} spikes, locked states held: {result['locked_held']}")
    return 0


def _rise(fig: dict) -> str:
    return "-" if fig["rise_time_s"] is None else f"{fig['rise_time_s']:.2f} s"


def _settle(value) -> str:
    return "never" if value is None else f"{value:.2f} s"


def summary_line(r: dict) -> str:
    estimated = r.get("estimator", "truth") != "truth"
    # with an estimator, settling is judged on the controller's view (estimate vs reference);
    # the true errors follow it
    view = r["control"] if estimated else r
    line = (f"{r['preset']} {r['scenario']}: {r['duration_s']:.1f} s, "
            f"{'estimator ' + r['estimator'] + ', control ' if estimated else ''}"
            f"settle {_settle(view['settle_time_s'])}, final error "
            f"{view['final_pos_err_m']:.3f} m, RMSE {view['rmse_m']:.3f} m")
    if "overshoot_m" in view:
        line += f", overshoot {view['overshoot_m']:.3f} m ({view['overshoot_pct']:.1f} %)"
    if estimated:
        est = r["est_rmse"]
        line += (f"; true final error {r['final_pos_err_m']:.3f} m, RMSE {r['rmse_m']:.3f} m; "
                 f"estimate horizontal RMSE {est['horiz_pos_m']:.2f} m (raw GNSS "
                 f"{est['raw_gnss_horiz_m']:.2f} m), z {est['z_m']:.2f} m, velocity "
                 f"{max(est['u_m_s'], est['v_m_s'], est['w_m_s']):.3f} m/s")
    line += (f", max tilt {r['max_tilt_deg']:.1f} deg, "
             f"PWM {r['pwm_us_min']}-{r['pwm_us_max']} us")
    link, radio = r["link"], r.get("radio")
    if radio is not None:
        line += (f"; link {link['acked']}/{link['sent']} PWM acked, radio "
                 f"{radio['acked']}/{radio['sent']} acked, {radio['retransmits']} "
                 f"retransmits, {r['drone']['failsafe_events']} failsafe")
        if "motors_off_at_s" in r:
            line += f", motors off at {r['motors_off_at_s']:.3f} s"
    return line + f", {r['sim_rtf']:.0f}x real time"
