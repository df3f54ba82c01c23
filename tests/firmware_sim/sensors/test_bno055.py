"""BNO055: device conventions (heading from magnetic north, sensor frame), quantisation, errors."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_sim.sensors.bno055 import Bno055, Bno055Config, to_frd
from protocol.frames import wrap_pi

from .conftest import G

IDEAL = Bno055Config(euler_noise_deg=0.0, tilt_error_deg=0.0, heading_error_deg=0.0,
                     gyro_noise_dps=0.0, gyro_bias_dps=0.0, accel_noise_m_s2=0.0,
                     accel_bias_m_s2=0.0)


def ideal_sensor(**changes):
    from dataclasses import replace
    return Bno055(replace(IDEAL, **changes), np.random.default_rng(0))


def test_heading_is_magnetic_0_to_360_clockwise_from_above(make_truth):
    imu = ideal_sensor(declination_deg=7.0)
    # True yaw 30 deg: magnetic heading 23 deg (magnetic north lies 7 deg east of true north).
    assert imu.sample(make_truth(euler=(0, 0, math.radians(30)))).heading_deg == 23.0
    # True yaw -10 deg wraps to 343 deg, never negative.
    assert imu.sample(make_truth(t_us=10_000, euler=(0, 0, math.radians(-10)))).heading_deg \
        == 343.0


def test_sensor_frame_is_frd_with_y_and_z_flipped(make_truth):
    imu = ideal_sensor()
    r = imu.sample(make_truth(rates=(0.1, 0.2, 0.3), accel=(1.0, 2.0, 3.0)))
    # p about +x is the same axis; q and r flip sign (sensor y left, z up), deg/s.
    assert r.gyro_dps == pytest.approx((math.degrees(0.1), -math.degrees(0.2),
                                        -math.degrees(0.3)), abs=1 / 32)
    assert r.lin_accel_m_s2 == pytest.approx((1.0, -2.0, -3.0), abs=0.005)


def test_linear_acceleration_at_rest_has_gravity_removed(make_truth):
    r = ideal_sensor().sample(make_truth(euler=(0.3, -0.2, 1.0)))
    assert r.lin_accel_m_s2 == pytest.approx((0.0, 0.0, 0.0), abs=0.005)


@settings(max_examples=60, deadline=None)
@given(roll=st.floats(-3.1, 3.1), pitch=st.floats(-1.5, 1.5), yaw=st.floats(-3.1, 3.1),
       rates=st.tuples(*[st.floats(-5, 5)] * 3), accel=st.tuples(*[st.floats(-20, 20)] * 3))
def test_to_frd_recovers_the_truth_within_the_datasheet_lsb(roll, pitch, yaw, rates, accel):
    from tests.firmware_sim.sensors.conftest import truth_at

    truth = truth_at(euler=(roll, pitch, yaw), rates=rates, accel=accel)
    imu = ideal_sensor(declination_deg=-4.5)
    frd = to_frd(imu.sample(truth), -4.5)
    half_lsb_rad = math.radians(1 / 32) + 1e-9
    err = [wrap_pi(a - b) for a, b in zip(frd.euler_rad, (roll, pitch, yaw), strict=True)]
    assert max(abs(e) for e in err) <= half_lsb_rad
    assert np.allclose(frd.rates_frd_rad_s, rates, atol=math.radians(1 / 32) + 1e-9)
    # Linear acceleration in FRD is R^T a; rotating it back gives the NED acceleration, up to
    # the acceleration's own LSB and the rotation error of three quantised angles (each at most
    # half an LSB; near pitch +-90 deg roll and yaw errors add rather than cancel)
    tol = 0.005 * math.sqrt(3) + np.linalg.norm(accel) * 3 * half_lsb_rad
    assert np.allclose(frd.accel_ned_m_s2(), accel, atol=tol)


def test_outputs_are_quantised_to_the_register_lsb(make_truth):
    imu = Bno055(Bno055Config(), np.random.default_rng(3))
    r = imu.sample(make_truth(euler=(0.1, 0.2, 0.3), rates=(0.3, -0.2, 0.1), accel=(0.3, 0, 0)))
    for v in (r.heading_deg, r.roll_deg, r.pitch_deg, *r.gyro_dps):
        assert v * 16 == pytest.approx(round(v * 16), abs=1e-9)
    for v in r.lin_accel_m_s2:
        assert v * 100 == pytest.approx(round(v * 100), abs=1e-6)


def test_gyro_and_accel_saturate_at_their_ranges(make_truth):
    r = ideal_sensor().sample(make_truth(rates=(100.0, 0, 0), accel=(100.0, 0, 0)))
    assert r.gyro_dps[0] == 2000.0
    assert r.lin_accel_m_s2[0] == pytest.approx(4 * G)


def test_a_tilt_error_leaks_g_sin_e_into_the_horizontal_acceleration(make_truth):
    # A frozen 1-degree fusion tilt error, nothing else: the Euler output shows it, and the
    # gravity removed along the wrong attitude appears as horizontal acceleration of g sin(e).
    imu = ideal_sensor(tilt_error_deg=1.0, tilt_error_tau_s=1e12)
    r = imu.sample(make_truth())
    frd = to_frd(r, IDEAL.declination_deg)
    tilt = math.hypot(frd.euler_rad[0], frd.euler_rad[1])
    assert tilt > 0.0
    horizontal = np.hypot(*frd.accel_ned_m_s2()[:2])
    assert horizontal == pytest.approx(G * math.sin(tilt), abs=0.02)


def test_noise_levels_match_the_configuration(make_truth):
    cfg = Bno055Config(gyro_bias_dps=0.0, accel_bias_m_s2=0.0, tilt_error_deg=0.0)
    imu = Bno055(cfg, np.random.default_rng(7))
    samples = [imu.sample(make_truth(t_us=k * 10_000)) for k in range(4000)]
    gyro = np.array([s.gyro_dps for s in samples])
    accel = np.array([s.lin_accel_m_s2 for s in samples])
    assert np.std(gyro, axis=0) == pytest.approx([cfg.gyro_noise_dps] * 3, rel=0.1)
    assert np.std(accel, axis=0) == pytest.approx([cfg.accel_noise_m_s2] * 3, rel=0.1)


def test_same_seed_same_readings_other_seed_other_readings(make_truth):
    def run(seed):
        imu = Bno055(Bno055Config(), np.random.default_rng(seed))
        return [imu.sample(make_truth(t_us=k * 10_000)) for k in range(20)]

    assert run(5) == run(5)
    assert run(5) != run(6)
    assert Bno055(Bno055Config(), np.random.default_rng(0)).period_us == 10_000
