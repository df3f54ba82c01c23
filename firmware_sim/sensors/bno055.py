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

from protocol.frames import BNO055_TO_FRD, rot_body_to_ned, wrap_pi

from .noise import GaussMarkov, dt_since, quantise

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
    yaw = wrap_pi(math.radians(reading.heading_deg + declination_deg))
    euler = np.array([math.radians(reading.roll_deg), math.radians(reading.pitch_deg), yaw])
    rates = BNO055_TO_FRD @ np.radians(reading.gyro_dps)
    accel = BNO055_TO_FRD @ np.asarray(reading.lin_accel_m_s2, dtype=float)
    return ImuFrd(reading.t_us, euler, rates, accel)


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
        self._gyro_bias_dps = rng.normal(0.0, config.gyro_bias_dps, 3)
        self._accel_bias = rng.normal(0.0, config.accel_bias_m_s2, 3)
        self._last_t_us: int | None = None

    def sample(self, truth: RigidBodyTruth) -> Bno055Reading:
        """The reading the chip would give at ``truth.t_us``."""
        cfg = self.config
        dt_s = dt_since(self._last_t_us, truth.t_us)
        self._last_t_us = truth.t_us
        tilt = self._tilt.step(dt_s)
        heading_err = float(self._heading.step(dt_s)[0])
        roll, pitch, yaw = (float(a) for a in truth.euler_rad)
        est = (roll + tilt[0], pitch + tilt[1], yaw + heading_err)
        euler = self._euler_deg(est)
        gravity_ned = np.array([0.0, 0.0, GRAVITY_M_S2])
        lin_frd = (np.asarray(truth.specific_force_frd_m_s2, dtype=float)
                   + rot_body_to_ned(*est).T @ gravity_ned)
        lin = (BNO055_TO_FRD @ lin_frd + self._accel_bias
               + self._rng.normal(0.0, cfg.accel_noise_m_s2, 3))
        lin = np.clip(quantise(lin, cfg.accel_lsb_m_s2), -cfg.accel_range_m_s2,
                      cfg.accel_range_m_s2)
        gyro = (BNO055_TO_FRD @ np.degrees(truth.rates_frd_rad_s) + self._gyro_bias_dps
                + self._rng.normal(0.0, cfg.gyro_noise_dps, 3))
        gyro = np.clip(quantise(gyro, cfg.gyro_lsb_dps), -cfg.gyro_range_dps, cfg.gyro_range_dps)
        return Bno055Reading(truth.t_us, *euler, tuple(float(g) for g in gyro),
                             tuple(float(a) for a in lin))

    def _euler_deg(self, est_rad) -> tuple[float, float, float]:
        cfg = self.config
        jitter = self._rng.normal(0.0, cfg.euler_noise_deg, 3)
        roll = _wrap180(float(quantise(math.degrees(est_rad[0]) + jitter[0], cfg.euler_lsb_deg)))
        pitch = _wrap180(float(quantise(math.degrees(est_rad[1]) + jitter[1], cfg.euler_lsb_deg)))
        heading = math.degrees(est_rad[2]) - cfg.declination_deg + jitter[2]
        heading = float(quantise(heading % 360.0, cfg.euler_lsb_deg)) % 360.0
        return heading, roll, pitch
