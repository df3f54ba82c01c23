"""The road of :func:`tools.car_drive.generate_drive`: sectors, segments and their integration.

A drive is a sequence of segments; in each, speed and lateral acceleration move from one value to
the next along a quintic ramp (zero slope at both ends), so both, and the yaw rate, are
continuous.  A segment is long enough for the longitudinal-acceleration and lateral-jerk bounds
below; heading and position are integrated at 1 kHz (trapezoid) and sampled at 100 Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TRUTH_RATE_HZ = 100
SUBSTEPS = 10                       # 1 kHz integration, sampled every 10th step
_FINE_DT_S = 1.0 / (TRUTH_RATE_HZ * SUBSTEPS)

REST_S = 2.0                         # at rest before driving off (the filters start here)
A_LON_MAX_M_S2 = 3.0                 # AWD traction / braking on ice, about 0.3 g
A_LAT_MAX_M_S2 = 5.0                 # hard cornering with studded tyres on ice, about 0.5 g
J_LAT_MAX_M_S3 = 4.0                 # how fast a driver winds the wheel in
MIN_CORNER_SPEED_M_S = 5.0           # bounds the yaw rate (a_lat / v <= 1 rad/s)
HOME_RADIUS_M = 350.0
_SMOOTHSTEP_PEAK = 1.875             # max slope of the quintic ramp (at mid-ramp), per unit


@dataclass(frozen=True)
class _Sector:
    """One sector of the drive; speeds as fractions of the drive's top speed."""

    end_fraction: float              # of the drive's duration
    straight: tuple[float, float]    # speed range on the straights
    corner: tuple[float, float]      # speed range in the corners
    a_lat_m_s2: float                # corner lateral acceleration bound
    corner_hold_s: tuple[float, float]


_SECTORS = (
    _Sector(0.35, (0.25, 0.40), (0.20, 0.35), 2.0, (4.0, 9.0)),   # slow, sweeping
    _Sector(0.65, (0.45, 0.65), (0.20, 0.30), 4.0, (2.0, 5.0)),   # medium, slow corners
    _Sector(1.00, (0.85, 1.00), (0.45, 0.65), A_LAT_MAX_M_S2, (2.0, 4.0)),  # fast, hard
)


def _ramp(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Quintic 0 -> 1 ramp at the ``n`` fine steps of a segment (excluding its start), and its
    slope per unit of segment time."""
    tau = np.arange(1, n + 1) / n
    s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau ** 2)
    ds = 30.0 * tau ** 2 * (1.0 - tau) ** 2
    return s, ds


class Road:
    """Accumulates segments on the 1 kHz grid: speed, lateral acceleration, heading, position."""

    def __init__(self, heading_rad: float):
        self.v = [np.zeros(1)]
        self.a_lat = [np.zeros(1)]
        self.a_lon = [np.zeros(1)]
        self.psi = [np.array([heading_rad])]
        self.north = [np.zeros(1)]
        self.east = [np.zeros(1)]
        self.n_steps = 0

    @property
    def t_s(self) -> float:
        return self.n_steps * _FINE_DT_S

    def last(self) -> tuple[float, float, float, float, float]:
        return (float(self.v[-1][-1]), float(self.a_lat[-1][-1]), float(self.psi[-1][-1]),
                float(self.north[-1][-1]), float(self.east[-1][-1]))

    def segment(self, duration_s: float, v_end: float, a_lat_end: float) -> None:
        """Ramp speed and lateral acceleration to the given values over ``duration_s`` (rounded
        up to the 10 ms truth grid, so the bounds it was sized for hold)."""
        n = SUBSTEPS * max(1, math.ceil(duration_s * TRUTH_RATE_HZ - 1e-9))
        v0, a0, psi0, n0, e0 = self.last()
        s, ds = _ramp(n)
        seg_s = n * _FINE_DT_S
        v = v0 + (v_end - v0) * s
        a_lat = a0 + (a_lat_end - a0) * s
        a_lon = (v_end - v0) * ds / seg_s
        omega = np.divide(a_lat, v, out=np.zeros_like(v), where=v > 1e-6)
        omega_prev = np.concatenate(([a0 / v0 if v0 > 1e-6 else 0.0], omega[:-1]))
        psi = psi0 + np.cumsum(0.5 * (omega_prev + omega) * _FINE_DT_S)
        v_prev = np.concatenate(([v0], v[:-1]))
        psi_prev = np.concatenate(([psi0], psi[:-1]))
        north = n0 + np.cumsum(0.5 * (v_prev * np.cos(psi_prev) + v * np.cos(psi)) * _FINE_DT_S)
        east = e0 + np.cumsum(0.5 * (v_prev * np.sin(psi_prev) + v * np.sin(psi)) * _FINE_DT_S)
        for store, values in ((self.v, v), (self.a_lat, a_lat), (self.a_lon, a_lon),
                              (self.psi, psi), (self.north, north), (self.east, east)):
            store.append(values)
        self.n_steps += n

    def sampled(self, n_samples: int) -> dict[str, np.ndarray]:
        idx = np.arange(n_samples) * SUBSTEPS
        out = {}
        for name in ("v", "a_lat", "a_lon", "psi", "north", "east"):
            out[name] = np.concatenate(getattr(self, name))[idx]
        return out


def _ramp_time_s(rng: np.random.Generator, dv: float, da: float) -> float:
    """A segment long enough for the acceleration and jerk bounds, and a driver's few seconds."""
    return max(float(rng.uniform(2.5, 5.0)), _SMOOTHSTEP_PEAK * abs(dv) / A_LON_MAX_M_S2,
               _SMOOTHSTEP_PEAK * abs(da) / J_LAT_MAX_M_S3)


def _turn_sign(rng: np.random.Generator, psi: float, north: float, east: float) -> float:
    """+1 (right) or -1 (left): towards the start when far from it, else at random."""
    if math.hypot(north, east) > HOME_RADIUS_M:
        bearing_home = math.atan2(-east, -north)
        return 1.0 if math.sin(bearing_home - psi) > 0.0 else -1.0
    return 1.0 if rng.random() < 0.5 else -1.0


def drive_road(rng: np.random.Generator, duration_s: float, max_speed_m_s: float) -> Road:
    """The segments of a drive (see :mod:`tools.car_drive`): rest, then per sector a straight
    (a sweeping bend at most) held a while, and a corner braked into and held."""
    road = Road(float(rng.uniform(0.0, 2.0 * math.pi)))
    road.segment(REST_S, 0.0, 0.0)
    first_fast_straight = True
    while road.t_s < duration_s:
        sector = next(s for s in _SECTORS if road.t_s < s.end_fraction * duration_s)
        fast = sector is _SECTORS[-1]
        v0, a0, psi, north, east = road.last()
        # straight (a sweeping bend at most), held a while
        if fast and first_fast_straight:
            v_straight, first_fast_straight = max_speed_m_s, False
        else:
            v_straight = max_speed_m_s * float(rng.uniform(*sector.straight))
        v_straight = max(v_straight, MIN_CORNER_SPEED_M_S)
        a_bend = 0.0 if v0 < MIN_CORNER_SPEED_M_S else (
            _turn_sign(rng, psi, north, east) * float(rng.uniform(0.0, 0.3)) * sector.a_lat_m_s2)
        road.segment(_ramp_time_s(rng, v_straight - v0, a_bend - a0), v_straight, a_bend)
        road.segment(float(rng.uniform(1.0, 4.0)), v_straight, a_bend)
        # corner: brake into it, hold it, and out again at the next straight
        v_corner = max(MIN_CORNER_SPEED_M_S, max_speed_m_s * float(rng.uniform(*sector.corner)))
        _, _, psi, north, east = road.last()
        a_corner = (_turn_sign(rng, psi, north, east) * float(rng.uniform(0.6, 1.0))
                    * sector.a_lat_m_s2)
        road.segment(_ramp_time_s(rng, v_corner - v_straight, a_corner - a_bend), v_corner,
                     a_corner)
        road.segment(float(rng.uniform(*sector.corner_hold_s)), v_corner, a_corner)
    return road
