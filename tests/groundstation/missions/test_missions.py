"""The three missions on short batches: the race through the observer, checkpoints with all
three controllers (and the payload), capture without a pull, determinism."""

import dataclasses

import numpy as np
import pytest

from groundstation.missions import MISSIONS, prepare_batch
from groundstation.missions.montecarlo import run_batch
from groundstation.missions.results import batch_result, without_timing
from groundstation.missions.trial import run_trial
from protocol.errors import ConfigError


def test_the_registry_has_the_three_missions():
    assert {"race", "checkpoints", "capture"} <= set(MISSIONS)


def test_race_finishes_fast_with_centimetre_estimates():
    batch = prepare_batch("race", course="ae353-seven-gates", trials=2, seed=3)
    results = run_batch(batch.specs)
    for r in results:
        assert r["finished"] and r["gates_passed"] == 7 and r["crash"] is None
        assert r["lap_time_s"] <= 18.0
        assert r["rmse_est_m"] <= 0.1 and r["rmse_des_m"] <= 0.2
        assert r["max_tilt_deg"] < 80.0
        assert all(m <= 1.0 for m in r["gate_miss_m"])
        assert sum(r["gate_split_s"]) == pytest.approx(r["lap_time_s"])
        assert r["lap_time_per_m_s"] == pytest.approx(r["lap_time_s"] / 102.468, rel=1e-3)


def test_same_spec_same_trial():
    batch = prepare_batch("race", course="ae353-seven-gates", trials=1, seed=9)
    a, b = run_trial(batch.specs[0]), run_trial(batch.specs[0])
    assert without_timing(a) == without_timing(b)


@pytest.mark.parametrize("controller", ["lqr", "lqr-i", "lqg"])
def test_checkpoints_all_reached_in_their_slots(controller):
    batch = prepare_batch("checkpoints", course="leuven-group14", trials=1, seed=1,
                          controller=controller)
    r = run_batch(batch.specs)[0]
    assert r["finished"] and r["reached"] == 7
    assert all(t <= 7.0 for t in r["checkpoint_time_s"])
    assert r["mean_checkpoint_time_s"] <= 0.75 * 3.743        # 25 % faster than the report
    assert r["max_input"] <= 1.0


@pytest.mark.parametrize("controller", ["lqr-i", "lqg"])
def test_checkpoints_with_the_payload(controller):
    batch = prepare_batch("checkpoints", course="leuven-group14", trials=1, seed=2,
                          controller=controller, payload_kg=0.1, payload_at_s=0.0)
    r = run_batch(batch.specs)[0]
    assert r["finished"] and r["reached"] == 7
    assert r["mean_checkpoint_time_s"] <= 0.75 * 4.057


def test_capture_without_a_pull_captures_and_returns():
    batch = prepare_batch("capture", course="wpi-capture", trials=2, seed=0)
    calm = dataclasses.replace(batch.course, force_max_n=0.0, moment_max_nm=0.0)
    for spec in batch.specs:
        r = run_trial(dataclasses.replace(spec, course=calm))
        assert r["captured"] and r["returned"], r["outcome"]
        assert r["min_distance_m"] <= 0.5
        assert r["capture_time_s"] < 40.0 and r["return_time_s"] < 40.0


def test_json_carries_the_design_contract():
    batch = prepare_batch("race", course="ae353-seven-gates", trials=2, seed=0)
    per_trial = run_batch(batch.specs)
    r = batch_result(batch.mission, batch.course, batch.options, seed=0, per_trial=per_trial,
                     wall_s=1.0, workers=1, executor="in-process")
    for key in ("mission", "course", "preset", "controller", "link", "seed", "trials",
                "finished", "per_trial", "lap_time_s", "rmse_est_m", "rmse_des_m",
                "gate_split_s", "crashes"):
        assert key in r
    assert set(r["lap_time_s"]) == {"mean", "p50", "p95", "max", "n"}
    assert len(r["gate_split_s"]) == 7 and r["finished"] == 2


def test_wrong_course_kind_and_bad_sensors_are_one_line_errors():
    with pytest.raises(ConfigError, match="kind 'gates'"):
        prepare_batch("race", course="leuven-group14", trials=1, seed=0)
    with pytest.raises(ConfigError, match="mocap"):
        prepare_batch("checkpoints", course="leuven-group14", trials=1, seed=0,
                      sensors="markers")


def test_random_courses_fly_one_course_per_trial():
    batch = prepare_batch("race", course="random:3", trials=2, seed=5)
    assert batch.specs[0].course.gates[0].center_ned_m.tolist() != \
        batch.specs[1].course.gates[0].center_ned_m.tolist()
    results = run_batch(batch.specs)
    assert all(np.isfinite(r["rmse_est_m"]) for r in results)
