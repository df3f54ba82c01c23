"""``quadgs sim endurance`` and the tuning rig on the whole stack.

Endurance flights here run on packs cut to a few tens of mAh (a full pack is twenty simulated
minutes); the figures they must agree with are charge = mean current x flight time and the
ordering the KTH thesis's Table 5 shows (setup 2's small propellers draw the most).
"""

import dataclasses
import json
from importlib import resources

import numpy as np
import pytest

from groundstation.cli.main import main
from groundstation.sim.endurance import EnduranceRun
from groundstation.sim.rig_test import run_rig_step
from groundstation.sim.runner import ScenarioRun, SimOptions
from groundstation.sim.scenarios import build_scenario
from protocol.preset import load_preset


def _small_pack(setup: str, usable_mah: float):
    params = load_preset("kth", setup=setup)
    battery = dataclasses.replace(params.power.battery, usable_mah=usable_mah)
    return dataclasses.replace(params, power=dataclasses.replace(params.power, battery=battery))


def test_endurance_ends_when_the_usable_charge_is_drawn():
    run = EnduranceRun(_small_pack("1", 40.0))
    r = run.fly()
    assert r["spent"]
    s = run.series
    mean_a = float(np.mean(s.bus_a))
    # 40 mAh = 144 C drawn at the mean pack current
    assert r["flight_time_s"] == pytest.approx(144.0 / mean_a, rel=0.03)
    assert 0.9 < r["energy_j"] / (144.0 * float(np.mean(s.bus_v))) < 1.1
    assert r["max_current_a"] > 5.0 and r["peak_power_w"] >= r["rated_power_w"]
    assert r["max_height_error_m"] < 0.3            # it flew the track, not fell
    # the pack sagged under load: below its full open-circuit 3 x 4.2 V
    assert r["min_pack_voltage_v"] < 12.6 - 0.1


def test_endurance_cli_json_and_figures(tmp_path, capsys):
    text = (resources.files("protocol") / "presets" / "kth.toml").read_text()
    preset = tmp_path / "short.toml"
    preset.write_text(text.replace("usable_mah = 4000.0", "usable_mah = 25.0"))
    out = tmp_path / "e.json"
    assert main(["sim", "endurance", "--preset", str(preset), "--setup", "1,2",
                 "--json", str(out), "--plot", str(tmp_path / "fig")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 4 and lines[0].startswith("setup 1: flight time")
    # beside each, what the thesis's Table 5 reported
    assert lines[1] == "  reported: 18 min, 13 A, 6 V, 150 W"
    assert lines[3] == "  reported: 7 min, 23 A, 8 V, 385 W"
    result = json.loads(out.read_text())
    one, two = result["setups"]["1"], result["setups"]["2"]
    for r in (one, two):
        for key in ("flight_time_s", "max_current_a", "max_voltage_v", "rated_power_w",
                    "energy_j", "peak_power_w"):
            assert r[key] > 0.0
    # Table 5's ordering: setup 2 needs the most power and current, and flies the shortest
    assert two["rated_power_w"] > 2.0 * one["rated_power_w"]
    assert two["max_current_a"] > one["max_current_a"]
    assert two["flight_time_s"] < 0.5 * one["flight_time_s"]
    assert sorted(p.rsplit("/", 1)[1] for p in result["plots"]) == [
        "endurance_1_energy.png", "endurance_1_power.png", "endurance_2_energy.png",
        "endurance_2_power.png"]


@pytest.mark.parametrize("argv, needle", [
    (["sim", "endurance", "--setup", "9"], "no setup '9'"),
    (["sim", "endurance", "--preset", "ae353"], "no power-train setups"),
    (["sim", "hover", "--spikes", "rate_hz=1,amp_a=5,dur_ms=2"], "power-train setup"),
    (["sim", "hover", "--setup", "1", "--spikes", "rate_hz=1"], "--spikes"),
    (["sim", "ellipse", "--rig", "pitch"], "--rig"),
    (["sim", "hover", "--rig", "x"], "invalid choice"),
])
def test_bad_power_and_rig_arguments_are_one_line_and_exit_2(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("link", ["ideal", "nrf24"])
def test_the_state_telemetry_carries_the_sagging_pack_voltage(link):
    params = load_preset("kth", setup="kth")
    scenario = build_scenario("hover", params, duration_s=2.0)
    run = ScenarioRun(params, scenario, SimOptions(scenario="hover", link=link))
    run.run()
    reported = run.session.autopilot.last_sample.vbat_v
    # a fresh 4S pack rests at 16.8 V; under the hover current it reads lower, and what the
    # ground station got is what the plant's pack terminals showed (to the wire's 1 mV)
    assert 14.8 < reported < 16.8 - 0.3
    assert abs(reported - run.plant.battery_v) < 0.05
    plain = ScenarioRun(load_preset("kth"), scenario, SimOptions(scenario="hover", link=link))
    plain.run()
    assert plain.session.autopilot.last_sample.vbat_v == 14.8


@pytest.mark.parametrize("axis", ["roll", "pitch", "yaw", "z"])
def test_rig_step_follows_the_linear_model(axis):
    r = run_rig_step(load_preset("kth"), axis, SimOptions(scenario="step"), duration_s=5.0)
    assert r["locked_held"]
    nl, lin = r["nonlinear"], r["linear"]
    change = abs(lin["final"] - (-2.0 if axis == "z" else 0.0))
    assert change > 1e-3
    # the nonlinear vehicle on its lagging motors lands where the design says, and on the way
    # stays within a fifth of the step of the linear response
    assert abs(nl["final"] - lin["final"]) < 0.05 * change
    assert r["max_abs_difference"] < 0.2 * change


def test_spikes_through_the_10_hz_filter_shake_the_airframe_more_than_unfiltered():
    from firmware_sim.plant.spikes import SpikeSpec
    from groundstation.sim.spike_study import SpikeCase, fly_case

    params = load_preset("kth", setup="kth")
    spec = SpikeSpec.parse("rate_hz=4,amp_a=40,dur_ms=5")
    quiet = fly_case(params, SpikeCase(None, None), duration_s=4.0)
    raw = fly_case(params, SpikeCase(None, spec), duration_s=4.0)
    slow = fly_case(params, SpikeCase(10.0, spec), duration_s=4.0)
    assert quiet["q_rms_true_deg_s"] < 1e-6 and quiet["held"]
    assert raw["spike_count"] == slow["spike_count"] > 5       # the same seeded train
    assert raw["q_rms_true_deg_s"] > 1.0 and raw["held"] and slow["held"]
    # the spikes are real motion of the airframe: a filter on the measurement cannot take them
    # out, and the 10 Hz filter's lag lets the loop reject them worse
    assert slow["q_rms_true_deg_s"] > 1.5 * raw["q_rms_true_deg_s"]
    assert slow["q_rms_seen_deg_s"] > 0.8 * slow["q_rms_true_deg_s"]


def test_spike_study_cli_is_one_line_on_bad_input(capsys):
    from groundstation.sim.spike_study import main as study_main

    assert study_main(["--amplitudes", "x"]) == 2
    err = capsys.readouterr().err
    assert "--amplitudes" in err and err.count("\n") == 1


def test_a_key_script_turns_the_heading_on_the_yaw_rig_and_nothing_else_moves():
    from groundstation.flight import FlightSpec, build_flight
    from groundstation.links.registry import SimVehicle
    from groundstation.teleop.script import parse_key_script

    spec = FlightSpec(url="embedded:nrf24", sim=SimVehicle(rig="yaw", estimator="kf"),
                      script=parse_key_script("t,wait:3,e*3,wait:3,l"))
    flight = build_flight(spec)
    try:
        flight.run(limit_s=40.0)
    finally:
        flight.close("done")
    result = flight.result()
    plant = flight.opened.vehicle.plant
    assert result["final_mode"] == "LANDED" and result["duration_s"] < 20.0
    # three presses of E: the heading reference is 30 degrees on; the rig held the rest
    assert np.degrees(plant.x[2]) == pytest.approx(29.0, abs=2.0)
    assert np.array_equal(plant.x[[0, 1, 3, 4, 6, 7, 8, 9, 10, 11]], np.zeros(10))


def test_the_tuis_quadsim_child_is_asked_for_the_setup_rig_and_spikes():
    from firmware_sim.cli import _build, build_parser
    from groundstation.links.registry import SimVehicle
    from groundstation.sim.quadsim_child import quadsim_argv
    from protocol.wire_format import WireFormat

    sim = SimVehicle(setup="kth", rig="yaw", spikes="rate_hz=2,amp_a=10,dur_ms=3")
    argv = quadsim_argv(sim, WireFormat.BINARY)
    args = build_parser().parse_args(argv[3:])          # after "python -m firmware_sim.cli"
    assert (args.setup, args.rig, args.spikes) == ("kth", "yaw", sim.spikes)
    _, vehicle = _build(args)
    plant = vehicle.plant
    assert plant.rig == "yaw" and plant.params.power.name == "kth"
    assert plant.spikes.spec.amplitude_a == 10.0
    plain = build_parser().parse_args(quadsim_argv(SimVehicle(), WireFormat.BINARY)[3:])
    assert (plain.setup, plain.rig, plain.spikes) == (None, None, None)
