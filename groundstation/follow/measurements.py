"""What the test car reports, as typed values: the inputs of the car-state filters.

A CAN source (a log replayed, or a live bus) turns decoded frames into these; the filters
(:mod:`groundstation.follow`) take them in time order.  Times are µs on the source's clock (the
log's timestamps, or the bus's); units SI, angles in radians except where a field names degrees
(geodetic coordinates); headings and yaw rates follow NED: clockwise seen from above, heading 0
is north.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GnssFix:
    """One VBOX GNSS epoch (10 Hz), assembled from its CAN frames.

    Attributes
    ----------
    t_us : int
        When the epoch's frames were received (its position frame).
    lat_deg, lon_deg : float
        WGS-84, north and east positive (the VBOX sends longitude west positive).
    alt_m : float or None
        Height above the ellipsoid, m (None when its frame was missing).
    speed_m_s : float or None
        Ground speed.
    heading_rad : float or None
        Course over ground, clockwise from north, [0, 2*pi).
    satellites : int
        In use; below 3 the VBOX sends only its position frame, zeroed, and the fix is unusable.
    """

    t_us: int
    lat_deg: float
    lon_deg: float
    alt_m: float | None
    speed_m_s: float | None
    heading_rad: float | None
    satellites: int

    @property
    def usable(self) -> bool:
        return self.satellites >= 3


@dataclass(frozen=True)
class ChassisMotion:
    """The chassis' yaw rate and accelerations (100 Hz, frame 0x180).

    Attributes
    ----------
    yaw_rate_rad_s : float
        Clockwise seen from above positive (NED ``r``), as measured: with the sensor's bias.
    accel_lon_m_s2, accel_lat_m_s2 : float
        Forward and rightward.
    counter : int
        The frame's 4-bit alive counter (a gap means lost frames).
    """

    t_us: int
    yaw_rate_rad_s: float
    accel_lon_m_s2: float
    accel_lat_m_s2: float
    counter: int


@dataclass(frozen=True)
class WheelSpeeds:
    """The four wheel speeds (100 Hz, frame 0x181), m/s; ``speed_m_s`` is the car's speed
    from them (the mean of the four)."""

    t_us: int
    front_left_m_s: float
    front_right_m_s: float
    rear_left_m_s: float
    rear_right_m_s: float

    @property
    def speed_m_s(self) -> float:
        return 0.25 * (self.front_left_m_s + self.front_right_m_s + self.rear_left_m_s
                       + self.rear_right_m_s)


CarMeasurement = GnssFix | ChassisMotion | WheelSpeeds


@dataclass(frozen=True)
class CarEstimate:
    """A car-state filter's estimate at ``t_us``.

    Attributes
    ----------
    north_m, east_m : float
        Position in the local NED frame of the filter's origin (its first usable fix).
    lat_deg, lon_deg : float
        The same position, geodetic.
    heading_rad : float
        Clockwise from north, [0, 2*pi).
    speed_m_s : float
    yaw_rate_rad_s : float
        With the estimated bias removed.
    yaw_rate_bias_rad_s : float
        The estimated bias of the chassis yaw-rate sensor.
    """

    t_us: int
    north_m: float
    east_m: float
    lat_deg: float
    lon_deg: float
    heading_rad: float
    speed_m_s: float
    yaw_rate_rad_s: float
    yaw_rate_bias_rad_s: float
