"""The drone MCU loop end to end: drone → air → ground MCU → serial → a fake laptop → back."""

import pytest

from firmware_sim.radio import RadioConfig, dead_link_write_time_us, write_time_us
from protocol.pwm import PwmCommand, PwmSigner, encode_pwm

from ..laptop import FakeLaptop
from .conftest import build, hover_pwm

KEY = bytes(range(1, 33))


def test_on_the_ground_disarmed_it_reports_every_cycle_with_the_armed_bit_clear():
    sched, v = build()
    esc = []
    v.drone.esc_output = lambda pwm: esc.append(tuple(pwm))
    lap = FakeLaptop(sched, v.host, pwm_us=(1700,) * 4, arm=False)
    sched.run_until(3_000_000)
    seqs = [s.seq for _, s in lap.states]
    assert len(seqs) >= 298
    assert all((b - a) & 0xFF == 1 for a, b in zip(seqs, seqs[1:], strict=False))
    t_ms = [s.t_ms for _, s in lap.states]
    assert all(b - a == 10 for a, b in zip(t_ms, t_ms[1:], strict=False))     # 100 Hz
    assert not any(s.armed or s.failsafe for _, s in lap.states)
    assert all(s.gnss_fix and s.estimator_ok for _, s in lap.states)
    assert lap.states[-1][1].vbat_v == pytest.approx(14.8)
    assert set(esc) == {(1000,) * 4}                      # pulses ignored while disarmed
    assert v.drone.stats()["failsafe_events"] == 0        # an idle drone never fails safe


def test_arm_command_arms_it_and_the_laptop_sees_the_armed_bit_and_the_motors_follow():
    sched, v = build()
    lap = FakeLaptop(sched, v.host, pwm_us=(1300,) * 4, arm=True)
    sched.run_until(500_000)
    armed = [s.armed for _, s in lap.states]
    first = armed.index(True)
    assert 1 <= first <= 4 and all(armed[first:])
    assert v.drone.esc_pwm_us == (1300,) * 4
    assert v.plant.cmd.min() > 0.0


def test_pwm_answers_the_previous_cycle():
    """Over a clean link each answer is exactly one cycle old (PROTOCOL.md §1, §3)."""
    sched, v = build(airborne=True)
    FakeLaptop(sched, v.host, pwm_us=hover_pwm(v))
    sched.run_until(2_000_000)
    ages = v.drone.pwm_age_cycles
    assert set(ages) == {1} and ages[1] >= 195


def test_a_dead_link_slows_the_loop_to_two_blocked_writes():
    sched, v = build()
    FakeLaptop(sched, v.host, arm=False)
    sched.run_until(500_000)
    v.air.cut(500_000)
    c0 = v.drone.cycles
    sched.run_until(1_500_000)
    cycles = v.drone.cycles - c0
    cfg = RadioConfig()
    blocked_us = (v.drone.config.compute_us + dead_link_write_time_us(17, cfg)
                  + dead_link_write_time_us(22, cfg))
    assert blocked_us == pytest.approx(60_611, abs=1)
    assert abs(cycles - 1e6 / blocked_us) <= 1            # ≈ 16 cycles instead of 100
    assert v.drone.overruns >= cycles - 1
    clean_us = write_time_us(17, 11, cfg) + write_time_us(22, 0, cfg)
    assert clean_us < 1_400                               # vs ~1.3 ms on a clean link


def test_authenticated_link_accepts_signed_payloads_only():
    sched, v = build(auth_key=KEY)
    lap = FakeLaptop(sched, v.host, pwm_us=(1250,) * 4, key=KEY)
    sched.run_until(1_000_000)
    assert v.drone.failsafe.armed and v.drone.esc_pwm_us == (1250,) * 4
    assert v.drone.decoder.valid >= 95 and sum(v.drone.decoder.rejected.values()) == 0
    assert lap.sent >= 96

    sched, v = build(auth_key=KEY)                        # a stranger without the key
    FakeLaptop(sched, v.host, pwm_us=(2000,) * 4)
    sched.run_until(1_000_000)
    assert not v.drone.failsafe.armed and v.drone.esc_pwm_us == (1000,) * 4
    assert v.drone.decoder.valid == 0 and v.drone.decoder.rejected["unauthenticated"] >= 95


def test_ascii_drone_arms_on_a_rise_after_a_second_of_zeros():
    sched, v = build(fmt="ascii")
    lap = FakeLaptop(sched, v.host, fmt="ascii", pwm_us=(1000,) * 4)
    sched.run_until(1_200_000)
    assert not v.drone.failsafe.armed
    lap.pwm_us = (1400,) * 4
    sched.run_until(1_300_000)
    assert v.drone.failsafe.armed and v.drone.esc_pwm_us == (1400,) * 4
    assert lap.states[-1][1].seq is None                  # ascii carries no seq or flags


def test_ascii_rise_too_early_does_not_arm():
    sched, v = build(fmt="ascii")
    lap = FakeLaptop(sched, v.host, fmt="ascii", pwm_us=(1000,) * 4)
    sched.run_until(600_000)
    lap.pwm_us = (1400,) * 4
    sched.run_until(2_000_000)
    assert not v.drone.failsafe.armed and v.drone.esc_pwm_us == (1000,) * 4


def test_garbage_in_ack_payloads_is_counted_not_obeyed():
    sched, v = build(airborne=True)
    FakeLaptop(sched, v.host, pwm_us=hover_pwm(v))
    sched.run_until(200_000)
    # a stranger's payloads, straight into the ground chip (as if the ground MCU queued them)
    for bad in (b"junk", encode_pwm(PwmCommand(None, (999,) * 4), "ascii"),
                PwmSigner(KEY).sign(PwmCommand(1, (2000,) * 4))):
        v.ground.slot.offer(bad)
        sched.run_until(sched.now_us() + 10_000)
    rejected = v.drone.decoder.rejected
    assert rejected["length"] == 3 and v.drone.failsafe.motors_enabled
    assert max(v.drone.esc_pwm_us) < 2000
