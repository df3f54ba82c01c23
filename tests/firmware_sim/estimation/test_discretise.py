"""Discretisations against closed forms and scipy's cont2discrete."""

import numpy as np
import pytest
from scipy.signal import cont2discrete

from firmware_sim.estimation.discretise import backward_euler, van_loan_q, zoh
from firmware_sim.estimation.kf_designs import bias_model, double_integrator, thesis_q

T = 0.01


def test_zoh_of_the_double_integrator_is_the_textbook_one():
    a, b = double_integrator(1)
    f, bd = zoh(a, b, T)
    assert f == pytest.approx(np.array([[1, T], [0, 1]]))
    assert bd == pytest.approx(np.array([[T * T / 2], [T]]))


def test_zoh_agrees_with_scipy_cont2discrete():
    a, b, _ = bias_model()
    f, bd = zoh(a, b, T)
    fd, bdd, *_ = cont2discrete((a, b, np.eye(9), np.zeros((9, 3))), T, method="zoh")
    assert f == pytest.approx(fd, abs=1e-14) and bd == pytest.approx(bdd, abs=1e-14)


def test_backward_euler_is_thesis_eq19_with_t_squared_on_position():
    a, b = double_integrator()
    f, bd = backward_euler(a, b, T)
    assert f == pytest.approx(np.block([[np.eye(3), T * np.eye(3)], [np.zeros((3, 3)),
                                                                    np.eye(3)]]))
    assert bd == pytest.approx(np.vstack([T * T * np.eye(3), T * np.eye(3)]))


def test_van_loan_matches_the_closed_form_white_acceleration_q():
    a, b = double_integrator(1)
    q = van_loan_q(a, b, np.array([[2.5]]), T)
    assert q == pytest.approx(2.5 * np.array([[T ** 3 / 3, T ** 2 / 2], [T ** 2 / 2, T]]),
                              rel=1e-9)


def test_van_loan_bias_model_matches_a_fine_riemann_sum():
    a, b, g = bias_model()
    qc = np.diag([1e-3] * 3 + [4e-4] * 3)
    q = van_loan_q(a, g, qc, T)
    from scipy.linalg import expm
    taus = (np.arange(4000) + 0.5) * T / 4000
    ref = sum(expm(a * s) @ g @ qc @ g.T @ expm(a * s).T for s in taus) * T / 4000
    assert q == pytest.approx(ref, rel=1e-5, abs=1e-16)


def test_thesis_q_is_eq27():
    q = thesis_q(0.02, 0.03 / 1.96, 0.1, 0.3)
    assert np.diag(q) == pytest.approx([2.34e-4 * 0.1 * 4e-4] * 3 + [2.34e-4 * 0.3 * 0.02] * 3,
                                       rel=2e-3)   # the thesis rounds 2.343e-4
