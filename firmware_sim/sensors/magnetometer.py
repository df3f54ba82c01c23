"""Magnetic heading: a 3-axis magnetometer model, declination, and the KTH initial-frame alignment.

The BNO055 already fuses its magnetometer into a *magnetic* heading (:mod:`.bno055`); what every
consumer then needs is the step to *true* yaw, ``yaw = heading + declination`` (east positive,
the NOAA/WMM sign).  This module also models a standalone compass (a Pixhawk-class board has one)
and keeps the KTH thesis's alignment of the GPS frame with the initial body frame (eq. 13-14)
next to a correct one, because the thesis's version is not a rotation (see
:func:`kth_eq14_matrix`) and the thesis itself blames its GPS transformation (§12.4).

quadstack does not need an "initial body frame": positions are NED from the arming point and
yaw is true yaw, so body velocities come from the current attitude.  The KTH functions are here
to show, with tests, what went wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from protocol.frames import rot_body_to_ned, wrap_pi

if TYPE_CHECKING:  # the truth record is only a type here; no plant import at run time
    from firmware_sim.plant.truth import RigidBodyTruth


def true_yaw_rad(mag_heading_deg: float, declination_deg: float) -> float:
    """True ZYX yaw from a magnetic heading and the site's declination (east +), rad."""
    return wrap_pi(math.radians(mag_heading_deg + declination_deg))


def earth_field_ned_ut(intensity_ut: float, inclination_deg: float,
                       declination_deg: float) -> np.ndarray:
    """The geomagnetic field vector in NED from its total intensity, dip and declination, µT."""
    inc, dec = math.radians(inclination_deg), math.radians(declination_deg)
    return intensity_ut * np.array([math.cos(inc) * math.cos(dec),
                                    math.cos(inc) * math.sin(dec), math.sin(inc)])


def tilt_compensated_heading_deg(field_frd_ut, roll_rad: float, pitch_rad: float) -> float:
    """Magnetic heading 0..360 deg from a body-frame field and the known roll and pitch."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    bx, by, bz = (float(b) for b in field_frd_ut)
    # Undo roll then pitch: the field in the yaw-only (levelled) frame.
    lev_x = cp * bx + sp * sr * by + sp * cr * bz
    lev_y = cr * by - sr * bz
    return math.degrees(math.atan2(-lev_y, lev_x)) % 360.0


@dataclass(frozen=True)
class MagnetometerConfig:
    """Standalone 3-axis magnetometer parameters."""

    rate_hz: float = 20.0             # BNO055 magnetometer ODR in fusion mode (datasheet 3.6.1)
    intensity_ut: float = 52.0        # Stockholm, WMM (rounded)
    inclination_deg: float = 73.0     # dip, positive down; Stockholm, WMM (rounded)
    declination_deg: float = 7.0      # east positive; same site value as Bno055Config
    noise_ut: float = 0.3             # per axis, white (BMM150 class: 0.3 uT RMS)
    hard_iron_ut: tuple[float, float, float] = (0.0, 0.0, 0.0)   # residual after calibration


@dataclass(frozen=True)
class MagnetometerReading:
    """Field along the body FRD axes, µT, at ``t_us``."""

    t_us: int
    field_frd_ut: tuple[float, float, float]


class Magnetometer:
    """Seeded magnetometer model; call :meth:`sample` every ``period_us``."""

    def __init__(self, config: MagnetometerConfig, rng: np.random.Generator):
        self.config = config
        self.period_us = round(1e6 / config.rate_hz)
        self._rng = rng
        self._field_ned = earth_field_ned_ut(config.intensity_ut, config.inclination_deg,
                                             config.declination_deg)

    def sample(self, truth: RigidBodyTruth) -> MagnetometerReading:
        rot = rot_body_to_ned(*(float(a) for a in truth.euler_rad))
        field = (rot.T @ self._field_ned + np.asarray(self.config.hard_iron_ut)
                 + self._rng.normal(0.0, self.config.noise_ut, 3))
        return MagnetometerReading(truth.t_us, tuple(float(b) for b in field))


# --- KTH thesis §11.1: GPS frame -> initial body frame --------------------------------------

def kth_eq13_angle_deg(psi0_deg: float, declination_deg: float) -> float:
    """KTH eq. 13 as printed: theta = Psi_0 - theta_D + 90 (deg)."""
    return psi0_deg - declination_deg + 90.0


def kth_eq14_matrix(theta_deg: float) -> np.ndarray:
    """KTH eq. 14 as printed, R_ItoB0 = [[c, -s, 0], [s, -c, 0], [0, 0, -1]].

    Its determinant is ``cos(2 theta)``: a rotation only for theta = 0 or 180 deg.
    """
    c, s = math.cos(math.radians(theta_deg)), math.sin(math.radians(theta_deg))
    return np.array([[c, -s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


def rot_nwu_to_initial_frd(yaw0_rad: float) -> np.ndarray:
    """The correct map from the thesis's eq.-12 frame (north, west, up) to the initial body
    frame (FRD at true yaw ``yaw0_rad``, level): ``Rz(yaw0)^T diag(1, -1, -1)``."""
    c, s = math.cos(yaw0_rad), math.sin(yaw0_rad)
    return np.array([[c, -s, 0.0], [-s, -c, 0.0], [0.0, 0.0, -1.0]])
