"""The drone's whole estimation path in one pure class: what the MCU loop calls.

Raw readings in, the 12-state vector out:

- ``on_imu(Bno055Reading)`` every IMU sample (100 Hz): sensor frame -> FRD, true yaw from the
  magnetic heading and the declination, Butterworth on p, q, r, and (when armed) a Kalman
  prediction with ``a_ned = R(euler) a_frd``.
- ``on_baro(Bmp280Reading)``, ``on_gnss(GnssReading)`` as they arrive (GNSS: at the reading's
  ``t_us``, i.e. after its latency).  Disarmed, they build the arming origin; armed, they update
  the filter.
- ``arm()`` freezes the origin (NED from the arming point, pressure reference) and starts the
  filter at the last IMU time, at rest.  ``disarm()`` stops it.
- ``state12()``: [roll, pitch, yaw, p, q, r, u, v, w, x, y, z] with filtered rates, body velocity
  ``R^T v_ned`` and NED position (zeros for velocity/position while disarmed).

Call ``on_imu`` before ``on_baro``/``on_gnss`` of the same tick.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from firmware_sim.sensors.bmp280 import Bmp280Reading
from firmware_sim.sensors.bno055 import Bno055Reading, frd_floats
from firmware_sim.sensors.gnss import GnssReading
from protocol.frames import rot_body_to_ned

from .kf_designs import KfDesign, zoh_design
from .nav_origin import NavOrigin, OriginCollector
from .position_kf import PositionEstimate, PositionKf, body_from_ned
from .rate_filter import RateFilter


@dataclass(frozen=True)
class NavConfig:
    """Navigator settings.

    Attributes
    ----------
    declination_deg : float
        The site's magnetic declination, east positive (must match the field, not the model).
    design : KfDesign
        The position filter (default: ours, :func:`~.kf_designs.zoh_design`).
    rate_cutoff_hz, imu_rate_hz : float
        Butterworth cut-off and the IMU sample rate (KTH: 10 Hz at 100 Hz).
    """

    declination_deg: float = 7.0
    design: KfDesign = field(default_factory=zoh_design)
    rate_cutoff_hz: float = 10.0
    imu_rate_hz: float = 100.0


class Navigator:
    """See the module docstring."""

    def __init__(self, config: NavConfig | None = None):
        self.config = config or NavConfig()
        self.kf = PositionKf(self.config.design,
                             nominal_dt_us=round(1e6 / self.config.imu_rate_hz))
        self._rates = RateFilter(self.config.rate_cutoff_hz, self.config.imu_rate_hz)
        self._collector = OriginCollector()
        self.origin: NavOrigin | None = None
        self._imu_t_us: int | None = None
        self._euler_rad = (0.0, 0.0, 0.0)
        self._filtered_rates = (0.0, 0.0, 0.0)
        self.gnss_fix = False

    @property
    def armed(self) -> bool:
        return self.origin is not None

    def on_imu(self, reading: Bno055Reading) -> None:
        euler, rates, accel = frd_floats(reading, self.config.declination_deg)
        if self._imu_t_us is None:
            self._rates.reset(rates)
        self._filtered_rates = self._rates.step(*rates)
        self._imu_t_us, self._euler_rad = reading.t_us, euler
        if self.armed and reading.t_us > self.kf.t_us:
            # numpy's product, not floats: its BLAS kernel rounds unlike a plain sum, and the
            # filter's every bit depends on that rounding
            self.kf.predict(rot_body_to_ned(*euler) @ np.array(accel), reading.t_us)

    def on_baro(self, reading: Bmp280Reading) -> None:
        if self.armed:
            self.kf.update_baro(self.origin.baro_z_m(reading))
        else:
            self._collector.add_baro(reading)

    def on_gnss(self, reading: GnssReading) -> None:
        self.gnss_fix = reading.fix
        if not reading.fix:
            return
        if self.armed:
            ned = self.origin.gnss_ned(reading)
            self.kf.update_gnss(ned[:2], reading.vel_ne_m_s(), reading.t_fix_us)
        else:
            self._collector.add_gnss(reading)

    @property
    def ready_to_arm(self) -> bool:
        """An IMU sample, a GNSS fix and a pressure have been seen."""
        return self._imu_t_us is not None and self._collector.ready

    def arm(self) -> NavOrigin:
        """Freeze the origin and start the filter at the last IMU time; RuntimeError if not
        :attr:`ready_to_arm`."""
        if not self.ready_to_arm:
            raise RuntimeError("cannot arm: need an IMU sample, a GNSS fix and a pressure")
        self.origin = self._collector.freeze()
        self.kf.start(self._imu_t_us)
        return self.origin

    def disarm(self) -> None:
        self.origin = None
        self._collector = OriginCollector()

    def translate(self, delta_pos_ned_m, delta_vel_ned_m_s=(0.0, 0.0, 0.0)) -> None:
        """Move the armed filter's estimate by a known displacement (see
        :meth:`PositionKf.translate`; for scenarios that start in the air)."""
        if not self.armed:
            raise RuntimeError("cannot translate the estimate of a disarmed navigator")
        self.kf.translate(delta_pos_ned_m, delta_vel_ned_m_s)

    def estimate(self) -> PositionEstimate | None:
        return self.kf.estimate() if self.armed else None

    def healthy(self, now_us: int) -> bool:
        return self.armed and self.kf.healthy(now_us)

    def state12(self) -> np.ndarray:
        """[roll pitch yaw p q r u v w x y z]; zeros until the first IMU sample."""
        if self._imu_t_us is None:
            return np.zeros(12)
        if not self.armed:
            return np.array([*self._euler_rad, *self._filtered_rates, 0.0, 0.0, 0.0,
                             0.0, 0.0, 0.0])
        pos, vel = self.kf.position_velocity()
        return np.array([*self._euler_rad, *self._filtered_rates,
                         *body_from_ned(self._euler_rad, vel), *pos])
