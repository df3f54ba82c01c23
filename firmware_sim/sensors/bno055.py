"""Bosch BNO055 9-axis IMU in fusion (NDOF) mode: Euler angles, gyro, linear acceleration.

What the KTH drone reads over I2C (thesis §10.3, Table 2), in the device's own units and frame:

- Euler ``(heading, roll, pitch)`` in degrees, 1/16 deg per LSB.  Heading is 0..360, measured
  about the sensor's negative z axis (sensor z points up, so: clockwise seen from above, the same
  sense as NED yaw) from *magnetic* north; roll and pitch are -180..180 and, as the thesis states
  (§10.3), equal the drone's ZYX roll and pitch.
- Gyro in deg/s, 1/16 deg/s per LSB, in the sensor frame.
- Linear acceleration (gravity removed by the fusion) in m/s^2, 0.01 m/s^2 per LSB, sensor frame.

The sensor frame maps to FRD by ``BNO055_TO_FRD = diag(1, -1, -1)`` (thesis §10.3).

Error model.  The fusion's attitude error is one slowly varying process shared by the Euler output
and the gravity removal, because the chip subtracts gravity along the attitude it believes: a tilt
error ``e`` leaks ``g * e`` (0.17 m/s^2 per degree) into the horizontal linear acceleration.  That
leak, not white noise, is what makes an accelerometer-driven velocity estimate drift (the KTH
drone's failure, thesis §12.4).  On top: accelerometer bias and white noise, gyro bias and noise,
quantisation and range clipping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from protocol.frames import rot_body_to_ned, wrap_pi

from .noise import GaussMarkov, dt_since, quantise_float

if TYPE_CHECKING:  # the truth record is only a type here; no plant import at run time
    from firmware_sim.plant.truth import RigidBodyTruth

#: Gravity used by the chip's gravity removal, m/s^2.
GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class Bno055Config:
    """BNO055 model parameters (datasheet BST-BNO055-DS000 unless noted)."""

    rate_hz: float = 100.0                  # fusion output rate, datasheet §3.6.1; thesis Table 2
    declination_deg: float = 7.0            # site property: magnetic north this far east of true
    #                                         north; ~7 deg E at Stockholm in the 2020s (WMM)
    euler_lsb_deg: float = 1.0 / 16.0       # datasheet Table 3-29 (1 deg = 16 LSB)
    euler_noise_deg: float = 0.05           # white jitter on the fused output (chosen)
    tilt_error_deg: float = 0.3             # fused roll/pitch error, 1 sigma (chosen: the
    #                                         datasheet gives none; ~1 deg worst case in flight)
    tilt_error_tau_s: float = 5.0           # the fusion re-levels from the accelerometer in seconds
    heading_error_deg: float = 1.0          # magnetic heading error after calibration (chosen;
    #                                         soft-iron residue the thesis mentions, §10.3)
    heading_error_tau_s: float = 60.0
    gyro_lsb_dps: float = 1.0 / 16.0        # datasheet Table 3-22 (1 dps = 16 LSB)
    gyro_noise_dps: float = 0.08            # 0.014 dps/sqrt(Hz) noise density x sqrt(32 Hz)
    gyro_bias_dps: float = 0.2              # residual after calibration (zero-rate offset is
    #                                         +-1 dps uncalibrated, datasheet Table 1-3)
    gyro_range_dps: float = 2000.0          # fusion mode default range
    accel_lsb_m_s2: float = 0.01            # datasheet Table 3-17 (1 m/s^2 = 100 LSB)
    accel_noise_m_s2: float = 0.03          # KTH §12.4 "uncertainty of about 0.03 m/s^2"
    #                                         (150 ug/sqrt(Hz) x sqrt(62.5 Hz) = 0.012 + vibration)
    accel_bias_m_s2: float = 0.02           # residual after calibration (zero-g offset +-80 mg
    #                                         uncalibrated, datasheet Table 1-2)
    accel_range_m_s2: float = 4.0 * 9.80665  # +-4 g, thesis Table 2


@dataclass(frozen=True)
class Bno055Reading:
    """One BNO055 sample as the registers give it (sensor frame, device units).

    Attributes
    ----------
    t_us : int
        Sample time, µs.
    heading_deg, roll_deg, pitch_deg : float
        Euler output: heading 0..360 from magnetic north, roll and pitch -180..180, deg.
    gyro_dps : tuple of 3 float
        Angular rate about the sensor x, y, z axes, deg/s.
    lin_accel_m_s2 : tuple of 3 float
        Linear acceleration (gravity removed) along the sensor axes, m/s^2.
    """

    t_us: int
    heading_deg: float
    roll_deg: float
    pitch_deg: float
    gyro_dps: tuple[float, float, float]
    lin_accel_m_s2: tuple[float, float, float]


@dataclass(frozen=True)
class ImuFrd:
    """A BNO055 sample converted to the vehicle's frames and SI units.

    Attributes
    ----------
    t_us : int
    euler_rad : ndarray (3,)
        Roll, pitch, yaw (ZYX, yaw from *true* north), rad.
    rates_frd_rad_s : ndarray (3,)
        p, q, r, rad/s.
    lin_accel_frd_m_s2 : ndarray (3,)
        Linear acceleration along the body FRD axes, m/s^2.
    """

    t_us: int
    euler_rad: np.ndarray
    rates_frd_rad_s: np.ndarray
    lin_accel_frd_m_s2: np.ndarray

    def accel_ned_m_s2(self) -> np.ndarray:
        """The linear acceleration rotated into NED, ``R(euler) a_frd`` (KTH eq. 11)."""
        return rot_body_to_ned(*self.euler_rad) @ self.lin_accel_frd_m_s2


def to_frd(reading: Bno055Reading, declination_deg: float) -> ImuFrd:
    """Convert a raw reading to FRD/SI; true yaw = magnetic heading + declination (east +)."""
    euler, rates, accel = frd_floats(reading, declination_deg)
    return ImuFrd(reading.t_us, np.array(euler), np.array(rates), np.array(accel))


def frd_floats(reading: Bno055Reading, declination_deg: float
               ) -> tuple[tuple[float, float, float], ...]:
    """:func:`to_frd`'s ``(euler_rad, rates_frd_rad_s, lin_accel_frd_m_s2)`` as float triples
    (the per-sample path).  ``0.0 + x`` and ``0.0 - x`` are what ``BNO055_TO_FRD @ v`` gives,
    zero signs included."""
    yaw = wrap_pi(math.radians(reading.heading_deg + declination_deg))
    euler = (math.radians(reading.roll_deg), math.radians(reading.pitch_deg), yaw)
    gx, gy, gz = reading.gyro_dps
    rates = (0.0 + math.radians(gx), 0.0 - math.radians(gy), 0.0 - math.radians(gz))
    ax, ay, az = reading.lin_accel_m_s2
    return euler, rates, (0.0 + ax, 0.0 - ay, 0.0 - az)


def _wrap180(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


class Bno055:
    """Seeded BNO055 model; call :meth:`sample` every ``period_us``.

    Parameters
    ----------
    config : Bno055Config
    rng : numpy.random.Generator
        This sensor's own generator; biases are drawn from it at construction.
    """

    def __init__(self, config: Bno055Config, rng: np.random.Generator):
        self.config = config
        self.period_us = round(1e6 / config.rate_hz)
        self._rng = rng
        self._tilt = GaussMarkov(math.radians(config.tilt_error_deg), config.tilt_error_tau_s,
                                 rng, 2)
        self._heading = GaussMarkov(math.radians(config.heading_error_deg),
                                    config.heading_error_tau_s, rng, 1)
        self._gyro_bias_dps = tuple(rng.normal(0.0, config.gyro_bias_dps, 3).tolist())
        self._accel_bias = tuple(rng.normal(0.0, config.accel_bias_m_s2, 3).tolist())
        self._last_t_us: int | None = None

    def sample(self, truth: RigidBodyTruth) -> Bno055Reading:
        """The reading the chip would give at ``truth.t_us``."""
        cfg = self.config
        dt_s = dt_since(self._last_t_us, truth.t_us)
        self._last_t_us = truth.t_us
        # one call takes the sample's draws in the order the per-quantity calls took them:
        # tilt, heading, Euler jitter, accelerometer noise, gyro noise
        n_tilt, n_heading = self._tilt.draws(dt_s), self._heading.draws(dt_s)
        z = self._rng.standard_normal(n_tilt + n_heading + 9).tolist()
        tilt_roll, tilt_pitch = self._tilt.advance(dt_s, z[:n_tilt])
        heading_err = self._heading.advance(dt_s, z[n_tilt:n_tilt + n_heading])[0]
        k = n_tilt + n_heading
        roll, pitch, yaw = truth.euler_rad.tolist()
        est_roll, est_pitch = roll + tilt_roll, pitch + tilt_pitch
        heading, roll_deg, pitch_deg = self._euler_deg(est_roll, est_pitch, yaw + heading_err,
                                                       z[k:k + 3])
        # the gravity the chip removes along the attitude it believes, in FRD: the last row of
        # R(est) times g ("0.0 +" keeps the zero signs of the matrix product it replaces)
        g = GRAVITY_M_S2
        sr, cr = math.sin(est_roll), math.cos(est_roll)
        sp, cp = math.sin(est_pitch), math.cos(est_pitch)
        fx, fy, fz = truth.specific_force_frd_m_s2.tolist()
        lin_frd = (fx + (0.0 + -sp * g), fy + (0.0 + sr * cp * g), fz + (0.0 + cr * cp * g))
        lin = _sensor_reading(lin_frd, self._accel_bias, cfg.accel_noise_m_s2, z[k + 3:k + 6],
                              cfg.accel_lsb_m_s2, cfg.accel_range_m_s2)
        rates_dps = [math.degrees(w) for w in truth.rates_frd_rad_s.tolist()]
        gyro = _sensor_reading(rates_dps, self._gyro_bias_dps, cfg.gyro_noise_dps,
                               z[k + 6:k + 9], cfg.gyro_lsb_dps, cfg.gyro_range_dps)
        return Bno055Reading(truth.t_us, heading, roll_deg, pitch_deg, gyro, lin)

    def _euler_deg(self, roll_rad: float, pitch_rad: float, yaw_rad: float, normals
                   ) -> tuple[float, float, float]:
        cfg = self.config
        lsb, sigma = cfg.euler_lsb_deg, cfg.euler_noise_deg
        n_roll, n_pitch, n_heading = normals
        j_roll, j_pitch, j_heading = (0.0 + sigma * n_roll, 0.0 + sigma * n_pitch,
                                      0.0 + sigma * n_heading)
        roll = _wrap180(quantise_float(math.degrees(roll_rad) + j_roll, lsb))
        pitch = _wrap180(quantise_float(math.degrees(pitch_rad) + j_pitch, lsb))
        heading = math.degrees(yaw_rad) - cfg.declination_deg + j_heading
        heading = quantise_float(heading % 360.0, lsb) % 360.0
        return heading, roll, pitch


def _sensor_reading(frd, bias: tuple[float, float, float], sigma: float, normals, lsb: float,
                    limit: float) -> tuple[float, float, float]:
    """An FRD vector as a register triple: into the sensor frame (``BNO055_TO_FRD``), plus bias
    and white noise, quantised to ``lsb`` and clipped to +-``limit``.

    ``0.0 + x`` and ``0.0 - x`` are the diagonal matrix product's results, zero signs included.
    """
    x, y, z = frd
    bx, by, bz = bias
    nx, ny, nz = normals
    return (_clip(quantise_float(0.0 + x + bx + (0.0 + sigma * nx), lsb), limit),
            _clip(quantise_float(0.0 - y + by + (0.0 + sigma * ny), lsb), limit),
            _clip(quantise_float(0.0 - z + bz + (0.0 + sigma * nz), lsb), limit))


def _clip(value: float, limit: float) -> float:
    """``np.clip(value, -limit, limit)``: NaN passes through."""
    return -limit if value < -limit else (limit if value > limit else value)
