"""Hover linearisation against a numerical Jacobian of the plant; LQR design checks."""

import numpy as np
import pytest
import scipy.linalg

from firmware_sim.plant import Plant
from groundstation.control.linearise import (
    controllability_rank,
    hover_model,
    observability_rank,
    output_matrix,
)
from groundstation.control.lqr import design_lqr
from protocol.mixer import actuation_for
from protocol.preset import SHIPPED, load_preset


def plant_rhs(params, x12, wrench):
    """The plant's rigid-body derivative with its actuators set to realise ``wrench``."""
    plant = Plant(params, state12=x12, on_ground=False)
    plant.x[12:] = actuation_for(params).command_from_wrench(wrench)
    plant.set_command(plant.x[12:])  # motors at their command: no lag terms
    return plant.derivative()[:12]


def numerical_jacobian(params, eps=1e-6):
    model = hover_model(params)
    x0 = np.zeros(12)
    x0[11] = -10.0
    u0 = model.u_eq
    a = np.zeros((12, 12))
    b = np.zeros((12, 4))
    for i in range(12):
        dx = np.zeros(12)
        dx[i] = eps
        a[:, i] = (plant_rhs(params, x0 + dx, u0) - plant_rhs(params, x0 - dx, u0)) / (2 * eps)
    for j in range(4):
        du = np.zeros(4)
        du[j] = eps * max(1.0, abs(u0[j]))
        b[:, j] = (plant_rhs(params, x0, u0 + du) - plant_rhs(params, x0, u0 - du)) / (2 * du[j])
    return a, b


@pytest.mark.parametrize("name", SHIPPED)
def test_analytic_hover_model_matches_the_plants_numerical_jacobian(name):
    params = load_preset(name)
    model = hover_model(params)
    a_num, b_num = numerical_jacobian(params)
    np.testing.assert_allclose(model.A, a_num, atol=1e-6)
    np.testing.assert_allclose(model.B, b_num, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("name", SHIPPED)
def test_hover_model_is_controllable_and_observable_from_position_and_yaw(name):
    model = hover_model(load_preset(name))
    assert controllability_rank(model) == 12
    assert observability_rank(model, output_matrix(("x", "y", "z", "yaw"))) == 12
    # attitude alone does not reveal position: an estimator needs position measurements
    assert observability_rank(model, output_matrix(("roll", "pitch", "yaw"))) < 12


@pytest.mark.parametrize("name", SHIPPED)
def test_discrete_lqr_is_stable_and_matches_scipy_dare(name):
    params = load_preset(name)
    design = design_lqr(params)
    assert np.abs(design.poles).max() < 1.0
    # independent reference: solve the DARE with scipy and form K = (R + B'PB)^-1 B'PA
    from control import c2d, ss
    n = design.model.n_states  # 16 with the actuator lag
    sysd = c2d(ss(design.model.A, design.model.B, np.eye(n), np.zeros((n, 4))), design.dt_s)
    a, b = np.asarray(sysd.A), np.asarray(sysd.B)
    p = scipy.linalg.solve_discrete_are(a, b, design.Q, design.R)
    k = np.linalg.solve(design.R + b.T @ p @ b, b.T @ p @ a)
    np.testing.assert_allclose(design.K, k, rtol=1e-6, atol=1e-9)


def test_discrete_gain_approaches_the_continuous_one_at_high_rate():
    params = load_preset("kth")
    k_c = design_lqr(params, discrete=False).K
    k_d = design_lqr(params, rate_hz=5000).K
    np.testing.assert_allclose(k_d, k_c, rtol=0.02, atol=1e-3)
    assert np.all(design_lqr(params, discrete=False).poles.real < 0)


def test_integral_design_adds_three_states_and_stays_stable():
    design = design_lqr(load_preset("leuven"), integral=True)
    assert design.K.shape == (4, 15) and design.K_int.shape == (4, 3)
    assert np.abs(design.poles).max() < 1.0
    # sitting too low (z > ref, NED) integrates a positive error; u = -K_int e_int must then
    # raise the thrust, so the fz/int-z gain is negative
    assert design.K_int[0, 2] < 0


def test_reference_input_gives_a_steady_state_at_the_reference():
    design = design_lqr(load_preset("kth"))
    from control import c2d, ss
    model = hover_model(load_preset("kth"))
    sysd = c2d(ss(model.A, model.B, np.eye(12), np.zeros((12, 4))), design.dt_s)
    a, b = np.asarray(sysd.A), np.asarray(sysd.B)
    r = np.array([1.0, -2.0, -3.0, 0.5])  # x, y, z, yaw
    x_ss, u_ss = design.Nx @ r, design.Nu @ r
    np.testing.assert_allclose(a @ x_ss + b @ u_ss, x_ss, atol=1e-12)
    np.testing.assert_allclose(output_matrix(("x", "y", "z", "yaw")) @ x_ss, r, atol=1e-12)


def test_presets_with_motor_lag_are_designed_with_it():
    kth = design_lqr(load_preset("kth"))
    assert kth.model.n_states == 16 and kth.K_act.shape == (4, 4)
    assert kth.model.actuator_tau_s == load_preset("kth").motors.time_constant_s
    assert design_lqr(load_preset("kth"), integral=True).K.shape == (4, 19)
    assert design_lqr(load_preset("leuven")).K_act is None  # no motor dynamics in the case study
    assert design_lqr(load_preset("kth"), model_actuators=False).K.shape == (4, 12)


def test_actuated_model_step_response_matches_the_plant():
    # a small thrust step through the 40 ms motors: the linear model's climb rate after 0.2 s
    # matches the compiled plant's to a few percent
    import control

    from groundstation.control.linearise import actuated_model
    params = load_preset("kth")
    model = actuated_model(params)
    dfz = 0.2
    sysd = control.c2d(control.ss(model.A, model.B, np.eye(16), np.zeros((16, 4))), 0.2)
    w_lin = (np.asarray(sysd.B) @ np.array([dfz, 0, 0, 0]))[8]
    x0 = np.zeros(12)
    x0[11] = -10.0
    plant = Plant(params, state12=x0, hovering=True)
    plant.set_command(actuation_for(params).command_from_wrench([params.weight_n + dfz, 0, 0, 0]))
    plant.advance_to(200_000)
    assert plant.x[8] == pytest.approx(w_lin, rel=0.03)


def test_negative_weights_are_rejected():
    from protocol.errors import ConfigError
    with pytest.raises(ConfigError, match="R weights"):
        design_lqr(load_preset("kth"), r_diag=[1, 1, 0, 1])
