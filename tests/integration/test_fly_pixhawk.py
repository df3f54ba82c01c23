"""The keyboard flies the Pixhawk-class vehicle over MAVLink in lockstep: same keys, same pilot,
set-points instead of pulses; the camera's keys move the real gimbal device."""

import math

import pytest

from groundstation.flight import FlightSpec, build_flight
from groundstation.links.registry import SimVehicle
from groundstation.teleop.script import parse_key_script


def fly(keys, tmp_path=None, **spec):
    flight = build_flight(FlightSpec(url="embedded:pixhawk", preset="borgwarner",
                                     sim=SimVehicle(estimator="truth"),
                                     script=parse_key_script(keys), **spec))
    flight.run(limit_s=60.0)
    flight.close()
    return flight, flight.result()


def test_take_off_fly_forward_aim_the_camera_and_land():
    flight, r = fly("t,wait:3,w*4,wait:3,h,down,down,right,wait:3,l")
    modes = [e["mode"] for e in r["timeline"]]
    assert modes[:3] == ["ARMED", "FLYING", "HOVER"] and modes[-2:] == ["LANDING", "LANDED"]
    assert r["end_reason"] == "script done" and r["true_on_ground"]
    assert 0.8 < r["max_alt_m"] < 1.3
    north_m = r["true_final_pos_ned_m"][0]
    assert 4.0 < north_m < 8.0                  # 1 m/s forward for a few seconds, then held
    link = r["link"]
    assert link["kind"] == "mavlink" and link["mode"] == "GUIDED"
    assert link["lost"] == 0 and link["denied"] == 0 and link["link_lost_events"] == 0
    gimbal = flight.opened.vehicle.gimbal_attitude.latest
    assert math.degrees(gimbal.pitch_rad) == pytest.approx(-10.0, abs=1.0)
    assert math.degrees(gimbal.yaw_rad) == pytest.approx(10.0, abs=1.0)


def test_signed_both_ways_with_one_key_file(tmp_path):
    key = tmp_path / "key"
    key.write_text("a passphrase for the lake\n")
    flight, r = fly("t,wait:3,l", signing_key=key)
    link = r["link"]
    assert r["final_mode"] == "LANDED" and link["signed"]
    assert link["unsigned_rejected"] == link["bad_signature"] == link["replayed"] == 0
    vehicle_rx = flight.opened.vehicle.stats()["mavlink"]["link"]
    assert vehicle_rx["rejected"] == 0 and vehicle_rx["packets"] > 100
