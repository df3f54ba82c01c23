"""Gimbal pointing: the PROTOCOL.md §5 angles, geodetic against local, limits and rates."""

import math

import pymap3d
import pytest

from groundstation.follow.pointing import (
    GimbalAngles,
    GimbalPointer,
    point_geodetic,
    point_ned,
    pointing_error_rad,
)
from groundstation.teleop.gimbal import AimLimits


def test_pitch_down_to_a_car_below_and_heading_relative_to_the_nose():
    a = point_ned([0.0, 0.0, -10.0], [0.0, 20.0, 0.0], vehicle_heading_rad=0.0)
    assert math.degrees(a.pitch_rad) == pytest.approx(-math.degrees(math.atan(0.5)))
    assert math.degrees(a.yaw_rad) == pytest.approx(90.0)
    # bearing 170 deg seen from a vehicle heading -170 deg: 20 deg to the left
    b = point_ned([0.0, 0.0, 0.0], [-math.cos(math.radians(10)), math.sin(math.radians(10)),
                                    0.0], math.radians(-170.0))
    assert math.degrees(b.yaw_rad) == pytest.approx(-20.0)
    assert b.degrees == pytest.approx((0.0, -20.0))


def test_geodetic_agrees_with_local_ned():
    lat0, lon0, alt0 = 55.8712, 12.864, 38.0
    drone_ned, car_ned = (120.0, -40.0, -15.0), (95.0, -30.0, 0.05)
    drone = pymap3d.ned2geodetic(*drone_ned, lat0, lon0, alt0)
    car = pymap3d.ned2geodetic(*car_ned, lat0, lon0, alt0)
    heading = math.radians(200.0)
    g = point_geodetic(*drone, *car, heading)
    n = point_ned(drone_ned, car_ned, heading)
    # the NED frame's level is the origin's; the drone's own, 126 m away, is tilted by
    # 126 m / R = 0.0011 deg, which is what geodetic2aer's elevation sees
    assert math.degrees(g.pitch_rad) == pytest.approx(math.degrees(n.pitch_rad), abs=2e-3)
    assert math.degrees(g.yaw_rad) == pytest.approx(math.degrees(n.yaw_rad), abs=1e-3)


def test_boresight_error_is_zero_on_target_and_the_angle_off_it():
    drone, car = [0.0, 0.0, -10.0], [15.0, 5.0, 0.0]
    a = point_ned(drone, car, 0.7)
    assert pointing_error_rad(a, 0.7, drone, car) == pytest.approx(0.0, abs=1e-7)
    off = GimbalAngles(a.pitch_rad, a.yaw_rad + math.radians(4.0))
    expected = math.acos(math.cos(a.pitch_rad) ** 2 * math.cos(math.radians(4.0))
                         + math.sin(a.pitch_rad) ** 2)
    assert pointing_error_rad(off, 0.7, drone, car) == pytest.approx(expected, rel=1e-9)


def test_the_command_slews_no_faster_than_the_gimbal():
    pointer = GimbalPointer()
    wanted = GimbalAngles(math.radians(-60.0), math.radians(100.0))
    trace = [pointer.step(wanted, 0.01) for _ in range(300)]
    pitch = [math.degrees(a.pitch_rad) for a in trace]
    yaw = [math.degrees(a.yaw_rad) for a in trace]
    assert pitch[9] == pytest.approx(-2.5) and yaw[9] == pytest.approx(7.5)   # after 0.1 s
    assert max(abs(b - a) for a, b in zip(pitch, pitch[1:], strict=False)) <= 0.25 + 1e-9
    assert max(abs(b - a) for a, b in zip(yaw, yaw[1:], strict=False)) <= 0.75 + 1e-9
    assert yaw[-1] == pytest.approx(100.0) and pitch[-1] == pytest.approx(-60.0)
    assert not pointer.rate_limited


def test_the_command_stays_within_the_limits():
    pointer = GimbalPointer(AimLimits(yaw_min_deg=-120.0, yaw_max_deg=120.0),
                            pitch_rate_deg_s=1e4, yaw_rate_deg_s=1e4)
    a = pointer.step(GimbalAngles(math.radians(-170.0), math.radians(179.0)), 1.0)
    assert a.degrees == pytest.approx((-150.0, 120.0))
    # a target passing behind: the yaw axis swings the long way, it does not wrap
    a = pointer.step(GimbalAngles(0.0, math.radians(-179.0)), 1.0)
    assert a.degrees == pytest.approx((0.0, -120.0))
