"""Flat-output trajectories the ground station can fly: hold, step, and the KTH ellipse."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .reference import FlatPoint


@dataclass(frozen=True)
class Hold:
    """Stay at one point with one heading."""

    pos_ned_m: np.ndarray
    yaw_rad: float = 0.0
    _point: FlatPoint = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        zero = np.zeros(3)
        object.__setattr__(self, "_point", FlatPoint(np.asarray(self.pos_ned_m, float), zero,
                                                     zero, self.yaw_rad))

    def sample(self, t_s: float) -> FlatPoint:
        # the same object every time, so a controller can compute its reference once
        return self._point


@dataclass(frozen=True)
class Step:
    """Hold ``start`` until ``t_step_s``, then hold ``start + delta`` (a step reference)."""

    start_ned_m: np.ndarray
    delta_ned_m: np.ndarray
    t_step_s: float = 0.0
    yaw_rad: float = 0.0

    def sample(self, t_s: float) -> FlatPoint:
        pos = np.asarray(self.start_ned_m, float)
        if t_s >= self.t_step_s:
            pos = pos + np.asarray(self.delta_ned_m, float)
        zero = np.zeros(3)
        return FlatPoint(pos, zero, zero, self.yaw_rad)


@dataclass(frozen=True)
class Ellipse:
    """The KTH thesis's elliptic test track, flown at constant speed after a smooth ramp.

    Parameters
    ----------
    start_ned_m : array_like (3,)
        Where the track starts (the vehicle hovers here first); the ellipse lies in the
        horizontal plane through it.
    length_m, width_m : float
        Extent along north and east (the thesis: 20 m x 10 m).
    speed_m_s : float
        Cruise speed along the track.
    ramp_s : float
        Time to reach cruise speed (a cubic smoothstep, so acceleration starts at zero); the
        track ends braking to rest over the same distance.
    laps : float
        After this many laps the reference holds the start point.
    """

    start_ned_m: np.ndarray
    length_m: float = 20.0
    width_m: float = 10.0
    speed_m_s: float = 2.0
    ramp_s: float = 3.0
    laps: float = 2.0
    yaw_rad: float = 0.0
    _table: tuple = field(init=False, repr=False, compare=False)
    #: flown from wherever the pilot starts it (a shape, not a place)
    relative: ClassVar[bool] = True

    def __post_init__(self):
        object.__setattr__(self, "_table", self._integrate())

    # The track: r(th) = c + (a cos th, b sin th), starting at th = 0 (the start point).
    @property
    def _ab(self):
        return self.length_m / 2.0, self.width_m / 2.0

    def _perimeter_m(self) -> float:
        a, b = self._ab
        return math.pi * (3 * (a + b) - math.sqrt((3 * a + b) * (a + 3 * b)))  # Ramanujan

    def _speed(self, t_s: float, remaining_m: float) -> tuple[float, float]:
        """Path speed and its rate: smoothstep up in ``ramp_s``, cruise, brake to a stop.

        Braking is constant deceleration over the same distance the ramp-up took, so the track
        ends at rest at the start point instead of jumping from cruise to hold.
        """
        v_cruise = self.speed_m_s
        brake_m = 0.5 * v_cruise * self.ramp_s
        if t_s < self.ramp_s:
            s = t_s / self.ramp_s
            v = v_cruise * (3 * s * s - 2 * s**3)
            v_dot = v_cruise * (6 * s - 6 * s * s) / self.ramp_s
        else:
            v, v_dot = v_cruise, 0.0
        if remaining_m < brake_m:
            v_brake = v_cruise * math.sqrt(max(remaining_m, 0.0) / brake_m)
            if v_brake < v:
                v, v_dot = v_brake, -v_cruise * v_cruise / (2.0 * brake_m)
        return v, v_dot

    def _integrate(self, dt_s: float = 1e-3):
        """Tabulate th(t), v(t), v'(t) on a 1 ms grid (midpoint rule on th' = v / |r'(th)|)."""
        a, b = self._ab
        total_m = self.laps * self._perimeter_m()
        theta, speed, accel = [0.0], [0.0], [0.0]
        th = travelled = 0.0
        t = 0.0
        while travelled < total_m - 1e-4 and t < 10 * total_m / self.speed_m_s + self.ramp_s:
            v_mid, _ = self._speed(t + 0.5 * dt_s, total_m - travelled)
            if v_mid <= 1e-6 and t > self.ramp_s:
                break
            s_mid = math.hypot(a * math.sin(th), b * math.cos(th))
            th_half = th + 0.5 * dt_s * v_mid / s_mid
            th += dt_s * v_mid / math.hypot(a * math.sin(th_half), b * math.cos(th_half))
            travelled += v_mid * dt_s
            t += dt_s
            v, v_dot = self._speed(t, total_m - travelled)
            theta.append(th)
            speed.append(v)
            accel.append(v_dot)
        return dt_s, np.array(theta), np.array(speed), np.array(accel)

    def duration_s(self) -> float:
        dt_s, theta, _, _ = self._table
        return (len(theta) - 1) * dt_s

    def sample(self, t_s: float) -> FlatPoint:
        a, b = self._ab
        dt_s, theta, speed, accel = self._table
        start = np.asarray(self.start_ned_m, float)
        idx = min(max(t_s / dt_s, 0.0), len(theta) - 1.0)
        i0 = int(idx)
        i1 = min(i0 + 1, len(theta) - 1)
        frac = idx - i0
        th = theta[i0] + (theta[i1] - theta[i0]) * frac
        v = speed[i0] + (speed[i1] - speed[i0]) * frac
        v_dot = accel[i1] if frac > 0 else accel[i0]
        if i0 == len(theta) - 1:
            v, v_dot = 0.0, 0.0
        sn, cs = math.sin(th), math.cos(th)
        d1 = np.array([-a * sn, b * cs, 0.0])      # dr/dth
        d2 = np.array([-a * cs, -b * sn, 0.0])     # d2r/dth2
        speed_th = float(np.linalg.norm(d1))
        th_dot = v / speed_th
        ds_dth = (a * a - b * b) * sn * cs / speed_th
        th_ddot = (v_dot - th_dot * th_dot * ds_dth) / speed_th
        pos = start + np.array([a * (cs - 1.0), b * sn, 0.0])
        return FlatPoint(pos, d1 * th_dot, d2 * th_dot**2 + d1 * th_ddot, self.yaw_rad)

    def lap_time_s(self) -> float:
        """Time for one lap at cruise speed, s."""
        return self._perimeter_m() / self.speed_m_s
