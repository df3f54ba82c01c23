"""One mission trial on the embedded vehicle: the flight, its outside sensors, and the truth.

A mission flight is an ordinary flight from :func:`groundstation.flight.build_flight` (the
embedded link the URL names, ideal or the emulated nRF24 stack; the session; the preset's
LQR), with the mission's pilot.  The rig adds what only a simulation has, on the vehicle's own
scheduler: the sensors that watch the vehicle from outside (:mod:`.measurement_feed`), the
referee's view of the true state, the physical events of a mission (a payload picked up, the
captured target pulling) and periodic hooks for the mission's referee.  The ground station's
controller sees only the link's states and the feed's measurements; the truth is for the
referee and the figures.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from firmware_sim.scheduler import s_to_us
from protocol.preset import VehicleParams

from ..autopilot import Pilot
from ..flight import FlightSpec, build_flight
from ..links.registry import SimVehicle
from . import embedded_link  # noqa: F401 - the opener of the links flown (imported up front so

#                                  a forked pool's workers inherit it, numba kernels and all)
from .measurement_feed import SENSORS, MeasurementFeed

#: Referee hooks run after the cycle's answer at the same microsecond.
REFEREE_PRIORITY = 20


class MissionRig:
    """The flight of one trial (see the module docstring).

    Parameters
    ----------
    params : VehicleParams
    pilot : Pilot
    link : str
        ``ideal`` or ``nrf24`` (the embedded link's target).
    controller : str
        The flight builder's design (``lqr``, ``lqr-i``).
    seed : int
        The vehicle's seed (its radio, serial line).
    start_ned_m : array_like (3,)
        Where the vehicle stands, armed, with its rotors at hover speed.
    sensor : str or None
        A kind of :data:`~.measurement_feed.SENSORS` to watch the vehicle, or None.
    sensor_rng : numpy.random.Generator, optional
        The sensor's noise stream.
    rotate_markers : bool
        False: the course simulator's markers that do not turn with the body.
    """

    def __init__(self, params: VehicleParams, pilot: Pilot, *, link: str = "ideal",
                 controller: str = "lqr", seed: int = 0, start_ned_m=(0.0, 0.0, 0.0),
                 sensor: str | None = None, sensor_rng: np.random.Generator | None = None,
                 rotate_markers: bool = True):
        state0 = np.zeros(12)
        state0[9:12] = np.asarray(start_ned_m, float)
        sim = SimVehicle(preset=params.name, seed=int(seed), estimator="truth",
                         state12=tuple(float(v) for v in state0))
        spec = FlightSpec(url=f"embedded:{link}", sim=sim, controller=controller,
                          peer_timeout_s=None)
        self.params = params
        self.link = link
        self.flight = build_flight(spec, pilot=pilot, params=params)
        self.session = self.flight.session
        self.vehicle = self.flight.opened.vehicle
        self.plant = self.vehicle.plant
        self.scheduler = self.flight.clock.scheduler
        self.feed: MeasurementFeed | None = None
        if sensor is not None:
            extra = {"rotate_markers": rotate_markers} if sensor == "markers" else {}
            rng = sensor_rng if sensor_rng is not None else np.random.default_rng(seed)
            self.feed = MeasurementFeed(self.scheduler, SENSORS[sensor](params, rng, **extra),
                                        lambda: self.plant.x, params.rates.mcu_period_us)

    # -- what the referee and the figures may know ----------------------------------------
    def now_us(self) -> int:
        return self.scheduler.now_us()

    def true_state12(self) -> np.ndarray:
        """The plant's true 12-state vector now (a view; copy it to keep it)."""
        return self.plant.x[:12]

    @property
    def touchdowns(self) -> int:
        return self.plant.touchdowns

    @property
    def last_touchdown_speed_m_s(self) -> float:
        return self.plant.last_touchdown_speed_m_s

    def applied_wrench(self) -> np.ndarray:
        """The body wrench the actuators produce now, [fz_n, tau_x, tau_y, tau_z]."""
        return self.plant.wrench()

    def actuator_fraction(self) -> float:
        """The largest actuator command now as a fraction of its full range (0..1)."""
        pwm = self.vehicle.esc_pwm_us
        if pwm is None:
            return 0.0
        act = self.plant.actuation
        lo, span = act.pwm_min_us, act.pwm_max_us - act.pwm_min_us
        return max([(p - lo) / span for p in pwm])

    # -- what happens to the vehicle --------------------------------------------------------
    def add_payload(self, mass_kg: float, at_s: float) -> None:
        """The vehicle picks up ``mass_kg`` at ``at_s`` (its controller is not told)."""
        self.plant.schedule_payload(max(s_to_us(at_s), self.now_us()), mass_kg)

    def push(self, force_ned_n, moment_frd_nm) -> None:
        """A constant external force (NED) and moment (FRD) from now on."""
        self.plant.set_disturbance(force_ned_n, moment_frd_nm)

    # -- running ----------------------------------------------------------------------------
    def every(self, period_us: int, fn: Callable[[int], object]) -> None:
        """Call ``fn(now_us)`` every ``period_us`` after the cycle's answer."""
        self.scheduler.every(period_us, fn, priority=REFEREE_PRIORITY, name="mission")

    def stop(self, reason: str) -> None:
        """End the flight now (the scheduler returns after the current event)."""
        self.session.stop(reason)
        self.scheduler.stop()

    def run(self, limit_s: float) -> None:
        try:
            self.flight.run(limit_s=limit_s)
        finally:
            self.flight.close()
