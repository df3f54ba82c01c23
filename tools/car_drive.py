"""A synthetic test-car drive on a frozen lake, and what the car's sensors report about it.

:func:`generate_drive` builds a 100 Hz truth in three sectors, as the Linköping thesis's logged
data has them (§4.4.1, Figure 4.9): a slow sweeping sector, a medium sector with corners taken
slowly, and a fast sector with hard cornering that reaches ``max_speed_m_s``.  The drive is a
sequence of segments; in each, speed and lateral acceleration move from one value to the next
along a quintic ramp (zero slope at both ends), so speed, lateral acceleration and therefore
yaw rate are continuous and the heading is smooth.  Longitudinal acceleration stays within
``A_LON_MAX_M_S2`` and lateral within the sector's bound (at most ``A_LAT_MAX_M_S2``: studded
tyres on ice); lateral jerk within ``J_LAT_MAX_M_S3``.  There is no side slip: the heading is the
course over ground and the chassis yaw rate is its rate.  When the car is more than
``HOME_RADIUS_M`` (350 m) from the start, its corners turn towards the start: it stays on the
lake.

Kinematics are integrated at 1 kHz (trapezoid) and sampled at 100 Hz (the road's segments are
in :mod:`tools.car_track`).  The start (t = 0, the car at rest for ``REST_S``) is the NED origin,
near the thesis's test site; lat/lon come from pymap3d's ``ned2geodetic`` and the height is the
lake's (constant ellipsoidal height), not the tangent plane's.

What the car's sensors report about a truth is :mod:`tools.car_sensors`'s.

``python -m tools.car_drive --seed 1 --truth drive.csv`` writes a truth CSV and prints a summary.
"""

from __future__ import annotations

import csv
import math
import sys
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pymap3d

from protocol.cli import OneLineParser, positive_float, run_cli
from protocol.errors import ConfigError
from tools.car_track import (  # noqa: F401 - the drive's bounds, part of this module's API
    A_LAT_MAX_M_S2,
    A_LON_MAX_M_S2,
    J_LAT_MAX_M_S3,
    REST_S,
    TRUTH_RATE_HZ,
    drive_road,
)

#: The start of every drive: the thesis's first logged sector (Figure 4.9, lat 55.8708-55.8718,
#: lon 12.862-12.866, by Landskrona).  Height: the lake's surface (about 2 m above sea level)
#: plus the geoid's height there (about 36 m above WGS-84), m.
ORIGIN_LAT_DEG = 55.8712
ORIGIN_LON_DEG = 12.864
ORIGIN_ALT_M = 38.0


@dataclass(frozen=True)
class DriveTruth:
    """A drive sampled at 100 Hz (NED about the start; headings clockwise from north).

    Attributes
    ----------
    t_s : ndarray
        Sample times from 0, s (exact multiples of 10 ms).
    north_m, east_m : ndarray
        Position in the NED frame of the start (the origin).
    heading_rad : ndarray
        Course (= heading, no side slip), [0, 2*pi).
    speed_m_s, yaw_rate_rad_s : ndarray
        Speed and the heading's rate (clockwise positive).
    accel_lon_m_s2 : ndarray
        Forward acceleration (the speed's rate).
    lat_deg, lon_deg, alt_m : ndarray
        The same positions, WGS-84 (height above the ellipsoid).
    origin_lat_deg, origin_lon_deg, origin_alt_m : float
        The NED origin (the car at t = 0).
    """

    t_s: np.ndarray
    north_m: np.ndarray
    east_m: np.ndarray
    heading_rad: np.ndarray
    speed_m_s: np.ndarray
    yaw_rate_rad_s: np.ndarray
    accel_lon_m_s2: np.ndarray
    lat_deg: np.ndarray
    lon_deg: np.ndarray
    alt_m: np.ndarray
    origin_lat_deg: float = ORIGIN_LAT_DEG
    origin_lon_deg: float = ORIGIN_LON_DEG
    origin_alt_m: float = ORIGIN_ALT_M

    @property
    def t_us(self) -> np.ndarray:
        """Sample times, integer µs."""
        return np.round(self.t_s * 1e6).astype(np.int64)

    @property
    def accel_lat_m_s2(self) -> np.ndarray:
        """Rightward (centripetal) acceleration, ``speed * yaw_rate``."""
        return self.speed_m_s * self.yaw_rate_rad_s


# ---------------------------------------------------------------------------------------------
# The drive


def _validate_drive(seed: int, duration_s: float, max_speed_m_s: float) -> None:
    if int(seed) < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    if not (math.isfinite(duration_s) and 1.0 <= duration_s <= 7200.0):
        raise ConfigError(f"duration must be within 1..7200 s, got {duration_s!r}")
    if not (math.isfinite(max_speed_m_s) and 8.0 <= max_speed_m_s <= 70.0):
        raise ConfigError(f"max speed must be within 8..70 m/s, got {max_speed_m_s!r}")


def generate_drive(seed: int, duration_s: float = 120.0,
                   max_speed_m_s: float = 30.0) -> DriveTruth:
    """A seeded drive (module docstring) of ``duration_s`` seconds.

    Parameters
    ----------
    seed : int
        Non-negative; the same seed gives the same drive, bit for bit.
    duration_s : float
        1 to 7200 s.
    max_speed_m_s : float
        The top speed, reached on the fast sector's first straight (8 to 70 m/s).

    Raises
    ------
    ConfigError
        On a duration or speed out of range.
    """
    _validate_drive(seed, duration_s, max_speed_m_s)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    road = drive_road(rng, duration_s, max_speed_m_s)
    n_samples = round(duration_s * TRUTH_RATE_HZ) + 1
    k = road.sampled(n_samples)
    lat, lon, _ = pymap3d.ned2geodetic(k["north"], k["east"], np.zeros(n_samples),
                                       ORIGIN_LAT_DEG, ORIGIN_LON_DEG, ORIGIN_ALT_M)
    speed = k["v"]
    yaw_rate = np.divide(k["a_lat"], speed, out=np.zeros_like(speed), where=speed > 1e-6)
    return _frozen(DriveTruth(
        t_s=np.arange(n_samples) / TRUTH_RATE_HZ, north_m=k["north"], east_m=k["east"],
        heading_rad=np.mod(k["psi"], 2.0 * math.pi), speed_m_s=speed, yaw_rate_rad_s=yaw_rate,
        accel_lon_m_s2=k["a_lon"], lat_deg=np.asarray(lat, float), lon_deg=np.asarray(lon, float),
        alt_m=np.full(n_samples, ORIGIN_ALT_M)))


def _frozen(truth: DriveTruth) -> DriveTruth:
    for f in fields(truth):
        value = getattr(truth, f.name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return truth


# ---------------------------------------------------------------------------------------------
# Truth files

_CSV_COLUMNS = (("t_s", "%.2f"), ("north_m", "%.4f"), ("east_m", "%.4f"),
                ("heading_rad", "%.7f"), ("speed_m_s", "%.5f"), ("yaw_rate_rad_s", "%.7f"),
                ("lat_deg", "%.9f"), ("lon_deg", "%.9f"), ("alt_m", "%.3f"),
                ("accel_lon_m_s2", "%.5f"))


def write_truth_csv(truth: DriveTruth, path) -> None:
    """Write the truth as CSV: a header row, then one row per 100 Hz sample (columns as the
    attributes of :class:`DriveTruth`; the origin is the first row, the car at rest at t = 0)."""
    columns = [getattr(truth, name) for name, _ in _CSV_COLUMNS]
    with open(path, "w", newline="") as out:
        writer = csv.writer(out)
        writer.writerow([name for name, _ in _CSV_COLUMNS])
        for row in zip(*columns, strict=True):
            writer.writerow([fmt % value for (_, fmt), value in zip(_CSV_COLUMNS, row,
                                                                     strict=True)])


def read_truth_csv(path) -> DriveTruth:
    """Read a file :func:`write_truth_csv` wrote.

    Raises
    ------
    ConfigError
        When the file is not such a truth file (missing column, non-number, empty).
    """
    try:
        with open(path, newline="") as src:
            rows = list(csv.DictReader(src))
        data = {name: np.array([float(r[name]) for r in rows]) for name, _ in _CSV_COLUMNS}
    except (KeyError, ValueError, TypeError) as exc:
        raise ConfigError(f"not a drive truth file ({exc})", source=str(path)) from None
    if not rows:
        raise ConfigError("no samples in the truth file", source=str(path))
    return _frozen(DriveTruth(**data, origin_lat_deg=float(data["lat_deg"][0]),
                              origin_lon_deg=float(data["lon_deg"][0]),
                              origin_alt_m=float(data["alt_m"][0])))


def _main(argv: list[str] | None) -> int:
    parser = OneLineParser(prog="car_drive", description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--duration", type=positive_float, default=120.0, help="s")
    parser.add_argument("--max-speed", type=positive_float, default=30.0, help="m/s")
    parser.add_argument("--truth", type=Path, help="write the truth CSV here")
    args = parser.parse_args(argv)
    truth = generate_drive(args.seed, args.duration, args.max_speed)
    if args.truth is not None:
        write_truth_csv(truth, args.truth)
    radius = np.hypot(truth.north_m, truth.east_m)
    print(f"drive seed {args.seed}: {truth.t_s[-1]:.0f} s, top speed "
          f"{truth.speed_m_s.max():.1f} m/s, max |yaw rate| "
          f"{math.degrees(np.abs(truth.yaw_rate_rad_s).max()):.0f} deg/s, max |a_lat| "
          f"{np.abs(truth.accel_lat_m_s2).max():.1f} m/s2, farthest {radius.max():.0f} m")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli("car_drive", lambda: _main(None)))
