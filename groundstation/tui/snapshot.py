"""What the screen shows, as one immutable snapshot of a flight session.

The session lives in the control thread; the UI never touches it.  A backend builds a
:class:`FlightSnapshot` (under its lock) with :func:`take_snapshot` and hands it over; every
field is an immutable value, so the UI may read it at leisure while the next cycle runs.

:class:`FlightWatch` is the part of a snapshot that needs history: the event log (mode changes,
refusals, link events) and the top-down track, both updated after each poll.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from protocol.state_packets import StateSample

from ..links.health import LinkHealth
from ..teleop.modes import AIRBORNE, Mode

#: Track points kept (at TRACK_PERIOD_US: two minutes).
TRACK_POINTS = 1200
TRACK_PERIOD_US = 100_000
EVENTS_KEPT = 200


@dataclass(frozen=True)
class FlightEvent:
    """One line of the event log: ``kind`` is mode, refused, key, link, failsafe or debug."""

    index: int
    t_s: float
    kind: str
    text: str


@dataclass(frozen=True)
class Reference:
    """The pilot's reference now: position (NED, m), velocity (NED, m/s), yaw (rad), and the
    stepped targets (body u, v in m/s, height above ground and heading)."""

    pos_ned_m: tuple[float, float, float] | None
    vel_ned_m_s: tuple[float, float, float] | None
    yaw_rad: float | None
    u_target_m_s: float
    v_target_m_s: float
    alt_target_m: float
    yaw_target_rad: float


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
    reference: Reference
    ground_z_m: float
    pwm_us: tuple[int, ...]
    pwm_range_us: tuple[int, int]
    health: LinkHealth
    link_cut: bool
    events: tuple[FlightEvent, ...]
    track_est: tuple[tuple[float, float], ...]
    track_ref: tuple[tuple[float, float], ...]
    timing: dict | None = None


class FlightWatch:
    """Event log and track history of a session (update after every poll and key press)."""

    def __init__(self):
        self.events: deque[FlightEvent] = deque(maxlen=EVENTS_KEPT)
        self.track_est: deque[tuple[float, float]] = deque(maxlen=TRACK_POINTS)
        self.track_ref: deque[tuple[float, float]] = deque(maxlen=TRACK_POINTS)
        self._count = 0
        self._timeline_seen = 0
        self._keys_seen = 0
        self._lost = False
        self._lost_since_us: int | None = None
        self._failsafe_events = 0
        self._peer_seen = False
        self._crc_reported = 0
        self._next_track_us: int | None = None
        self.status: tuple[str | None, str] = (None, "info")
        self._message_seen: str | None = None

    def on_key(self, result, pilot) -> None:
        """A key press's answer becomes the status line (refusals say why)."""
        self.status = status_for(result)
        self._message_seen = pilot.last_message

    def add(self, t_s: float, kind: str, text: str) -> None:
        self._count += 1
        self.events.append(FlightEvent(self._count, round(t_s, 3), kind, text))

    def update(self, session, now_us: int) -> None:
        """Pick up what changed in ``session`` up to ``now_us``."""
        start_us = session.start_us if session.start_us is not None else now_us

        def t_s(t_us: int) -> float:
            return (t_us - start_us) / 1e6

        pilot = session.pilot
        self._link(session, now_us, t_s)  # first: a link coming up precedes what it enables
        if pilot.last_message is not self._message_seen:
            # the pilot said something of its own (a mode entered on an event)
            self._message_seen = pilot.last_message
            self.status = (pilot.last_message, "info")
        for t_us, mode, cause in pilot.timeline[self._timeline_seen:]:
            self.add(t_s(t_us), "mode", f"{mode.value} ({cause})")
        self._timeline_seen = len(pilot.timeline)
        for t_us, result in session.keys[self._keys_seen:]:
            if result.status == "refused":
                self.add(t_s(t_us), "refused", f"{result.key}: {result.message}")
            elif result.status == "confirm":
                self.add(t_s(t_us), "key", result.message)
        self._keys_seen = len(session.keys)
        self._track(session, now_us)

    def _link(self, session, now_us: int, t_s) -> None:
        link, est = session.link, session.link.health_estimator
        if not self._peer_seen and link.peer_seen:
            self._peer_seen = True
            self.add(t_s(now_us), "link", "link up: the ground MCU answers")
        if link.lost != self._lost:
            self._lost = link.lost
            if link.lost:
                self._lost_since_us = now_us
                self.add(t_s(now_us), "link", "LINK LOST: no state from the drone")
            else:
                gap = "" if self._lost_since_us is None else \
                    f" after {(now_us - self._lost_since_us) / 1e6:.1f} s"
                self.add(t_s(now_us), "link", f"link back{gap}")
        if est.failsafe_events != self._failsafe_events:
            self._failsafe_events = est.failsafe_events
            self.add(t_s(now_us), "failsafe", "drone in failsafe: motors off")
        crc = link.framer.stats["crc"]
        if crc != self._crc_reported:
            self._crc_reported = crc
            self.add(t_s(now_us), "link", f"serial CRC errors: {crc}")

    def _track(self, session, now_us: int) -> None:
        if self._next_track_us is not None and now_us < self._next_track_us:
            return
        self._next_track_us = now_us + TRACK_PERIOD_US
        sample = session.autopilot.last_sample
        if sample is not None and sample.x_m is not None and sample.y_m is not None:
            self.track_est.append((sample.x_m, sample.y_m))
        ref = session.pilot.reference
        if ref is not None:
            self.track_ref.append((float(ref.pos_ned_m[0]), float(ref.pos_ned_m[1])))


QUIT_HINT = " (Esc again or Ctrl+C: kill the motors and stop now)"


def status_for(result) -> tuple[str, str]:
    """The status line for a key's :class:`KeyResult`: (message, kind)."""
    message = result.message
    if result.ok and result.key in ("esc", "escape") and result.mode in AIRBORNE:
        message += QUIT_HINT
    return message, result.status


def take_snapshot(session, watch: FlightWatch, now_us: int, *, link_cut: bool = False,
                  status: tuple[str | None, str] | None = None,
                  timing: dict | None = None) -> FlightSnapshot:
    """The snapshot of ``session`` at ``now_us`` (call with the session's lock held)."""
    pilot, loop = session.pilot, session.autopilot.loop
    start_us = session.start_us if session.start_us is not None else now_us
    sh, cfg = pilot.shaper, pilot.config
    ref = pilot.reference
    reference = Reference(
        pos_ned_m=None if ref is None else tuple(float(v) for v in ref.pos_ned_m),
        vel_ned_m_s=None if ref is None else tuple(float(v) for v in ref.vel_ned_m_s),
        yaw_rad=None if ref is None else float(ref.yaw_rad),
        u_target_m_s=sh.u_m_s, v_target_m_s=sh.v_m_s,
        alt_target_m=cfg.ground_z_m - sh.z_target_m, yaw_target_rad=sh.yaw_target_rad)
    message, kind = status if status is not None else watch.status
    act = loop.controller.actuation
    lo, hi = int(act.pwm_min_us), int(act.pwm_max_us)
    return FlightSnapshot(
        t_s=(now_us - start_us) / 1e6, mode=pilot.mode, status=message, status_kind=kind,
        quit_requested=pilot.quit_requested, done=session.done, end_reason=session.end_reason,
        sample=session.autopilot.last_sample, reference=reference, ground_z_m=cfg.ground_z_m,
        pwm_us=tuple(int(p) for p in loop.last_pwm_us), pwm_range_us=(lo, hi),
        health=session.health(now_us), link_cut=link_cut, events=tuple(watch.events),
        track_est=tuple(watch.track_est), track_ref=tuple(watch.track_ref), timing=timing)

