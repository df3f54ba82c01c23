"""The LQR loop broken at the roll-torque input: its margins as designed, with the drone's rate
filter, with the link's one-cycle delay, and with the motors' lag."""

import numpy as np
import pytest

from firmware_sim.estimation import RateFilter
from groundstation.control.loop_margins import (
    LoopConfig,
    broken_loop,
    butterworth_rates,
    loop_margins,
    phase_lag_deg,
)
from groundstation.control.lqr import design_lqr
from protocol.preset import load_preset

KTH = load_preset("kth")
FS = KTH.rates.control_hz
DT = 1.0 / FS


@pytest.fixture(scope="module")
def design():
    """The 12-state design (as the source reports make it): the motor lag is not in it."""
    return design_lqr(KTH, model_actuators=False)


@pytest.fixture(scope="module")
def lag_design():
    """The default design: the motors' 40 ms lag is in the model."""
    return design_lqr(KTH)


def test_the_ground_model_of_the_filter_is_the_firmware_filter():
    fw = RateFilter(10.0, FS)
    b, a = butterworth_rates(10.0, FS)
    np.testing.assert_allclose(b, fw.b)
    np.testing.assert_allclose(a, fw.a)
    assert phase_lag_deg(b, a, 4.0, FS) == pytest.approx(fw.phase_lag_deg(4.0), abs=1e-9)


def test_closing_the_broken_loop_gives_back_the_designed_closed_loop_poles(design):
    for channel in range(4):
        loop = broken_loop(design, channel)
        poles = np.linalg.eigvals(loop.A - loop.B @ loop.C)
        np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(design.poles),
                                   atol=1e-9)


def test_the_filter_costs_phase_margin_but_the_designed_loop_keeps_some(design):
    plain = loop_margins(broken_loop(design, 1))
    filt = butterworth_rates(10.0, FS)
    with_filter = loop_margins(broken_loop(design, 1, LoopConfig(rate_filter=filt)))
    linked = loop_margins(broken_loop(design, 1, LoopConfig(
        rate_filter=filt, delay_cycles=1, predictor_delay_s=DT)))
    assert 1.0 < plain.crossover_hz < 10.0
    assert 0.0 < with_filter.phase_margin_deg < plain.phase_margin_deg - 20.0
    assert 0.0 < linked.phase_margin_deg < plain.phase_margin_deg
    assert plain.closed_loop_stable and with_filter.closed_loop_stable and linked.closed_loop_stable


def test_closing_the_lag_design_on_its_own_plant_gives_its_poles_and_the_model_poles(
        lag_design):
    # plant = design model (motors 40 ms): closed loop = designed poles plus the ground
    # station's actuator-model error poles, exp(-dt / tau), which the gain cannot move
    tau = KTH.motors.time_constant_s
    loop = broken_loop(lag_design, 1, LoopConfig(motor_time_constant_s=tau))
    poles = np.linalg.eigvals(loop.A - loop.B @ loop.C)
    expected = np.concatenate([lag_design.poles, np.full(4, np.exp(-DT / tau))])
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(expected), atol=1e-6)


def test_modelling_the_motor_lag_buys_back_the_phase_margin_of_the_flown_loop(design,
                                                                             lag_design):
    tau = KTH.motors.time_constant_s

    def flown(d, cutoff_hz):
        cfg = LoopConfig(rate_filter=butterworth_rates(cutoff_hz, FS), delay_cycles=1,
                         predictor_delay_s=DT, motor_time_constant_s=tau)
        return loop_margins(broken_loop(d, 1, cfg))

    for cutoff in (10.0, 30.0):
        with_lag, without = flown(lag_design, cutoff), flown(design, cutoff)
        assert with_lag.closed_loop_stable
        assert with_lag.phase_margin_deg > without.phase_margin_deg + 20.0
    assert flown(lag_design, 30.0).phase_margin_deg > 25.0


def test_with_the_40_ms_motors_the_thesis_filter_destabilises_the_flown_loop_and_30_hz_does_not(
        design):
    tau = KTH.motors.time_constant_s

    def flown(cutoff_hz):
        cfg = LoopConfig(rate_filter=None if cutoff_hz is None
                         else butterworth_rates(cutoff_hz, FS),
                         delay_cycles=1, predictor_delay_s=DT, motor_time_constant_s=tau)
        return loop_margins(broken_loop(design, 1, cfg))

    truth, thesis, ours = flown(None), flown(10.0), flown(30.0)
    assert truth.closed_loop_stable and truth.phase_margin_deg > 5.0
    assert not thesis.closed_loop_stable and thesis.phase_margin_deg < 0.0
    assert ours.closed_loop_stable and 0.0 < ours.phase_margin_deg < truth.phase_margin_deg


def test_a_delay_without_a_predictor_is_refused():
    with pytest.raises(ValueError):
        LoopConfig(predictor_delay_s=0.01)
