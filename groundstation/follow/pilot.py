"""The pilot of follow mode: the keyboard's, whose R follows the car and aims the camera at it.

:class:`FollowPilot` is a :class:`~groundstation.teleop.pilot.TeleopPilot` (all its keys, modes
and refusals) whose track is the follow set-point (:class:`~.follower.FollowTrack`); while it
tracks, the camera is aimed at the car.
"""

from __future__ import annotations

import numpy as np

from protocol.frames import rot_body_to_ned
from protocol.state_packets import StateSample

from ..control.reference import FlatPoint
from ..teleop.gimbal import GimbalAim
from ..teleop.modes import Mode
from ..teleop.pilot import TeleopPilot
from ..teleop.reference import TeleopConfig
from .follower import CarFollower

#: How high the drone takes off before it turns to follow (the follow altitude comes after).
TAKEOFF_ALT_M = 3.0
#: Down from the follow altitude faster than the teleop's 0.3 m/s (ArduCopter's LAND_SPEED_HIGH
#: is 1.5 m/s above 10 m).
LAND_RATE_M_S = 1.0


class FollowPilot(TeleopPilot):
    """See the module docstring.

    Parameters
    ----------
    follower : CarFollower
    config : TeleopConfig, optional
    """

    def __init__(self, follower: CarFollower, config: TeleopConfig | None = None):
        super().__init__(config or TeleopConfig(takeoff_alt_m=TAKEOFF_ALT_M,
                                                land_rate_m_s=LAND_RATE_M_S),
                         track=follower.track, gimbal=GimbalAim())
        self.follower = follower

    def setpoint(self, now_us: int, x: np.ndarray, sample: StateSample) -> FlatPoint | None:
        vel = rot_body_to_ned(x[0], x[1], x[2]) @ x[6:9]
        tracking = self.mode is Mode.TRACK
        keys_aim = None if tracking else (self.gimbal.pitch_deg, self.gimbal.yaw_deg)
        aim = self.follower.update(now_us, x[9:12], vel, float(x[2]), self.shaper.pos_ned_m,
                                   keys_aim)
        if aim is not None and tracking:
            self.gimbal.aim(*aim)
        return super().setpoint(now_us, x, sample)
