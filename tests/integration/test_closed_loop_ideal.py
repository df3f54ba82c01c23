"""Closed-loop flights through the ideal link (bytes cross, no delay, no loss): hover recovery,
steps within the rotor limits, the ellipse, determinism, and the ascii format."""

import numpy as np
import pytest

from groundstation.sim.runner import ScenarioRun, SimOptions, run_scenario
from groundstation.sim.scenarios import build_scenario
from protocol.preset import load_preset


@pytest.mark.parametrize("name", ["kth", "leuven"])
@pytest.mark.parametrize("controller", ["lqr", "lqr-i"])
def test_hover_recovers_from_half_a_metre_and_ten_degrees_within_five_seconds(name, controller):
    r = run_scenario(load_preset(name), SimOptions("hover", duration_s=8.0,
                                                   controller=controller))
    assert r["settle_time_s"] is not None and r["settle_time_s"] <= 5.0
    assert r["final_pos_err_m"] < 0.05


@pytest.mark.parametrize("axis", ["x", "z"])
def test_two_metre_steps_stay_inside_the_rotor_limits(axis):
    params = load_preset("kth")
    scenario = build_scenario("step", params, step_axis=axis, duration_s=8.0)
    flight = ScenarioRun(params, scenario, SimOptions("step", step_axis=axis))
    rec = flight.run().arrays()
    omega = rec["cmd"]
    top = params.motors.omega_max_rad_s
    assert omega.min() >= 0.0 and omega.max() <= top + 1e-9
    assert rec["pwm"].min() >= 1000 and rec["pwm"].max() <= 2000
    summary = flight.metrics.summary(target_ned_m=scenario.target_ned_m,
                                      settle_from_s=scenario.settle_from_s,
                                      step_axis=scenario.step_axis, step_m=scenario.step_m)
    assert summary["final_pos_err_m"] < 0.05
    assert 0.0 <= summary["overshoot_pct"] < 10.0


def test_kth_ellipse_at_two_metres_per_second_tracks_within_0_3_m_rmse():
    r = run_scenario(load_preset("kth"), SimOptions("ellipse"))
    assert r["rmse_m"] < 0.3
    assert r["duration_s"] > 48.0  # two laps of the 20 m x 10 m track at 2 m/s
    assert r["final_pos_err_m"] < 0.1


def test_same_seed_same_flight_bit_for_bit():
    a = run_scenario(load_preset("kth"), SimOptions("hover", duration_s=3.0, seed=7))
    b = run_scenario(load_preset("kth"), SimOptions("hover", duration_s=3.0, seed=7))
    a.pop("sim_rtf"), b.pop("sim_rtf")
    assert a == b


def test_ascii_format_holds_altitude_without_x_y():
    # the thesis format carries no x, y: the loop still stabilises attitude and altitude
    r = run_scenario(load_preset("kth"), SimOptions("hover", duration_s=8.0, fmt="ascii"))
    final = np.array(r["final_state"]["pos_ned_m"])
    assert abs(final[2] + 2.0) < 0.15
