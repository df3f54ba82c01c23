"""``quadsim``: run a simulated vehicle alone: the Arduino drone's serial side on a pty, a TCP
port or a serial URL, or the Pixhawk's MAVLink side on UDP.

    quadsim --vehicle arduino [--preset kth] [--pty | --serial URL | --tcp PORT] [--loss MODEL]
            [--format binary|ascii] [--data-rate 250k|1M|2M] [--seed N] [--failsafe-timeout S]
            [--baud N] [--serial-error-rate P] [--pwm-key FILE] [--realtime|--lockstep]
            [--duration S]
    quadsim --vehicle pixhawk [--preset borgwarner] [--mavlink udpout:HOST:PORT | udpin:HOST:PORT]
            [--signing-key FILE] [--estimator kf|truth] [--seed N] [--realtime|--lockstep]
            [--duration S]

The Pixhawk sends to ``udpout:127.0.0.1:14550`` by default and answers whoever sends to it; its
first stdout line is ``udp:HOST:PORT``, the address it receives on (``udpin:127.0.0.1:0`` lets
the system choose the port).

Real time (the default): the first line on stdout is what the peer opens (the pty path, or the
``socket://`` URL), flushed; the vehicle starts on the ground, disarmed, and runs until
``--duration``, SIGINT/SIGTERM/SIGHUP or the peer closing, then prints a one-line summary on
stderr and exits 0.  ``--lockstep`` runs the vehicle alone, as fast as the CPU allows, for
``--duration`` and prints its statistics as JSON on stdout.  Bad arguments: one line on stderr,
exit status 2 (the exit rule of :func:`protocol.cli.run_cli`, which quadgs follows too).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

from protocol.blas_threads import one_blas_thread
from protocol.cli import (
    OneLineParser,
    UsageError,
    baud_rate,
    nonneg_int,
    port,
    positive_float,
    probability,
    run_cli,
)
from protocol.errors import ConfigError
from protocol.pwm_key import AcceptedCounterStore, read_pwm_key
from protocol.wire_format import WireFormat

VEHICLES = ("arduino", "pixhawk")
#: Each vehicle's preset when --preset is not given.
DEFAULT_PRESETS = {"arduino": "kth", "pixhawk": "borgwarner"}
DEFAULT_MAVLINK = "udpout:127.0.0.1:14550"


def build_parser() -> OneLineParser:
    p = OneLineParser(prog="quadsim", description="Run a simulated vehicle alone, its serial side "
                "exposed to a ground station in another process.")
    p.add_argument("--vehicle", choices=VEHICLES, default="arduino")
    p.add_argument("--preset", default=None, help="vehicle preset name or TOML file "
                   "(default: kth for arduino, borgwarner for pixhawk)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--pty", action="store_true", help="expose a pty (the default)")
    where.add_argument("--serial", metavar="URL", help="connect to a pyserial URL or port")
    where.add_argument("--tcp", metavar="PORT", type=port,
                       help="listen on 127.0.0.1:PORT for one client (socket://); 0 = any")
    p.add_argument("--mavlink", metavar="URL", default=None,
                   help="pixhawk: udpout:HOST:PORT (default udpout:127.0.0.1:14550) or "
                        "udpin:HOST:PORT; whoever sends to it is answered")
    p.add_argument("--signing-key", type=Path, metavar="FILE",
                   help="pixhawk: MAVLink 2 signing key: 64 hex characters, or a passphrase "
                        "(hashed with SHA-256 as MAVProxy's 'signing setup' does)")
    p.add_argument("--loss", default="none", metavar="MODEL",
                   help="air loss model: none | iid:p=P | ber:B | ge:p_good=..,p_bad=..,"
                        "good_ms=..,bad_ms=..")
    p.add_argument("--format", dest="fmt", choices=[fmt.value for fmt in WireFormat],
                   default=WireFormat.BINARY.value)
    p.add_argument("--estimator", choices=("kf", "kth-kf", "truth"), default="kf",
                   help="what the drone reports: its Kalman filter on simulated BNO055, "
                        "BMP280 and GNSS (default), the KTH thesis's filter, or the true "
                        "state (no sensors)")
    p.add_argument("--data-rate", choices=("250k", "1M", "2M"), default="1M")
    p.add_argument("--setup", default=None, metavar="N",
                   help="fly the preset's power-train setup N (arduino vehicle)")
    p.add_argument("--rig", choices=("roll", "pitch", "yaw", "z"), default=None,
                   help="sit on the tuning rig with this axis free (arduino vehicle)")
    p.add_argument("--spikes", default=None, metavar="SPEC",
                   help="motor-current spikes rate_hz=R,amp_a=A,dur_ms=D (needs --setup)")
    p.add_argument("--seed", type=nonneg_int, default=0, metavar="N")
    p.add_argument("--failsafe-timeout", type=positive_float, default=0.5, metavar="S")
    p.add_argument("--baud", type=baud_rate, default=115_200)
    p.add_argument("--serial-error-rate", type=probability, default=0.0, metavar="P",
                   help="probability that a serial byte is garbled")
    p.add_argument("--pwm-key", type=Path, metavar="FILE",
                   help="accept only motor commands signed with this 32-byte key: a file of "
                        "64 hex characters readable by its owner only (the last accepted "
                        "counter is kept beside it in FILE.accepted)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--realtime", action="store_true", help="paced to the wall clock "
                      "(the default)")
    mode.add_argument("--lockstep", action="store_true", help="alone, unpaced, for --duration; "
                      "statistics as JSON on stdout")
    p.add_argument("--duration", type=positive_float, metavar="S")
    return p


def _check(args: argparse.Namespace) -> None:
    if args.preset is None:
        args.preset = DEFAULT_PRESETS[args.vehicle]
    if args.vehicle == "pixhawk":
        _check_pixhawk(args)
    elif args.mavlink is not None or args.signing_key is not None:
        raise UsageError("quadsim: --mavlink and --signing-key are for --vehicle pixhawk (the "
                         "arduino vehicle's side is serial)")
    if args.lockstep:
        if args.duration is None:
            raise UsageError("quadsim: --lockstep needs --duration")
        if args.pty or args.serial or args.tcp is not None:
            raise UsageError("quadsim: --lockstep runs the vehicle alone; it cannot bridge a "
                             "real-time peer (drop --pty/--serial/--tcp)")
    if args.pwm_key is not None and WireFormat(args.fmt).signed_pwm_format is None:
        raise UsageError("quadsim: --pwm-key needs --format binary")


def _check_pixhawk(args: argparse.Namespace) -> None:
    if args.setup is not None or args.rig is not None or args.spikes is not None:
        raise UsageError("quadsim: --setup, --rig and --spikes are for --vehicle arduino")
    if args.pty or args.serial or args.tcp is not None or args.pwm_key is not None:
        raise UsageError("quadsim: the pixhawk vehicle speaks MAVLink over UDP (--mavlink); "
                         "--pty/--serial/--tcp/--pwm-key are for --vehicle arduino")
    if args.estimator not in ("kf", "truth"):
        raise UsageError("quadsim: the pixhawk vehicle reports its estimate (kf) or the "
                         "truth (truth)")
    if args.lockstep and args.mavlink is not None:
        raise UsageError("quadsim: --lockstep runs the vehicle alone; it cannot bridge a "
                         "real-time peer (drop --mavlink)")
    if args.mavlink is not None:
        from protocol.udp_url import parse_udp_url

        try:
            parse_udp_url(args.mavlink)
        except ValueError as exc:
            raise UsageError(f"quadsim: --mavlink: {exc}") from None


def _build(args: argparse.Namespace):
    if args.vehicle == "pixhawk":
        from firmware_sim.pixhawk.run import build_pixhawk

        return build_pixhawk(args)
    from firmware_sim.plant.spikes import SpikeSpec
    from firmware_sim.radio import parse_loss
    from firmware_sim.scheduler import Scheduler
    from firmware_sim.vehicle import ArduinoVehicle
    from protocol.preset import load_preset

    parse_loss(args.loss)                  # fail on a bad model before anything starts
    params = load_preset(args.preset, setup=args.setup)
    spikes = None if args.spikes is None else SpikeSpec.parse(args.spikes)
    key = memory = None
    if args.pwm_key is not None:
        key = read_pwm_key(args.pwm_key)
        # the drone's EEPROM: its last accepted counter outlives this process
        memory = AcceptedCounterStore.beside(args.pwm_key, key)
    scheduler = Scheduler()
    vehicle = ArduinoVehicle(scheduler, params, fmt=args.fmt, data_rate=args.data_rate,
                             loss=args.loss, seed=args.seed,
                             failsafe_timeout_s=args.failsafe_timeout, baud=args.baud,
                             serial_byte_error_rate=args.serial_error_rate, auth_key=key,
                             estimator=args.estimator, rig=args.rig, spikes=spikes,
                             counter_memory=memory)
    return scheduler, vehicle


def _open_bridge(args: argparse.Namespace):
    from firmware_sim import realtime

    if args.serial:
        try:
            return realtime.SerialUrlBridge(args.serial, args.baud)
        except Exception as exc:           # pyserial raises SerialException/ValueError/OSError
            raise ConfigError(f"cannot open {args.serial}: {exc}", source="--serial") from None
    if args.tcp is not None:
        try:
            return realtime.TcpBridge(args.tcp)
        except OSError as exc:
            raise ConfigError(f"cannot listen on 127.0.0.1:{args.tcp}: {exc.strerror or exc}",
                              source="--tcp") from None
    return realtime.PtyBridge()


def summary_line(stats: dict, report) -> str:
    """The one-line summary printed on stderr at the end of a real-time run: link and firmware
    counters, then how late the paced events ran (the largest lateness, the late events, and
    every paced event per lateness bin in ms, e.g. ``<=1:9980 1-2:15 2-5:5 ... >100:0``)."""
    r, s, g, d = stats["radio"], stats["serial"], stats["ground_mcu"], stats["drone"]
    return (f"quadsim: stopped ({report.reason}) after {report.sim_s:.1f} s: radio sent "
            f"{r['sent']} acked {r['acked']} lost {r['lost']} crc_errors {r['crc_errors']}; "
            f"serial {s['bytes']} B ({s['corrupted']} corrupted), peer in "
            f"{report.bridge.bytes_in} B out {report.bridge.bytes_out} B dropped "
            f"{report.bridge.bytes_dropped} B; resyncs {g['resyncs']}; armed {d['armed']}, "
            f"failsafe_events {d['failsafe_events']}, pwm_valid {d['pwm_valid']}, "
            f"pwm_rejected {_rejected_text(d['pwm_rejected'])}; {report.lateness_text()}")


def _rejected_text(rejected: dict) -> str:
    """The commands the drone refused, in all and by cause: ``3 (replay 2, tag 1)``."""
    causes = ", ".join(f"{cause} {n}" for cause, n in sorted(rejected.items()) if n)
    return f"{sum(rejected.values())}" + (f" ({causes})" if causes else "")


def _run(args: argparse.Namespace) -> int:
    from firmware_sim import realtime

    if args.vehicle == "pixhawk" and not args.lockstep:
        from firmware_sim.pixhawk.run import run_pixhawk_realtime

        return run_pixhawk_realtime(args)
    scheduler, vehicle = _build(args)
    if args.lockstep:
        scheduler.run_until(round(args.duration * 1e6))
        json.dump(vehicle.stats(), sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    bridge = _open_bridge(args)
    realtime.pace_garbage_collector(scheduler)
    try:
        realtime.attach_bridge(scheduler, vehicle.host, bridge)
        print(bridge.endpoint, flush=True)
        report = realtime.run_realtime(scheduler, bridge, args.duration)
    finally:
        # the run is over: a signal arriving now (a parent closing the pty, then sending
        # SIGTERM) must not cut the summary short
        for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(signum, signal.SIG_IGN)
        bridge.close()
    print(summary_line(vehicle.stats(), report), file=sys.stderr, flush=True)
    return 0


def _interrupt(signum, _frame):
    raise KeyboardInterrupt


def _stopped_before_start() -> int:
    # a signal before the run loop took over: not a failure, but say why nothing ran
    print("quadsim: stopped before the run started", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    one_blas_thread()     # a real-time vehicle shares two cores with the ground station
    # until the run loop installs its own handlers, SIGTERM/SIGHUP end startup quietly
    for signum in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, _interrupt)

    def command() -> int:
        args = build_parser().parse_args(argv)
        _check(args)
        return _run(args)

    return run_cli("quadsim", command, interrupted=_stopped_before_start)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
