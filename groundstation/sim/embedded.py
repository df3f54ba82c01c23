"""The embedded default vehicle for ``quadgs fly``: a key-script flight against the simulation.

The same :class:`~groundstation.session.FlightSession` that flies a real ground MCU in real time
is scheduled here on the simulation clock against the embedded vehicle's serial line, so the
bytes, key semantics and mode machine are exactly those of a flight with hardware.  Lockstep by
default (as fast as the CPU allows, deterministic for a seed); ``--realtime`` paces it to the wall
clock.
"""

from __future__ import annotations

import argparse
import time

from firmware_sim.plant import Plant
from firmware_sim.scheduler import Scheduler, WallPacer
from protocol.errors import ConfigError
from protocol.preset import load_preset

from ..cli.common import write_json
from ..control.lqr import design_lqr
from ..control.predictor import StatePredictor, ack_payload_delay_s
from ..session import FlightSession, build_session
from .ideal_link import IdealSerialVehicle
from .rig import SerialRig, build_vehicle

#: How far the scheduler runs between checks of "is the session done" (simulated µs).
CHUNK_US = 50_000
#: A flight with no --duration still ends: scripts plus landing fit well inside this.
DEFAULT_LIMIT_S = 600.0


def build_embedded_flight(params, *, link: str = "nrf24", fmt: str = "binary", seed: int = 0,
                          script=None, duration_s: float | None = None, loss: str = "none",
                          data_rate: str = "1M", latency_comp: bool = True, recorder=None,
                          estimator: str = "kf", rate_cutoff_hz: float | None = None):
    """Scheduler, embedded vehicle (on the ground, disarmed) and a flight session wired up
    (``recorder``: a :class:`~groundstation.telemetry.recorder.FlightRecorder` for its logs)."""
    if link not in ("ideal", "nrf24"):
        raise ConfigError(f"unknown link {link!r} (ideal or nrf24)", key="--link")
    scheduler = Scheduler()
    design = design_lqr(params)
    if link == "nrf24":
        vehicle = build_vehicle(scheduler, params, fmt=fmt, data_rate=data_rate, loss=loss,
                                seed=seed, failsafe_timeout_s=0.5, serial_garble=0.0,
                                estimator=estimator, rate_cutoff_hz=rate_cutoff_hz)
        delay_s = ack_payload_delay_s(params, fmt, data_rate)
    else:
        plant = Plant(params)
        scheduler.add_world(plant)
        vehicle = IdealSerialVehicle(scheduler, plant, fmt=fmt)
        delay_s = 0.0
    predictor = StatePredictor(design.model, delay_s) if latency_comp and delay_s else None
    holder: dict[str, FlightSession] = {}

    def make_session(transport):
        holder["session"] = build_session(transport, params, fmt=fmt, script=script,
                                          duration_s=duration_s, design=design,
                                          predictor=predictor, recorder=recorder,
                                          command_delay_cycles=0 if link == "ideal" else 1)
        return holder["session"]

    rig = SerialRig(scheduler, vehicle, make_session)
    return scheduler, rig, holder["session"]


def fly_headless(args: argparse.Namespace) -> int:
    """``quadgs fly --headless`` against the embedded vehicle; prints/writes the result."""
    from ..cli.fly import log_paths, open_recorder

    params = load_preset(args.preset)
    recorder = open_recorder(getattr(args, "log", None))
    session = None
    try:
        scheduler, rig, session = build_embedded_flight(
            params, link=args.link or "nrf24", fmt=args.fmt, seed=args.seed,
            script=args.key_script, duration_s=args.duration,
            loss=getattr(args, "loss", None) or "none", recorder=recorder,
            estimator=getattr(args, "estimator", "kf"))
        pacer = WallPacer() if args.realtime else None
        limit_us = round((args.duration or DEFAULT_LIMIT_S) * 1e6) + CHUNK_US
        wall0 = time.perf_counter()
        while not session.done and scheduler.now_us() < limit_us:
            scheduler.run_until(scheduler.now_us() + CHUNK_US, pacer)
        wall_s = time.perf_counter() - wall0
        if not session.done:
            session.stop("time limit")
    finally:
        if recorder is not None:
            recorder.close(session)
    result = session.result()
    result["log"] = log_paths(recorder)
    sim_s = scheduler.now_us() / 1e6
    result.update({"preset": params.name, "vehicle": "embedded", "link_type": args.link or "nrf24",
                   "seed": args.seed, "sim_rtf": sim_s / wall_s if wall_s > 0 else None,
                   "true_final_pos_ned_m": [float(v) for v in rig.plant.x[9:12]],
                   "true_on_ground": rig.plant.on_ground})
    write_json(result, args.json)
    if args.json != "-":
        from ..cli.fly import summary_line
        print(summary_line(result))
    return 0
