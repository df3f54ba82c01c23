"""``quadsim --vehicle pixhawk``: the Pixhawk alone in lockstep, or in real time on UDP.

Real time: the vehicle's datagram link is bridged to a UDP socket
(:class:`~firmware_sim.udp_bridge.UdpBridge`); the first stdout line is ``udp:HOST:PORT``, where it
receives; simulated time 0 is the wall clock's now (the signing clock follows it); the run ends
at ``--duration`` or a signal and prints a one-line summary on stderr.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time

from firmware_sim.scheduler import Scheduler
from protocol.errors import ConfigError
from protocol.mavlink import SigningKey

from .estimator import EstimateNoise
from .vehicle import DEFAULT_EPOCH_UNIX_US, PixhawkVehicle


def build_pixhawk(args: argparse.Namespace, *, epoch_unix_us: int = DEFAULT_EPOCH_UNIX_US):
    """(scheduler, vehicle) as the command line asks."""
    from protocol.preset import load_preset

    params = load_preset(args.preset)
    if params.actuation != "rotors":
        raise ConfigError("the pixhawk vehicle needs a rotor preset (its cascade mixes rotor "
                          "speeds)", source=str(args.preset))
    key = SigningKey.read(args.signing_key) if args.signing_key is not None else None
    scheduler = Scheduler()
    noise = EstimateNoise.none() if args.estimator == "truth" else EstimateNoise()
    vehicle = PixhawkVehicle(scheduler, params, seed=args.seed, signing=key,
                             epoch_unix_us=epoch_unix_us, noise=noise)
    return scheduler, vehicle


def summary_line(stats: dict, report) -> str:
    """The one line on stderr after a real-time run: the MAVLink link, the vehicle, lateness."""
    link, mav = stats["mavlink"]["link"], stats["mavlink"]
    bridge = report.bridge
    commands = sum(mav["commands"].values())
    return (f"quadsim: stopped ({report.reason}) after {report.sim_s:.1f} s: udp in "
            f"{bridge.datagrams_in} datagrams ({bridge.bytes_in} B) out {bridge.datagrams_out} "
            f"({bridge.bytes_out} B) dropped {bridge.bytes_dropped} B; mavlink packets "
            f"{link['packets']}, rejected {link['rejected']} (unsigned {link['unsigned']}, "
            f"bad signature {link['bad_signature']}, replayed {link['replayed']}), bad crc "
            f"{link['bad_crc']}, seq lost {link['seq_lost']}; commands {commands}; armed "
            f"{stats['armed']}, mode {stats['mode']}, gcs failsafe events "
            f"{stats['gcs_failsafe_events']}; {report.lateness_text()}")


def run_pixhawk_realtime(args: argparse.Namespace) -> int:
    from firmware_sim import realtime, udp_bridge

    from ..cli import DEFAULT_MAVLINK

    url = args.mavlink or DEFAULT_MAVLINK
    scheduler, vehicle = build_pixhawk(args, epoch_unix_us=time.time_ns() // 1000)
    try:
        bridge = udp_bridge.UdpBridge(url)
    except OSError as exc:
        raise ConfigError(f"cannot open {url}: {exc.strerror or exc}", source="--mavlink") \
            from None
    realtime.pace_garbage_collector(scheduler)
    try:
        udp_bridge.attach_datagram_bridge(scheduler, vehicle.host, bridge)
        host, port = bridge.local_address
        print(f"udp:{host}:{port}", flush=True)
        report = realtime.run_realtime(scheduler, bridge, args.duration)
    finally:
        for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(signum, signal.SIG_IGN)
        bridge.close()
    print(summary_line(vehicle.stats(), report), file=sys.stderr, flush=True)
    return 0
