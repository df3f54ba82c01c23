"""The failsafe's timing guarantee, its latch, and what loss trips it (PROTOCOL.md §3)."""

import numpy as np
import pytest

from ..laptop import FakeLaptop
from .conftest import build, hover_pwm

TIMEOUT_US = 500_000
PERIOD_US = 10_000


def _cut_and_measure(seed: int, *, loss: str = "iid:p=0.05", fmt: str = "binary",
                     data_rate: str = "1M") -> tuple[int, int]:
    """Fly armed, cut the link at a seeded instant; return (t_cut, motors at 1000 µs since)."""
    sched, v = build(airborne=True, seed=seed, loss=loss, fmt=fmt, data_rate=data_rate)
    FakeLaptop(sched, v.host, fmt=fmt, pwm_us=hover_pwm(v))
    pulses = []
    esc = v.drone.esc_output
    v.drone.esc_output = lambda pwm: (pulses.append((sched.now_us(), tuple(pwm))), esc(pwm))
    t_cut = int(np.random.default_rng([seed, 7]).integers(300_000, 400_000))
    v.air.cut(t_cut)
    sched.run_until(t_cut + TIMEOUT_US + 3 * PERIOD_US)
    off = [t for t, pwm in pulses if pwm == (1000,) * 4]
    assert off and all(pwm == (1000,) * 4 for t, pwm in pulses if t >= off[0])
    assert v.drone.motors_off_at_us == off[:1]
    assert v.drone.stats()["failsafe_at_s"] == [off[0] / 1e6]
    return t_cut, off[0]


def test_motors_off_by_cut_plus_timeout_plus_one_period_in_100_seeded_runs():
    margins = []
    for seed in range(100):
        t_cut, t_off = _cut_and_measure(seed)
        margins.append(t_cut + TIMEOUT_US + PERIOD_US - t_off)
        assert t_off >= t_cut + TIMEOUT_US - 4 * PERIOD_US    # not spuriously early either
    assert min(margins) > 0
    print(f"worst margin {min(margins)} µs, best {max(margins)} µs")


@pytest.mark.parametrize("fmt, data_rate", [("ascii", "1M"), ("binary", "250k"),
                                            ("binary", "2M")])
def test_the_guarantee_holds_for_other_formats_and_rates(fmt, data_rate):
    for seed in range(10):
        t_cut, t_off = _cut_and_measure(seed, fmt=fmt, data_rate=data_rate)
        assert t_off <= t_cut + TIMEOUT_US + PERIOD_US


def test_a_loop_check_alone_would_miss_the_deadline():
    """Counterfactual: the loop itself is blocked ~60 ms per iteration on a dead link, so a
    check only at the top of the loop could act up to that late; the watchdog does not wait."""
    sched, v = build(airborne=True)
    FakeLaptop(sched, v.host, pwm_us=hover_pwm(v))
    starts = []
    loop_sample = v.drone._sample
    v.drone._sample = lambda now: (starts.append(now), loop_sample(now))[1]
    v.air.cut(300_000)
    sched.run_until(900_000)
    t_off = v.drone.motors_off_at_us[0]
    first_loop_check_after = min(t for t in starts if t >= v.drone.failsafe.deadline_us)
    assert first_loop_check_after - v.drone.failsafe.deadline_us > PERIOD_US
    assert t_off == v.drone.failsafe.deadline_us


def test_re_arming_after_a_failsafe_needs_an_explicit_arm():
    sched, v = build(airborne=True)
    lap = FakeLaptop(sched, v.host, pwm_us=hover_pwm(v), arm=False)
    v.air.cut(200_000)
    v.air.restore(900_000)
    sched.run_until(2_000_000)
    assert v.drone.failsafe.failsafe and v.drone.esc_pwm_us == (1000,) * 4
    assert lap.states[-1][1].failsafe and not lap.states[-1][1].armed
    valid_before = v.drone.decoder.valid
    assert valid_before > 100                       # the link is back and PWM is valid...
    lap.arm_next()
    sched.run_until(2_100_000)
    assert v.drone.failsafe.motors_enabled          # ...but only the arm command releases it
    assert v.drone.esc_pwm_us == hover_pwm(v)
    assert not lap.states[-1][1].failsafe and lap.states[-1][1].armed


def test_300_ms_of_total_loss_does_not_trip_a_half_second_failsafe():
    for seed in range(10):
        sched, v = build(airborne=True, seed=seed, loss="iid:p=0.02")
        FakeLaptop(sched, v.host, pwm_us=hover_pwm(v))
        t_cut = 400_000 + 1_000 * seed
        v.air.cut(t_cut)
        v.air.restore(t_cut + 300_000)
        sched.run_until(2_000_000)
        st = v.drone.stats()
        assert st["failsafe_events"] == 0 and v.drone.failsafe.motors_enabled
        assert st["pwm_valid"] > 150


def _trips(loss: str, seconds: float, seed: int = 1) -> int:
    sched, v = build(airborne=True, loss=loss, seed=seed)
    FakeLaptop(sched, v.host, pwm_us=hover_pwm(v), arm="always")   # re-arms at once
    sched.run_until(round(seconds * 1e6))
    return v.drone.stats()["failsafe_events"]


def test_bursty_loss_trips_it_where_independent_loss_at_a_higher_rate_does_not():
    """FIELD-NOTES: 60 % independent loss never trips 0.5 s; 10 % average in 300 ms bursts
    does (~200 times an hour: P(spell > 0.5 s) = exp(-5/3) ≈ 0.19 per spell, one spell per 3 s)."""
    assert _trips("iid:p=0.6", 20.0) == 0
    assert _trips("ge:p_good=0,p_bad=1,good_ms=2700,bad_ms=300", 20.0) >= 1
