"""``quadgs follow`` in lockstep: a generated drive's CAN log replayed, the embedded Pixhawk
following and filming the car; figures against the drive's truth; bad logs counted."""

from __future__ import annotations

import json
import math

import pytest

from groundstation.cli.main import main
from tools.make_car_log import make_car_log


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    folder = tmp_path_factory.mktemp("drive")
    log, truth = folder / "drive.blf", folder / "truth.csv"
    make_car_log(2, log, duration_s=45.0, truth_path=truth)
    return log, truth


@pytest.fixture(scope="module")
def followed(drive, tmp_path_factory):
    log, truth = drive
    out = tmp_path_factory.mktemp("out")
    code = main(["follow", "--can-log", str(log), "--truth", str(truth), "--json",
                 str(out / "r.json"), "--track-csv", str(out / "track.csv"), "--plot",
                 str(out / "plots"), "--log", str(out / "f.tlog")])
    return code, json.loads((out / "r.json").read_text()), out


def test_it_takes_off_follows_the_whole_drive_and_lands(followed):
    code, r, _ = followed
    assert code == 0 and r["mission"] == "follow" and r["error"] is None
    modes = [e["mode"] for e in r["timeline"]]
    assert modes[:3] == ["ARMED", "FLYING", "HOVER"] and "TRACK" in modes
    assert modes[-2:] == ["LANDING", "LANDED"] and r["true_on_ground"]
    assert r["follow_time_s"] > 30.0
    assert r["frames_read"] == r["frames_decoded"] > 9000 and r["frames_rejected"] == 0


def test_the_fused_car_beats_raw_gnss_and_steps_smoothly(followed):
    _, r, _ = followed
    assert r["car_rmse_fused_m"] <= 0.75 * r["car_rmse_raw_m"]
    assert r["fused_step_jitter_p99_m"] < 0.05


def test_the_camera_points_at_the_car_within_its_rate_limits(followed):
    _, r, _ = followed
    assert r["gimbal_err_deg"]["rms"] < 3.0
    assert r["gimbal_rate_limited_pct"] < 20.0


def test_the_track_csv_has_a_row_per_10_ms_in_degrees(followed, drive):
    _, r, out = followed
    lines = (out / "track.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header == ["t_s", "car_lat_deg", "car_lon_deg", "drone_lat_deg", "drone_lon_deg",
                      "drone_alt_m", "gimbal_pitch_deg", "gimbal_yaw_deg", "follow_dist_m"]
    rows = [dict(zip(header, line.split(","), strict=True)) for line in lines[1:]]
    times = [float(row["t_s"]) for row in rows]
    assert all(abs(b - a - 0.01) < 1e-6 for a, b in zip(times[:-1], times[1:], strict=True))
    assert all(abs(float(row["car_lat_deg"]) - 55.87) < 0.01 for row in rows)
    yaw = [float(row["gimbal_yaw_deg"]) for row in rows if row["gimbal_yaw_deg"]]
    assert yaw and all(0.0 <= v < 360.0 for v in yaw)
    assert (out / "plots" / "follow_map.png").stat().st_size > 10_000


def test_the_mavlink_traffic_log_reads_back_with_pymavlink(followed):
    from pymavlink import mavutil

    _, r, out = followed
    log = mavutil.mavlink_connection(str(out / "f.mavlink.tlog"))
    counts = {}
    while (msg := log.recv_match()) is not None:
        counts[msg.get_type()] = counts.get(msg.get_type(), 0) + 1
    assert counts["SET_POSITION_TARGET_LOCAL_NED"] == r["link"]["setpoints_sent"]
    assert counts["GIMBAL_MANAGER_SET_PITCHYAW"] == r["link"]["aims_sent"]
    assert counts["COMMAND_LONG"] == r["link"]["sent"]


def test_a_truncated_log_is_followed_as_far_as_it_goes_with_one_message(drive, tmp_path,
                                                                          capsys):
    log, truth = drive
    cut = tmp_path / "cut.blf"
    data = log.read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    assert main(["follow", "--can-log", str(cut), "--truth", str(truth), "--json", "-"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert "ends early" in r["can_error"] and "\n" not in r["can_error"]
    assert 3000 < r["frames_read"] < 8000 and r["final_mode"] == "LANDED"
    assert math.isfinite(r["car_rmse_fused_m"])


@pytest.mark.parametrize("argv, words", [
    (["--can-log", "nowhere.blf"], "cannot"),
    (["--can-log", "drive.xyz"], "unknown CAN log format .xyz"),
    (["--can-log", "x.blf", "--speed", "fast"], "--speed is max or a positive factor"),
    (["--can-log", "x.blf", "--mavlink", "udpin:127.0.0.1:14550"], "--speed max is lockstep"),
])
def test_bad_options_are_one_line_and_exit_2(tmp_path, monkeypatch, capsys, argv, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "drive.xyz").write_text("")
    assert main(["follow", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "Traceback" not in err
