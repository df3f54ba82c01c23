"""Motion capture: AE353 marker geometry in FRD, rotation with the body, the unrotated flag."""

import math

import numpy as np
import pytest

from firmware_sim.sensors.mocap import AE353_MARKERS_FRD_M, Mocap, MocapConfig, marker_positions_ned

# The AE353 report's C (its §III.B): rows m1x..m4z; columns (its state order) of the attitude
# phi, theta, psi, in its z-up frames.  Entries as printed.
AE353_C_ATTITUDE = np.array([
    [0, 0.046875, 0], [-0.046875, 0, 0.25], [0, -0.25, 0],
    [0, 0.046875, -0.25], [-0.046875, 0, 0], [0.25, 0, 0],
    [0, 0.046875, 0], [-0.046875, 0, -0.25], [0, 0.25, 0],
    [0, 0.046875, 0.25], [-0.046875, 0, 0], [-0.25, 0, 0],
])


def test_frd_markers_are_the_course_markers_with_y_and_z_flipped():
    assert AE353_MARKERS_FRD_M == ((0.25, 0.0, -0.046875), (0.0, -0.25, -0.046875),
                                   (-0.25, 0.0, -0.046875), (0.0, 0.25, -0.046875))


def test_marker_jacobian_matches_the_course_report_after_the_frame_change():
    # Numerical d(marker)/d(roll, pitch, yaw) at hover in NED/FRD ...
    h = 1e-6
    jac = np.zeros((12, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        up = marker_positions_ned((0, 0, 0), e, AE353_MARKERS_FRD_M).ravel()
        dn = marker_positions_ned((0, 0, 0), -e, AE353_MARKERS_FRD_M).ravel()
        jac[:, k] = (up - dn) / (2 * h)
    # ... equals the report's z-up C mapped through T = diag(1, -1, -1) on both the marker
    # coordinates and the angles (roll about x keeps its sign; pitch and yaw flip).
    t = np.diag([1.0, -1.0, -1.0])
    expected = np.kron(np.eye(4), t) @ AE353_C_ATTITUDE @ t
    assert jac == pytest.approx(expected, abs=1e-8)


def test_markers_turn_with_the_body_unless_the_course_flag_is_set(make_truth):
    truth = make_truth(pos=(1.0, 2.0, -3.0), euler=(0.0, 0.0, math.pi / 2))
    ideal = MocapConfig(sigma_m=0.0)
    turned = Mocap(ideal, np.random.default_rng(0)).sample(truth)
    # Yawed 90 deg right: the nose marker (+x body) points east.
    assert turned.markers_ned_m[0] == pytest.approx((1.0, 2.25, -3.046875))
    from dataclasses import replace
    fixed = Mocap(replace(ideal, rotate_markers=False), np.random.default_rng(0)).sample(truth)
    assert fixed.markers_ned_m[0] == pytest.approx((1.25, 2.0, -3.046875))


def test_noise_is_gaussian_with_the_configured_sigma(make_truth):
    mocap = Mocap(MocapConfig(), np.random.default_rng(1))
    truth = make_truth(pos=(0.5, -0.5, -1.0))
    exact = marker_positions_ned(truth.pos_ned_m, truth.euler_rad, AE353_MARKERS_FRD_M).ravel()
    errs = np.array([mocap.sample(truth).flat() - exact for _ in range(2000)])
    assert np.std(errs) == pytest.approx(0.01, rel=0.05)
    assert abs(np.mean(errs)) < 0.001
    assert mocap.period_us == 10_000
