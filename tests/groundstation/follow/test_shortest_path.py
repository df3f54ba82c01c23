"""The follow reference: Algorithm 1's geometry, eq. 4.6's filter, no lag, limits."""

import math

import numpy as np
import pytest

from groundstation.follow.measurements import CarEstimate
from groundstation.follow.shortest_path import (
    THESIS_POLE,
    FirstOrderLowPass,
    FollowConfig,
    FollowReference,
)
from protocol.errors import ConfigError


def car(t_s, north, east, heading=0.0, speed=0.0):
    return CarEstimate(round(t_s * 1e6), north, east, 0.0, 0.0, heading % (2 * math.pi), speed,
                       0.0, 0.0)


def test_the_reference_is_on_the_line_from_the_car_to_the_drone():
    follow = FollowReference(FollowConfig(standoff_m=20.0, altitude_m=12.0))
    sp = follow.update(car(0.0, 100.0, 50.0), np.array([130.0, 90.0, -5.0]))
    # (30, 40) from the car: 20 m along it is (12, 16); east stays east (atan2(dy, dx))
    assert sp.reference_ne_m == pytest.approx((112.0, 66.0))
    # the set-point starts at the drone, at the stand-off's height, facing the car
    assert sp.target.pos_ned_m == pytest.approx([130.0, 90.0, -12.0])
    assert sp.target.yaw_rad == pytest.approx(math.atan2(-40.0, -30.0))
    for k in range(1, 1000):
        sp = follow.update(car(0.01 * k, 100.0, 50.0), sp.target.pos_ned_m)
    assert sp.target.pos_ned_m == pytest.approx([112.0, 66.0, -12.0], abs=1e-3)
    assert sp.target.yaw_rad == pytest.approx(math.atan2(-16.0, -12.0))
    assert not sp.limited


def test_eq_4_6_as_a_unit_gain_lag_with_one_sample_delay():
    lp = FirstOrderLowPass()
    assert lp.time_constant_s == pytest.approx(0.5301, abs=1e-3)
    assert 0.01867 / (1 - THESIS_POLE) == pytest.approx(0.9984, abs=1e-4)   # the thesis's gain
    lp.reset([0.0])
    out = [float(lp.step([1.0], 0.01)[0]) for _ in range(400)]
    # y[k] = 1 - a^(k-1): the first step still shows the old input
    expected = [1.0 - THESIS_POLE ** (k - 1) if k >= 1 else 0.0 for k in range(1, 401)]
    assert out[0] == 0.0
    assert out == pytest.approx(expected, abs=1e-12)
    assert out[-1] == pytest.approx(1.0, abs=1e-3)
    # another step size keeps the time constant: 0.1 s at 20 ms = 5 steps of 10 ms
    lp2 = FirstOrderLowPass()
    lp2.reset([0.0])
    lp2.step([1.0], 0.02)
    y = lp2.step([1.0], 0.02)[0]
    assert y == pytest.approx(1.0 - THESIS_POLE ** 2, abs=1e-12)


def fly(follow, cars, start, start_vel=None):
    """The drone at each set-point (starting at ``start``, moving at ``start_vel``)."""
    drone = np.array(start, float)
    out = []
    for c in cars:
        sp = follow.update(c, drone, start_vel)
        drone = sp.target.pos_ned_m
        out.append(sp)
    return out


def test_no_lag_behind_a_car_at_30_m_s():
    cfg = FollowConfig(standoff_m=20.0)
    v = 30.0
    cars = [car(k * 0.01, v * k * 0.01, 0.0, 0.0, v) for k in range(1000)]
    sps = fly(FollowReference(cfg), cars, [-20.0, 0.0, -10.0], [v, 0.0, 0.0])
    for c, sp in zip(cars[100:], sps[100:], strict=True):
        assert sp.target.pos_ned_m[0] == pytest.approx(c.north_m - 20.0, abs=0.01)
        assert sp.target.vel_ned_m_s[:2] == pytest.approx([v, 0.0], abs=0.01)
    # the lag F(z) would add on the position itself: 1 / (1 - a) samples
    assert v * 0.01 / (1 - THESIS_POLE) == pytest.approx(16.0, abs=0.1)


def test_a_turning_car_is_trailed_at_the_standoff():
    v, r, d = 15.0, 0.3, 20.0                           # a 50 m radius, 17 deg/s
    cars = []
    for k in range(3000):
        t = k * 0.01
        psi = r * t
        cars.append(car(t, v / r * math.sin(psi), v / r * (1 - math.cos(psi)), psi, v))
    sps = fly(FollowReference(FollowConfig(standoff_m=d)), cars, [-d, 0.0, -10.0], [v, 0.0, 0.0])
    dist = [math.hypot(sp.target.pos_ned_m[0] - c.north_m, sp.target.pos_ned_m[1] - c.east_m)
            for c, sp in zip(cars[500:], sps[500:], strict=True)]
    assert max(abs(x - d) for x in dist) < 0.05
    # trailing: behind the car (the bearing from the car to the drone is behind its heading)
    c, sp = cars[-1], sps[-1]
    behind = math.atan2(sp.target.pos_ned_m[1] - c.east_m, sp.target.pos_ned_m[0] - c.north_m)
    assert abs(math.remainder(behind - (c.heading_rad + math.pi), 2 * math.pi)) < math.pi / 2


def test_speed_and_acceleration_limits_hold_when_the_car_jumps():
    # (a restart's first set-point is the drone's position, so the limits hold from the start)
    cfg = FollowConfig(standoff_m=20.0, max_speed_m_s=12.0, max_accel_m_s2=4.0)
    cars = [car(k * 0.01, 0.0 if k < 50 else 200.0, 0.0) for k in range(3000)]
    sps = fly(FollowReference(cfg), cars, [-20.0, 0.0, -10.0])
    vel = np.array([sp.target.vel_ned_m_s[:2] for sp in sps])
    pos = np.array([sp.target.pos_ned_m[:2] for sp in sps])
    assert np.hypot(*vel.T).max() <= 12.0 + 1e-9
    assert np.hypot(*np.diff(vel, axis=0).T).max() <= 4.0 * 0.01 + 1e-9
    assert np.hypot(*(np.diff(pos, axis=0) / 0.01).T).max() <= 12.0 + 1e-9
    assert any(sp.limited for sp in sps)
    assert pos[-1] == pytest.approx([180.0, 0.0], abs=0.01)   # arrives, hardly overshooting
    assert pos[:, 0].max() <= 180.0 + 0.1


def test_restarts_after_a_gap_from_the_drone_and_ignores_repeated_times():
    follow = FollowReference(FollowConfig(standoff_m=10.0, max_gap_s=0.5))
    first = follow.update(car(0.0, 0.0, 0.0), [-10.0, 0.0, 0.0])
    assert follow.update(car(0.0, 5.0, 5.0), [0.0, 0.0, 0.0]) is first
    sp = follow.update(car(2.0, 50.0, 0.0), [50.0, 30.0, 0.0], [3.0, 4.0, 0.0])
    assert sp.target.pos_ned_m[:2] == pytest.approx([50.0, 30.0])      # where the drone is
    assert sp.target.vel_ned_m_s[:2] == pytest.approx([3.0, 4.0])
    assert sp.reference_ne_m == pytest.approx((50.0, 10.0))            # and where it goes
    for k in range(1, 800):
        sp = follow.update(car(2.0 + 0.01 * k, 50.0, 0.0), sp.target.pos_ned_m)
    assert sp.target.pos_ned_m[:2] == pytest.approx([50.0, 10.0], abs=0.01)
    # a drone on top of the car is sent behind it
    sp = FollowReference(FollowConfig(standoff_m=10.0)).update(car(0.0, 0.0, 0.0, 0.5 * math.pi),
                                                               [0.0, 0.0, -3.0])
    assert sp.reference_ne_m == pytest.approx((0.0, -10.0))


def test_bad_configs_are_refused():
    with pytest.raises(ConfigError):
        FollowConfig(standoff_m=0.0)
    with pytest.raises(ConfigError):
        FirstOrderLowPass(pole=1.0)
