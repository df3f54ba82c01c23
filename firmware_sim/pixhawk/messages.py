"""The typed messages the Pixhawk's tasks exchange (PX4's uORB idea), and the topic that
carries them.

Every message is a frozen dataclass whose first field is the simulated time it describes, µs.
Frames: NED world from the home point, FRD body, Euler ZYX.  A NaN in a set-point field means
"not controlled" (the PX4 convention; MAVLink's type_mask is turned into NaNs at the edge).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

NAN = math.nan
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class VehicleEstimate:
    """What the autopilot believes about itself (the estimator's output).

    Attributes
    ----------
    t_us : int
    pos_ned_m, vel_ned_m_s, accel_ned_m_s2 : tuple of 3 float
        Position from home, velocity and inertial acceleration, NED.
    euler_rad : tuple of 3 float
        Roll, pitch, yaw.
    rates_frd_rad_s : tuple of 3 float
        Body rates p, q, r.
    landed : bool
        The vehicle rests on the ground (land detector).
    """

    t_us: int
    pos_ned_m: Vec3
    vel_ned_m_s: Vec3
    accel_ned_m_s2: Vec3
    euler_rad: Vec3
    rates_frd_rad_s: Vec3
    landed: bool


@dataclass(frozen=True)
class TrajectorySetpoint:
    """Where the position controller is asked to go; NaN fields are free.

    Horizontal: a position (with the velocity as feed-forward when given), else a velocity,
    else stop.  Vertical: the same with ``pos_ned_m[2]`` and ``vel_ned_m_s[2]``.
    Heading: ``yaw_rad``, else ``yaw_rate_rad_s``, else hold the present heading.
    """

    t_us: int
    pos_ned_m: Vec3 = (NAN, NAN, NAN)
    vel_ned_m_s: Vec3 = (NAN, NAN, NAN)
    yaw_rad: float = NAN
    yaw_rate_rad_s: float = NAN


@dataclass(frozen=True)
class ActuatorOutputs:
    """The motor pulses the controller wrote, and whether the mixer had to give something
    up (``saturated``)."""

    t_us: int
    pwm_us: tuple[int, int, int, int]
    saturated: bool


@dataclass(frozen=True)
class GimbalAttitude:
    """The gimbal's angles relative to the vehicle (roll about the camera axis stabilised to
    the horizon) and the three servo pulses that command them."""

    t_us: int
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    pitch_rate_rad_s: float
    yaw_rate_rad_s: float
    pwm_us: tuple[int, int, int]        # pitch, roll, yaw servo


class FlightMode(enum.IntEnum):
    """The custom modes in HEARTBEAT.custom_mode: ArduCopter's numbers for the modes this
    autopilot has, so MAVProxy and QGroundControl show their names.

    ========  =====  ===========================================================
    mode      value  behaviour
    ========  =====  ===========================================================
    GUIDED    4      flies SET_POSITION_TARGET_LOCAL_NED; NAV_TAKEOFF climbs here
    LOITER    5      HOLD: holds the position and heading where it was entered
    LAND      9      descends at LAND_SPEED where it is, disarms on touchdown
    ========  =====  ===========================================================
    """

    GUIDED = 4
    LOITER = 5
    LAND = 9


T = TypeVar("T")


class Topic(Generic[T]):
    """The latest message of one kind, and who wants to hear of new ones."""

    __slots__ = ("name", "latest", "_subscribers")

    def __init__(self, name: str, initial: T | None = None):
        self.name = name
        self.latest: T | None = initial
        self._subscribers: list[Callable[[T], object]] = []

    def publish(self, message: T) -> None:
        self.latest = message
        for callback in self._subscribers:
            callback(message)

    def subscribe(self, callback: Callable[[T], object]) -> None:
        self._subscribers.append(callback)
