"""What the screen shows: the flight's status now plus the history the screen keeps.

:class:`FlightView` lives on the screen's side.  It is a listener of the session's events (passed
over from the flight core process, or subscribed directly in a test) and builds the event log
and the status line from them; from each :class:`~groundstation.tui.status.FlightStatus` it
samples the top-down track.  :meth:`FlightView.snapshot` combines the newest status with that
history into the immutable :class:`FlightSnapshot` the panels draw.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from protocol.state_packets import StateSample

from ..events import (
    CarSeen,
    FailsafeReported,
    FlightEnded,
    FlightEvent,
    KeyPressed,
    LinkBack,
    LinkLost,
    LoopReport,
    ModeChanged,
    Notice,
    PeerSeen,
)
from ..links.base import LinkHealth
from ..teleop.modes import AIRBORNE, Mode
from .status import FlightStatus, ReferenceView

#: Track points kept (at TRACK_PERIOD_S: two minutes).
TRACK_POINTS = 1200
TRACK_PERIOD_S = 0.1
EVENTS_KEPT = 200
QUIT_HINT = " (Esc again or Ctrl+C: kill the motors and stop now)"


@dataclass(frozen=True)
class LogLine:
    """One line of the event log: ``kind`` is mode, refused, key, link, failsafe or debug."""

    index: int
    t_s: float
    kind: str
    text: str


@dataclass(frozen=True)
class FlightSnapshot:
    """Everything the panels draw, at ``t_s`` seconds into the session."""

    t_s: float
    mode: Mode
    status: str | None
    status_kind: str            # "ok", "refused", "confirm", "info"
    quit_requested: bool
    done: bool
    end_reason: str | None
    sample: StateSample | None
    reference: ReferenceView
    ground_z_m: float
    pwm_us: tuple[int, ...]
    pwm_range_us: tuple[int, int]
    health: LinkHealth
    link_cut: bool
    events: tuple[LogLine, ...]
    track_est: tuple[tuple[float, float], ...]
    track_ref: tuple[tuple[float, float], ...]
    timing: dict | None = None
    car: CarSeen | None = None
    track_car: tuple[tuple[float, float], ...] = ()


def status_for(result) -> tuple[str, str]:
    """The status line for a key's :class:`KeyResult`: (message, kind)."""
    message = result.message
    if result.ok and result.key in ("esc", "escape") and result.mode in AIRBORNE:
        message += QUIT_HINT
    return message, result.status


class FlightView:
    """Event log, status line, track and loop timing of a flight, from its events and
    statuses (see the module docstring)."""

    def __init__(self):
        self.lines: deque[LogLine] = deque(maxlen=EVENTS_KEPT)
        self.track_est: deque[tuple[float, float]] = deque(maxlen=TRACK_POINTS)
        self.track_ref: deque[tuple[float, float]] = deque(maxlen=TRACK_POINTS)
        self.track_car: deque[tuple[float, float]] = deque(maxlen=TRACK_POINTS)
        self.car: CarSeen | None = None
        self.status: tuple[str | None, str] = (None, "info")
        self.timing: dict | None = None
        self.ended: FlightEnded | None = None
        self.start_us: int | None = None
        self._count = 0
        self._next_track_s: float | None = None
        self._handlers = {
            PeerSeen: self._peer, LinkLost: self._lost, LinkBack: self._back,
            FailsafeReported: self._failsafe, Notice: self._notice, ModeChanged: self._mode,
            KeyPressed: self._key, LoopReport: self._loop, FlightEnded: self._end,
            CarSeen: self._car,
        }

    # ------------------------------------------------------------------ inputs

    def __call__(self, event: FlightEvent) -> None:
        """A session event (the view is a session listener)."""
        handler = self._handlers.get(type(event))
        if handler is not None:
            handler(event)

    def observe(self, status: FlightStatus) -> None:
        """A new status: sample the track (every :data:`TRACK_PERIOD_S` of flight time); the
        log's times count from the session's start it gives."""
        self.start_us = status.start_us
        if self._next_track_s is not None and status.t_s < self._next_track_s:
            return
        self._next_track_s = status.t_s + TRACK_PERIOD_S
        s = status.sample
        if s is not None and s.x_m is not None and s.y_m is not None:
            self.track_est.append((s.x_m, s.y_m))
        pos = status.reference.pos_ned_m
        if pos is not None:
            self.track_ref.append((pos[0], pos[1]))

    def snapshot(self, status: FlightStatus) -> FlightSnapshot:
        message, kind = self.status
        return FlightSnapshot(
            t_s=status.t_s, mode=status.mode, status=message, status_kind=kind,
            quit_requested=status.quit_requested, done=status.done,
            end_reason=status.end_reason, sample=status.sample, reference=status.reference,
            ground_z_m=status.ground_z_m, pwm_us=status.pwm_us,
            pwm_range_us=status.pwm_range_us, health=status.health,
            link_cut=status.link_cut, events=tuple(self.lines),
            track_est=tuple(self.track_est), track_ref=tuple(self.track_ref),
            timing=self.timing, car=self.car, track_car=tuple(self.track_car))

    def add(self, t_us: int, kind: str, text: str) -> None:
        self._count += 1
        start = self.start_us if self.start_us is not None else t_us
        self.lines.append(LogLine(self._count, round((t_us - start) / 1e6, 3), kind, text))

    # ------------------------------------------------------------------ events

    def _peer(self, e: PeerSeen) -> None:
        self.add(e.t_us, "link", f"link up: {e.text}")

    def _lost(self, e: LinkLost) -> None:
        self.add(e.t_us, "link", "LINK LOST: no state from the drone")

    def _back(self, e: LinkBack) -> None:
        self.add(e.t_us, "link", f"link back after {e.lost_s:.1f} s")

    def _failsafe(self, e: FailsafeReported) -> None:
        self.add(e.t_us, "failsafe", "drone in failsafe: motors off")

    def _notice(self, e: Notice) -> None:
        self.add(e.t_us, e.source, e.text)

    def _mode(self, e: ModeChanged) -> None:
        self.add(e.t_us, "mode", f"{e.mode.value} ({e.cause})")
        self.status = (e.message, "info")  # a key's own answer, published next, wins

    def _key(self, e: KeyPressed) -> None:
        r = e.result
        if r.status == "refused":
            self.add(e.t_us, "refused", f"{r.key}: {r.message}")
        elif r.status == "confirm":
            self.add(e.t_us, "key", r.message)
        self.status = status_for(r)

    def _loop(self, e: LoopReport) -> None:
        self.timing = e.summary

    def _end(self, e: FlightEnded) -> None:
        self.ended = e

    def _car(self, e: CarSeen) -> None:
        self.car = e
        self.track_car.append((e.north_m, e.east_m))
