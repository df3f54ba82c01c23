"""What a test car's sensors report about a drive of :mod:`tools.car_drive`.

:func:`car_measurements` turns a :class:`~tools.car_drive.DriveTruth` into the time-ordered typed
measurements a CAN source delivers (:mod:`groundstation.follow.measurements`): VBOX GNSS fixes
at 10 Hz with white and Gauss-Markov error and a fixed latency, chassis yaw rate (with bias) and
accelerations, and wheel speeds at 100 Hz.  Errors follow a :class:`SensorModel`.  Every random
number comes from a ``numpy.random.Generator`` seeded from the ``seed`` argument
(``SeedSequence``), one per sensor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d

from groundstation.follow.measurements import CarMeasurement, ChassisMotion, GnssFix, WheelSpeeds
from protocol.errors import ConfigError
from tools.car_drive import DriveTruth
from tools.car_track import TRUTH_RATE_HZ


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


