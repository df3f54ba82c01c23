"""MTK3339-class GNSS receiver (Adafruit Ultimate GPS, KTH thesis §10.4): 10 Hz NMEA fixes.

Position error per axis = white noise + a first-order Gauss-Markov drift (real GNSS error is
mostly slow: multipath, atmosphere, satellite geometry), sized so the total is "3 m" at 95 %
per axis as the thesis reads the datasheet (sigma = 3 / 1.96 m).  Speed over ground and course
come from Doppler, independent of the position error, with the datasheet's 0.1 m/s accuracy.
Lat/lon/alt come from the true NED position about a configurable origin, rounded as the NMEA
sentences round them: pymap3d's ``ned2geodetic``, bit for bit after the rounding
(:mod:`.nmea_position`).

Latency: a fix describes the instant ``t_fix_us`` but reaches the MCU ``latency_s`` later, at
``t_us`` (the PX4 convention: ``t_us`` is when the message exists).  The MCU task must deliver
the reading at ``t_us`` (e.g. ``clock.at(reading.t_us, ...)``), never earlier.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .nmea_position import NmeaPosition
from .noise import GaussMarkov, dt_since, quantise_float

if TYPE_CHECKING:  # the truth record is only a type here; no plant import at run time
    from firmware_sim.plant.truth import RigidBodyTruth

KNOT_M_S = 1852.0 / 3600.0


@dataclass(frozen=True)
class GnssConfig:
    """GNSS model parameters (MTK3339 / PA6H datasheet unless noted)."""

    rate_hz: float = 10.0                 # "up to 10 Hz" update rate, thesis §10.4
    origin_lat_deg: float = 59.3498       # plant NED origin: KTH campus, Stockholm
    origin_lon_deg: float = 18.0707
    origin_alt_m: float = 30.0            # ellipsoidal height of the origin, m
    horiz_white_m: float = 0.8            # per axis; white^2 + drift^2 = (3/1.96)^2 (thesis §11.2)
    horiz_drift_m: float = 1.3
    drift_tau_s: float = 60.0             # correlation time of the slow error (chosen)
    vert_scale: float = 1.7               # vertical error / horizontal error (VDOP ~ 1.7 HDOP)
    vel_sigma_m_s: float = 0.1 / 1.96     # "speed accuracy 0.1 m/s", read as 95 % like position
    latency_s: float = 0.1                # fix to last NMEA byte (PX4 EKF2_GPS_DELAY ~ 0.11 s)
    time_to_fix_s: float = 1.0            # hot start (datasheet TTFF)
    outages_s: tuple[tuple[float, float], ...] = ()   # (start, end) windows without a fix
    latlon_lsb_arcmin: float = 1e-4       # NMEA ddmm.mmmm: 0.19 m in latitude
    alt_lsb_m: float = 0.1                # GGA altitude field, one decimal
    speed_lsb_knot: float = 0.01          # RMC speed field, two decimals
    course_lsb_deg: float = 0.01          # RMC course field, two decimals


@dataclass(frozen=True)
class GnssReading:
    """One fix as the NMEA RMC/GGA sentences carry it.

    Attributes
    ----------
    t_us : int
        When the fix is available to the MCU, µs.
    t_fix_us : int
        The instant the fix describes, µs (``t_us - latency``).
    fix : bool
        False before the first fix and during outages; then every other field is NaN.
    lat_deg, lon_deg : float
        Geodetic latitude and longitude, deg.
    alt_m : float
        Height, m.
    speed_m_s : float
        Horizontal speed over ground, m/s.
    course_deg : float
        Course over ground, 0..360 clockwise from true north, deg.
    """

    t_us: int
    t_fix_us: int
    fix: bool
    lat_deg: float
    lon_deg: float
    alt_m: float
    speed_m_s: float
    course_deg: float

    def vel_ne_m_s(self) -> np.ndarray:
        """Horizontal velocity (north, east) rebuilt from speed and course, m/s."""
        c = math.radians(self.course_deg)
        return np.array([self.speed_m_s * math.cos(c), self.speed_m_s * math.sin(c)])


class Gnss:
    """Seeded GNSS receiver model; call :meth:`sample` every ``period_us``.

    Parameters
    ----------
    config : GnssConfig
    rng : numpy.random.Generator
    power_on_us : int
        When the receiver was switched on; ``time_to_fix_s`` counts from here (a vehicle whose
        scenario starts in the air was powered up before its t = 0).
    """

    def __init__(self, config: GnssConfig, rng: np.random.Generator, *, power_on_us: int = 0):
        self.config = config
        self.power_on_us = int(power_on_us)
        self.period_us = round(1e6 / config.rate_hz)
        self.latency_us = round(config.latency_s * 1e6)
        self._rng = rng
        scale = (1.0, 1.0, config.vert_scale)
        self._white_m = tuple(config.horiz_white_m * s for s in scale)
        self._drift = GaussMarkov(config.horiz_drift_m, config.drift_tau_s, rng, 3)
        self._drift_scale = scale
        self._nmea = NmeaPosition(config.origin_lat_deg, config.origin_lon_deg,
                                  config.origin_alt_m, config.latlon_lsb_arcmin / 60.0,
                                  config.alt_lsb_m)
        self._last_t_us: int | None = None

    def _has_fix(self, t_s: float) -> bool:
        if t_s - self.power_on_us * 1e-6 < self.config.time_to_fix_s:
            return False
        return not any(start <= t_s < end for start, end in self.config.outages_s)

    def sample(self, truth: RigidBodyTruth) -> GnssReading:
        """The fix describing ``truth``; it becomes available at ``truth.t_us + latency``."""
        cfg = self.config
        dt_s = dt_since(self._last_t_us, truth.t_us)
        self._last_t_us = truth.t_us
        fix = self._has_fix(truth.t_us * 1e-6)
        # one call takes the drift's draws, then (with a fix) the position's and the velocity's
        n_drift = self._drift.draws(dt_s)
        z = self._rng.standard_normal(n_drift + (5 if fix else 0)).tolist()
        drift = [d * s for d, s in zip(self._drift.advance(dt_s, z[:n_drift]),
                                       self._drift_scale, strict=True)]
        t_avail = truth.t_us + self.latency_us
        if not fix:
            nan = math.nan
            return GnssReading(t_avail, truth.t_us, False, nan, nan, nan, nan, nan)
        white = z[n_drift:n_drift + 3]
        pos = [p + d + (0.0 + sigma * n) for p, d, sigma, n in
               zip(truth.pos_ned_m.tolist(), drift, self._white_m, white, strict=True)]
        lat, lon, alt = self._nmea.rounded(*pos)
        n_north, n_east = z[n_drift + 3:n_drift + 5]
        v_north, v_east = truth.vel_ned_m_s.tolist()[:2]
        v_north += 0.0 + cfg.vel_sigma_m_s * n_north
        v_east += 0.0 + cfg.vel_sigma_m_s * n_east
        speed = quantise_float(math.hypot(v_north, v_east) / KNOT_M_S, cfg.speed_lsb_knot)
        course = math.degrees(math.atan2(v_east, v_north)) % 360.0
        course = quantise_float(course, cfg.course_lsb_deg) % 360.0
        return GnssReading(t_avail, truth.t_us, True, lat, lon, alt, speed * KNOT_M_S, course)
