"""Latency compensation predicts the plant over the link delay far better than no prediction."""

import math

import numpy as np
import pytest

from firmware_sim.plant import Plant
from groundstation.control.linearise import hover_model
from groundstation.control.predictor import StatePredictor
from protocol.mixer import actuation_for
from protocol.preset import load_preset


@pytest.mark.parametrize("yaw_deg", [0.0, 70.0, -135.0])
def test_prediction_over_the_ack_payload_delay(yaw_deg):
    params = load_preset("leuven")  # no motor lag: the wrench applies at once, as modelled
    x0 = np.zeros(12)
    x0[:3] = (0.05, -0.04, math.radians(yaw_deg))
    x0[3:6] = (0.3, -0.2, 0.1)
    x0[6:9] = (1.0, -0.5, 0.2)
    x0[9:12] = (3.0, -1.0, -5.0)
    wrench = np.array([params.mass_kg * params.gravity_m_s2 * 1.05, 0.002, -0.001, 0.0005])
    plant = Plant(params, state12=x0, on_ground=False)
    plant.set_command(actuation_for(params).command_from_wrench(wrench))
    delay_s = 0.0106
    plant.advance_to(10_600)
    truth = plant.state12
    predicted, _ = StatePredictor(hover_model(params), delay_s).predict(x0, wrench)
    err_pred = np.abs(predicted - truth)
    err_none = np.abs(x0 - truth)
    for i in (0, 1, 6, 7, 9, 10, 11):
        assert err_pred[i] < 0.2 * err_none[i] + 1e-6, i
    # body rates also carry the gyroscopic p*r, q*r terms the hover model leaves out
    for i in (3, 4):
        assert err_pred[i] < 0.3 * err_none[i], i


def test_zero_delay_is_the_identity():
    x = np.arange(12.0) * 0.01
    pred = StatePredictor(hover_model(load_preset("kth")), 0.0)
    np.testing.assert_array_equal(pred.predict(x, np.zeros(4))[0], x)


def test_with_actuator_states_the_prediction_follows_the_motor_lag():
    # kth: 40 ms motors. Commanded 5 % more thrust while the motors still produce hover thrust:
    # over the delay the applied thrust rises towards the command, as the first-order lag says
    import math

    from groundstation.control.linearise import actuated_model
    params = load_preset("kth")
    model = actuated_model(params)
    hover = model.u_eq
    cmd = hover * np.array([1.05, 0, 0, 0])
    x0 = np.zeros(12)
    x0[11] = -5.0
    delay = 0.0106
    _, w = StatePredictor(model, delay).predict(x0, cmd, hover)
    frac = 1 - math.exp(-delay / params.motors.time_constant_s)
    assert w[0] == pytest.approx(hover[0] + frac * (cmd[0] - hover[0]), rel=1e-9)


@pytest.mark.parametrize("rate", ["250k", "1M", "2M"])
@pytest.mark.parametrize("fmt", ["binary", "ascii"])
def test_the_laptops_link_delay_agrees_with_the_emulated_radio(rate, fmt):
    # what the laptop computes from the shared configuration vs the emulator's datasheet timing
    from firmware_sim.radio import RadioConfig, write_time_us
    from groundstation.control.predictor import ack_payload_delay_s
    from protocol.state_sample import PACKET_LENGTHS
    params = load_preset("kth")
    pwm_len = {"binary": 11, "ascii": 15}[fmt]
    emulated_s = 0.01 + write_time_us(PACKET_LENGTHS[fmt][0], pwm_len,
                                      RadioConfig.for_rate(rate)) / 1e6
    assert ack_payload_delay_s(params, fmt, rate) == pytest.approx(emulated_s, abs=1e-4)
