"""``quadgs follow``: a Pixhawk-class drone follows and films a test car from its CAN data.

    quadgs follow --can-log drive.blf [--dbc FILE ...] [--speed max|X] [--mavlink URL]
                  [--filter cf|ekf] [--truth drive_truth.csv] [--json OUT] [--plot DIR]
                  [--track-csv FILE] [--signing-key FILE] [--tui]

The log (any python-can format, by suffix) or a live bus (``--can-interface virtual|socketcan
--can-channel CH``) is replayed through the car-state filter and the follow reference into
MAVLink set-points and gimbal aims.  ``--speed max`` (the default) flies the embedded Pixhawk in
lockstep, as fast as the CPU allows; ``--speed X`` replays at the log's timing × X against a
vehicle in real time: ``--mavlink URL``, or the embedded Pixhawk as a quadsim child.  The drone
takes off, follows once the car is known, and lands when the drive is over.  ``--tui`` watches
it in the ground station's screen (real time).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from protocol.errors import ConfigError

from .common import nonneg_int, positive_float, write_json


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "follow", help="follow and film a test car from its CAN log or bus",
        description="A Pixhawk-class drone follows a test car: CAN replay or live bus -> "
                    "complementary filter -> follow reference -> MAVLink set-points and "
                    "gimbal aims.")
    car = p.add_mutually_exclusive_group(required=True)
    car.add_argument("--can-log", type=Path, metavar="FILE",
                     help="a CAN log: .asc .blf .log .csv .trc (optionally .gz)")
    car.add_argument("--can-interface", metavar="NAME",
                     help="a live bus: python-can interface (virtual, socketcan, pcan, ...)")
    p.add_argument("--can-channel", default="vcan0", metavar="CH",
                   help="the live bus's channel (default vcan0)")
    p.add_argument("--dbc", type=Path, action="append", default=[], metavar="FILE",
                   help="a DBC file added to the shipped VBOX and test-car ones (repeatable)")
    p.add_argument("--speed", default="max", metavar="max|X",
                   help="replay speed: max (lockstep, default) or a factor on the log's timing")
    p.add_argument("--mavlink", metavar="URL", default=None,
                   help="fly a real vehicle (udpin:HOST:PORT or udpout:HOST:PORT), real time")
    p.add_argument("--filter", dest="filter_name", choices=("cf", "ekf"), default="cf",
                   help="car-state filter: the Linköping complementary filter (default) or "
                        "the EKF beside it")
    p.add_argument("--truth", type=Path, default=None, metavar="CSV",
                   help="the car's true track (a generated drive's truth CSV): error figures")
    p.add_argument("--standoff", type=positive_float, default=20.0, metavar="M",
                   help="horizontal distance to keep from the car (default 20)")
    p.add_argument("--altitude", type=positive_float, default=10.0, metavar="M",
                   help="height above the car's ground (default 10)")
    p.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                   help="MAVLink signing key file (64 hex characters or a passphrase)")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="N",
                   help="embedded vehicle: run seed")
    p.add_argument("--log", type=Path, default=None, metavar="FILE.tlog",
                   help="record the flight (and every MAVLink packet beside it)")
    p.add_argument("--track-csv", type=Path, default=None, metavar="FILE",
                   help="one row per 10 ms: fused car, drone, gimbal (absolute), distance")
    p.add_argument("--plot", type=Path, default=None, metavar="DIR",
                   help="write follow_map.png and follow_errors.png here")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON ('-' for stdout)")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="end the flight after this many seconds")
    p.add_argument("--tui", action="store_true", help="watch (and steer) it in the TUI")
    p.set_defaults(func=run)


def follow_spec(args: argparse.Namespace):
    """The :class:`~groundstation.follow.run.FollowSpec` of the options."""
    from ..flight import FlightSpec
    from ..follow.run import FollowSpec
    from ..follow.shortest_path import FollowConfig
    from ..links.registry import SimVehicle
    from ..telemetry.recorder import default_log_path

    lockstep = args.speed == "max"
    speed = 1.0 if lockstep else _speed(args.speed)
    if lockstep and (args.mavlink is not None or args.tui):
        raise ConfigError("--speed max is lockstep with the embedded drone; a real vehicle "
                          "or the TUI needs --speed X (e.g. 1)", key="--speed")
    if args.mavlink is not None:
        url = args.mavlink
    else:
        url = "embedded:pixhawk" if lockstep else "quadsim-pixhawk:"
    log = args.log if args.log is not None or not args.tui else default_log_path()
    flight = FlightSpec(url=url, preset="borgwarner", sim=SimVehicle(preset="borgwarner",
                                                                      seed=args.seed),
                        duration_s=args.duration, log_path=log, debug_cut=args.tui,
                        signing_key=args.signing_key)
    bus = None if args.can_interface is None else f"{args.can_interface}:{args.can_channel}"
    return FollowSpec(flight=flight, can_log=args.can_log, can_bus=bus, dbc=tuple(args.dbc),
                      speed=speed, filter_name=args.filter_name, truth=args.truth,
                      auto=not args.tui, track_csv=args.track_csv,
                      follow=FollowConfig(standoff_m=args.standoff, altitude_m=args.altitude,
                                          max_speed_m_s=20.0))


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 < value < float("inf"):
        raise ConfigError(f"--speed is max or a positive factor, not {text!r}", key="--speed")
    return value


def run(args: argparse.Namespace) -> int:
    spec = follow_spec(args)
    if args.tui:
        from ..tui.launch import fly_in_tui

        backend = fly_in_tui(spec)
        result, error = backend.result, backend.error
    else:
        result, error = fly_follow(spec, args.plot)
    if result is not None:
        write_json(result, args.json)
        if args.json != "-":
            print(summary_line(result))
    if error:
        print(f"quadgs: error: {error}", file=sys.stderr)
        return 2
    return 0


def fly_follow(spec, plot_dir: Path | None) -> tuple[dict, str | None]:
    """Fly the follow run headless; its result and the error that ended it (or None)."""
    from ..follow.plots import write_plots

    run = spec.build()
    try:
        run.run()
    finally:
        run.close("interrupted")
    result = run.result()
    if plot_dir is not None:
        result["plots"] = [str(p) for p in write_plots(plot_dir, run.metrics, run.truth,
                                                       run.follower.origin)]
    return result, result["error"]


def _fmt(block, key="rms", unit="") -> str:
    if block is None:
        return "n/a"
    value = block[key] if isinstance(block, dict) else block
    return f"{value:.2f}{unit}"


def summary_line(r: dict) -> str:
    return (f"follow: {r['final_mode']} after {r['duration_s']:.1f} s ({r['end_reason']}), "
            f"followed {r['follow_time_s']:.1f} s; car RMSE raw {_fmt(r['car_rmse_raw_m'])} m, "
            f"fused {_fmt(r['car_rmse_fused_m'])} m; follow distance error "
            f"{_fmt(r['follow_dist_err_m'])} m RMS, gimbal {_fmt(r['gimbal_err_deg'])} deg RMS;"
            f" CAN frames {r['frames_read']} read, {r['frames_decoded']} decoded, "
            f"{r['frames_rejected']} rejected")
