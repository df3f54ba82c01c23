"""What a flight session tells its listeners, as typed, immutable events.

The session is the one place where edges are detected (a mode entered, the link lost or back, the
drone's failsafe, a key refused, the end); it publishes each as one event, in order, to every
listener (a callable taking the event): the flight recorder, the screen's view, the JSON result.
Every event carries ``t_us``, the session clock when it happened (PX4's uORB rule: the first
field of a message is its timestamp).  Events are plain frozen dataclasses of values, so they
cross a process boundary (pickled) unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from protocol.state_packets import StateSample

from .teleop.modes import Mode
from .teleop.pilot import KeyResult


@dataclass(frozen=True)
class FlightEvent:
    """Base of every event: when it happened on the session clock, µs."""

    t_us: int


@dataclass(frozen=True)
class PeerSeen(FlightEvent):
    """The vehicle's end answered for the first time (``text`` says who, for the log)."""

    text: str


@dataclass(frozen=True)
class LinkLost(FlightEvent):
    """No state from the vehicle for the link's timeout: LINK LOST."""


@dataclass(frozen=True)
class LinkBack(FlightEvent):
    """States again after LINK LOST, ``lost_s`` after it was declared."""

    lost_s: float


@dataclass(frozen=True)
class FailsafeReported(FlightEvent):
    """The vehicle reports that its failsafe cut the motors."""


@dataclass(frozen=True)
class Notice(FlightEvent):
    """A line for the flight's log: about the link (the peer's format, CRC errors), from the
    user (a debug cut, Ctrl+C) or from the session (a kill before stopping).  ``severity`` is
    MAVLink's (2 critical ... 6 info); ``source`` is ``link``, ``debug`` or ``key``."""

    text: str
    severity: int = 6
    source: str = "link"


@dataclass(frozen=True)
class ModeChanged(FlightEvent):
    """The pilot's mode machine entered ``mode`` because of ``cause`` (a key or an event);
    ``message`` is the pilot's one-line news for a status bar."""

    mode: Mode
    cause: str
    message: str


@dataclass(frozen=True)
class KeyPressed(FlightEvent):
    """A key press and what it did (refused ones say why)."""

    result: KeyResult


@dataclass(frozen=True)
class CycleAnswered(FlightEvent):
    """One state answered: what the vehicle reported, the pulses sent back and the setpoint
    position (NED, m) and yaw (rad) they aim at (None: motors off)."""

    sample: StateSample
    pwm_us: tuple[int, ...]
    setpoint_ned_m: tuple[float, float, float] | None
    setpoint_yaw_rad: float | None


@dataclass(frozen=True)
class VehicleOrigin(FlightEvent):
    """Where the vehicle's local NED frame starts (its home), geodetic: deg, deg, m."""

    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclass(frozen=True)
class CarSeen(FlightEvent):
    """Follow mode: the followed car's estimate (the drone's local NED, m), its speed and the
    drone's horizontal distance to it."""

    north_m: float
    east_m: float
    speed_m_s: float
    distance_m: float


@dataclass(frozen=True)
class ServoOutputs(FlightEvent):
    """The motor pulses a vehicle that flies itself reports it is sending, µs."""

    pwm_us: tuple[int, ...]


@dataclass(frozen=True)
class LoopReport(FlightEvent):
    """The real-time loop's timing over its recent cycles (:meth:`LoopTimer.summary`)."""

    summary: dict


@dataclass(frozen=True)
class FlightEnded(FlightEvent):
    """The session is over: why, in the mode it ended in, and the error if it failed."""

    reason: str
    mode: Mode
    error: str | None = None


Listener = Callable[[FlightEvent], None]
