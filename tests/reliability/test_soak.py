"""The soak's short version (the full 30 minutes is ``python -m tools.soak``): each vehicle
flown under random faults keeps its memory, its counters and its telemetry log; a ground
station killed with SIGKILL in mid-flight loses at most the record it was writing."""

import pytest

from tools.soak import MAX_RECORD_BYTES, kill_check, soak


@pytest.mark.parametrize("vehicle", ["nrf24", "pixhawk"])
def test_a_short_soak_under_random_faults(tmp_path, vehicle):
    report = soak(vehicle, minutes=1.0, seed=3, out_dir=tmp_path, mean_fault_gap_s=6.0)
    print("\n" + report.line())
    assert report.ok, report.problems
    assert sum(report.faults.values()) >= 3 and report.keys.get("t", 0) >= 1
    assert report.answered > 2000 and report.log_attitudes == report.answered


@pytest.mark.parametrize("vehicle", ["nrf24", "pixhawk"])
def test_a_sigkilled_ground_station_loses_at_most_the_last_record(tmp_path, vehicle):
    result = kill_check(vehicle, tmp_path, min_bytes=100_000)
    print(f"\n{result}")
    assert result["killed_in_flight"] and result["bytes"] >= 100_000
    assert result["torn_bytes"] < MAX_RECORD_BYTES and result["records"] > 1000
