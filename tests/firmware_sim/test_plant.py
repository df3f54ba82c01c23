"""The plant against closed-form physics and an independent numpy implementation."""

import dataclasses
import math

import numpy as np
import pytest

from firmware_sim.plant import Plant
from firmware_sim.plant.reference_numpy import NumpyPlant
from protocol.preset import SHIPPED, load_preset

G = 9.81


def drag_free(name):
    p = load_preset(name)
    return dataclasses.replace(p, drag_linear_n_s_m=(0.0, 0.0, 0.0), drag_quadratic_n_s2_m2=0.0)


def airborne(z=-100.0):
    x = np.zeros(12)
    x[11] = z
    return x


@pytest.mark.parametrize("name", SHIPPED)
def test_free_fall_with_motors_off_is_g_t2_over_2(name):
    params = drag_free(name)
    plant = Plant(params, state12=airborne(-100.0))
    plant.motors_off()
    plant.advance_to(2_000_000)
    fallen = plant.x[11] + 100.0
    expected = 0.5 * params.gravity_m_s2 * 2.0**2
    assert fallen == pytest.approx(expected, rel=1e-6)
    assert plant.x[8] == pytest.approx(params.gravity_m_s2 * 2.0, rel=1e-6)


@pytest.mark.parametrize("name", SHIPPED)
def test_hover_command_holds_still_and_its_thrust_is_m_g(name):
    params = load_preset(name)
    plant = Plant(params, state12=airborne(-5.0), hovering=True)
    assert plant.wrench()[0] == pytest.approx(params.mass_kg * params.gravity_m_s2, rel=1e-12)
    plant.advance_to(5_000_000)
    assert np.abs(plant.x[:12] - airborne(-5.0)).max() < 1e-9


def test_terminal_velocity_with_quadratic_drag():
    p = load_preset("kth")
    p = dataclasses.replace(p, drag_linear_n_s_m=(0.0, 0.0, 0.0))
    plant = Plant(p, state12=airborne(-5000.0))
    plant.motors_off()
    plant.advance_to(60_000_000)
    v_terminal = math.sqrt(p.mass_kg * p.gravity_m_s2 / p.drag_quadratic_n_s2_m2)
    assert plant.x[8] == pytest.approx(v_terminal, rel=1e-6)


def test_motor_lag_is_first_order():
    p = load_preset("kth")
    plant = Plant(p, state12=airborne(-100.0))
    plant.set_command([1000.0] * 4)
    tau = p.motors.time_constant_s
    plant.advance_to(int(tau * 1e6))
    assert plant.x[12] == pytest.approx(1000.0 * (1 - math.exp(-1)), rel=1e-6)


@pytest.mark.parametrize("name", ["kth", "leuven", "borgwarner", "ae353"])
def test_compiled_kernel_matches_the_numpy_reference(name):
    params = load_preset(name)
    rng = np.random.default_rng(3)
    x0 = airborne(-50.0)
    x0[:9] = rng.normal(0, 0.2, 9)
    fast = Plant(params, state12=x0, hovering=True, on_ground=False)
    slow = NumpyPlant(params, x0, hover_command=fast.cmd.copy())
    fast.set_disturbance(force_ned_n=(0.3, -0.2, 0.1), moment_frd_nm=(0.01, 0.0, -0.02))
    slow.force_ned[:] = (0.3, -0.2, 0.1)
    slow.moment_frd[:] = (0.01, 0.0, -0.02)
    for k in range(50):
        cmd = fast.cmd * (1 + rng.normal(0, 0.05, 4)) if k % 10 == 0 else fast.cmd
        fast.set_command(cmd)
        slow.cmd = cmd.copy()
        fast.advance_to((k + 1) * 10_000)
        for _ in range(10):
            slow.step()
    np.testing.assert_allclose(fast.x, slow.x, rtol=1e-9, atol=1e-9)


def test_faster_ccw_rotors_yaw_the_body_positive():
    p = load_preset("kth")  # rotors 2 and 4 are ccw (eq. 10: +d)
    plant = Plant(p, state12=airborne(-50.0), hovering=True)
    cmd = plant.cmd.copy()
    cmd[[1, 3]] *= 1.02
    cmd[[0, 2]] *= 0.98
    plant.set_command(cmd)
    plant.advance_to(500_000)
    assert plant.x[5] > 0.05 and abs(plant.x[3]) < 1e-9 and abs(plant.x[4]) < 1e-9


def test_payload_pickup_makes_the_hover_command_sink():
    p = drag_free("leuven")
    plant = Plant(p, state12=airborne(-10.0), hovering=True)
    plant.schedule_payload(1_000_000, 0.1)
    plant.advance_to(3_000_000)
    # after pickup the same thrust accelerates the heavier body down at g * dm / (m + dm)
    a = p.gravity_m_s2 * 0.1 / 0.6
    assert plant.mass_kg == pytest.approx(0.6)
    assert plant.x[8] == pytest.approx(a * 2.0, rel=1e-6)
    assert plant.x[11] == pytest.approx(-10.0 + 0.5 * a * 2.0**2, rel=1e-6)


def test_resting_on_the_ground_until_thrust_exceeds_weight():
    p = load_preset("kth")
    plant = Plant(p)  # at the origin: on the ground
    assert plant.on_ground
    plant.motors_off()
    plant.advance_to(1_000_000)
    assert plant.x[11] == 0.0 and plant.on_ground
    truth = plant.truth()
    np.testing.assert_allclose(truth.specific_force_frd_m_s2, [0, 0, -p.gravity_m_s2])
    plant.set_command(plant.hover_command() * 1.1)
    plant.advance_to(3_000_000)
    assert not plant.on_ground and plant.x[11] < -0.5


def test_landing_records_the_touchdown_speed():
    p = drag_free("kth")
    plant = Plant(p, state12=airborne(-1.0))
    plant.motors_off()
    plant.advance_to(2_000_000)
    assert plant.on_ground and plant.touchdowns == 1
    assert plant.last_touchdown_speed_m_s == pytest.approx(math.sqrt(2 * p.gravity_m_s2), rel=2e-2)


def test_truth_accelerometer_reads_minus_g_in_hover_and_zero_in_free_fall():
    p = drag_free("kth")
    plant = Plant(p, state12=airborne(-10.0), hovering=True)
    truth = plant.truth()
    np.testing.assert_allclose(truth.specific_force_frd_m_s2, [0, 0, -p.gravity_m_s2], atol=1e-9)
    np.testing.assert_allclose(truth.accel_ned_m_s2, 0.0, atol=1e-9)
    plant.motors_off()
    plant.advance_to(plant.t_us + 1_000_000)
    truth = plant.truth()
    np.testing.assert_allclose(truth.specific_force_frd_m_s2, 0.0, atol=1e-9)
    np.testing.assert_allclose(truth.accel_ned_m_s2, [0, 0, p.gravity_m_s2], atol=1e-9)


def test_advance_only_moves_on_the_step_grid():
    plant = Plant(load_preset("kth"), state12=airborne(-5.0), hovering=True)
    plant.advance_to(2_500)
    assert plant.t_us == 2_000
    plant.advance_to(2_999)
    assert plant.t_us == 2_000
    plant.advance_to(3_000)
    assert plant.t_us == 3_000
