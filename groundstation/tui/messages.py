"""The messages between the screen and the flight core (:mod:`groundstation.tui.core`).

Plain frozen dataclasses, pickled over the :mod:`.channel`; they live in a module of their own
so both processes name them the same (the core runs as ``__main__``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..events import FlightEvent
from .status import FlightStatus


@dataclass(frozen=True)
class Press:
    """Screen → core: a pilot key."""

    key: str


@dataclass(frozen=True)
class SetCut:
    """Screen → core: the debug switch cuts (True) or restores the link."""

    cut: bool


@dataclass(frozen=True)
class QuitNow:
    """Screen → core: stop safely now (kill the motors if they may be running)."""

    reason: str


@dataclass(frozen=True)
class Started:
    """Core → screen: the flight is built; what is flown, and whether F9 can cut it."""

    label: str
    can_cut: bool


@dataclass(frozen=True)
class Update:
    """Core → screen: the newest status and the session's events since the last update."""

    status: FlightStatus | None
    events: tuple[FlightEvent, ...]


@dataclass(frozen=True)
class Finished:
    """Core → screen: the flight is over (its result), or could not be built (the error)."""

    result: dict | None
    error: str | None
