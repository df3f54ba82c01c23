"""Every key in every mode, against a spec written here independently of the table."""

import copy

import pytest

from groundstation.teleop.keymap import KEYMAP, Action
from groundstation.teleop.modes import (
    DEFAULT_REFUSAL,
    RESUME,
    TRANSITIONS,
    Event,
    Mode,
    Refusal,
    transition,
)
from tests.groundstation.teleop.conftest import drive_to

KEYS = "t w s a d e q space c h l r esc".split()

# What a key press leads to in each mode ('-' = refused).  K and Y are the kill dialog (below).
ABBR = {"DIS": "DISARMED", "ARM": "ARMED", "FLY": "FLYING", "HOV": "HOVER", "TRK": "TRACK",
        "LDG": "LANDING", "LDD": "LANDED", "KIL": "KILL", "LOS": "LINK_LOST", "FS": "FAILSAFE"}
SPEC = {
    #          t    w    s    a    d    e    q    spc  c    h    l    r    esc
    "DIS": "  ARM  -    -    -    -    -    -    -    -    -    -    -    DIS",
    "ARM": "  -    -    -    -    -    -    -    -    -    -    -    -    LDD",
    "FLY": "  -    FLY  FLY  FLY  FLY  FLY  FLY  FLY  FLY  HOV  -    -    LDG",
    "HOV": "  -    FLY  FLY  FLY  FLY  HOV  HOV  HOV  HOV  HOV  LDG  TRK  LDG",
    "TRK": "  -    -    -    -    -    -    -    -    -    HOV  -    -    LDG",
    "LDG": "  -    -    -    -    -    -    -    -    -    HOV  -    -    LDG",
    "LDD": "  ARM  -    -    -    -    -    -    -    -    -    -    -    LDD",
    "KIL": "  ARM  -    -    -    -    -    -    -    -    -    -    -    KIL",
    "LOS": "  -    -    -    -    -    -    -    -    -    -    -    -    LOS",
    "FS":  "  ARM  -    -    -    -    -    -    -    -    -    -    -    FS",
}

CASES = [(Mode[ABBR[mode]], key, target if target == "-" else ABBR[target])
         for mode, row in SPEC.items() for key, target in zip(KEYS, row.split(), strict=True)]

# Which events each mode acts on (the rest it ignores).
EVENT_SPEC = {
    Mode.DISARMED: {Event.FOUND_FLYING: Mode.HOVER},
    Mode.ARMED: {Event.ARM_CONFIRMED: Mode.FLYING, Event.ARM_TIMEOUT: Mode.DISARMED,
                 Event.LINK_LOST: Mode.LINK_LOST},
    Mode.FLYING: {Event.TAKEOFF_DONE: Mode.HOVER, Event.LINK_LOST: Mode.LINK_LOST,
                  Event.FAILSAFE: Mode.FAILSAFE},
    Mode.HOVER: {Event.LINK_LOST: Mode.LINK_LOST, Event.FAILSAFE: Mode.FAILSAFE},
    Mode.TRACK: {Event.TRACK_DONE: Mode.HOVER, Event.LINK_LOST: Mode.LINK_LOST,
                 Event.FAILSAFE: Mode.FAILSAFE},
    Mode.LANDING: {Event.LANDED: Mode.LANDED, Event.LINK_LOST: Mode.LINK_LOST,
                   Event.FAILSAFE: Mode.FAILSAFE},
    Mode.LINK_LOST: {Event.LINK_BACK: RESUME, Event.LINK_BACK_FAILSAFE: Mode.FAILSAFE},
}


def test_the_spec_covers_every_mode_and_key():
    assert {ABBR[m] for m in SPEC} == {m.value for m in Mode}
    # K and Y are the pilot's own (kill and its confirmation); the camera's keys leave the
    # mode alone (tests/groundstation/teleop/test_gimbal_keys.py)
    assert set(KEYS) | {"k", "y", "up", "down", "left", "right", "g"} == set(KEYMAP)


@pytest.mark.parametrize("mode, key, target", CASES)
def test_table(mode, key, target):
    got = transition(mode, KEYMAP[key])
    if target == "-":
        assert isinstance(got, Refusal) and got.reason
    else:
        assert got is Mode[target]


@pytest.mark.parametrize("mode", list(Mode))
def test_kill_key_leads_to_kill_from_every_mode(mode):
    assert transition(mode, Action.KILL) is Mode.KILL


@pytest.mark.parametrize("mode", list(Mode))
def test_events(mode):
    for event in Event:
        assert transition(mode, event) == EVENT_SPEC.get(mode, {}).get(event)


@pytest.mark.parametrize("mode, key, reason", [
    (Mode.FLYING, "l", "land from HOVER: press H first"),
    (Mode.TRACK, "l", "land from HOVER: press H first"),
    (Mode.FLYING, "r", "track from HOVER: press H first"),
    (Mode.FAILSAFE, "w", "drone in failsafe: press T to re-arm"),
    (Mode.KILL, "space", "motors killed: press T to re-arm"),
    (Mode.DISARMED, "w", "disarmed: press T to arm and take off"),
    (Mode.LINK_LOST, "t", "link lost: waiting for the drone's state"),
])
def test_refusal_reasons_say_what_to_do(mode, key, reason):
    assert transition(mode, KEYMAP[key]) == Refusal(reason)


def test_every_refusal_is_one_line():
    reasons = [r.reason for r in DEFAULT_REFUSAL.values()]
    reasons += [t.reason for row in TRANSITIONS.values() for t in row.values()
                if isinstance(t, Refusal)]
    assert all(r and "\n" not in r and len(r) < 60 for r in reasons)


# ---- the same matrix through a real pilot, brought to each mode by keys and reported state

@pytest.fixture(scope="module")
def pilots():
    return {mode: drive_to(mode) for mode in Mode}


@pytest.mark.parametrize("mode, key, target", CASES)
def test_pilot_keys_in_every_mode(pilots, mode, key, target):
    v = copy.deepcopy(pilots[mode])
    result = v.press(key)
    if target == "-":
        assert result.status == "refused" and v.pilot.mode is mode
        assert v.pilot.last_refusal == result.message
    else:
        assert result.status == "ok" and v.pilot.mode is Mode[target]


@pytest.mark.parametrize("mode", list(Mode))
def test_pilot_kill_asks_first_in_every_mode(pilots, mode):
    v = copy.deepcopy(pilots[mode])
    first = v.press("k")
    assert first.status == "confirm" and v.pilot.mode is mode and "K again" in first.message
    assert v.press("k").status == "ok" and v.pilot.mode is Mode.KILL


@pytest.mark.parametrize("mode", list(Mode))
def test_pilot_y_without_a_pending_kill_is_refused(pilots, mode):
    v = copy.deepcopy(pilots[mode])
    assert v.press("y").status == "refused" and v.pilot.mode is mode
