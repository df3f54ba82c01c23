"""``quadgs sim endurance``: fly the KTH ellipse on a power-train setup until the pack is spent.

The KTH thesis chose its power train this way (§10.8, Figures 14-15, Table 5): each setup flew
the 20 m x 10 m ellipse on its LiPo until the usable 80 % of the charge was drawn.  Here the
whole stack flies it (ideal link, LQR with integral action, which holds the height while the
pack sags), lap after lap; a recorder samples the plant's power train every
:data:`SAMPLE_PERIOD_US` and ends the flight when the drawn charge reaches the usable charge.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from protocol.errors import ConfigError
from protocol.preset import VehicleParams

from ..control.trajectory import Ellipse
from .runner import ScenarioRun, SimOptions
from .scenarios import HOME_NED_M, Scenario

SAMPLE_PERIOD_US = 100_000
#: Longest endurance flight flown before giving up (a setup that never drains its pack), s.
MAX_FLIGHT_S = 4 * 3600.0


@dataclass(frozen=True)
class EndlessEllipse:
    """The ellipse flown lap after lap: the first laps of :class:`Ellipse` (ramp-up, cruise),
    then its second lap repeated (at cruise speed every lap is the same)."""

    track: Ellipse

    @property
    def speed_m_s(self) -> float:
        return self.track.speed_m_s

    def laps_at(self, t_s: float) -> float:
        return max(t_s - self.track.ramp_s, 0.0) / self.track.lap_time_s()

    def sample(self, t_s: float):
        lap_s = self.track.lap_time_s()
        t_a = self.track.ramp_s + lap_s           # the start of the second lap
        if t_s > t_a:
            t_s = t_a + (t_s - t_a) % lap_s
        return self.track.sample(t_s)


@dataclass
class PowerSeries:
    """The power train sampled over a flight (lists of floats, SI units)."""

    t_s: list = dataclasses.field(default_factory=list)
    bus_v: list = dataclasses.field(default_factory=list)
    bus_a: list = dataclasses.field(default_factory=list)
    power_w: list = dataclasses.field(default_factory=list)
    motor_v: list = dataclasses.field(default_factory=list)
    motor_a: list = dataclasses.field(default_factory=list)
    energy_j: list = dataclasses.field(default_factory=list)
    z_err_m: list = dataclasses.field(default_factory=list)

    def add(self, t_s: float, reading, z_err_m: float) -> None:
        self.t_s.append(t_s)
        self.bus_v.append(reading.bus_v)
        self.bus_a.append(reading.bus_a)
        self.power_w.append(reading.power_w)
        self.motor_v.append(max(reading.motor_v))
        self.motor_a.append(max(reading.motor_a))
        self.energy_j.append(reading.energy_j)
        self.z_err_m.append(z_err_m)


class EnduranceRun:
    """One setup flown until its usable charge is drawn.

    Parameters
    ----------
    params : VehicleParams
        A preset flown with a setup (``params.power`` set).
    speed_m_s : float
        Cruise speed on the ellipse.
    seed : int
    """

    def __init__(self, params: VehicleParams, *, speed_m_s: float = 2.0, seed: int = 0):
        if params.power is None:
            raise ConfigError("endurance needs a power-train setup (--setup N)", key="--setup")
        self.params = params
        state0 = np.zeros(12)
        state0[9:12] = HOME_NED_M
        # three laps: the repeated second ends well before the third's braking
        track = EndlessEllipse(Ellipse(HOME_NED_M.copy(), speed_m_s=speed_m_s, laps=3.0))
        self.scenario = Scenario("endurance", state0, track, MAX_FLIGHT_S, None,
                                 HOME_NED_M.copy())
        self.run = ScenarioRun(params, self.scenario,
                               SimOptions(scenario="ellipse", seed=seed, controller="lqr-i"))
        self.plant = self.run.plant
        self.series = PowerSeries()
        self.usable_mah = params.power.battery.usable_mah
        self.spent_at_s: float | None = None
        self.run.flight.clock.scheduler.every(SAMPLE_PERIOD_US, self._sample, priority=21,
                                              name="endurance")

    def _sample(self, now_us: int) -> None:
        if now_us == 0:
            return                          # nothing drawn before the first plant step
        reading = self.plant.power_reading()
        self.series.add(now_us / 1e6, reading, float(self.plant.x[11] - HOME_NED_M[2]))
        if reading.charge_mah >= self.usable_mah and self.spent_at_s is None:
            self.spent_at_s = now_us / 1e6
            self.run.session.stop("usable charge spent")

    def fly(self) -> dict:
        """Fly until the charge is spent (or :data:`MAX_FLIGHT_S`); the setup's figures."""
        wall0 = time.perf_counter()
        self.run.run()
        wall_s = time.perf_counter() - wall0
        return self.summary(wall_s)

    def summary(self, wall_s: float) -> dict:
        power = self.params.power
        ext = self.plant.power.extremes()
        s = self.series
        flown_s = s.t_s[-1] if s.t_s else 0.0
        z_err = np.abs(np.asarray(s.z_err_m)) if s.z_err_m else np.zeros(1)
        return {
            "setup": power.name, "description": power.description,
            "battery": {"cells": power.battery.cells,
                        "capacity_mah": power.battery.capacity_mah,
                        "usable_mah": power.battery.usable_mah,
                        "usable_energy_j": power.battery.usable_energy_j},
            "spent": self.spent_at_s is not None,
            "flight_time_s": self.spent_at_s if self.spent_at_s is not None else flown_s,
            "max_current_a": ext["max_motor_a"], "max_voltage_v": ext["max_motor_v"],
            # what the busiest motor needs lap after lap (the maxima include the start)
            "cruise_current_a": _median(s.motor_a), "cruise_voltage_v": _median(s.motor_v),
            "rated_power_w": float(np.mean(s.power_w)) if s.power_w else 0.0,
            "peak_power_w": ext["peak_power_w"], "max_pack_current_a": ext["max_bus_a"],
            "min_pack_voltage_v": ext["min_bus_v"],
            "energy_j": s.energy_j[-1] if s.energy_j else 0.0,
            # the thesis's criterion (its Fig. 15): the energy drawn reaches the usable charge
            # at the nominal voltage; a pack that rests above its nominal voltage for most of
            # the flight crosses it before the charge is spent
            "energy_threshold_time_s": _first_crossing(s.t_s, s.energy_j,
                                                       power.battery.usable_energy_j),
            "max_height_error_m": float(z_err.max()),
            "laps": self.run.scenario.trajectory.laps_at(flown_s),
            # the ESC ratings are recorded against, not enforced
            "esc": {"continuous_a": power.esc.continuous_a, "burst_a": power.esc.burst_a,
                    "over_burst": ext["max_motor_a"] > power.esc.burst_a},
            "reported": None if power.reported is None else dataclasses.asdict(power.reported),
            "sim_rtf": flown_s / wall_s if wall_s > 0 else float("inf"),
        }


def _median(values: list) -> float:
    return float(np.median(values)) if values else 0.0


def _first_crossing(t_s: list, values: list, level: float) -> float | None:
    for t, v in zip(t_s, values, strict=True):
        if v >= level:
            return t
    return None


def run_endurance(params_by_setup: dict[str, VehicleParams], *, speed_m_s: float = 2.0,
                  seed: int = 0) -> tuple[dict, dict[str, PowerSeries]]:
    """Fly each setup; the ``sim endurance`` JSON and each setup's sampled series."""
    setups, series = {}, {}
    preset = None
    for name, params in params_by_setup.items():
        preset = params.name
        run = EnduranceRun(params, speed_m_s=speed_m_s, seed=seed)
        setups[name] = run.fly()
        series[name] = run.series
    return {"preset": preset, "scenario": "endurance", "controller": "lqr-i", "seed": seed,
            "speed_m_s": speed_m_s, "setups": setups}, series
