"""The vehicle-link seam: what the flight session needs from any link to a vehicle.

A link carries the vehicle's state in and the ground station's commands out, and knows how the
link is doing.  The session sees nothing else: not framers, codecs or ports.  The serial link to
a ground MCU (nRF24 bridge) implements it over any byte transport; the embedded simulation's
ideal link implements it in memory; a MAVLink link implements it over UDP.  Which link a URL
means is :mod:`groundstation.links.registry`'s business.

Calls go both ways:

* the session calls :meth:`VehicleLink.poll` (do everything due: read, decode, timers),
  :meth:`VehicleLink.send` (one command, answering the newest state), :meth:`VehicleLink.health`
  and :meth:`VehicleLink.close`;
* the link calls its :class:`LinkListener` (the session) from inside ``poll``:
  ``on_state`` for every state that decodes, ``on_link_event`` for edges only the link can see
  (the peer answering, LINK LOST and back, the vehicle's failsafe, notices).

Health is a typed, immutable snapshot (:class:`LinkHealth`); each link kind may extend it with a
subclass carrying its own figures.  The counters mean the same on every link (see the fields).
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import ClassVar, Protocol, runtime_checkable

from protocol.pwm import PwmCommand
from protocol.state_packets import StateSample

from ..events import FlightEvent


class LinkStatus(enum.StrEnum):
    WAITING = "waiting"     # nothing from the vehicle yet
    UP = "up"
    LOST = "lost"           # LINK LOST: states stopped arriving


@dataclass(frozen=True)
class LinkHealth:
    """One snapshot of a link as the ground station sees it, at ``t_us`` (session clock).

    ``None`` means "not observable (yet)" on this link.

    Attributes
    ----------
    sent : int
        Commands the ground station wrote to the link.
    acked : int or None
        Of those, how many the far end confirmed it passed on to the vehicle.
    lost : int or None
        Commands written early enough to be confirmed by now that were not.
    crc_errors : int
        Frames the ground station dropped for a bad checksum.
    resyncs : int
        Frames dropped by the deframers on either end (each costs a resynchronisation).
    failsafe_events : int
        Times the vehicle reported entering its failsafe.
    lost_events, recoveries : int
        LINK LOST declared, and states arriving again after it.
    states_received, states_missed, duplicates : int
        States decoded; states the vehicle sent that never arrived (from its sequence
        numbers); repeats.
    """

    t_us: int
    status: LinkStatus
    peer_seen: bool
    peer_format: str | None
    states_received: int
    states_missed: int
    duplicates: int
    state_rate_hz: float
    loss_pct: float | None
    rtt_ms: float | None
    sent: int
    acked: int | None
    lost: int | None
    crc_errors: int
    resyncs: int
    drops: Mapping[str, int]
    failsafe: bool | None
    failsafe_events: int
    failsafe_countdown_s: float | None
    armed: bool | None
    lost_events: int
    recoveries: int
    last_error: str | None

    #: The link kind's name in the JSON result (``link.kind``).
    kind: ClassVar[str] = "link"

    @property
    def link_lost(self) -> bool:
        return self.status is LinkStatus.LOST

    def stats(self) -> dict:
        """The ``link`` block of a result: the counters every link has first (DESIGN.md §7),
        then this link's own figures, as plain JSON values."""
        out = {"kind": self.kind, "sent": self.sent, "acked": self.acked, "lost": self.lost,
               "crc_errors": self.crc_errors, "resyncs": self.resyncs,
               "failsafe_events": self.failsafe_events}
        skip = set(out) | {"t_us", "status", "kind"}
        for f in fields(self):
            if f.name not in skip and f.repr:
                value = getattr(self, f.name)
                out[f.name] = dict(value) if isinstance(value, Mapping) else value
        out["status"] = self.status.value
        out["link_lost_events"] = out.pop("lost_events")
        return out


@runtime_checkable
class LinkListener(Protocol):
    """The session's side of a link (see the module docstring)."""

    def on_state(self, sample: StateSample, now_us: int) -> None:
        """A state decoded at ``now_us``; the listener may :meth:`VehicleLink.send` at once."""

    def on_link_event(self, event: FlightEvent) -> None:
        """An edge only the link sees: PeerSeen, LinkLost, LinkBack, FailsafeReported,
        Notice."""


@runtime_checkable
class VehicleLink(Protocol):
    """A link to one vehicle (see the module docstring).

    Attributes
    ----------
    listener : LinkListener
        Set by the session before the first poll.
    peer_seen : bool
        The vehicle's end has answered.
    lost : bool
        LINK LOST now.
    """

    listener: LinkListener

    @property
    def peer_seen(self) -> bool: ...

    @property
    def lost(self) -> bool: ...

    def poll(self, now_us: int) -> None:
        """Do everything due at ``now_us``; calls the listener for what arrived."""

    def send(self, command: PwmCommand, now_us: int) -> bool:
        """Send ``command`` (the answer to the newest state); False if it could not go out."""

    def health(self, now_us: int) -> LinkHealth:
        """A snapshot of the link at ``now_us``."""

    def close(self) -> None:
        """Release what the link holds (its port); idempotent."""


class NullListener:
    """A listener that ignores everything (a link before its session is attached)."""

    def on_state(self, sample: StateSample, now_us: int) -> None:
        pass

    def on_link_event(self, event: FlightEvent) -> None:
        pass

