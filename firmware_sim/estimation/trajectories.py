"""Analytic truth trajectories for evaluating the estimators without the plant.

Each trajectory gives exact position, velocity and acceleration (NED) as functions of time; the
attitude follows from them as it would for a multirotor: body z along minus the specific force
(thrust direction), yaw prescribed.  Body rates come from a central difference of that analytic
attitude (h = 0.1 ms, error ~1e-8 rad/s).  Every trajectory starts at rest on the ground at the
NED origin (the arming point), climbs smoothly, then does its manoeuvre.

- :class:`HoverTrajectory`: climb to 2 m, then hover with small random motion (a few seeded
  sinusoids per axis, tens of cm, faded in).
- :class:`EllipseTrajectory`: the KTH thesis's 10 m x 20 m ellipse (§9.2) at 2 m/s, constant
  speed after a smooth ramp, arc-length parametrised through the incomplete elliptic integral,
  nose along the path.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ellipe, ellipeinc

from firmware_sim.plant.truth import RigidBodyTruth
from protocol.frames import euler_from_rot

GRAVITY_M_S2 = 9.80665
PVA = tuple[np.ndarray, np.ndarray, np.ndarray]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product (np.cross costs ~40 µs on arrays this small)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def smoothstep(t_s: float, t0_s: float, duration_s: float) -> tuple[float, float, float]:
    """Quintic 0 -> 1 ramp over [t0, t0 + duration] and its first two time derivatives."""
    tau = (t_s - t0_s) / duration_s
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
    ds = 30 * tau ** 2 * (1 - tau) ** 2 / duration_s
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / duration_s ** 2
    return s, ds, dds


class Trajectory:
    """Base: subclasses give :meth:`pva` and :meth:`yaw_rad`; this builds the truth record.

    Parameters
    ----------
    takeoff_s : float
        Time the climb starts (the vehicle is on the ground and at rest before).
    climb_s : float
        Duration of the climb.
    height_m : float
        Hover height above the origin.
    mass_kg : float
        Recorded in the truth (no dynamics here).
    """

    def __init__(self, takeoff_s: float = 5.0, climb_s: float = 4.0, height_m: float = 2.0,
                 mass_kg: float = 1.0):
        self.takeoff_s, self.climb_s, self.height_m = takeoff_s, climb_s, height_m
        self.mass_kg = mass_kg

    def climb_pva(self, t_s: float) -> PVA:
        s, ds, dds = smoothstep(t_s, self.takeoff_s, self.climb_s)
        h = -self.height_m
        return np.array([0, 0, h * s]), np.array([0, 0, h * ds]), np.array([0, 0, h * dds])

    def pva(self, t_s: float) -> PVA:
        raise NotImplementedError

    def yaw_rad(self, t_s: float) -> float:
        raise NotImplementedError

    def rotation(self, t_s: float) -> np.ndarray:
        """Body-to-NED rotation: body z opposite the specific force, heading ``yaw_rad``."""
        _, _, acc = self.pva(t_s)
        force = acc - np.array([0.0, 0.0, GRAVITY_M_S2])
        z_b = -force / np.linalg.norm(force)
        yaw = self.yaw_rad(t_s)
        # x_b orthogonal to the yawed frame's y axis keeps the ZYX yaw exactly ``yaw``.
        y_c = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        x_b = _cross(y_c, z_b)
        x_b /= np.linalg.norm(x_b)
        y_b = _cross(z_b, x_b)
        return np.column_stack([x_b, y_b, z_b])

    def truth(self, t_us: int) -> RigidBodyTruth:
        t_s = t_us * 1e-6
        pos, vel, acc = self.pva(t_s)
        rot = self.rotation(t_s)
        h = 1e-4
        rdot = (self.rotation(t_s + h) - self.rotation(t_s - h)) / (2 * h)
        w = rot.T @ rdot
        rates = np.array([w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]]) / 2
        on_ground = t_s <= self.takeoff_s
        return RigidBodyTruth(
            t_us=int(t_us), euler_rad=np.array(euler_from_rot(rot)), rates_frd_rad_s=rates,
            vel_frd_m_s=rot.T @ vel, pos_ned_m=pos, vel_ned_m_s=vel, accel_ned_m_s2=acc,
            specific_force_frd_m_s2=rot.T @ (acc - np.array([0.0, 0.0, GRAVITY_M_S2])),
            rotor_rad_s=np.zeros(4), on_ground=on_ground, mass_kg=self.mass_kg)


class HoverTrajectory(Trajectory):
    """Hover at ``height_m`` with seeded small motion: 3 sinusoids per axis, 0.03-0.3 Hz.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws amplitudes, frequencies and phases.
    amplitude_m : float
        Largest single-sinusoid amplitude (horizontal; vertical is half).
    yaw_deg : float
        Constant heading.
    """

    def __init__(self, rng: np.random.Generator, amplitude_m: float = 0.3,
                 yaw_deg: float = 30.0, **kwargs):
        super().__init__(**kwargs)
        self._amp = rng.uniform(0.3, 1.0, (3, 3)) * amplitude_m * np.array([[1], [1], [0.5]])
        self._omega = 2 * math.pi * rng.uniform(0.03, 0.3, (3, 3))
        self._phase = rng.uniform(0, 2 * math.pi, (3, 3))
        self._yaw = math.radians(yaw_deg)
        self._fade_start_s = self.takeoff_s + self.climb_s

    def pva(self, t_s: float) -> PVA:
        p, v, a = self.climb_pva(t_s)
        w, dw, ddw = smoothstep(t_s, self._fade_start_s, 5.0)
        if w == 0.0:
            return p, v, a
        arg = self._omega * t_s + self._phase
        s = (self._amp * np.sin(arg)).sum(axis=1)
        ds = (self._amp * self._omega * np.cos(arg)).sum(axis=1)
        dds = -(self._amp * self._omega ** 2 * np.sin(arg)).sum(axis=1)
        s0 = (self._amp * np.sin(self._phase)).sum(axis=1)   # start the motion from p = 0
        return (p + w * (s - s0), v + dw * (s - s0) + w * ds,
                a + ddw * (s - s0) + 2 * dw * ds + w * dds)

    def yaw_rad(self, t_s: float) -> float:
        return self._yaw


class EllipseTrajectory(Trajectory):
    """Ellipse with semi-axes ``semi_north_m`` >= ``semi_east_m`` through the origin.

    ``r(phi) = (a sin phi, b (1 - cos phi))``: it leaves the origin heading north and turns
    east.  Arc length ``s(phi) = a E(phi | 1 - b^2/a^2)``.
    """

    def __init__(self, speed_m_s: float = 2.0, semi_north_m: float = 10.0,
                 semi_east_m: float = 5.0, ramp_s: float = 4.0, hold_s: float = 2.0, **kwargs):
        super().__init__(**kwargs)
        if semi_east_m > semi_north_m:
            raise ValueError("semi_north_m must be the major semi-axis")
        self._a, self._b, self._v, self._ramp_s = semi_north_m, semi_east_m, speed_m_s, ramp_s
        self._m = 1.0 - (semi_east_m / semi_north_m) ** 2
        self._perimeter = 4.0 * self._a * ellipe(self._m)
        self._start_s = self.takeoff_s + self.climb_s + hold_s

    def _arc(self, t_s: float) -> tuple[float, float, float]:
        """Distance along the path and its first two derivatives."""
        tau = (t_s - self._start_s) / self._ramp_s
        v, tr = self._v, self._ramp_s
        if tau <= 0.0:
            return 0.0, 0.0, 0.0
        if tau >= 1.0:
            return v * tr / 2 + v * (t_s - self._start_s - tr), v, 0.0
        return (v * tr * (tau ** 3 - tau ** 4 / 2), v * (3 * tau ** 2 - 2 * tau ** 3),
                v * (6 * tau - 6 * tau ** 2) / tr)

    def _phi(self, s_m: float) -> float:
        """Invert the arc length by Newton's method (ds/dphi = |r'(phi)| > 0, smooth)."""
        phi = 2.0 * math.pi * s_m / self._perimeter
        for _ in range(30):
            speed = math.hypot(self._a * math.cos(phi), self._b * math.sin(phi))
            step = (self._a * ellipeinc(phi, self._m) - s_m) / speed
            phi -= step
            if abs(step) < 1e-13:
                break
        return phi

    def _tangent(self, phi: float) -> tuple[np.ndarray, np.ndarray]:
        a, b = self._a, self._b
        d1 = np.array([a * math.cos(phi), b * math.sin(phi), 0.0])
        d2 = np.array([-a * math.sin(phi), b * math.cos(phi), 0.0])
        return d1, d2

    def pva(self, t_s: float) -> PVA:
        p, v, acc = self.climb_pva(t_s)
        s, ds, dds = self._arc(t_s)
        phi = self._phi(s)
        d1, d2 = self._tangent(phi)
        norm = float(np.linalg.norm(d1))
        phid = ds / norm
        phidd = (dds - float(d1 @ d2) / norm * phid ** 2) / norm
        r = np.array([self._a * math.sin(phi), self._b * (1 - math.cos(phi)), 0.0])
        return p + r, v + d1 * phid, acc + d2 * phid ** 2 + d1 * phidd

    def yaw_rad(self, t_s: float) -> float:
        d1, _ = self._tangent(self._phi(self._arc(t_s)[0]))
        return math.atan2(d1[1], d1[0])
