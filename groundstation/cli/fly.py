"""``quadgs fly``: fly with the keyboard (TUI) or a key script (``--headless``).

* ``--headless --serial PORT|URL``: real time against a ground MCU on a serial port, a pty
  (``quadsim --pty``), ``socket://HOST:PORT`` or ``loop://``.  A loop polls the flight session
  with the wall clock; the first Ctrl+C lands (Esc), a second stops at once.  Nobody answering
  within ``--peer-timeout`` (no 'S' frame, no ground-MCU 'H') is a one-line error, exit 2.
* ``--headless`` without ``--serial``: the embedded simulated vehicle
  (``groundstation.sim.embedded.fly_headless``), in lockstep unless ``--realtime``.
* without ``--headless``: the TUI (``groundstation.tui.app.run``).

``--log FILE.tlog`` records the flight (MAVLink tlog plus the serial traffic log beside it,
``FILE.serial.log``), flushed record by record; the TUI always records (default
``runs/<time>.tlog``).  Real-time flights report their control-loop timing (``loop_timing``).

The key script is parsed before anything is opened, so a bad ``--keys`` fails at once.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time

from protocol.errors import ConfigError, QuadstackError

from .common import (
    add_preset_option,
    baud_rate,
    nonneg_float,
    nonneg_int,
    positive_float,
    write_json,
)

POLL_PERIOD_S = 0.001
DEFAULT_PEER_TIMEOUT_S = 3.0

# the wall clock, only here (tests replace these two)
_clock_ns = time.monotonic_ns
_sleep = time.sleep


class PeerTimeoutError(QuadstackError):
    """Nobody answered on the serial link."""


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
                       help="a MAVLink vehicle (not available yet: issue 6/7)")
    p.add_argument("--baud", type=baud_rate, default=115200, metavar="N",
                   help="serial line rate (default 115200)")
    add_preset_option(p)
    p.add_argument("--format", dest="fmt", choices=("binary", "ascii"), default="binary",
                   help="state/PWM wire format (default binary)")
    p.add_argument("--link", choices=("ideal", "nrf24"), default=None,
                   help="embedded vehicle only: the emulated link")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="N",
                   help="embedded vehicle only: run seed")
    p.add_argument("--estimator", choices=("kf", "kth-kf", "truth"), default="kf",
                   help="embedded vehicle only: what the drone reports — its Kalman filter on "
                        "simulated sensors (default), the KTH thesis's filter, or the true state")
    p.add_argument("--loss", default=None, metavar="MODEL",
                   help="embedded vehicle only: radio loss model (quadsim --loss), e.g. "
                        "ge:p_good=0,p_bad=0.8,good_ms=2000,bad_ms=300")
    p.add_argument("--log", metavar="FILE.tlog", default=None,
                   help="record telemetry here (and FILE.serial.log beside it); the TUI "
                        "records to runs/<time>.tlog by default")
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
    p.add_argument("--peer-timeout", type=positive_float, default=DEFAULT_PEER_TIMEOUT_S,
                   metavar="S", help="give up if the serial peer says nothing for this long "
                                     f"(default {DEFAULT_PEER_TIMEOUT_S:g})")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..teleop.script import parse_key_script

    args.key_script = None if args.keys is None else parse_key_script(args.keys,
                                                                      args.key_interval)
    if args.mavlink is not None:
        raise ConfigError("MAVLink (Pixhawk-class) vehicles are not available yet (issue 6/7); "
                          "fly the embedded drone (no option) or a ground MCU with --serial",
                          key="--mavlink")
    if not args.headless:
        return _delegate("groundstation.tui.app", "run", args,
                         "the TUI is not available yet; use --headless --keys SCRIPT")
    if args.serial is None:
        return _delegate("groundstation.sim.embedded", "fly_headless", args,
                         "the embedded simulated vehicle is not available yet; "
                         "fly a ground MCU with --serial PORT|URL")
    return fly_serial_headless(args)


def _delegate(module_name: str, function: str, args: argparse.Namespace, missing: str) -> int:
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        missing_name = exc.name or ""
        if missing_name != module_name and not module_name.startswith(missing_name + "."):
            raise  # something the module itself imports is broken: a bug, not "not built"
        raise ConfigError(missing) from None
    return int(getattr(module, function)(args) or 0)


def fly_serial_headless(args: argparse.Namespace) -> int:
    """Real-time scripted flight against ``args.serial``; returns the exit status."""
    from protocol.preset import load_preset

    from ..links.transports import open_serial
    from ..loop_timing import LoopTimer
    from ..session import build_session

    if args.loss is not None:
        raise ConfigError("--loss sets the embedded drone's radio; a real link has its own",
                          key="--loss")
    params = load_preset(args.preset)
    recorder = open_recorder(args.log)
    timer = LoopTimer()
    session = None
    try:
        transport = open_serial(args.serial, args.baud)
        try:
            session = build_session(transport, params, fmt=args.fmt, script=args.key_script,
                                    duration_s=args.duration, recorder=recorder, timer=timer)
            error = run_realtime(session, url=args.serial, peer_timeout_s=args.peer_timeout)
        finally:
            transport.close()
    finally:
        if recorder is not None:
            recorder.close(session)
    result = session.result()
    result.update({"preset": params.name, "serial": args.serial, "baud": args.baud,
                   "error": error, "loop_timing": timer.summary(), "log": log_paths(recorder)})
    write_json(result, args.json)
    if args.json != "-":
        print(summary_line(result))
    if error is not None:
        print(f"quadgs: error: {error}", file=sys.stderr)
        return 2
    return 0


def open_recorder(path: str | None):
    """The flight's logs for ``--log PATH`` (None: no logs)."""
    if path is None:
        return None
    from ..telemetry.recorder import FlightRecorder

    return FlightRecorder(path)


def log_paths(recorder) -> dict | None:
    if recorder is None:
        return None
    return {"tlog": str(recorder.tlog_path), "traffic": str(recorder.traffic_path)}


def run_realtime(session, *, url: str, peer_timeout_s: float = DEFAULT_PEER_TIMEOUT_S,
                 poll_period_s: float = POLL_PERIOD_S) -> str | None:
    """Poll ``session`` with wall µs until it is done; the error that ended it, or None.

    Raises
    ------
    PeerTimeoutError
        No 'S' frame and no ground-MCU heartbeat within ``peer_timeout_s``.
    """
    from ..links.transports import TransportClosedError

    t0_ns = _clock_ns()
    peer_timeout_us = round(peer_timeout_s * 1e6)
    interrupts = 0
    now_us = 0
    while not session.done:
        try:
            now_us = (_clock_ns() - t0_ns) // 1000
            session.poll(now_us)
            if not session.link.peer_seen and now_us >= peer_timeout_us:
                raise PeerTimeoutError(
                    f"no answer from {url} within {peer_timeout_s:g} s (no state frame or "
                    f"ground-MCU heartbeat; is the vehicle running, the baud rate right?)")
            _sleep(poll_period_s)
        except TransportClosedError as exc:
            session.stop("peer closed")
            return str(exc)
        except KeyboardInterrupt:
            interrupts += 1
            if interrupts >= 2 or not session.link.peer_seen:
                session.stop("interrupted")
                return None
            session.press("esc", now_us)
            print("quadgs fly: landing (Ctrl+C again to stop now)", file=sys.stderr)
    return None


def summary_line(r: dict) -> str:
    link = r["link"]
    alt = "n/a" if r["max_alt_m"] is None else f"{r['max_alt_m']:.2f} m"
    rtt = "n/a" if link["rtt_ms"] is None else f"{link['rtt_ms']:.0f} ms"
    return (f"fly: {r['final_mode']} after {r['duration_s']:.1f} s ({r['end_reason']}), "
            f"max alt {alt}; link {link['format']}: sent {link['sent']}, "
            f"acked {link['acked']}, lost {link['lost']}, states {link['states_received']} "
            f"(missed {link['states_missed']}), crc errors {link['crc_errors']}, "
            f"resyncs {link['resyncs']}, failsafe events {link['failsafe_events']}, "
            f"link lost {link['link_lost_events']}x, rtt {rtt}")
