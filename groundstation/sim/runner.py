"""Lockstep headless scenarios (``quadgs sim``): a trajectory flown by the embedded vehicle.

A scenario is an ordinary flight from :func:`groundstation.flight.build_flight` (the embedded
link, the session, the autopilot) with a :class:`~groundstation.autopilot.TrajectoryPilot`
instead of the keyboard, started in the air, plus :class:`~groundstation.sim.metrics.FlightMetrics`
sampling the truth every control period.  Everything runs on the simulated clock; the only
wall-clock reading is the real-time factor reported at the end.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from firmware_sim.vehicle_options import ESTIMATORS
from protocol.errors import ConfigError
from protocol.preset import VehicleParams

from ..autopilot import TrajectoryPilot
from ..control.lqr import CONTROLLER_DESIGNS
from ..flight import FlightSpec, build_flight
from ..links.registry import SimVehicle
from .embedded_link import LINKS
from .metrics import FlightMetrics
from .scenarios import Scenario, build_scenario

CONTROLLERS = tuple(CONTROLLER_DESIGNS)
_NOT_YET = object()


@dataclass(frozen=True)
class SimOptions:
    """What ``quadgs sim`` was asked for (defaults are the reference case)."""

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
    rate_cutoff_hz: float | None = None       # None: the drone's own default
    rig: str | None = None
    spikes: str | None = None
    pwm_key: Path | None = None

    def rate_cutoff(self) -> float:
        """The drone's rate-filter cut-off, Hz: the one asked for, else the drone's default."""
        if self.rate_cutoff_hz is not None:
            return self.rate_cutoff_hz
        # the vehicle's estimator modules, loaded only by a flight that runs them
        from firmware_sim.mcu.estimator_source import DEFAULT_RATE_CUTOFF_HZ

        return DEFAULT_RATE_CUTOFF_HZ

    def __post_init__(self):
        if self.estimator not in ESTIMATORS:
            raise ConfigError(f"unknown estimator {self.estimator!r} (choose from "
                              f"{', '.join(ESTIMATORS)})", key="--estimator")
        if self.link not in LINKS:
            raise ConfigError(f"unknown link {self.link!r} (nrf24 or ideal)", key="--link")
        if self.estimator != "truth" and self.link != "nrf24":
            raise ConfigError(f"{self.estimator} needs --link nrf24 (the ideal link "
                              "reports the plant's true state)", key="--estimator")

    def vehicle(self, scenario: Scenario) -> SimVehicle:
        return SimVehicle(seed=self.seed, loss=self.loss, estimator=self.estimator,
                          data_rate=self.data_rate, serial_garble=self.serial_garble,
                          rate_cutoff_hz=self.rate_cutoff_hz if self.link == "nrf24" else None,
                          state12=tuple(float(v) for v in scenario.state0),
                          cut_link_at_s=self.cut_link_at_s,
                          failsafe_timeout_s=self.failsafe_timeout_s, rig=self.rig,
                          spikes=self.spikes)


class ScenarioRun:
    """One assembled scenario flight; :meth:`run` returns its metrics."""

    def __init__(self, params: VehicleParams, scenario: Scenario, options: SimOptions):
        self.params = params
        self.scenario = scenario
        self.options = options
        spec = FlightSpec(url=f"embedded:{options.link}", fmt=options.fmt,
                          sim=options.vehicle(scenario), controller=options.controller,
                          latency_comp=options.latency_comp, peer_timeout_s=None,
                          pwm_key=options.pwm_key)
        self.flight = build_flight(spec, pilot=TrajectoryPilot(scenario.trajectory),
                                   params=params)
        self.session = self.flight.session
        self.vehicle = self.flight.opened.vehicle
        self.plant = self.vehicle.plant
        self.metrics = FlightMetrics()
        self._ref: object = _NOT_YET  # the reference last recorded, and its position
        self._ref_pos: list[float] = []
        self._source = self.vehicle.state_source
        if self._source is not None and options.estimator != "truth":
            self._source.fix_listener = self.metrics.record_fix
        # record after the cycle has run (higher priority number = later at the same µs)
        self.flight.clock.scheduler.every(params.rates.control_period_us, self._record,
                                          priority=20, name="metrics")

    def _record(self, now_us: int) -> None:
        loop = self.session.autopilot.loop
        ref = loop.last_reference
        if ref is not self._ref:  # a held setpoint's reference is one object: convert it once
            self._ref = ref
            self._ref_pos = (ref.pos_ned_m if ref is not None
                             else self.scenario.target_ned_m).tolist()
        ref_pos = self._ref_pos
        # the drone's report describes this very microsecond (its IMU ticks on the same grid)
        est = self._source.read(now_us) if self._source is not None else None
        plant = self.plant
        self.metrics.record(now_us, plant.x[:12], ref_pos, _esc_pulses(self.vehicle),
                            plant.cmd, view_state12=self.session.autopilot.last_state,
                            est_report=est)

    def run(self) -> FlightMetrics:
        self.flight.run(limit_s=self.scenario.duration_s)
        return self.metrics

    def link_result(self) -> dict:
        """The ``link`` block of the JSON (the ground station's view, as in ``fly``), and on
        the emulated link what the radio, the serial line and the drone counted."""
        opts = self.options
        out = {"link": self.session.health().stats()}
        out["link"]["type"] = opts.link
        if opts.link == "ideal":
            return out
        stats = self.vehicle.stats()
        radio, drone, ground = stats["radio"], stats["drone"], stats["ground_mcu"]
        out["radio"] = {"data_rate": opts.data_rate, "loss": opts.loss, "sent": radio["sent"],
                        "acked": radio["acked"], "lost": radio["lost"],
                        "retransmits": radio["retransmits"], "crc_errors": radio["crc_errors"],
                        "duplicates": radio["duplicates"]}
        out["serial"] = stats["serial"]
        out["drone"] = {"failsafe_events": drone["failsafe_events"],
                        "pwm_age_cycles": drone["pwm_age_cycles"],
                        "loop_overruns": drone["loop_overruns"],
                        "ground_mcu_resyncs": ground.get("resyncs", 0)}
        out["latency_comp"] = opts.latency_comp
        if "estimator" in stats:
            out["estimator_stats"] = stats["estimator"]
        if drone["failsafe_at_s"]:
            out["failsafe_at_s"] = drone["failsafe_at_s"][0]
        if drone["motors_off_at_s"]:
            out["motors_off_at_s"] = drone["motors_off_at_s"][0]
        return out


def _esc_pulses(vehicle) -> tuple[int, ...]:
    pwm = vehicle.esc_pwm_us
    # before the first command arrives the ESCs hold what the plant started with
    return tuple(pwm) if pwm is not None else vehicle.plant.actuation.pwm_from_command(
        vehicle.plant.cmd)


def run_scenario(params: VehicleParams, options: SimOptions) -> dict:
    """Fly one scenario in lockstep and return the ``quadgs sim`` JSON object."""
    scenario = build_scenario(options.scenario, params, duration_s=options.duration_s,
                              step_axis=options.step_axis, step_m=options.step_m,
                              speed_m_s=options.speed_m_s)
    run = ScenarioRun(params, scenario, options)
    wall0 = time.perf_counter()
    metrics = run.run()
    wall_s = time.perf_counter() - wall0
    result = {
        "preset": params.name,
        "scenario": scenario.name,
        "controller": options.controller,
        "estimator": options.estimator,
        **({"rate_cutoff_hz": options.rate_cutoff()} if options.estimator != "truth" else {}),
        "seed": options.seed,
        "duration_s": scenario.duration_s,
    }
    result.update(run.link_result())
    if options.cut_link_at_s is not None:
        result["cut_link_at_s"] = options.cut_link_at_s
    result.update(metrics.summary(target_ned_m=scenario.target_ned_m,
                                  settle_from_s=scenario.settle_from_s,
                                  step_axis=scenario.step_axis, step_m=scenario.step_m))
    result["sim_rtf"] = scenario.duration_s / wall_s if wall_s > 0 else float("inf")
    result["final_state"] = {"pos_ned_m": [float(v) for v in run.plant.x[9:12]],
                             "on_ground": run.plant.on_ground}
    reading = run.plant.power_reading()
    if reading is not None:
        # the setup's power train at the end of the flight, and its peaks over the flight
        result["power"] = {"setup": params.power.name, "pack_v": reading.bus_v,
                           "pack_a": reading.bus_a, "power_w": reading.power_w,
                           "motor_a": list(reading.motor_a), "motor_v": list(reading.motor_v),
                           "charge_mah": reading.charge_mah, "energy_j": reading.energy_j,
                           **run.plant.power.extremes()}
    return _jsonable(result)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj
