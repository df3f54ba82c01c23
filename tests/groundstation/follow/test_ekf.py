"""The car EKF: filterpy's shapes, its Jacobian, the course's wrap, and tracking."""

import math
from dataclasses import replace

import numpy as np
import pytest

from groundstation.follow.ekf import N_STATES, CarEkf, _EkfState
from groundstation.follow.fusion import FusionStep, GnssObservation
from groundstation.follow.geodesy import GeodeticOrigin
from tests.groundstation.follow.helpers import PERFECT, fused_errors
from tools.car_sensors import SensorModel
from tools.tune_car_filter import make_case, rms

ORIGIN = GeodeticOrigin(55.8712, 12.864, 38.0)


def state(heading=0.3, bias=0.01, scale=1.02):
    x = np.array([[10.0], [-4.0], [heading], [bias], [scale]])
    return _EkfState(x, np.diag([0.5, 0.5, 1e-3, 1e-5, 1e-4]), True)


def test_propagation_keeps_filterpy_column_shapes_and_a_valid_covariance():
    ekf = CarEkf(origin=ORIGIN)
    st = state()
    for _ in range(50):
        st = ekf._propagate(st, FusionStep(0, 0.2, 12.0), FusionStep(10_000, 0.21, 12.1), 0.01)
    assert st.x.shape == (N_STATES, 1) and st.P.shape == (N_STATES, N_STATES)
    obs = GnssObservation(0, 12.0, -2.0, 12.0, 0.5, 0.2, 12.0)
    st = ekf._correct(st, obs)
    assert st.x.shape == (N_STATES, 1)
    assert np.allclose(st.P, st.P.T) and np.all(np.linalg.eigvalsh(st.P) > 0.0)


def test_jacobian_matches_numerical_differentiation():
    ekf = CarEkf(origin=ORIGIN)
    s0, s1, dt = FusionStep(0, 0.25, 14.0), FusionStep(10_000, 0.27, 14.5), 0.01
    base = state()
    ekf._propagate(base, s0, s1, dt)
    F = ekf._core.F
    numeric = np.zeros((N_STATES, N_STATES))
    for j in range(N_STATES):
        h = 1e-6
        plus, minus = base.x.copy(), base.x.copy()
        plus[j, 0] += h
        minus[j, 0] -= h
        xp = ekf._propagate(base._replace(x=plus), s0, s1, dt).x
        xm = ekf._propagate(base._replace(x=minus), s0, s1, dt).x
        numeric[:, j] = ((xp - xm) / (2 * h))[:, 0]
    assert F == pytest.approx(numeric, abs=1e-7)


def test_the_course_innovation_wraps_across_north():
    ekf = CarEkf(origin=ORIGIN)
    st = state(heading=math.radians(359.0))
    obs = GnssObservation(0, 10.0, -4.0, 20.0, math.radians(1.0), 0.0, 20.0)
    after = ekf._correct(st, obs)
    heading = math.degrees(float(after.x[2, 0]))
    assert 359.0 < heading < 361.0                    # towards 360 = 0, not back through 180


def test_perfect_sensors_and_learned_bias():
    sensors = replace(PERFECT, yaw_rate_bias_rad_s=math.radians(-2.5), wheel_scale_error=0.02)
    case = make_case(7, sensors)
    filt = CarEkf(gnss_latency_s=0.02, origin=case.origin)
    err, est = fused_errors(case, filt)
    assert rms(err) < 0.05
    assert math.degrees(est[-1].yaw_rate_bias_rad_s) == pytest.approx(-2.5, abs=0.02)


def test_real_sensors_beat_the_raw_fixes():
    case = make_case(8, SensorModel())
    err, _ = fused_errors(case, CarEkf(gnss_latency_s=0.02, origin=case.origin))
    assert rms(err) < 0.75 * math.sqrt(2) * 0.85
