"""The L (17 B) + Q (22 B) + 11-byte ACK-payload cycle, measured against the airtime formula.

Per cycle, by hand from the datasheet (T_UL = 10 µs csDelay + 8·(1 + n) bits at 8 MHz; two
130 µs settlings per write; ToA = (8·(8 + n) + 9) / rate; IRQ; 12 µs STATUS write):
L with the 11-byte reply on its ACK, then Q with a plain ACK.
"""

from __future__ import annotations

import pytest

from firmware_sim.radio import RadioConfig, lq_cycle_time_us, max_loop_rate_hz, measure_lq_loop


def _by_hand(rate_bps: float, irq_us: float) -> float:
    bits = {n: 8 * (8 + n) + 9 for n in (0, 11, 17, 22)}
    toa = {n: b / rate_bps * 1e6 for n, b in bits.items()}
    l_write = (10 + 18) + 130 + toa[17] + 130 + toa[11] + irq_us + 12
    q_write = (10 + 23) + 130 + toa[22] + 130 + toa[0] + irq_us + 12
    return l_write + q_write


@pytest.mark.parametrize("rate, irq_us, cycle_us", [
    (250_000, 21.4, 3415.8),
    (1_000_000, 8.2, 1313.4),
    (2_000_000, 6.0, 963.0),
])
def test_measured_cycle_is_within_5_percent_of_the_airtime_formula(rate, irq_us, cycle_us):
    config = RadioConfig(data_rate_bps=rate)
    assert _by_hand(rate, irq_us) == pytest.approx(cycle_us)
    assert lq_cycle_time_us(config) == pytest.approx(cycle_us)
    measured = measure_lq_loop(config, cycles=50)
    assert measured.cycle_us == pytest.approx(cycle_us, rel=0.05)
    assert abs(measured.cycle_us - cycle_us) <= 1.0          # in fact to rounding
    assert measured.writes_lost == 0 and measured.replies_received == 50


def test_max_loop_rate_is_the_inverse_cycle_and_rises_with_data_rate():
    rates = [max_loop_rate_hz(r, cycles=30) for r in (250_000, 1_000_000, 2_000_000)]
    assert rates == sorted(rates)
    assert rates[1] == pytest.approx(1e6 / 1313.4, rel=1e-3)


def test_loss_slows_the_loop_down():
    clean = measure_lq_loop(RadioConfig(), cycles=300)
    lossy = measure_lq_loop(RadioConfig(), cycles=300, loss="iid:p=0.2", seed=3)
    assert lossy.cycle_us > clean.cycle_us * 1.3
    assert lossy.writes_acked + lossy.writes_lost == 2 * 301
