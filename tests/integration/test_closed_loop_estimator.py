"""Closed-loop flights with the drone's estimator in the loop, through the full nRF24 link.

The drone reports what its BNO055, BMP280 and GNSS give through its filters; the ground station
flies on that.  Control figures (estimate vs reference) answer "did the loop do its job", true
figures "where did the vehicle go", ``est_rmse`` how far the estimate was from the truth.
"""

import subprocess
import sys

import pytest

from groundstation.sim.runner import SimOptions, run_scenario
from protocol.errors import ConfigError
from protocol.preset import load_preset

KTH = load_preset("kth")


def fly(scenario, estimator="kf", **kw):
    return run_scenario(KTH, SimOptions(scenario, link="nrf24", estimator=estimator, **kw))


@pytest.fixture(scope="module")
def hover_kf():
    return fly("hover", duration_s=10.0, seed=1)


def test_hover_on_the_estimate_holds_and_the_estimate_beats_raw_gnss(hover_kf):
    r = hover_kf
    est = r["est_rmse"]
    assert r["link"]["failsafe_events"] == 0
    assert max(est["u_m_s"], est["v_m_s"], est["w_m_s"]) < 0.1
    assert est["z_m"] < 0.3
    assert est["raw_gnss_fixes"] >= 95
    assert est["horiz_pos_m"] < est["raw_gnss_horiz_m"]
    assert max(est["roll_deg"], est["pitch_deg"]) < 1.0
    control = r["control"]
    assert control["final_pos_err_m"] < 0.05 and control["rmse_m"] < 0.3
    assert r["final_pos_err_m"] < 3.0              # truth: off by the estimate's error only


def test_a_step_on_the_estimate_overshoots_less_than_ten_percent():
    r = fly("step", duration_s=8.0, seed=2, step_axis="x")
    c = r["control"]
    assert 0.0 <= c["overshoot_pct"] < 10.0
    assert c["final_pos_err_m"] < 0.05


def test_the_thesis_filter_on_the_same_seed_estimates_velocity_worse(hover_kf):
    thesis = fly("hover", estimator="kth-kf", duration_s=10.0, seed=1)["est_rmse"]
    ours = hover_kf["est_rmse"]
    assert max(ours["u_m_s"], ours["v_m_s"]) < max(thesis["u_m_s"], thesis["v_m_s"])


def test_a_truth_run_keeps_its_meaning_and_its_estimate_error_is_nil():
    r = fly("hover", estimator="truth", duration_s=6.0, seed=1)
    est = r["est_rmse"]
    assert est.pop("raw_gnss_horiz_m") is None and est.pop("raw_gnss_fixes") == 0
    assert all(v == 0.0 for k, v in est.items() if not k.endswith("20s"))
    assert r["settle_time_s"] == pytest.approx(r["control"]["settle_time_s"], abs=0.02)


def test_estimators_need_the_nrf24_link():
    with pytest.raises(ConfigError):
        SimOptions("hover", estimator="kf")
    out = subprocess.run([sys.executable, "-m", "groundstation.cli.main", "sim", "hover",
                          "--estimator", "kf"], capture_output=True, text=True)
    assert out.returncode == 2 and "needs --link nrf24" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_from_the_ground_it_arms_at_the_first_fix_takes_off_hovers_and_lands_on_the_estimate():
    from groundstation.flight import FlightSpec, build_flight
    from groundstation.links.registry import SimVehicle
    from groundstation.teleop.script import parse_key_script

    flight = build_flight(FlightSpec(url="embedded:nrf24", sim=SimVehicle(estimator="kf", seed=3),
                                     script=parse_key_script("t,space*5,h,l")))
    flight.run(limit_s=40.0)
    r = flight.result()
    vehicle = flight.opened.vehicle
    drone = vehicle.stats()["drone"]
    assert r["final_mode"] == "LANDED"
    assert drone["arm_refused"] > 0 and drone["armed_at_s"][0] >= 1.1   # no fix, no arming
    assert 1.5 < r["max_alt_m"] < 3.0
    assert drone["failsafe_events"] == 0
