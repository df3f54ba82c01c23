"""The pilot's mode machine (DESIGN.md §4) as one transition table.

DISARMED → ARMED → FLYING ⇄ HOVER → LANDING → LANDED, TRACK from HOVER, KILL from anywhere.
ARMED is "arming": the drone has been asked to arm and take-off starts when it reports armed.
Two modes cover the link: LINK_LOST while no state arrives, FAILSAFE once the drone has (or,
in ascii, must have) cut its motors; both need T to fly again after a failsafe.  A ground
station whose first state shows the drone armed and in the air (it was restarted while the
drone flew) takes the drone over in HOVER where it is, rather than disarming it in mid-air.

Inputs are the pilot's :class:`~groundstation.teleop.keymap.Action` keys and the
:class:`Event` values the pilot derives from the reported state.  :func:`transition` looks an
input up: the new mode, or a :class:`Refusal` with a one-line reason for a key the mode does not
take.  An event a mode does not list is ignored.  What each input *does* to the reference is the
pilot's business (:mod:`groundstation.teleop.pilot`); this table only says where it leads.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from .keymap import MOTION, Action


class Mode(enum.Enum):
    DISARMED = "DISARMED"
    ARMED = "ARMED"
    FLYING = "FLYING"
    HOVER = "HOVER"
    TRACK = "TRACK"
    LANDING = "LANDING"
    LANDED = "LANDED"
    KILL = "KILL"
    LINK_LOST = "LINK_LOST"
    FAILSAFE = "FAILSAFE"


class Event(enum.Enum):
    ARM_CONFIRMED = "arm_confirmed"        # the drone reports armed (ascii: the arming wait)
    ARM_TIMEOUT = "arm_timeout"            # it did not within the arming time
    TAKEOFF_DONE = "takeoff_done"          # the climb reached the take-off altitude
    LANDED = "landed"                      # the reported state is on the ground
    TRACK_DONE = "track_done"              # the track is flown
    LINK_LOST = "link_lost"                # the link declared LINK LOST
    LINK_BACK = "link_back"                # states again, the drone still flying
    LINK_BACK_FAILSAFE = "link_back_failsafe"  # states again, the drone cut its motors
    FAILSAFE = "failsafe"                  # the drone reports failsafe (or disarmed itself)
    FOUND_FLYING = "found_flying"          # the first state: armed and in the air


@dataclass(frozen=True)
class Refusal:
    """A key the current mode does not take, and why (one line, for a status bar)."""

    reason: str


#: Target meaning "back to the mode before LINK_LOST" (see :data:`RESUME`).
RESUME = "resume"

#: Modes in which the pilot sends no setpoint (motors off).
MOTORS_OFF = frozenset({Mode.DISARMED, Mode.ARMED, Mode.LANDED, Mode.KILL, Mode.LINK_LOST,
                        Mode.FAILSAFE})
#: Modes in which the vehicle is (or may be) in the air under our control.
AIRBORNE = frozenset({Mode.FLYING, Mode.HOVER, Mode.TRACK, Mode.LANDING})

#: After LINK_BACK, where each interrupted mode resumes: velocities are zeroed, a landing goes on.
RESUME_MODE: Mapping[Mode, Mode] = MappingProxyType({
    Mode.FLYING: Mode.HOVER, Mode.HOVER: Mode.HOVER, Mode.TRACK: Mode.HOVER,
    Mode.LANDING: Mode.LANDING, Mode.ARMED: Mode.ARMED,
})

_LOST = {Event.LINK_LOST: Mode.LINK_LOST, Event.FAILSAFE: Mode.FAILSAFE}
_ALWAYS = {Action.KILL: Mode.KILL}
_LAND_FROM_HOVER = Refusal("land from HOVER: press H first")
_TRACK_FROM_HOVER = Refusal("track from HOVER: press H first")
_FLYING_ALREADY = Refusal("already flying")

#: mode -> input -> new mode (or RESUME) or a Refusal.  Keys not listed get DEFAULT_REFUSAL.
TRANSITIONS: Mapping[Mode, Mapping[Action | Event, Mode | Refusal | str]] = MappingProxyType({
    Mode.DISARMED: {
        Action.TAKEOFF: Mode.ARMED, Action.QUIT: Mode.DISARMED,
        Event.FOUND_FLYING: Mode.HOVER, **_ALWAYS,
    },
    Mode.ARMED: {
        Event.ARM_CONFIRMED: Mode.FLYING, Event.ARM_TIMEOUT: Mode.DISARMED,
        Event.LINK_LOST: Mode.LINK_LOST, Action.QUIT: Mode.LANDED,
        Action.TAKEOFF: Refusal("already arming: waiting for the drone to report armed"),
        **_ALWAYS,
    },
    Mode.FLYING: {
        **dict.fromkeys(MOTION, Mode.FLYING), Action.HOVER: Mode.HOVER,
        Event.TAKEOFF_DONE: Mode.HOVER, Action.QUIT: Mode.LANDING,
        Action.LAND: _LAND_FROM_HOVER, Action.TRACK: _TRACK_FROM_HOVER,
        Action.TAKEOFF: _FLYING_ALREADY, **_LOST, **_ALWAYS,
    },
    Mode.HOVER: {
        **dict.fromkeys(MOTION, Mode.HOVER),
        Action.FORWARD: Mode.FLYING, Action.BACK: Mode.FLYING,
        Action.LEFT: Mode.FLYING, Action.RIGHT: Mode.FLYING,
        Action.HOVER: Mode.HOVER, Action.LAND: Mode.LANDING, Action.TRACK: Mode.TRACK,
        Action.QUIT: Mode.LANDING, Action.TAKEOFF: _FLYING_ALREADY, **_LOST, **_ALWAYS,
    },
    Mode.TRACK: {
        Action.HOVER: Mode.HOVER, Event.TRACK_DONE: Mode.HOVER, Action.QUIT: Mode.LANDING,
        Action.LAND: _LAND_FROM_HOVER, Action.TRACK: Refusal("already tracking"),
        Action.TAKEOFF: _FLYING_ALREADY, **_LOST, **_ALWAYS,
    },
    Mode.LANDING: {
        Action.HOVER: Mode.HOVER, Event.LANDED: Mode.LANDED, Action.QUIT: Mode.LANDING,
        Action.LAND: Refusal("already landing"), Action.TAKEOFF: _FLYING_ALREADY,
        **_LOST, **_ALWAYS,
    },
    Mode.LANDED: {
        Action.TAKEOFF: Mode.ARMED, Action.QUIT: Mode.LANDED, **_ALWAYS,
    },
    Mode.KILL: {
        Action.TAKEOFF: Mode.ARMED, Action.QUIT: Mode.KILL, **_ALWAYS,
    },
    Mode.LINK_LOST: {
        Event.LINK_BACK: RESUME, Event.LINK_BACK_FAILSAFE: Mode.FAILSAFE,
        Action.QUIT: Mode.LINK_LOST, **_ALWAYS,
    },
    Mode.FAILSAFE: {
        Action.TAKEOFF: Mode.ARMED, Action.QUIT: Mode.FAILSAFE, **_ALWAYS,
    },
})

#: Why a mode refuses a key it does not list.
DEFAULT_REFUSAL: Mapping[Mode, Refusal] = MappingProxyType({
    Mode.DISARMED: Refusal("disarmed: press T to arm and take off"),
    Mode.ARMED: Refusal("arming: wait for the drone to report armed"),
    Mode.FLYING: Refusal("not while flying"),
    Mode.HOVER: Refusal("not while hovering"),
    Mode.TRACK: Refusal("tracking: press H to take over"),
    Mode.LANDING: Refusal("landing: press H to stop the descent"),
    Mode.LANDED: Refusal("landed: press T to take off"),
    Mode.KILL: Refusal("motors killed: press T to re-arm"),
    Mode.LINK_LOST: Refusal("link lost: waiting for the drone's state"),
    Mode.FAILSAFE: Refusal("drone in failsafe: press T to re-arm"),
})


def transition(mode: Mode, what: Action | Event) -> Mode | Refusal | str | None:
    """Where ``what`` leads from ``mode``: a Mode, :data:`RESUME`, a Refusal (keys), or None
    (an event this mode ignores)."""
    target = TRANSITIONS[mode].get(what)
    if target is not None:
        return target
    return DEFAULT_REFUSAL[mode] if isinstance(what, Action) else None
