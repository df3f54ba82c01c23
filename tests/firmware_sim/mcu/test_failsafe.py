"""The pure arming/failsafe rules of PROTOCOL.md §3."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from firmware_sim.mcu.failsafe import ASCII_ARM_HOLD_US, LinkFailsafe
from protocol.errors import ConfigError
from protocol.pwm import PwmCommand

T = 500_000
HOVER = PwmCommand(seq=0, pwm_us=(1550,) * 4)
ARM = PwmCommand(seq=0, pwm_us=(1000,) * 4, command="arm")
ZEROS = PwmCommand(seq=None, pwm_us=(1000,) * 4)
RISE = PwmCommand(seq=None, pwm_us=(1100, 1000, 1000, 1000))


def test_each_valid_pwm_pushes_the_deadline_back():
    fs = LinkFailsafe(T, armed=True, now_us=0)
    assert fs.deadline_us == T
    fs.accept(HOVER, 120_000)
    assert fs.deadline_us == 120_000 + T
    assert not fs.expire(120_000 + T - 1)
    assert fs.motors_enabled


def test_armed_and_overdue_trips_once_and_latches():
    fs = LinkFailsafe(T, armed=True, now_us=0)
    assert fs.expire(T)
    assert fs.failsafe and not fs.armed and not fs.motors_enabled
    assert not fs.expire(T + 1)                       # already tripped: no second event
    assert not fs.accept(HOVER, T + 10)               # valid PWM again: motors stay off
    assert fs.failsafe
    assert fs.record.failsafe_at_us == [T]


def test_only_an_explicit_arm_clears_a_latched_failsafe():
    fs = LinkFailsafe(T, armed=True, now_us=0)
    fs.expire(T)
    fs.accept(PwmCommand(0, (1000,) * 4, "disarm"), T + 1)
    fs.accept(PwmCommand(0, (1000,) * 4, "kill"), T + 2)
    assert fs.failsafe and not fs.motors_enabled
    assert fs.accept(ARM, T + 3)
    assert not fs.failsafe and fs.armed
    assert fs.record.armed_at_us == [0, T + 3]


def test_a_disarmed_drone_never_fails_safe():
    fs = LinkFailsafe(T, armed=False, now_us=0)
    assert not fs.expire(10 * T)
    assert fs.record.failsafe_events == 0
    assert not fs.accept(HOVER, 10 * T)               # pulses without arming do nothing


def test_disarm_and_kill_stop_the_motors():
    for command in ("disarm", "kill"):
        fs = LinkFailsafe(T, armed=True, now_us=0)
        assert not fs.accept(PwmCommand(0, (1500,) * 4, command), 1)
        assert not fs.armed and not fs.failsafe
        assert fs.record.commands[command] == 1


def _hold_zeros(fs, t0, t1, step=10_000):
    for t in range(t0, t1 + 1, step):
        fs.accept(ZEROS, t)


def test_ascii_arms_on_a_rise_after_one_second_of_zeros():
    fs = LinkFailsafe(T, fmt="ascii", now_us=0)
    _hold_zeros(fs, 0, ASCII_ARM_HOLD_US)
    assert fs.accept(RISE, ASCII_ARM_HOLD_US + 10_000)
    assert fs.armed


def test_ascii_rise_after_a_short_zero_spell_does_not_arm_and_restarts_the_count():
    fs = LinkFailsafe(T, fmt="ascii", now_us=0)
    _hold_zeros(fs, 0, ASCII_ARM_HOLD_US - 20_000)
    assert not fs.accept(RISE, ASCII_ARM_HOLD_US - 10_000)
    _hold_zeros(fs, ASCII_ARM_HOLD_US, ASCII_ARM_HOLD_US + 500_000)
    assert not fs.accept(RISE, ASCII_ARM_HOLD_US + 510_000)   # only 0.5 s since the restart
    assert not fs.armed


def test_ascii_zero_spell_with_a_link_gap_does_not_count():
    fs = LinkFailsafe(T, fmt="ascii", now_us=0)
    _hold_zeros(fs, 0, 400_000)
    _hold_zeros(fs, 400_000 + T + 1, 1_200_000)           # a gap longer than the timeout
    assert not fs.accept(RISE, 1_210_000)


def test_ascii_failsafe_clears_by_the_same_rule():
    fs = LinkFailsafe(T, fmt="ascii", armed=True, now_us=0)
    fs.accept(PwmCommand(None, (1500,) * 4), 1)
    assert fs.expire(1 + T)
    t0 = 2 * T
    assert not fs.accept(PwmCommand(None, (1500,) * 4), t0)   # hover pulses: still latched
    _hold_zeros(fs, t0 + 10_000, t0 + 10_000 + ASCII_ARM_HOLD_US)
    assert fs.accept(RISE, t0 + 20_000 + ASCII_ARM_HOLD_US)
    assert not fs.failsafe


def test_configuration_is_checked():
    with pytest.raises(ConfigError):
        LinkFailsafe(0)
    with pytest.raises(ConfigError):
        LinkFailsafe(T, fmt="auth")


@given(st.lists(st.integers(1, 3 * T), min_size=1, max_size=40))
def test_without_arm_commands_a_tripped_failsafe_never_releases_the_motors(gaps):
    fs = LinkFailsafe(T, armed=True, now_us=0)
    t = 0
    tripped = False
    for gap in gaps:
        t += gap
        if t >= fs.deadline_us:
            tripped |= fs.expire(fs.deadline_us)
        enabled = fs.accept(HOVER, t)
        assert enabled == (not tripped)
    assert tripped == any(g >= T for g in gaps)
    assert fs.record.failsafe_events == (1 if tripped else 0)
