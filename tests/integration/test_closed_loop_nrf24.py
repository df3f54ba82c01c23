"""Closed-loop flights through the full emulated link.

Drone MCU -> nRF24 air (with loss) -> ground MCU -> 115200-baud serial line -> ground station
LQR -> 'P' frame -> ACK payload -> drone ESCs: every byte of the real system.
"""

import numpy as np
import pytest

from groundstation.sim.runner import ScenarioRun, SimOptions, run_scenario
from groundstation.sim.scenarios import build_scenario
from protocol.preset import load_preset

GE_10PCT = "ge:p_good=0.01,p_bad=0.95,bad_ms=50,good_ms=450"


def fly(scenario, **kw):
    params = load_preset("kth")
    options = SimOptions(scenario, link="nrf24", **kw)
    sc = build_scenario(scenario, params, duration_s=options.duration_s)
    flight = ScenarioRun(params, sc, options)
    rec = flight.run().arrays()
    err = np.linalg.norm(rec["pos"] - rec["ref"], axis=1)
    return flight, rec["t_s"], err


@pytest.mark.parametrize("seed", [1, 2])
def test_hover_holds_within_0_2_m_through_bursty_ten_percent_loss(seed):
    flight, t, err = fly("hover", duration_s=20.0, loss=GE_10PCT, seed=seed)
    result = flight.link_result()
    radio = result["radio"]
    assert radio["lost"] > 0 and radio["retransmits"] > 100  # the bursts really happened
    assert err[t >= 5.0].max() < 0.2
    assert result["drone"]["failsafe_events"] == 0 and result["link"]["failsafe_events"] == 0


def test_cut_link_motors_off_by_timeout_plus_one_period():
    r = run_scenario(load_preset("kth"), SimOptions("hover", duration_s=4.0, link="nrf24",
                                                   cut_link_at_s=2.0, seed=3))
    period_s = 1.0 / load_preset("kth").rates.mcu_hz
    # the drone's failsafe tripped once; the laptop, cut off, never heard it say so
    assert r["drone"]["failsafe_events"] == 1 and r["link"]["failsafe_events"] == 0
    assert 2.0 < r["motors_off_at_s"] <= 2.0 + 0.5 + period_s
    assert r["pwm_us_min"] == 1000  # the ESCs really got the motors-off pulses


def test_one_percent_garbled_serial_bytes_are_counted_and_hover_holds():
    flight, t, err = fly("hover", duration_s=12.0, serial_garble=0.01, seed=4)
    link = flight.link_result()["link"]
    drops = link["drops"]
    assert drops["crc"] + drops["cobs"] > 50 and link["crc_errors"] == drops["crc"]
    assert link["failsafe_events"] == 0
    assert err[t >= 5.0].max() < 0.05


def test_ascii_format_flies_the_thesis_packets_over_the_full_link():
    r = run_scenario(load_preset("kth"), SimOptions("hover", duration_s=8.0, link="nrf24",
                                                   fmt="ascii"))
    assert r["link"]["format"] == "ascii" and r["link"]["failsafe_events"] == 0
    final = np.array(r["final_state"]["pos_ned_m"])
    assert abs(final[2] + 2.0) < 0.15  # altitude holds; ascii carries no x, y


@pytest.mark.parametrize("rate", ["250k", "2M"])
def test_other_air_data_rates_fly_too(rate):
    r = run_scenario(load_preset("kth"), SimOptions("hover", duration_s=6.0, link="nrf24",
                                                   data_rate=rate))
    assert r["settle_time_s"] is not None and r["settle_time_s"] < 5.0
