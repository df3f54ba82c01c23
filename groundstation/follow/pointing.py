"""Where the gimbal points the camera: angles to the car, within the gimbal's limits and rates.

PROTOCOL.md §5 (the thesis's eq. 5.1 and §5.3.1): pitch = atan2(delta down, horizontal distance)
and heading = bearing to the target - vehicle heading.  Conventions are MAVLink's gimbal
manager's (and :mod:`groundstation.teleop.gimbal`'s): pitch positive up, so a car below the drone
is a negative pitch (``delta down`` is the drone's down minus the car's); heading relative to
the vehicle's nose, clockwise positive, in [-pi, pi).  The FeiYu Tech Mini 3D turns its pitch at
most 25 deg/s within +-150 deg and its heading at most 75 deg/s within +-120 deg (thesis Table
5.4): :class:`GimbalPointer` moves its command towards the wanted angles no faster, so the
command is one the gimbal can follow.

Geodetic inputs go through pymap3d's ``geodetic2aer`` (azimuth and elevation on the ellipsoid,
FIELD-NOTES); local ones are plain NED.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymap3d

from ..teleop.gimbal import AimLimits
from .fusion import wrap_pi

#: Thesis Table 5.4 (FeiYu Tech Mini 3D), deg/s.
PITCH_RATE_DEG_S = 25.0
YAW_RATE_DEG_S = 75.0


@dataclass(frozen=True)
class GimbalAngles:
    """A camera direction relative to the vehicle (module docstring), rad."""

    pitch_rad: float
    yaw_rad: float

    @property
    def degrees(self) -> tuple[float, float]:
        """(pitch, yaw) in degrees, as gimbal commands carry them."""
        return math.degrees(self.pitch_rad), math.degrees(self.yaw_rad)


def point_ned(observer_ned_m, target_ned_m, vehicle_heading_rad: float) -> GimbalAngles:
    """The angles from an observer (the drone) to a target (the car), both local NED, m."""
    dn = float(target_ned_m[0]) - float(observer_ned_m[0])
    de = float(target_ned_m[1]) - float(observer_ned_m[1])
    delta_down = float(observer_ned_m[2]) - float(target_ned_m[2])
    pitch = math.atan2(delta_down, math.hypot(dn, de))
    return GimbalAngles(pitch, wrap_pi(math.atan2(de, dn) - vehicle_heading_rad))


def point_geodetic(observer_lat_deg: float, observer_lon_deg: float, observer_alt_m: float,
                   target_lat_deg: float, target_lon_deg: float, target_alt_m: float,
                   vehicle_heading_rad: float) -> GimbalAngles:
    """The angles between two WGS-84 points (heights above the ellipsoid, m)."""
    az, el, _ = pymap3d.geodetic2aer(target_lat_deg, target_lon_deg, target_alt_m,
                                     observer_lat_deg, observer_lon_deg, observer_alt_m)
    return GimbalAngles(math.radians(float(el)),
                        wrap_pi(math.radians(float(az)) - vehicle_heading_rad))


def boresight_ned(angles: GimbalAngles, vehicle_heading_rad: float) -> np.ndarray:
    """The camera's unit direction in NED.

    The gimbal stabilises roll and holds its pitch against the horizon (the drone's tilt is its
    to cancel); its heading turns with the vehicle's.
    """
    azimuth = vehicle_heading_rad + angles.yaw_rad
    c = math.cos(angles.pitch_rad)
    return np.array([c * math.cos(azimuth), c * math.sin(azimuth), -math.sin(angles.pitch_rad)])


def pointing_error_rad(angles: GimbalAngles, vehicle_heading_rad: float, observer_ned_m,
                       target_ned_m) -> float:
    """The angle between where the camera looks and where the target is, rad."""
    los = np.asarray(target_ned_m, float) - np.asarray(observer_ned_m, float)
    norm = float(np.linalg.norm(los))
    if norm == 0.0:
        return 0.0
    cos = float(np.dot(boresight_ned(angles, vehicle_heading_rad), los)) / norm
    return math.acos(min(1.0, max(-1.0, cos)))


class GimbalPointer:
    """The gimbal command: towards the wanted angles, within the limits, at most at the rates.

    Starts at neutral (0, 0), where the gimbal is at power-up.

    Parameters
    ----------
    limits : AimLimits, optional
        Angle limits, deg (default: the FeiYu Mini 3D's).
    pitch_rate_deg_s, yaw_rate_deg_s : float
        Slew-rate limits.

    Attributes
    ----------
    angles : GimbalAngles
        The current command.
    rate_limited : bool
        Whether the last step was cut short by a rate limit.
    """

    def __init__(self, limits: AimLimits | None = None, *,
                 pitch_rate_deg_s: float = PITCH_RATE_DEG_S,
                 yaw_rate_deg_s: float = YAW_RATE_DEG_S):
        self.limits = limits = limits or AimLimits()
        self._pitch_range = (math.radians(limits.pitch_min_deg), math.radians(limits.pitch_max_deg))
        self._yaw_range = (math.radians(limits.yaw_min_deg), math.radians(limits.yaw_max_deg))
        self._pitch_rate = math.radians(pitch_rate_deg_s)
        self._yaw_rate = math.radians(yaw_rate_deg_s)
        self.angles = GimbalAngles(0.0, 0.0)
        self.rate_limited = False

    def clip(self, wanted: GimbalAngles) -> GimbalAngles:
        """``wanted`` within the angle limits."""
        return GimbalAngles(min(max(wanted.pitch_rad, self._pitch_range[0]), self._pitch_range[1]),
                            min(max(wanted.yaw_rad, self._yaw_range[0]), self._yaw_range[1]))

    def step(self, wanted: GimbalAngles, dt_s: float) -> GimbalAngles:
        """Move the command towards ``wanted`` for ``dt_s`` seconds; the new command."""
        goal = self.clip(wanted)
        now = self.angles
        dp = goal.pitch_rad - now.pitch_rad
        dy = goal.yaw_rad - now.yaw_rad           # no wrap: the yaw axis stops at its limits
        max_dp, max_dy = self._pitch_rate * dt_s, self._yaw_rate * dt_s
        self.rate_limited = abs(dp) > max_dp or abs(dy) > max_dy
        self.angles = GimbalAngles(now.pitch_rad + min(max(dp, -max_dp), max_dp),
                                   now.yaw_rad + min(max(dy, -max_dy), max_dy))
        return self.angles
