"""``quadgs fly``: fly with the keyboard (TUI) or a key script (``--headless``).

Every flight is built by :func:`groundstation.flight.build_flight` from a link URL
(:mod:`groundstation.links.registry`):

* ``--serial PORT|URL``: a ground MCU on a serial port, a pty (``quadsim --pty``),
  ``socket://HOST:PORT`` or ``loop://``, in real time;
* ``--mavlink URL``: a MAVLink vehicle;
* neither: the embedded simulated drone.  Headless, in this process on the simulation clock
  (``--link nrf24|ideal``, lockstep unless ``--realtime``); in the TUI, as a quadsim child on a
  pty.

Real-time headless flights run on the one wall-clock loop (:mod:`groundstation.realtime`): the
first Ctrl+C lands (Esc), a second kills the motors and stops.  Nobody answering within
``--peer-timeout`` is a one-line error, exit 2.  ``--log FILE.tlog`` records the flight (the TUI
always records, by default to ``runs/<time>.tlog``).  The key script is parsed before anything
is opened, so a bad ``--keys`` fails at once.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from protocol.errors import ConfigError

from ..flight import DEFAULT_PEER_TIMEOUT_S, FlightSpec
from ..links.registry import SimVehicle
from .common import (
    add_preset_option,
    baud_rate,
    nonneg_float,
    nonneg_int,
    positive_float,
    write_json,
)


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "fly", help="fly with the keyboard (TUI) or a key script (--headless)",
        description="Fly a vehicle: the embedded simulated drone by default, or a ground MCU "
                    "on --serial. Keys (KTH thesis Table 7): W/S +-u, A/D -+v, E/Q +-yaw, "
                    "Space/C up/down, H hover, L land, R track, T arm and take off, "
                    "K kill (twice), Esc quit.")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--serial", metavar="PORT|URL", default=None,
                       help="a serial port, pty path, socket://HOST:PORT or loop://")
    where.add_argument("--mavlink", metavar="URL", default=None,
                       help="a MAVLink vehicle, e.g. udpin:127.0.0.1:14550")
    p.add_argument("--baud", type=baud_rate, default=115200, metavar="N",
                   help="serial line rate (default 115200)")
    add_preset_option(p)
    p.set_defaults(preset=None)  # per vehicle: kth, or borgwarner for the Pixhawk
    p.add_argument("--format", dest="fmt", choices=("binary", "ascii"), default=None,
                   help="pin the state/PWM wire format (default: follow the peer's heartbeat; "
                        "binary for the embedded drone)")
    p.add_argument("--link", choices=("ideal", "nrf24", "pixhawk"), default=None,
                   help="embedded vehicle only: the emulated nRF24 link of the KTH drone "
                        "(default), the ideal link, or a Pixhawk-class drone over MAVLink")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="N",
                   help="embedded vehicle only: run seed")
    p.add_argument("--estimator", choices=("kf", "kth-kf", "truth"), default="kf",
                   help="embedded vehicle only: what the drone reports — its Kalman filter on "
                        "simulated sensors (default), the KTH thesis's filter, or the true state")
    p.add_argument("--loss", default=None, metavar="MODEL",
                   help="embedded vehicle only: radio loss model (quadsim --loss), e.g. "
                        "ge:p_good=0,p_bad=0.8,good_ms=2000,bad_ms=300")
    p.add_argument("--log", metavar="FILE.tlog", default=None,
                   help="record telemetry here (and the link's logs beside it); the TUI "
                        "records to runs/<time>.tlog by default")
    p.add_argument("--setup", default=None, metavar="N",
                   help="the simulated drone flies the preset's power-train setup N")
    p.add_argument("--rig", choices=("roll", "pitch", "yaw", "z"), default=None,
                   help="the simulated drone sits on the tuning rig with this axis free")
    p.add_argument("--spikes", default=None, metavar="SPEC",
                   help="motor-current spikes rate_hz=R,amp_a=A,dur_ms=D (needs --setup)")
    p.add_argument("--headless", action="store_true", help="no screen: fly --keys")
    p.add_argument("--keys", metavar="SCRIPT", default=None,
                   help='key script, e.g. "t,space*5,w*3,h,l,wait:2.5"')
    p.add_argument("--key-interval", type=nonneg_float, default=1.0, metavar="S",
                   help="seconds after each scripted key (default 1)")
    p.add_argument("--duration", type=positive_float, default=None, metavar="S",
                   help="end the flight after this many seconds")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON ('-' for stdout)")
    p.add_argument("--realtime", action="store_true",
                   help="embedded vehicle: pace to the wall clock (default: lockstep)")
    p.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                   help="MAVLink: sign what is sent and accept only signed packets (a file "
                        "of 64 hex characters, or a passphrase)")
    p.add_argument("--pwm-key", type=Path, default=None, metavar="FILE",
                   help="nRF24 link: sign every motor command with this key (64 hex "
                        "characters, mode 0600; give the drone the same file); the counter "
                        "is kept in FILE.counter")
    p.add_argument("--peer-timeout", type=positive_float, default=DEFAULT_PEER_TIMEOUT_S,
                   metavar="S", help="give up if the vehicle says nothing for this long "
                                     f"(default {DEFAULT_PEER_TIMEOUT_S:g})")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..teleop.script import parse_key_script

    args.key_script = None if args.keys is None else parse_key_script(args.keys,
                                                                      args.key_interval)
    if not args.headless:
        return fly_tui(args)
    return fly_headless(args)


#: The preset each embedded vehicle flies unless ``--preset`` says otherwise.
DEFAULT_PRESETS = {"pixhawk": "borgwarner"}
#: What the TUI starts for ``--link``: the embedded drone as a child process.
TUI_CHILD_LINKS = {"nrf24": "pty:", "pixhawk": "quadsim-pixhawk:"}


def tui_spec(args: argparse.Namespace) -> FlightSpec:
    """The flight the TUI flies for these options; refuses what it cannot fly."""
    from ..telemetry.recorder import default_log_path

    if args.link == "ideal":
        raise ConfigError("the TUI flies the embedded drone over its emulated nRF24 link "
                          "(quadsim); --link ideal is for --headless flights", key="--link")
    log_path = Path(args.log) if args.log else default_log_path()
    if args.serial is None and args.mavlink is None:
        # the embedded vehicles as child processes, flown over a pty or UDP as hardware is
        url = TUI_CHILD_LINKS[args.link or "nrf24"]
    else:
        url = vehicle_url(args, "")
    return flight_spec(args, url=url, log_path=log_path, debug_cut=True)


def fly_tui(args: argparse.Namespace) -> int:
    """The TUI flight; its closing lines on the terminal; exit status 2 if it failed."""
    from ..loop_timing import timing_line
    from ..tui.launch import fly_in_tui

    backend = fly_in_tui(tui_spec(args))
    result = backend.result
    try:
        if result is not None:
            write_json(result, args.json)
            if args.json != "-":
                print(summary_line(result))
                if result.get("loop"):
                    print(timing_line(result["loop"]))
                logs = result.get("log") or {}
                print("log: " + ", ".join(v for v in logs.values() if v))
                if result.get("vehicle_summary"):
                    print(result["vehicle_summary"])
        if backend.error:
            print(f"quadgs: error: {backend.error}", file=sys.stderr)
    except OSError:
        pass  # no terminal left to tell (SIGHUP): the logs have it all
    return 2 if backend.error is not None else 0


def vehicle_url(args: argparse.Namespace, default_url: str) -> str:
    """The link URL the options mean (``default_url`` for the embedded drone)."""
    if args.serial is not None:
        return args.serial
    if args.mavlink is not None:
        return f"mavlink:{args.mavlink}"
    if args.link is not None:
        return f"embedded:{args.link}"
    return default_url


def flight_spec(args: argparse.Namespace, *, url: str, log_path: Path | None,
                debug_cut: bool = False) -> FlightSpec:
    """The :class:`FlightSpec` of ``quadgs fly`` options, flying ``url``."""
    preset = args.preset or DEFAULT_PRESETS.get(args.link, "kth")
    return FlightSpec(
        url=url, preset=preset, fmt=args.fmt, baud=args.baud,
        sim=SimVehicle(preset=preset, seed=args.seed, loss=args.loss or "none",
                       estimator=args.estimator, setup=args.setup, rig=args.rig,
                       spikes=args.spikes),
        realtime=args.realtime, script=args.key_script, duration_s=args.duration,
        peer_timeout_s=args.peer_timeout, log_path=log_path, debug_cut=debug_cut,
        signing_key=args.signing_key, pwm_key=args.pwm_key)


def fly_headless(args: argparse.Namespace) -> int:
    """A scripted flight without a screen; prints/writes the result, returns the exit status."""
    from ..flight import build_flight

    spec = flight_spec(args, url=vehicle_url(args, "embedded:nrf24"),
                       log_path=Path(args.log) if args.log else None)
    flight = build_flight(spec)
    if flight.clock.realtime:
        flight.session.subscribe(_print_notices)
    try:
        # a safety net past the session's own end (its duration, the script, the landing)
        flight.run(limit_s=None if args.duration is None else args.duration + 1.0)
    finally:
        flight.close("interrupted")
    result = flight.result()
    write_json(result, args.json)
    if args.json != "-":
        print(summary_line(result))
    if result["error"] is not None:
        print(f"quadgs: error: {result['error']}", file=sys.stderr)
        return 2
    return 0


def _print_notices(event) -> None:
    """Real-time flights tell the terminal what the log is told (a peer's format, Ctrl+C)."""
    from ..events import LinkLost, Notice

    if isinstance(event, Notice):
        print(f"quadgs fly: {event.text}", file=sys.stderr)
    elif isinstance(event, LinkLost):
        print("quadgs fly: LINK LOST: no state from the vehicle", file=sys.stderr)


def summary_line(r: dict) -> str:
    link = r["link"]
    alt = "n/a" if r["max_alt_m"] is None else f"{r['max_alt_m']:.2f} m"
    rtt = "n/a" if link.get("rtt_ms") is None else f"{link['rtt_ms']:.0f} ms"
    return (f"fly: {r['final_mode']} after {r['duration_s']:.1f} s ({r['end_reason']}), "
            f"max alt {alt}; link {link['kind']} {link.get('peer_format')}: sent "
            f"{link['sent']}, acked {link['acked']}, lost {link['lost']}, states "
            f"{link['states_received']} (missed {link['states_missed']}), crc errors "
            f"{link['crc_errors']}, resyncs {link['resyncs']}, failsafe events "
            f"{link['failsafe_events']}, link lost {link['link_lost_events']}x, rtt {rtt}")
