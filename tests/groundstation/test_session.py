"""FlightSession in lockstep against a byte-level fake ground MCU flying the real plant."""

import json

import pytest

from groundstation.events import CycleAnswered, FlightEnded, Notice, PeerSeen
from groundstation.result import session_result
from groundstation.session import KILL_HOLD_US
from groundstation.teleop.modes import Mode
from groundstation.teleop.script import parse_key_script
from protocol.preset import load_preset
from tests.groundstation.fake_peer import FakeGroundMcu, fake_session, run_lockstep

PARAMS = load_preset("kth")

#: Fields every result has (DESIGN.md §7), and the link block's common counters.
RESULT_KEYS = {"final_mode", "max_alt_m", "duration_s", "end_reason", "error", "landed", "link",
               "loop", "final_state", "script", "timeline", "keys", "refusals"}


def fly(keys, *, fmt="binary", link_fmt="same", duration_s=60.0, silent_between=(),
        key_interval_s=1.0, events=None):
    """Fly ``keys`` against a fake ground MCU speaking ``fmt``; the link is pinned to
    ``link_fmt`` (``"same"``: the MCU's; None: follows the peer)."""
    mcu = FakeGroundMcu(PARAMS, fmt=fmt, silent_between=silent_between)
    session = fake_session(mcu.host, PARAMS, parse_key_script(keys, key_interval_s),
                           fmt=fmt if link_fmt == "same" else link_fmt,
                           duration_s=duration_s)
    if events is not None:
        session.subscribe(events.append)
    run_lockstep(session, mcu, until_s=duration_s + 1)
    result = session_result(session)
    json.dumps(result, allow_nan=False)  # the --json contract: plain JSON
    assert RESULT_KEYS <= set(result) and result["loop"] is None  # lockstep: no loop timing
    return result, mcu


def timeline(result):
    return [e["mode"] for e in result["timeline"]]


def test_takeoff_climb_hover_land():
    r, mcu = fly("t,space*2,h,l")
    assert r["final_mode"] == "LANDED" and r["end_reason"] == "script done" and r["landed"]
    assert r["error"] is None and r["link"]["kind"] == "serial"
    assert timeline(r) == ["ARMED", "FLYING", "HOVER", "LANDING", "LANDED"]
    assert r["max_alt_m"] == pytest.approx(1.5, abs=0.1)
    link = r["link"]
    assert link["sent"] == link["states_received"] > 500
    assert link["lost"] == 0 and link["crc_errors"] == 0 and link["failsafe_events"] == 0
    assert link["acked"] <= link["sent"] and link["link_lost_events"] == 0
    assert link["rtt_ms"] == pytest.approx(10.0)   # the fake applies PWM one cycle later
    assert mcu.plant.on_ground and not mcu.armed
    assert [c for _, c in mcu.commands] == ["arm", "disarm"]
    assert r["refusals"] == [] and r["script"]["done"]


def test_an_outage_past_the_failsafe_needs_a_rearm():
    # radio silence 3.0-3.6 s while hovering: the drone cuts its motors, the pilot must press T
    r, mcu = fly("t,wait:4,w,t,wait:4,h,l", silent_between=[(3_000_000, 3_600_000)])
    assert timeline(r)[:5] == ["ARMED", "FLYING", "HOVER", "LINK_LOST", "FAILSAFE"]
    assert r["final_mode"] == "LANDED"
    link = r["link"]
    assert link["link_lost_events"] == 1 and link["recoveries"] == 1
    assert link["failsafe_events"] == 1 and link["states_missed"] == 60
    assert r["refusals"][0]["key"] == "w"
    assert "press T to re-arm" in r["refusals"][0]["reason"]


def test_a_short_outage_resumes_hover():
    r, _ = fly("t,wait:4,h,l", silent_between=[(3_000_000, 3_300_000)])
    assert timeline(r)[:5] == ["ARMED", "FLYING", "HOVER", "LINK_LOST", "HOVER"]
    assert r["link"]["failsafe_events"] == 0 and r["final_mode"] == "LANDED"


def test_duration_ends_a_flight_that_never_lands():
    r, mcu = fly("t", duration_s=5.0)
    assert r["end_reason"] == "duration" and r["final_mode"] == "HOVER"
    assert r["duration_s"] == pytest.approx(5.0)
    assert not mcu.plant.on_ground


def test_esc_lands_and_quits():
    r, mcu = fly("t,wait:3,esc")
    assert r["end_reason"] == "quit" and r["final_mode"] == "LANDED" and mcu.plant.on_ground


def test_ascii_flight():
    r, mcu = fly("t,space,h,l", fmt="ascii", key_interval_s=2.0)
    assert r["final_mode"] == "LANDED" and mcu.plant.on_ground
    assert r["link"]["loss_pct"] is None and r["link"]["format"] == "ascii"
    assert r["max_alt_m"] == pytest.approx(1.25, abs=0.15)


def test_an_unpinned_link_flies_an_ascii_peer_after_learning_its_format():
    events = []
    r, mcu = fly("t,space,h,l", fmt="ascii", link_fmt=None, key_interval_s=2.0, events=events)
    assert r["final_mode"] == "LANDED" and mcu.plant.on_ground and r["error"] is None
    assert r["link"]["format"] == "ascii" and r["link"]["drops"]["bad_state"] == 0
    assert mcu.bad_pwm == 0                 # every command went out in ascii
    # the very first state taught it: it said so before the link came up, at t = 0
    notice, seen = events[0], events[1]
    assert isinstance(notice, Notice) and notice.t_us == 0
    assert notice.text == "the ground MCU speaks ascii (its state frames): following it"
    assert isinstance(seen, PeerSeen) and seen.text == "the ground MCU answers (ascii)"
    assert r["max_alt_m"] == pytest.approx(1.25, abs=0.15)


def test_a_link_pinned_to_binary_refuses_an_ascii_peer_in_one_line():
    events = []
    r, mcu = fly("t,space,h,l", fmt="ascii", link_fmt="binary", events=events)
    assert r["end_reason"] == "link refused" and r["final_mode"] == "DISARMED"
    error = r["error"]
    assert "\n" not in error and "ascii" in error and "binary" in error
    # refused at the ground MCU's first heartbeat, before anything was flown
    assert r["duration_s"] < 0.1 and r["link"]["sent"] == 0 and mcu.commands == []
    assert r["link"]["drops"]["bad_state"] == 0   # refused at its first state, none dropped
    assert isinstance(events[-1], FlightEnded) and events[-1].error == error


def test_quit_now_kills_and_keeps_answering_until_the_kill_went_out():
    mcu = FakeGroundMcu(PARAMS)
    session = fake_session(mcu.host, PARAMS, parse_key_script("t,wait:3"))
    events = []
    session.subscribe(events.append)
    t_us = 0
    while session.pilot.mode is not Mode.HOVER:
        t_us += 1000
        mcu.step_to(t_us)
        session.poll(t_us)
    t_kill = t_us
    session.quit_now(t_kill, "Ctrl+C")
    assert session.end_reason == "Ctrl+C" and session.pilot.mode is Mode.KILL
    assert [r.key for _, r in session.keys][-2:] == ["k", "k"]
    assert not session.done                    # still answering: the kill must reach the drone
    while not session.done:
        t_us += 1000
        mcu.step_to(t_us)
        session.poll(t_us)
    assert t_us == t_kill + KILL_HOLD_US
    answered = [e.t_us for e in events if isinstance(e, CycleAnswered)]
    assert answered[-1] >= t_kill + KILL_HOLD_US - 10_000   # answers up to the end of the hold
    mcu.step_to(t_us + 20_000)
    assert not mcu.armed and mcu.commands[-1][1] == "kill"
    assert isinstance(events[-1], FlightEnded) and events[-1].reason == "Ctrl+C"
    assert events[-1].mode is Mode.KILL


def test_quit_now_on_the_ground_stops_at_once():
    mcu = FakeGroundMcu(PARAMS)
    session = fake_session(mcu.host, PARAMS)
    for t_us in range(0, 50_000, 1000):
        mcu.step_to(t_us)
        session.poll(t_us)
    session.quit_now(50_000, "quit now")
    assert session.done and session.keys == [] and mcu.commands == []


def test_a_script_that_ends_in_the_air_lands_when_no_duration_is_given():
    mcu = FakeGroundMcu(PARAMS)
    session = fake_session(mcu.host, PARAMS, parse_key_script("t,space"))
    events = []
    session.subscribe(events.append)
    run_lockstep(session, mcu, until_s=60.0)
    r = session_result(session)
    assert r["end_reason"] == "script done" and r["final_mode"] == "LANDED"
    assert [(e["mode"], e["cause"]) for e in r["timeline"]][-2:] == [("LANDING", "esc"),
                                                                    ("LANDED", "landed")]
    assert any(getattr(e, "text", "") == "the script is over: landing" for e in events)
    assert mcu.plant.on_ground and not mcu.armed


def test_with_a_duration_a_script_that_ends_in_the_air_keeps_flying_until_it():
    r, _ = fly("t,space", duration_s=8.0)
    assert r["end_reason"] == "duration" and r["final_mode"] == "HOVER"
