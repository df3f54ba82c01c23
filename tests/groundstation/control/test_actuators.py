"""The laptop's model of what the motors produce, and the control loop that keeps it."""

import math

import numpy as np
import pytest

from groundstation.control.actuators import ActuatorModel
from groundstation.control.loop import ControlLoop
from groundstation.control.lqr import design_lqr
from groundstation.control.trajectory import Hold
from protocol.preset import load_preset

HOVER = np.array([9.81, 0.0, 0.0, 0.0])
STEP = np.array([10.81, 0.1, 0.0, 0.0])


def test_first_order_lag_with_a_one_cycle_link_delay():
    m = ActuatorModel(HOVER, tau_s=0.04, dt_s=0.01, delay_cycles=1)
    a = math.exp(-0.01 / 0.04)
    m.advance(STEP)                 # sent now: takes effect one cycle later
    np.testing.assert_allclose(m.applied, HOVER)
    np.testing.assert_allclose(m.in_effect(), STEP)
    m.advance(STEP)
    np.testing.assert_allclose(m.applied, a * HOVER + (1 - a) * STEP)


def test_without_a_delay_the_command_acts_at_once_and_no_lag_is_a_step():
    m = ActuatorModel(HOVER, tau_s=0.0, dt_s=0.01, delay_cycles=0)
    m.advance(STEP)
    np.testing.assert_allclose(m.applied, STEP)


def test_hold_flies_the_last_command_and_reset_clears_what_is_in_flight():
    m = ActuatorModel(HOVER, tau_s=0.04, dt_s=0.01, delay_cycles=1)
    m.advance(STEP)
    m.hold(30)
    np.testing.assert_allclose(m.applied, STEP, atol=1e-3)
    m.reset(np.zeros(4))
    np.testing.assert_allclose(m.applied, 0.0)
    np.testing.assert_allclose(m.in_effect(), 0.0)


def loop_for(delay):
    params = load_preset("kth")
    return ControlLoop(params, design_lqr(params), command_delay_cycles=delay)


@pytest.mark.parametrize("delay", [0, 1])
def test_the_control_loop_keeps_the_model_on_the_link_it_was_told(delay):
    loop = loop_for(delay)
    x = np.zeros(12)
    x[11] = -1.0                        # 1 m too low: it asks for more thrust
    sp = Hold(np.array([0.0, 0.0, -2.0])).sample(0.0)
    loop.step(x, sp, seq=0)
    sent = loop.controller.realised_wrench.copy()
    assert sent[0] > HOVER[0]
    # the thrust already produced lags by the link delay (and the motors' first-order lag)
    produced = loop.actuators.applied[0]
    hover = loop.controller.actuation.hover_wrench[0]
    if delay:
        assert produced == pytest.approx(hover)
    else:
        assert hover < produced < sent[0]


def test_lost_states_advance_the_motor_model_by_the_seq_gap():
    a, b = loop_for(1), loop_for(1)
    x = np.zeros(12)
    x[11] = -1.5
    sp = Hold(np.array([0.0, 0.0, -2.0])).sample(0.0)
    a.step(x, sp, seq=10)
    b.step(x, sp, seq=10)
    a.step(x, sp, seq=11)
    b.step(x, sp, seq=15)               # three states never arrived
    assert b.actuators.applied[0] > a.actuators.applied[0]


def test_the_loop_refuses_a_command_the_wire_cannot_carry():
    from protocol.errors import EncodeError

    loop = loop_for(0)
    sp = Hold(np.array([0.0, 0.0, -2.0])).sample(0.0)
    assert loop.step(np.zeros(12), sp, seq=1, command="arm").command == "arm"
    with pytest.raises(EncodeError):
        loop.step(np.zeros(12), sp, seq=2, command="launch")
