"""AE353 mocap observer: the marker Jacobian against the course report, gain, convergence."""

import math

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from firmware_sim.plant.truth import RigidBodyTruth
from firmware_sim.sensors.mocap import AE353_MARKERS_FRD_M as SENSOR_MARKERS
from firmware_sim.sensors.mocap import Mocap, MocapConfig
from groundstation.control.linearise import hover_model
from groundstation.estimation.mocap_observer import (
    AE353_MARKERS_FRD_M,
    design_mocap_observer,
    marker_jacobian,
    marker_measurement,
)
from protocol.preset import load_preset
from protocol.state_vector import ATTITUDE, POS_NED, RATES, VEL_BODY

# The AE353 report's C (§III.B), columns in its order px py pz vx vy vz phi theta psi wx wy wz.
AE353_C = np.zeros((12, 12))
for i in range(4):
    AE353_C[3 * i:3 * i + 3, 0:3] = np.eye(3)
AE353_C[:, 6:9] = [
    [0, 0.046875, 0], [-0.046875, 0, 0.25], [0, -0.25, 0],
    [0, 0.046875, -0.25], [-0.046875, 0, 0], [0.25, 0, 0],
    [0, 0.046875, 0], [-0.046875, 0, -0.25], [0, 0.25, 0],
    [0, 0.046875, 0.25], [-0.046875, 0, 0], [-0.25, 0, 0],
]


@pytest.fixture(scope="module")
def model():
    return hover_model(load_preset("ae353"))


def test_ground_station_and_sensor_agree_on_the_marker_geometry():
    assert AE353_MARKERS_FRD_M == SENSOR_MARKERS


def test_marker_jacobian_is_the_course_reports_c_in_our_frames_and_order(model):
    ours = marker_jacobian(model.x_eq, AE353_MARKERS_FRD_M)
    t = np.diag([1.0, -1.0, -1.0])                   # z-up <-> NED/FRD, on rows and angles
    rows = np.kron(np.eye(4), t)
    assert ours[:, POS_NED] == pytest.approx(rows @ AE353_C[:, 0:3] @ t)
    assert ours[:, ATTITUDE] == pytest.approx(rows @ AE353_C[:, 6:9] @ t, abs=1e-8)
    assert ours[:, VEL_BODY] == pytest.approx(0.0) and ours[:, RATES] == pytest.approx(0.0)


def test_gain_is_dlqe_consistent_and_stable(model):
    d = design_mocap_observer(model, 0.01).design
    assert d.predictor_gain == pytest.approx(d.ad @ d.gain, abs=1e-9)
    assert np.max(np.abs(d.poles)) < 1.0


def test_steady_state_gain_equals_a_converged_filterpy_kalman_filter(model):
    obs = design_mocap_observer(model, 0.01)
    d = obs.design
    c = marker_jacobian(model.x_eq, AE353_MARKERS_FRD_M)
    kf = KalmanFilter(dim_x=12, dim_z=12)
    kf.F, kf.H, kf.R = d.ad, c, np.eye(12) * 1e-4
    kf.Q = d.bd @ np.diag(np.square((0.5, 3e-3, 3e-3, 3e-3))) @ d.bd.T
    kf.P = np.eye(12)
    for _ in range(3000):
        kf.predict()
        kf.update(np.zeros((12, 1)))
    assert kf.K == pytest.approx(d.gain, abs=1e-6)


def simulate(obs, model, x0, n, rng, *, rotate=True):
    """Linear hover plant, hover input, markers from the firmware's Mocap sensor."""
    from groundstation.control.discretise import zoh

    ad, _ = zoh(model.A, model.B, 0.01)
    mocap = Mocap(MocapConfig(rotate_markers=rotate), rng)
    x, errs = np.asarray(x0, float), []
    for k in range(n):
        truth = RigidBodyTruth(k * 10_000, x[ATTITUDE], x[RATES], x[VEL_BODY], x[POS_NED],
                               np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(4), False, 0.5)
        est = obs.update(mocap.sample(truth).flat(), model.u_eq, k * 10_000)
        errs.append(est - x)
        x = ad @ x
    return np.array(errs)


def test_observer_converges_from_a_wrong_start_and_beats_the_marker_noise(model):
    obs = design_mocap_observer(model, 0.01)
    x0 = np.zeros(12)
    x0[POS_NED] = (0.4, -0.3, -1.0)
    x0[ATTITUDE] = (0.05, -0.04, 0.3)
    x0[VEL_BODY] = (0.2, 0.0, -0.1)
    errs = simulate(obs, model, x0, 800, np.random.default_rng(2))
    settled = errs[400:]
    rms = np.sqrt(np.mean(settled ** 2, axis=0))
    # A 4-marker centroid alone would be 0.01 / 2 m per axis; the observer does better.
    assert np.max(rms[POS_NED]) < 0.004
    assert np.max(rms[ATTITUDE]) < math.radians(1.0)
    assert np.max(rms[VEL_BODY]) < 0.05


def test_the_course_simulators_unrotated_markers_hide_the_attitude(model):
    # A body held tilted: rotated markers reveal the tilt, the course's unrotated ones do not.
    tilt = np.zeros(12)
    tilt[ATTITUDE] = (0.1, 0.0, 0.0)
    for rotate, expect_roll in ((True, 0.1), (False, 0.0)):
        obs = design_mocap_observer(model, 0.01, x0=tilt * 0)
        mocap = Mocap(MocapConfig(sigma_m=0.0, rotate_markers=rotate), np.random.default_rng(0))
        truth = RigidBodyTruth(0, tilt[ATTITUDE], np.zeros(3), np.zeros(3), np.zeros(3),
                               np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(4), False, 0.5)
        y = mocap.sample(truth).flat()
        est = obs.update(y, model.u_eq, 0)
        for _ in range(200):
            est = obs.update(y, model.u_eq, obs._last_us + 10_000)
        assert est[0] == pytest.approx(expect_roll, abs=0.02)


def test_a_gap_is_bridged_by_several_predictions(model):
    obs = design_mocap_observer(model, 0.01)
    y = marker_measurement(model.x_eq, AE353_MARKERS_FRD_M)
    obs.update(y, model.u_eq, 0)
    obs.update(y, model.u_eq, 40_000)
    assert obs.steps_missed == 3
