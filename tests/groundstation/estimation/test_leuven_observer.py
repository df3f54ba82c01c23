"""Leuven lqe observer: the case study's noise model, covariance consistency, angle wrapping."""

import math

import numpy as np
import pytest

from groundstation.control.discretise import zoh
from groundstation.control.linearise import hover_model
from groundstation.estimation.leuven_observer import (
    LEUVEN_R_V,
    LEUVEN_R_W,
    design_leuven_observer,
    output_matrix,
    wrench_per_v2,
)
from protocol.preset import load_preset
from protocol.state_vector import YAW, P, Q, R, W


@pytest.fixture(scope="module")
def leuven():
    params = load_preset("leuven")
    return params, hover_model(params)


def test_wrench_per_v2_reproduces_the_case_study_hover_and_b_matrix(leuven):
    params, model = leuven
    jac = wrench_per_v2(params)
    # Hover at v^2 = m g / (4 k cm) = 40.875 V^2 on every rotor (case study §2).
    assert jac @ np.full(4, 40.875) == pytest.approx([0.5 * 9.81, 0, 0, 0], abs=1e-9)
    # Its B_d rows for the rates and vertical speed (Ts = 0.05 s): 0.075, 0.005, 0.003 per V^2.
    _, bd = zoh(model.A, model.B, 0.05)
    per_v2 = bd @ jac
    assert np.sort(np.abs(per_v2[P])) == pytest.approx([0, 0, 0.075, 0.075], abs=1e-12)
    assert np.sort(np.abs(per_v2[Q])) == pytest.approx([0, 0, 0.075, 0.075], abs=1e-12)
    assert np.abs(per_v2[R]) == pytest.approx([0.005] * 4, rel=1e-9)
    assert per_v2[W] == pytest.approx([-0.003] * 4, rel=0.02)   # NED w is down; drag 1.2 %


def test_empirical_error_covariance_matches_the_design(leuven):
    # The case study's own noise model on the linear plant: a correct steady-state filter's
    # error covariance is (I - M C) P_prior.
    params, model = leuven
    obs = design_leuven_observer(model, params, x0=np.zeros(12))
    d = obs.design
    c = output_matrix()
    g = d.bd @ wrench_per_v2(params)
    rng = np.random.default_rng(5)
    x = np.zeros(12)
    errs = []
    for k in range(6000):
        y = c @ x + rng.multivariate_normal(np.zeros(6), LEUVEN_R_V)
        errs.append(obs.update(y, model.u_eq, k * 50_000) - x)
        x = d.ad @ x + g @ rng.multivariate_normal(np.zeros(4), LEUVEN_R_W)
    emp = np.cov(np.array(errs[500:]).T)
    theory = (np.eye(12) - d.gain @ c) @ d.p_prior
    assert np.sqrt(np.diag(emp)) == pytest.approx(np.sqrt(np.diag(theory)), rel=0.1)


def test_yaw_innovation_is_wrapped(leuven):
    params, model = leuven
    x0 = np.zeros(12)
    x0[YAW] = math.pi - 0.01
    obs = design_leuven_observer(model, params, x0=x0)
    y = np.array([0, 0, 0, 0, 0, -math.pi + 0.01])             # 0.02 rad away, not 6.26
    est = obs.update(y, model.u_eq, 0)
    assert abs(est[YAW] - x0[YAW]) < 0.02
