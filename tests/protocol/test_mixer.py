"""Mixer and ESC map: KTH eq. 10, a saturating inverse that never asks for negative Omega^2."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.mixer import Mixer, actuation_for, allocation_matrix
from protocol.preset import SHIPPED, load_preset

ROTOR_PRESETS = [n for n in SHIPPED if load_preset(n).actuation == "rotors"]


def test_kth_allocation_is_eq_10():
    p = load_preset("kth")
    b, d, l = p.rotors.thrust_coeff, p.rotors.torque_coeff, p.rotors.arm_length_m
    expected = np.array([[b, b, b, b],
                         [-b * l, 0, b * l, 0],
                         [0, -b * l, 0, b * l],
                         [-d, d, -d, d]])
    np.testing.assert_allclose(allocation_matrix(p), expected, atol=1e-12)


def test_borgwarner_allocation_is_linkoping_eq_2_7():
    p = load_preset("borgwarner")
    ct, cq = p.rotors.thrust_coeff, p.rotors.torque_coeff
    dx = p.rotors.arm_length_m * np.sin(np.radians(45))
    expected = np.array([[ct] * 4,
                         [dx * ct, -dx * ct, -dx * ct, dx * ct],
                         [dx * ct, dx * ct, -dx * ct, -dx * ct],
                         [-cq, cq, -cq, cq]])
    np.testing.assert_allclose(allocation_matrix(p), expected, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("name", ROTOR_PRESETS)
def test_inverse_is_exact_inside_the_envelope(name):
    mixer = Mixer(load_preset(name))
    w = mixer.wrench(np.full(4, 0.5 * mixer.omega_sq_max) + np.array([1, -2, 3, -4]) * 1e3)
    omega_sq, saturated = mixer.allocate(w)
    assert not saturated
    # a component that is zero comes back as a few ulps of the thrust, not as zero
    np.testing.assert_allclose(mixer.wrench(omega_sq), w, rtol=1e-9,
                               atol=1e-12 * float(np.max(np.abs(w))))


wrenches = st.tuples(st.floats(-50, 200), st.floats(-20, 20), st.floats(-20, 20),
                     st.floats(-5, 5))


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(ROTOR_PRESETS), w=wrenches)
def test_no_rotor_is_ever_asked_below_zero_or_above_its_maximum(name, w):
    mixer = Mixer(load_preset(name))
    omega_sq, _ = mixer.allocate(np.array(w))
    assert omega_sq.min() >= 0.0
    assert omega_sq.max() <= mixer.omega_sq_max * (1 + 1e-12)


def test_yaw_is_given_up_before_thrust_and_roll():
    p = load_preset("kth")
    mixer = Mixer(p)
    weight = p.mass_kg * p.gravity_m_s2
    w = np.array([weight, 0.2, 0.0, 5.0])  # far more yaw torque than the rotors can give
    omega_sq, saturated = mixer.allocate(w)
    got = mixer.wrench(omega_sq)
    assert saturated
    assert got[0] == pytest.approx(weight, rel=1e-9)
    assert got[1] == pytest.approx(0.2, rel=1e-9)
    assert 0 < got[3] < 5.0


def test_thrust_beyond_the_maximum_keeps_the_attitude_torques():
    p = load_preset("kth")
    mixer = Mixer(p)
    w = np.array([100.0, 0.3, -0.2, 0.0])
    omega_sq, saturated = mixer.allocate(w)
    got = mixer.wrench(omega_sq)
    assert saturated and omega_sq.max() == pytest.approx(mixer.omega_sq_max)
    np.testing.assert_allclose(got[1:3], w[1:3], rtol=1e-9)
    assert got[0] < 100.0


@pytest.mark.parametrize("name", SHIPPED)
def test_esc_pulse_round_trip_and_clamp(name):
    act = actuation_for(load_preset(name))
    for pwm in ([1000] * 4, [1234, 1500, 1777, 2000]):
        cmd = act.command_from_pwm(pwm)
        assert act.pwm_from_command(cmd) == tuple(pwm)
    assert act.pwm_from_command(act.command_from_pwm(act.motors_off_pwm())) == tuple(
        act.motors_off_pwm().tolist())
    # out-of-range pulses are clamped by the ESC, not extrapolated
    np.testing.assert_allclose(act.command_from_pwm([500, 2500, 1000, 2000])[:2],
                               act.command_from_pwm([1000, 2000, 1000, 2000])[:2])


@pytest.mark.parametrize("name", SHIPPED)
def test_a_wrenchs_command_produces_it_and_its_pulses_are_the_ones_that_realise_it(name):
    act = actuation_for(load_preset(name))
    wrench = act.hover_wrench * [1.1, 1.0, 1.0, 1.0] + [0.0, 1e-3, -1e-3, 5e-4]
    cmd = act.command_from_wrench(wrench)
    np.testing.assert_allclose(act.wrench_from_command(cmd), wrench, rtol=1e-9, atol=1e-12)
    pwm, saturated = act.pwm_from_wrench(wrench)
    assert not saturated
    assert act.pwm_from_command(cmd) == tuple(pwm.tolist())


@pytest.mark.parametrize("name", SHIPPED)
def test_pulses_of_an_out_of_range_command_are_clamped_to_the_esc_range(name):
    act = actuation_for(load_preset(name))
    top = act.command_from_pwm([act.pwm_max_us] * 4)
    assert act.pwm_from_command(2.0 * top) == (act.pwm_max_us,) * 4
    assert act.pwm_from_command(act.command_from_pwm([act.pwm_min_us] * 4) - 2.0 * abs(top)) \
        == (act.pwm_min_us,) * 4


def test_wrench_preset_channels_carry_the_wrench():
    p = load_preset("ae353")
    act = actuation_for(p)
    pwm, saturated = act.pwm_from_wrench([p.wrench.fz_max_n / 2, 0.03, -0.015, 0.0])
    assert not saturated
    assert list(pwm) == [1500, 2000, 1250, 1500]
    np.testing.assert_allclose(act.command_from_pwm(pwm), [7.36, 0.03, -0.015, 0.0])
    _, saturated = act.pwm_from_wrench([20.0, 0.0, 0.0, 0.0])
    assert saturated
    assert list(act.motors_off_pwm()) == [1000, 1500, 1500, 1500]
