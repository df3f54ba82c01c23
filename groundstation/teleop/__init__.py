"""Keyboard flight: the KTH thesis key map, the mode machine, the pilot, and key scripts.

UI-free and clock-agnostic, so the TUI and ``quadgs fly --headless --keys`` share exactly the
same key semantics.
"""

from groundstation.teleop.keymap import KEYMAP, Action, action_for_key, canonical_key
from groundstation.teleop.modes import Event, Mode, Refusal, transition
from groundstation.teleop.pilot import KeyResult, TeleopPilot
from groundstation.teleop.reference import TeleopConfig
from groundstation.teleop.script import KeyScript, parse_key_script

__all__ = ["KEYMAP", "Action", "Event", "KeyResult", "KeyScript", "Mode", "Refusal",
           "TeleopConfig", "TeleopPilot", "action_for_key", "canonical_key",
           "parse_key_script", "transition"]
