"""The pilot's keys: the KTH thesis Table 7 plus arm/take-off, kill, quit.

=====  =====================  ==========================================================
key    action                 effect on the reference (increments in :class:`TeleopConfig`)
=====  =====================  ==========================================================
W      ``FORWARD``            body velocity u += 0.25 m/s (up to 2 m/s)
S      ``BACK``               u -= 0.25 m/s
A      ``LEFT``               body velocity v -= 0.25 m/s (FRD: v is to the right)
D      ``RIGHT``              v += 0.25 m/s
E      ``YAW_RIGHT``          heading target +10° (NED yaw: clockwise seen from above)
Q      ``YAW_LEFT``           heading target -10°
Space  ``UP``                 altitude target +0.25 m
C      ``DOWN``               altitude target -0.25 m (not below 0.3 m: land with L)
H      ``HOVER``              u = v = 0, hold the reference position
L      ``LAND``               descend at 0.3 m/s and stop the motors on the ground (HOVER)
R      ``TRACK``              fly the KTH ellipse from the hover point (from HOVER)
T      ``TAKEOFF``            arm, then climb at 0.5 m/s to 1 m
K      ``KILL``               motors off now; asks to confirm: a second K (or Y) within 3 s
Y      ``CONFIRM``            confirms a pending kill
Esc    ``QUIT``               land first (if flying), then end the session
↑ / ↓  ``GIMBAL_UP/DOWN``     camera pitch +/- 5° (vehicles with a gimbal; any mode)
← / →  ``GIMBAL_LEFT/RIGHT``  camera heading -/+ 10° relative to the vehicle
G      ``GIMBAL_CENTER``      camera level, straight ahead
=====  =====================  ==========================================================

The thesis steps yaw and altitude as positions, not rates; u and v are body velocities that the
reference integrates into position.  A held key is a stream of presses (terminal autorepeat), so
holding it ramps the reference.  Key *names* are what ``--keys`` scripts and the TUI use:
lower-case letters, ``space``, ``esc``, the arrows ``up`` ``down`` ``left`` ``right``; textual's
``escape`` and a literal ``" "`` are aliases.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from types import MappingProxyType


class Action(enum.Enum):
    FORWARD = "forward"
    BACK = "back"
    LEFT = "left"
    RIGHT = "right"
    YAW_RIGHT = "yaw_right"
    YAW_LEFT = "yaw_left"
    UP = "up"
    DOWN = "down"
    HOVER = "hover"
    LAND = "land"
    TRACK = "track"
    TAKEOFF = "takeoff"
    KILL = "kill"
    CONFIRM = "confirm"
    QUIT = "quit"
    GIMBAL_UP = "gimbal_up"
    GIMBAL_DOWN = "gimbal_down"
    GIMBAL_LEFT = "gimbal_left"
    GIMBAL_RIGHT = "gimbal_right"
    GIMBAL_CENTER = "gimbal_center"


#: Key name -> action (the canonical names, in the order of the table above).
KEYMAP: Mapping[str, Action] = MappingProxyType({
    "w": Action.FORWARD, "s": Action.BACK, "a": Action.LEFT, "d": Action.RIGHT,
    "e": Action.YAW_RIGHT, "q": Action.YAW_LEFT, "space": Action.UP, "c": Action.DOWN,
    "h": Action.HOVER, "l": Action.LAND, "r": Action.TRACK, "t": Action.TAKEOFF,
    "k": Action.KILL, "y": Action.CONFIRM, "esc": Action.QUIT,
    "up": Action.GIMBAL_UP, "down": Action.GIMBAL_DOWN, "left": Action.GIMBAL_LEFT,
    "right": Action.GIMBAL_RIGHT, "g": Action.GIMBAL_CENTER,
})

KEY_ALIASES: Mapping[str, str] = MappingProxyType({
    " ": "space", "escape": "esc", "\x1b": "esc",
})

#: The actions that move the reference while flying (the thesis's Table 7 minus H, L, R).
MOTION = frozenset({Action.FORWARD, Action.BACK, Action.LEFT, Action.RIGHT,
                    Action.YAW_RIGHT, Action.YAW_LEFT, Action.UP, Action.DOWN})
#: Of those, the ones that command a body velocity (the others step a position).
VELOCITY = frozenset({Action.FORWARD, Action.BACK, Action.LEFT, Action.RIGHT})
#: The camera's keys: they aim the gimbal and leave the flight mode alone.
GIMBAL = frozenset({Action.GIMBAL_UP, Action.GIMBAL_DOWN, Action.GIMBAL_LEFT,
                    Action.GIMBAL_RIGHT, Action.GIMBAL_CENTER})


def canonical_key(name: str) -> str | None:
    """The canonical key name for ``name`` (case-insensitive, aliases resolved), or None."""
    if name in KEY_ALIASES:
        return KEY_ALIASES[name]
    lowered = name.strip().lower()
    lowered = KEY_ALIASES.get(lowered, lowered)
    return lowered if lowered in KEYMAP else None


def action_for_key(name: str) -> Action | None:
    """The action a key name means, or None for a key the pilot does not use."""
    key = canonical_key(name)
    return None if key is None else KEYMAP[key]
