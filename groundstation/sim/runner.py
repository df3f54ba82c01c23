"""Lockstep headless flights: plant, link and ground station on one scheduler.

``run_scenario`` is what ``quadgs sim`` and the benchmarks call.  Everything runs on the
simulated clock; the only wall-clock reading is the real-time factor reported at the end.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from firmware_sim.mcu.estimator_source import DEFAULT_RATE_CUTOFF_HZ
from firmware_sim.plant import Plant
from firmware_sim.scheduler import Scheduler, s_to_us
from firmware_sim.vehicle import ESTIMATORS, ArduinoVehicle
from protocol.errors import ConfigError
from protocol.preset import VehicleParams

from ..autopilot import Autopilot, TrajectoryPilot
from ..control.loop import ControlLoop
from ..control.lqr import design_lqr
from ..control.predictor import StatePredictor, ack_payload_delay_s
from ..links.serial_link import SerialLink
from .ideal_link import IdealLinkVehicle
from .metrics import FlightMetrics as FlightRecorder
from .rig import SerialRig, build_vehicle
from .scenarios import Scenario, build_scenario

CONTROLLERS = ("lqr", "lqr-i", "lqr-c")
LINKS = ("ideal", "nrf24")


@dataclass(frozen=True)
class SimOptions:
    """What ``quadgs sim`` was asked for (defaults are the issue's reference case)."""

    scenario: str = "hover"
    duration_s: float | None = None
    seed: int = 0
    controller: str = "lqr"
    link: str = "ideal"
    fmt: str = "binary"
    step_axis: str = "x"
    step_m: float = 2.0
    speed_m_s: float = 2.0
    data_rate: str = "1M"
    loss: str = "none"
    cut_link_at_s: float | None = None
    failsafe_timeout_s: float = 0.5
    serial_garble: float = 0.0
    latency_comp: bool = True
    estimator: str = "truth"
    rate_cutoff_hz: float = DEFAULT_RATE_CUTOFF_HZ

    def __post_init__(self):
        if self.estimator not in ESTIMATORS:
            raise ConfigError(f"unknown estimator {self.estimator!r} (choose from "
                              f"{', '.join(ESTIMATORS)})", key="--estimator")
        if self.estimator != "truth" and self.link != "nrf24":
            raise ConfigError(f"{self.estimator} needs --link nrf24 (the ideal link "
                              "reports the plant's true state)", key="--estimator")


def design_for(params: VehicleParams, controller: str):
    """The LQR the named controller uses: discrete at the loop rate, optionally with integral."""
    if controller == "lqr-i":
        return design_lqr(params, integral=True)
    if controller == "lqr-c":  # continuous design run at the loop rate (for comparison)
        return design_lqr(params, discrete=False)
    return design_lqr(params)


class Flight:
    """One assembled lockstep flight; ``run()`` returns the recorder."""

    def __init__(self, params: VehicleParams, scenario: Scenario, options: SimOptions):
        self.params = params
        self.scenario = scenario
        self.options = options
        self.scheduler = Scheduler()
        design = design_for(params, options.controller)
        predictor = None
        if options.link == "nrf24" and options.latency_comp:
            predictor = StatePredictor(design.model, ack_payload_delay_s(
                params, options.fmt, options.data_rate))
        self.loop = ControlLoop(params, design, predictor=predictor,
                                command_delay_cycles=1 if options.link == "nrf24" else 0)
        self.autopilot = Autopilot(self.loop, TrajectoryPilot(scenario.trajectory),
                                   fmt=options.fmt)
        self.vehicle: ArduinoVehicle | None = None
        self.recorder = FlightRecorder()
        if options.link == "nrf24":
            vehicle = build_vehicle(
                self.scheduler, params, fmt=options.fmt, data_rate=options.data_rate,
                loss=options.loss, seed=options.seed,
                failsafe_timeout_s=options.failsafe_timeout_s,
                serial_garble=options.serial_garble, state12=scenario.state0,
                airborne=True, estimator=options.estimator,
                rate_cutoff_hz=options.rate_cutoff_hz)
            self.vehicle = vehicle
            if options.estimator != "truth":
                vehicle.state_source.fix_listener = self.recorder.record_fix
            self.rig = SerialRig(self.scheduler, vehicle, lambda transport: SerialLink(
                transport, self.autopilot.on_state_packets, fmt=options.fmt,
                failsafe_timeout_s=options.failsafe_timeout_s,
                expected_rate_hz=float(params.rates.mcu_hz)))
            if options.cut_link_at_s is not None:
                vehicle.air.cut(s_to_us(options.cut_link_at_s))
            self.plant = vehicle.plant
        else:
            self.plant = Plant(params, state12=scenario.state0, hovering=True, on_ground=False)
            self.scheduler.add_world(self.plant)
            self.rig = IdealLinkVehicle(self.scheduler, self.plant,
                                        self.autopilot.on_state_packets, fmt=options.fmt)
        # record after the cycle has run (higher priority number = later at the same µs)
        self.scheduler.every(params.rates.control_period_us, self._record, priority=20,
                             name="recorder")

    def _record(self, now_us: int) -> None:
        ref = self.loop.last_reference
        ref_pos = ref.pos_ned_m if ref is not None else self.scenario.target_ned_m
        # the drone's report describes this very microsecond (its IMU ticks on the same grid)
        est = (None if self.vehicle is None
               else self.vehicle.state_source.read(now_us))
        self.recorder.record(now_us, self.plant.x[:12], ref_pos, self.rig.last_pwm_us,
                             self.plant.cmd, view_state12=self.autopilot.last_state,
                             est_report=est)

    def run(self) -> FlightRecorder:
        self.scheduler.run_until(s_to_us(self.scenario.duration_s))
        return self.recorder

    def link_result(self) -> dict:
        """The ``link`` block of the JSON, plus failsafe timing when the link was cut."""
        opts = self.options
        if opts.link == "ideal":
            v = self.rig
            return {"link": {"type": "ideal", "format": opts.fmt, "sent": v.sent,
                             "acked": v.acked, "lost": v.sent - v.acked, "retransmits": 0,
                             "crc_errors": 0, "duplicates": 0, "resyncs": 0,
                             "failsafe_events": 0}}
        stats = self.rig.vehicle.stats()
        radio, drone, ground = stats["radio"], stats["drone"], stats["ground_mcu"]
        health = self.rig.link.health(self.scheduler.now_us())
        out = {"link": {
            "type": "nrf24", "format": opts.fmt, "data_rate": opts.data_rate, "loss": opts.loss,
            "sent": radio["sent"], "acked": radio["acked"], "lost": radio["lost"],
            "retransmits": radio["retransmits"], "crc_errors": radio["crc_errors"],
            "duplicates": radio["duplicates"],
            "resyncs": ground.get("resyncs", 0) + health.serial_resyncs,
            "failsafe_events": drone["failsafe_events"],
            "serial": stats["serial"], "serial_drops": dict(health.drops),
            "state_rate_hz": health.state_rate_hz, "loss_pct": health.loss_pct,
            "rtt_ms": health.rtt_ms, "ack_age_ms": health.ack_age_ms,
            "link_lost_events": health.lost_events,
            "pwm_age_cycles": drone["pwm_age_cycles"], "loop_overruns": drone["loop_overruns"],
        }, "latency_comp": opts.latency_comp}
        if "estimator" in stats:
            out["estimator_stats"] = stats["estimator"]
        if drone["failsafe_at_s"]:
            out["failsafe_at_s"] = drone["failsafe_at_s"][0]
        if drone["motors_off_at_s"]:
            out["motors_off_at_s"] = drone["motors_off_at_s"][0]
        return out


def run_scenario(params: VehicleParams, options: SimOptions) -> dict:
    """Fly one scenario in lockstep and return the ``quadgs sim`` JSON object."""
    scenario = build_scenario(options.scenario, params, duration_s=options.duration_s,
                              step_axis=options.step_axis, step_m=options.step_m,
                              speed_m_s=options.speed_m_s)
    flight = Flight(params, scenario, options)
    wall0 = time.perf_counter()
    recorder = flight.run()
    wall_s = time.perf_counter() - wall0
    result = {
        "preset": params.name,
        "scenario": scenario.name,
        "controller": options.controller,
        "estimator": options.estimator,
        **({"rate_cutoff_hz": options.rate_cutoff_hz} if options.estimator != "truth" else {}),
        "seed": options.seed,
        "duration_s": scenario.duration_s,
    }
    result.update(flight.link_result())
    if options.cut_link_at_s is not None:
        result["cut_link_at_s"] = options.cut_link_at_s
    result.update(recorder.summary(target_ned_m=scenario.target_ned_m,
                                   settle_from_s=scenario.settle_from_s,
                                   step_axis=scenario.step_axis, step_m=scenario.step_m))
    result["sim_rtf"] = scenario.duration_s / wall_s if wall_s > 0 else float("inf")
    result["final_state"] = {"pos_ned_m": [float(v) for v in flight.plant.x[9:12]],
                             "on_ground": flight.plant.on_ground}
    return _jsonable(result)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj
