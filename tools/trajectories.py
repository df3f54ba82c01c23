"""Analytic truth trajectories for evaluating the drone's estimators without the plant.

Each trajectory gives position, velocity and acceleration (NED) as functions of time; the
attitude follows from them as it would for a multirotor: body z along minus the specific force
(thrust direction), yaw prescribed.  Body rates come from a central difference of that attitude.
Every trajectory starts at rest on the ground at the NED origin (the arming point), climbs
smoothly, then does its manoeuvre.

- :class:`HoverTrajectory`: climb to 2 m, then hover with small random motion (a few seeded
  sinusoids per axis, tens of cm, faded in).
- :class:`TrackTrajectory`: climb, hover, then fly a track of the ground station exactly as its
  pilot flies it from the hover point: by default the KTH thesis's ellipse that R flies
  (:func:`groundstation.teleop.pilot.kth_ellipse`, 20 m x 10 m at 2 m/s, two laps), then hold.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import make_interp_spline

from firmware_sim.plant.truth import RigidBodyTruth
from groundstation.teleop.pilot import kth_ellipse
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


class TrackTrajectory(Trajectory):
    """Climb, hover ``hold_s``, then fly ``track`` from the hover point, as the pilot does.

    A rigid body cannot change its thrust direction at once, but a flown reference may change
    its acceleration at once (the KTH ellipse does where it starts and stops braking), and its
    attitude would jump with it.  So the truth follows the track smoothed over ``smooth_s``: its
    positions convolved with a Gaussian of that width, through a quintic spline, whose
    derivatives are the velocity and acceleration (consistent to rounding, with smooth rates).
    The smoothing moves the path by about ``a smooth_s^2 / 2`` (2 mm at the ellipse's tight
    ends, where it also slows the track by 0.1 %).

    Parameters
    ----------
    track : object, optional
        Anything the ground station flies: ``sample(t_s) -> FlatPoint`` and ``duration_s()``,
        relative to its ``sample(0)``, which is put at the hover point.  The KTH ellipse R flies
        by default; after ``duration_s()`` the track's last point is held.
    hold_s : float
        Hover between the climb and the track, s.
    yaw_deg : float
        The heading, held throughout: the pilot keeps its own heading while tracking.
    smooth_s : float
        Standard deviation of the smoothing, s.
    """

    def __init__(self, track=None, hold_s: float = 2.0, yaw_deg: float = 0.0,
                 smooth_s: float = 0.05, **kwargs):
        super().__init__(**kwargs)
        self.track = track if track is not None else kth_ellipse()
        self.start_s = self.takeoff_s + self.climb_s + hold_s
        self._yaw = math.radians(yaw_deg)
        self._path, self._span_s = _smoothed_path(self.track, smooth_s)
        self._vel = self._path.derivative(1)
        self._acc = self._path.derivative(2)

    def pva(self, t_s: float) -> PVA:
        p, v, a = self.climb_pva(t_s)
        tau = t_s - self.start_s
        first_s, last_s = self._span_s
        if tau <= first_s:
            return p, v, a
        if tau >= last_s:
            return p + self._path(last_s), v, a
        return p + self._path(tau), v + self._vel(tau), a + self._acc(tau)

    def yaw_rad(self, t_s: float) -> float:
        return self._yaw


def _smoothed_path(track, smooth_s: float, dt_s: float = 0.01):
    """The track's displacement from its start, Gaussian-smoothed, as a quintic spline, and the
    time span it covers (from before the start, where the track still rests, to past its end)."""
    half = math.ceil(4.0 * smooth_s / dt_s)
    kernel = np.exp(-0.5 * (np.arange(-half, half + 1) * dt_s / smooth_s) ** 2)
    kernel /= kernel.sum()
    n_track = math.ceil(track.duration_s() / dt_s)
    t_s = np.arange(-2 * half, n_track + 2 * half + 1) * dt_s
    origin = np.asarray(track.sample(0.0).pos_ned_m, float)
    raw = np.array([track.sample(max(t, 0.0)).pos_ned_m for t in t_s]) - origin
    smooth = np.column_stack([np.convolve(raw[:, i], kernel, mode="valid") for i in range(3)])
    t_smooth = t_s[half:-half]
    return make_interp_spline(t_smooth, smooth, k=5), (t_smooth[0], t_smooth[-1])
