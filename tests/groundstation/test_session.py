"""FlightSession in lockstep against a byte-level fake ground MCU flying the real plant."""

import json

import pytest

from groundstation.session import build_session
from groundstation.teleop.script import parse_key_script
from protocol.preset import load_preset
from tests.groundstation.fake_peer import FakeGroundMcu, run_lockstep

PARAMS = load_preset("kth")


def fly(keys, *, fmt="binary", duration_s=60.0, silent_between=(), key_interval_s=1.0):
    mcu = FakeGroundMcu(PARAMS, fmt=fmt, silent_between=silent_between)
    session = build_session(mcu.host, PARAMS, fmt=fmt, duration_s=duration_s,
                            script=parse_key_script(keys, key_interval_s))
    run_lockstep(session, mcu, until_s=duration_s + 1)
    result = session.result()
    json.dumps(result, allow_nan=False)  # the --json contract: plain JSON
    return result, mcu


def timeline(result):
    return [e["mode"] for e in result["timeline"]]


def test_takeoff_climb_hover_land():
    r, mcu = fly("t,space*2,h,l")
    assert r["final_mode"] == "LANDED" and r["end_reason"] == "script done" and r["landed"]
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
