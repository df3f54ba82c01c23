"""The drone's follow set-point: the thesis's shortest-path reference, low-passed and limited.

Algorithm 1 of the Linköping thesis (§4.4.2) puts the reference on the circle of radius
``d_distance`` about the car, on the line from the car to the drone, i.e. the nearest point from
where the drone is::

    dx, dy = x_quad - x_car, y_quad - y_car
    Psi    = atan2(dy, dx)
    x_ref  = x_car + d cos(Psi),   y_ref = y_car + d sin(Psi)

(the extracted text reads ``atan2(dx, dy)``, which with ``cos`` on x would mirror the reference
about the diagonal; ``x`` is north and ``y`` east here).  Repeated from where the last step put
the drone, this is a towed trailer: the reference trails the car at the stand-off and cuts its
corners.  Here it is repeated from the reference's own previous point (where a drone that
followed it would be), seeded from the drone's position at the start and after a gap, so a
drone that lags its set-point does not drag the reference with it.

The thesis then smooths the reference with eq. 4.6::

    F(z) = 0.01867 / (z - 0.9813)

read as the 100 Hz control loop's filter: a first-order lag with one sample of delay and a time
constant of 0.53 s.  Two things in it matter:

- its DC gain is 0.01867 / 0.0187 = 0.9984, not 1: applied to positions in a frame whose origin
  is hundreds of metres away it pulls the reference 0.16 % towards the origin (0.8 m at
  500 m).  The numerator is 1 - 0.9813 rounded; :class:`FirstOrderLowPass` uses 1 - pole.
- on a moving car a lag lags: a ramp through F(z) comes out 1 / (1 - 0.9813) = 53 samples late,
  16 m behind a car at 30 m/s.  So the filter is applied to the stand-off direction (the unit
  vector from the car to the trailer point), not to the position, and the stand-off length is
  restored after it: the reference swings smoothly round the car (lagging the trailer's bearing
  by the yaw rate times 0.53 s, 9 deg at 17 deg/s) and moves with the car without lag.

The set-point follows that reference with the drone's limits: its velocity is the reference's
(car velocity plus the swing of the stand-off) plus a catch-up term ``catch_up_1_s`` times the
position gap (at most what braking at the acceleration limit can stop in, so a long chase does
not overshoot).  The car's speed is low-passed first (``speed_tau_s``): the estimate's speed is
the wheel speeds', whose sample noise (a few cm/s per 10 ms) would otherwise ask the drone for
metres per second squared of jitter; its heading, integrated from the yaw rate, is smooth and
passes unfiltered (a lagging direction would cost decimetres in every corner).  The velocity's
change per step is limited by ``max_accel_m_s2`` and its size by ``max_speed_m_s``; the position
integrates it.  Within the limits the set-point stays on the reference to within the catch-up
term's smoothing of the car estimate's fix-to-fix corrections and the speed low-pass's lag
(centimetres).  The altitude is ``altitude_m`` above the car's ground (``ground_down_m``, flat:
a frozen lake), the yaw faces the car.

Frame: the car estimate's local NED frame (its filter's origin, :mod:`.geodesy`); give the
car filter the drone's origin to get set-points in the drone's LOCAL_NED.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.errors import ConfigError

from ..control.reference import FlatPoint
from .measurements import CarEstimate

THESIS_POLE = 0.9813
THESIS_DT_S = 0.01


class FirstOrderLowPass:
    """``y[k] = a y[k-1] + (1 - a) u[k-1]`` (eq. 4.6 with unit DC gain), for any step size:
    the pole is ``pole ** (dt / design_dt)``, the same continuous time constant.

    Parameters
    ----------
    pole : float
        ``a`` at the design step, in [0, 1).
    design_dt_s : float
    """

    def __init__(self, pole: float = THESIS_POLE, design_dt_s: float = THESIS_DT_S):
        if not 0.0 <= pole < 1.0:
            raise ConfigError(f"pole must be in [0, 1), got {pole!r}")
        self.pole, self.design_dt_s = pole, design_dt_s
        self.y: np.ndarray | None = None
        self._u_prev: np.ndarray | None = None

    @property
    def time_constant_s(self) -> float:
        return math.inf if self.pole == 0.0 else -self.design_dt_s / math.log(self.pole)

    def reset(self, u) -> np.ndarray:
        self.y = np.array(u, dtype=float)
        self._u_prev = self.y.copy()
        return self.y.copy()

    def step(self, u, dt_s: float) -> np.ndarray:
        """The output after a step of ``dt_s`` whose input is now ``u``."""
        if self.y is None:
            return self.reset(u)
        a = self.pole ** (dt_s / self.design_dt_s)
        self.y = a * self.y + (1.0 - a) * self._u_prev
        self._u_prev = np.array(u, dtype=float)
        return self.y.copy()


@dataclass(frozen=True)
class FollowConfig:
    """Where the drone follows the car, and within what limits.

    Attributes
    ----------
    standoff_m : float
        ``d_distance`` of Algorithm 1, horizontal.
    altitude_m : float
        Above the car's ground.
    ground_down_m : float
        The car's ground in the local frame (a flat frozen lake: 0 at the origin's height; the
        ellipsoid falls away 8 cm at 1 km, ignored).
    pole, design_dt_s : float
        Eq. 4.6's pole at its 100 Hz step.
    max_speed_m_s, max_accel_m_s2 : float
        The set-point's limits.  Defaults: faster than the 30 m/s car, and g tan 40 deg (the
        thesis's tilt limit, §4.3.4).  The borgwarner airframe tops out near 20 m/s (DESIGN §6):
        give it its own limit and the stand-off stretches on the fast straights.
    catch_up_1_s : float
        How fast the set-point closes a gap to the reference, 1/s.
    speed_tau_s : float
        Time constant of the car-speed low-pass (module docstring).
    max_gap_s : float
        A longer pause between car estimates restarts the follower.
    """

    standoff_m: float = 20.0
    altitude_m: float = 10.0
    ground_down_m: float = 0.0
    pole: float = THESIS_POLE
    design_dt_s: float = THESIS_DT_S
    max_speed_m_s: float = 35.0
    max_accel_m_s2: float = 8.0
    catch_up_1_s: float = 2.0
    speed_tau_s: float = 0.1
    max_gap_s: float = 0.5

    def __post_init__(self):
        for name in ("standoff_m", "max_speed_m_s", "max_accel_m_s2", "catch_up_1_s",
                     "speed_tau_s", "max_gap_s", "design_dt_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"{name} must be positive, got {value!r}")


@dataclass(frozen=True)
class FollowSetpoint:
    """A position/velocity set-point for the drone (local NED, see the module docstring).

    Attributes
    ----------
    t_us : int
        The car estimate's time.
    target : FlatPoint
        Position, velocity and yaw (facing the car); the acceleration is zero (no feed-forward:
        the car's acceleration is too noisy at 100 Hz to pass on).
    reference_ne_m : tuple of float
        The unlimited reference (north, east) the set-point is following.
    limited : bool
        The speed or acceleration limit acted on this step.
    """

    t_us: int
    target: FlatPoint
    reference_ne_m: tuple[float, float]
    limited: bool


def _clip_norm(v: np.ndarray, limit: float) -> tuple[np.ndarray, bool]:
    norm = math.hypot(v[0], v[1])
    return (v * (limit / norm), True) if norm > limit else (v, False)


class FollowReference:
    """Follow set-points from car estimates and the drone's position (module docstring).

    Call :meth:`update` at the control rate (100 Hz, the rate eq. 4.6 was designed for; other
    rates keep its time constant).
    """

    def __init__(self, config: FollowConfig | None = None):
        self.config = config = config or FollowConfig()
        self._lowpass = FirstOrderLowPass(config.pole, config.design_dt_s)
        self._car_speed = FirstOrderLowPass(math.exp(-1.0 / config.speed_tau_s), 1.0)
        self._t_us: int | None = None
        self._direction: np.ndarray | None = None
        self._trailer = np.zeros(2)                 # Algorithm 1's point, unfiltered
        self._pos = np.zeros(2)
        self._vel = np.zeros(2)
        self.last: FollowSetpoint | None = None

    def _trailer_direction(self, car: CarEstimate, point) -> np.ndarray:
        """Algorithm 1's unit vector from the car towards ``point`` (behind the car when on it)."""
        dn, de = float(point[0]) - car.north_m, float(point[1]) - car.east_m
        if math.hypot(dn, de) < 1e-3 * self.config.standoff_m:
            psi = car.heading_rad + math.pi
        else:
            psi = math.atan2(de, dn)                # Algorithm 1 (module docstring)
        return np.array([math.cos(psi), math.sin(psi)])

    def _catch_up(self, gap: np.ndarray) -> np.ndarray:
        """The velocity that closes ``gap``: proportional when small, and never faster than
        braking at the acceleration limit can stop (so a long chase does not overshoot)."""
        cfg = self.config
        dist = math.hypot(gap[0], gap[1])
        if dist == 0.0:
            return np.zeros(2)
        speed = min(cfg.catch_up_1_s * dist, math.sqrt(2.0 * cfg.max_accel_m_s2 * dist))
        return gap * (speed / dist)

    def update(self, car: CarEstimate, drone_ned_m, drone_vel_ned_m_s=None) -> FollowSetpoint:
        """The set-point for now (``car.t_us``).

        At the first call and after a gap the set-point starts where the drone is
        (``drone_ned_m``, m) and as it moves (``drone_vel_ned_m_s``, m/s; at rest when not
        given), and the drone's position seeds Algorithm 1; in between the reference trails on
        its own (module docstring) and the drone's arguments are not used.
        """
        cfg = self.config
        dt_s = None if self._t_us is None else (car.t_us - self._t_us) * 1e-6
        if dt_s is not None and dt_s <= 0.0 and self.last is not None:
            return self.last
        restart = dt_s is None or dt_s > cfg.max_gap_s
        raw = self._trailer_direction(car, drone_ned_m if restart else self._trailer)
        self._trailer = np.array([car.north_m, car.east_m]) + cfg.standoff_m * raw
        smoothed = self._lowpass.reset(raw) if restart else self._lowpass.step(raw, dt_s)
        norm = math.hypot(smoothed[0], smoothed[1])
        direction = smoothed / norm if norm > 1e-6 else raw
        car_ne = np.array([car.north_m, car.east_m])
        speed = float((self._car_speed.reset([car.speed_m_s]) if restart
                       else self._car_speed.step([car.speed_m_s], dt_s))[0])
        car_vel = speed * np.array([math.cos(car.heading_rad), math.sin(car.heading_rad)])
        reference = car_ne + cfg.standoff_m * direction
        limited = False
        if restart:
            self._pos = np.array([float(drone_ned_m[0]), float(drone_ned_m[1])])
            vel = np.zeros(2) if drone_vel_ned_m_s is None else np.array(
                [float(drone_vel_ned_m_s[0]), float(drone_vel_ned_m_s[1])])
            self._vel, limited = _clip_norm(vel, cfg.max_speed_m_s)
        else:
            ref_vel = car_vel + cfg.standoff_m * (direction - self._direction) / dt_s
            # the gap left once the set-point has moved with the reference for this step
            moved = self._pos + 0.5 * dt_s * (self._vel + ref_vel)
            wanted = ref_vel + self._catch_up(reference - moved)
            dv, accel_limited = _clip_norm(wanted - self._vel, cfg.max_accel_m_s2 * dt_s)
            vel, speed_limited = _clip_norm(self._vel + dv, cfg.max_speed_m_s)
            self._pos = self._pos + 0.5 * dt_s * (self._vel + vel)
            self._vel, limited = vel, accel_limited or speed_limited
        self._t_us, self._direction = car.t_us, direction
        to_car = car_ne - self._pos
        yaw = math.atan2(to_car[1], to_car[0])
        down = cfg.ground_down_m - cfg.altitude_m
        target = FlatPoint(np.array([self._pos[0], self._pos[1], down]),
                           np.array([self._vel[0], self._vel[1], 0.0]), np.zeros(3), yaw)
        self.last = FollowSetpoint(car.t_us, target, (float(reference[0]), float(reference[1])),
                                   limited)
        return self.last
