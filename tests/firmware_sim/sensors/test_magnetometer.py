"""Magnetic heading, declination, and the KTH thesis's initial-frame alignment (eq. 13-14)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_sim.sensors.magnetometer import (
    Magnetometer,
    MagnetometerConfig,
    kth_eq13_angle_deg,
    kth_eq14_matrix,
    rot_nwu_to_initial_frd,
    tilt_compensated_heading_deg,
    true_yaw_rad,
)
from protocol.frames import wrap_pi


def test_true_yaw_adds_the_east_positive_declination():
    assert true_yaw_rad(23.0, 7.0) == pytest.approx(math.radians(30.0))
    assert true_yaw_rad(355.0, 7.0) == pytest.approx(math.radians(2.0))


@settings(max_examples=50, deadline=None)
@given(roll=st.floats(-1.2, 1.2), pitch=st.floats(-1.2, 1.2), yaw=st.floats(-3.1, 3.1))
def test_tilt_compensated_heading_recovers_magnetic_heading(roll, pitch, yaw):
    from tests.firmware_sim.sensors.conftest import truth_at

    cfg = MagnetometerConfig(noise_ut=0.0, declination_deg=7.0)
    mag = Magnetometer(cfg, np.random.default_rng(0))
    r = mag.sample(truth_at(euler=(roll, pitch, yaw)))
    heading = tilt_compensated_heading_deg(r.field_frd_ut, roll, pitch)
    assert wrap_pi(true_yaw_rad(heading, 7.0) - yaw) == pytest.approx(0.0, abs=1e-9)


def test_thesis_eq14_is_not_a_rotation_but_the_correct_map_is():
    for theta in (0.0, 30.0, 45.0, 97.0):
        m = kth_eq14_matrix(theta)
        assert np.linalg.det(m) == pytest.approx(math.cos(math.radians(2 * theta)))
        good = rot_nwu_to_initial_frd(math.radians(theta))
        assert good @ good.T == pytest.approx(np.eye(3))
        assert np.linalg.det(good) == pytest.approx(1.0)
    # Only at theta = 0 do the two agree.
    assert kth_eq14_matrix(0.0) == pytest.approx(rot_nwu_to_initial_frd(0.0))


def test_correct_map_puts_a_point_north_on_the_left_when_facing_east():
    # Facing east (yaw 90 deg), a point due north (NWU (1, 0, 0)) is to the left: FRD -y.
    assert rot_nwu_to_initial_frd(math.pi / 2) @ [1, 0, 0] == pytest.approx([0, -1, 0])
    # The thesis's eq. 13 + 14 for the same case (magnetic heading 90, no declination).
    theta = kth_eq13_angle_deg(90.0, 0.0)
    assert kth_eq14_matrix(theta) @ [1, 0, 0] == pytest.approx([-1, 0, 0])   # "behind"
