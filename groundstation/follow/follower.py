"""Following the car: its measurements in, the drone's set-point and the camera's aim out.

:class:`CarFollower` is the thin task around the pure parts of this package.  It waits for the
vehicle's home (its local NED frame, from the link's :class:`~groundstation.events.VehicleOrigin`)
so that car and drone share one frame, feeds the car's measurements to the car-state filter
(the complementary filter of the Linköping thesis, or the EKF beside it), and on every drone
state gives the follow reference (Algorithm 1) as a place to be and the gimbal's angles towards
the car, rate-limited as the FeiYu gimbal moves.  :class:`FollowTrack` is that set-point as a
track the keyboard pilot flies in its TRACK mode (R), as it is (a place, not a shape).
"""

from __future__ import annotations

import math

import numpy as np

from ..control.reference import FlatPoint
from .complementary import CarComplementaryFilter
from .ekf import CarEkf
from .geodesy import GeodeticOrigin
from .measurements import CarEstimate, CarMeasurement
from .pointing import GimbalAngles, GimbalPointer, point_ned
from .shortest_path import FollowConfig, FollowReference

#: The car-state filters ``--filter`` names.
FILTERS = {"cf": CarComplementaryFilter, "ekf": CarEkf}


class FollowTrack:
    """The follow set-point as a track for the keyboard pilot's TRACK mode (module docstring).

    Until the car is known it holds where the drone was when following began.
    """

    relative = False

    def __init__(self):
        self.point: FlatPoint | None = None

    def duration_s(self) -> float:
        return math.inf      # following ends when the pilot (or the end of the drive) says

    def sample(self, t_s: float) -> FlatPoint:
        return self.point


class CarFollower:
    """See the module docstring.

    Parameters
    ----------
    filter_name : str
        ``cf`` or ``ekf``.
    config : FollowConfig, optional
    gimbal_limits : AimLimits, optional
    """

    def __init__(self, filter_name: str = "cf", config: FollowConfig | None = None,
                 gimbal_limits=None):
        self.filter_name = filter_name
        self.config = config or FollowConfig()
        self.filter = None
        self.origin: GeodeticOrigin | None = None
        self.reference = FollowReference(self.config)
        self.pointer = GimbalPointer(gimbal_limits)
        self.track = FollowTrack()
        self.estimate: CarEstimate | None = None
        self.setpoint = None
        self._pending: list[CarMeasurement] = []
        self._last_aim_us: int | None = None

    def set_origin(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        """The drone's home: the car filter starts in its frame (measurements waiting for it
        are fed at once)."""
        if self.filter is not None:
            return
        self.origin = GeodeticOrigin(lat_deg, lon_deg, alt_m)
        self.filter = FILTERS[self.filter_name](origin=self.origin)
        pending, self._pending = self._pending, []
        for measurement in pending:
            self.filter.update(measurement)

    def feed(self, measurements: list[CarMeasurement]) -> None:
        """The car's measurements, in time order."""
        if self.filter is None:
            self._pending.extend(measurements)
            return
        for measurement in measurements:
            self.filter.update(measurement)

    def update(self, now_us: int, drone_ned_m, drone_vel_ned_m_s, drone_yaw_rad: float,
               hold_ned_m, aim_deg: tuple[float, float] | None = None
               ) -> tuple[float, float] | None:
        """On a drone state: the set-point into :attr:`track` and the gimbal's angles (pitch,
        yaw relative to the nose, deg), or None before the car is known.

        ``aim_deg``: where the camera is aimed now when the follower does not aim it (the
        pilot's keys): the pointer starts from there when it takes over, and its rate limit
        is that of the real gimbal's travel."""
        if aim_deg is not None:
            self.pointer.angles = GimbalAngles(math.radians(aim_deg[0]),
                                               math.radians(aim_deg[1]))
            self._last_aim_us = None
        if self.filter is None:
            self.track.point = self.track.point or _hold(hold_ned_m, drone_yaw_rad)
            return None
        car = self.filter.estimate(now_us)
        if car is None:
            self.track.point = self.track.point or _hold(hold_ned_m, drone_yaw_rad)
            return None
        self.estimate = car
        self.setpoint = self.reference.update(car, drone_ned_m, drone_vel_ned_m_s)
        self.track.point = self.setpoint.target
        car_ned = (car.north_m, car.east_m, self.config.ground_down_m)
        dt_s = 0.0 if self._last_aim_us is None else (now_us - self._last_aim_us) / 1e6
        self._last_aim_us = now_us
        angles = self.pointer.step(point_ned(drone_ned_m, car_ned, drone_yaw_rad), dt_s)
        return angles.degrees


def _hold(pos_ned_m, yaw_rad: float) -> FlatPoint:
    return FlatPoint(np.asarray(pos_ned_m, float), np.zeros(3), np.zeros(3), float(yaw_rad))
