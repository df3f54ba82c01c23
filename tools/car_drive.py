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

:func:`car_measurements` turns a truth into the time-ordered typed measurements a CAN source
delivers (:mod:`groundstation.follow.measurements`): VBOX GNSS fixes at 10 Hz with white and
Gauss-Markov error and a fixed latency, chassis yaw rate (with bias) and accelerations, and wheel
speeds at 100 Hz.  Errors follow a :class:`SensorModel`.  Every random number comes from a
``numpy.random.Generator`` seeded from the ``seed`` argument (``SeedSequence``), one per sensor.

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

from groundstation.follow.measurements import CarMeasurement, ChassisMotion, GnssFix, WheelSpeeds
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
# The sensors


@dataclass(frozen=True)
class SensorModel:
    """What the car's sensors get wrong (1-sigma values unless noted).

    The GNSS is a Racelogic VBOX 3i (single antenna, standalone): its data sheet gives a
    horizontal accuracy of 1.2 m RMS (0.85 m per axis), vertical 1.8 m RMS, a fixed latency of
    about 20 ms, velocity to 0.1 km/h and heading to 0.1 deg.  The data sheet does not split the
    position error into epoch-to-epoch noise and slow wander (atmosphere, orbits, geometry);
    the split here is a choice: 0.7 m white and 0.48 m Gauss-Markov with a 30 s correlation time
    (0.7^2 + 0.48^2 = 0.85^2).  A filter removes much of the white part and almost none of the
    slow one (FIELD-NOTES), so a model with more slow error shows smaller gains (see
    ``tools/tune_car_filter.py --slow-gnss``).  The chassis signals come from the car's
    stability-control (ESC) cluster: automotive yaw-rate sensors have zero-point errors of
    0.2-3.75 deg/s (FIELD-NOTES), and wheel speeds carry the tyres' rolling-radius error.

    Attributes
    ----------
    gnss_rate_hz : float
        Fix rate (the VBOX CAN output at 10 Hz, as in the thesis); must divide 100 Hz.
    gnss_white_m, gnss_drift_m : float
        Horizontal position error per axis: white, and a first-order Gauss-Markov process's
        stationary standard deviation.
    gnss_drift_tau_s : float
        The Gauss-Markov correlation time.
    gnss_vertical_scale : float
        Vertical error / horizontal error (1.8 m / 1.2 m on the data sheet).
    gnss_latency_s : float
        From the instant a fix describes to its frames on the bus.
    gnss_velocity_m_s : float
        Velocity error per axis; course and speed come from the noisy velocity, so the course
        gets noisy at low speed as a receiver's does (0.1 km/h, read as 1-sigma).
    satellites : int
        Reported with every fix.
    gnss_outages_s : tuple of (start_s, end_s)
        Windows where the VBOX has fewer than 3 satellites: it then sends only its position
        frame, zeroed (a fix with ``satellites`` 0 and no altitude, speed or heading).
    yaw_rate_bias_rad_s : float
        Zero-point error of the yaw-rate sensor (1.5 deg/s, mid-range of FIELD-NOTES).
    yaw_rate_noise_rad_s : float
        White noise per 100 Hz sample (0.1 deg/s, a MEMS rate sensor's after its filter).
    accel_noise_m_s2 : float
        White noise on both accelerations per sample.
    wheel_noise_m_s : float
        White noise per wheel per sample (tone-ring quantisation at 100 Hz, about 0.2 km/h).
    wheel_scale_error : float
        Rolling-radius error common to all wheels (+1.5 %: tyre pressure, wear, studs).
    track_width_m : float
        The outer wheels in a corner turn faster by ``yaw_rate * track / 2``.
    wheel_cutoff_m_s : float
        Below this a wheel-speed sensor reads 0 (too few tone-ring edges per sample).
    """

    gnss_rate_hz: float = 10.0
    gnss_white_m: float = 0.7
    gnss_drift_m: float = 0.48
    gnss_drift_tau_s: float = 30.0
    gnss_vertical_scale: float = 1.5
    gnss_latency_s: float = 0.02
    gnss_velocity_m_s: float = 0.03
    satellites: int = 11
    gnss_outages_s: tuple[tuple[float, float], ...] = ()
    yaw_rate_bias_rad_s: float = math.radians(1.5)
    yaw_rate_noise_rad_s: float = math.radians(0.1)
    accel_noise_m_s2: float = 0.05
    wheel_noise_m_s: float = 0.05
    wheel_scale_error: float = 0.015
    track_width_m: float = 1.6
    wheel_cutoff_m_s: float = 0.3

    def __post_init__(self):
        ratio = TRUTH_RATE_HZ / self.gnss_rate_hz if self.gnss_rate_hz > 0 else 0.0
        if not (ratio >= 1.0 and ratio == round(ratio)):
            raise ConfigError(f"gnss_rate_hz must divide {TRUTH_RATE_HZ} Hz, "
                              f"got {self.gnss_rate_hz!r}")
        if self.gnss_drift_tau_s <= 0.0 or self.gnss_latency_s < 0.0:
            raise ConfigError("gnss_drift_tau_s must be positive and gnss_latency_s >= 0")


def _gauss_markov(rng: np.random.Generator, sigma: float, tau_s: float, dt_s: float,
                  shape: tuple[int, int]) -> np.ndarray:
    """First-order Gauss-Markov samples along axis 0, stationary from the first one."""
    phi = math.exp(-dt_s / tau_s)
    drive = rng.normal(0.0, sigma * math.sqrt(1.0 - phi * phi), shape)
    out = np.empty(shape)
    out[0] = rng.normal(0.0, sigma, shape[1])
    for k in range(1, shape[0]):
        out[k] = phi * out[k - 1] + drive[k]
    return out


def _gnss_fixes(truth: DriveTruth, sensors: SensorModel,
                rng: np.random.Generator) -> list[GnssFix]:
    step = round(TRUTH_RATE_HZ / sensors.gnss_rate_hz)
    idx = np.arange(0, truth.t_s.size, step)
    n = idx.size
    scale = np.array([1.0, 1.0, sensors.gnss_vertical_scale])
    err = (rng.normal(0.0, sensors.gnss_white_m, (n, 3))
           + _gauss_markov(rng, sensors.gnss_drift_m, sensors.gnss_drift_tau_s,
                           step / TRUTH_RATE_HZ, (n, 3))) * scale
    lat, lon, alt = pymap3d.ned2geodetic(
        truth.north_m[idx] + err[:, 0], truth.east_m[idx] + err[:, 1], np.zeros(n),
        truth.origin_lat_deg, truth.origin_lon_deg, truth.origin_alt_m)
    alt = truth.alt_m[idx] - err[:, 2]            # the lake's height, not the tangent plane's
    psi, v = truth.heading_rad[idx], truth.speed_m_s[idx]
    vel_n = v * np.cos(psi) + rng.normal(0.0, sensors.gnss_velocity_m_s, n)
    vel_e = v * np.sin(psi) + rng.normal(0.0, sensors.gnss_velocity_m_s, n)
    speed = np.hypot(vel_n, vel_e)
    course = np.mod(np.arctan2(vel_e, vel_n), 2.0 * math.pi)
    t_fix_us = truth.t_us[idx]
    latency_us = round(sensors.gnss_latency_s * 1e6)
    t_end_us = int(truth.t_us[-1])
    fixes = []
    for k in range(n):
        t_us = int(t_fix_us[k]) + latency_us
        if t_us > t_end_us:
            break
        t_fix_s = t_fix_us[k] * 1e-6
        if any(start <= t_fix_s < end for start, end in sensors.gnss_outages_s):
            fixes.append(GnssFix(t_us, 0.0, 0.0, None, None, None, 0))
            continue
        fixes.append(GnssFix(t_us, float(lat[k]), float(lon[k]), float(alt[k]),
                             float(speed[k]), float(course[k]), sensors.satellites))
    return fixes


def _chassis(truth: DriveTruth, sensors: SensorModel,
             rng: np.random.Generator) -> list[ChassisMotion]:
    n = truth.t_s.size
    yaw = (truth.yaw_rate_rad_s + sensors.yaw_rate_bias_rad_s
           + rng.normal(0.0, sensors.yaw_rate_noise_rad_s, n))
    lon = truth.accel_lon_m_s2 + rng.normal(0.0, sensors.accel_noise_m_s2, n)
    lat = truth.accel_lat_m_s2 + rng.normal(0.0, sensors.accel_noise_m_s2, n)
    t_us = truth.t_us
    return [ChassisMotion(int(t_us[k]), float(yaw[k]), float(lon[k]), float(lat[k]), k % 16)
            for k in range(n)]


def _wheels(truth: DriveTruth, sensors: SensorModel,
            rng: np.random.Generator) -> list[WheelSpeeds]:
    n = truth.t_s.size
    half_track = 0.5 * sensors.track_width_m * truth.yaw_rate_rad_s
    # FL, FR, RL, RR: a right turn (positive yaw rate) speeds up the left (outer) wheels
    side = np.array([1.0, -1.0, 1.0, -1.0])
    true_wheel = truth.speed_m_s[:, None] + half_track[:, None] * side[None, :]
    read = ((1.0 + sensors.wheel_scale_error) * true_wheel
            + rng.normal(0.0, sensors.wheel_noise_m_s, (n, 4)))
    read = np.where(true_wheel < sensors.wheel_cutoff_m_s, 0.0, np.maximum(read, 0.0))
    t_us = truth.t_us
    return [WheelSpeeds(int(t_us[k]), *(float(x) for x in read[k])) for k in range(n)]


def car_measurements(truth: DriveTruth, seed: int,
                     sensors: SensorModel = SensorModel()) -> list[CarMeasurement]:
    """What the car's CAN bus reports about ``truth``, time-ordered by ``t_us``.

    Chassis and wheel frames carry the truth's sample times (µs from the drive's start); a fix
    describes the truth at a multiple of the fix period and carries the time it arrives,
    ``latency`` later.  At equal times the order is chassis, wheels, fix.

    Parameters
    ----------
    truth : DriveTruth
    seed : int
        Seeds the sensors (one generator each, spawned from it); independent of the drive's
        own stream even for the same number.
    sensors : SensorModel
    """
    gnss_rng, chassis_rng, wheel_rng = (np.random.default_rng(s) for s in
                                        np.random.SeedSequence(int(seed)).spawn(3))
    chassis = _chassis(truth, sensors, chassis_rng)
    wheels = _wheels(truth, sensors, wheel_rng)
    fixes = _gnss_fixes(truth, sensors, gnss_rng)
    merged: list[tuple[int, int, int, CarMeasurement]] = []
    for order, stream in enumerate((chassis, wheels, fixes)):
        merged.extend((m.t_us, order, i, m) for i, m in enumerate(stream))
    merged.sort(key=lambda item: item[:3])
    return [m for *_, m in merged]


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
