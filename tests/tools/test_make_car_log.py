"""tools/make_car_log.py: what it writes, read back by independent references (python-can's
LogReader and cantools' log parser, decoded by cantools from the shared DBC files, with the
PROTOCOL.md §6 conventions undone by hand here), and its command line."""

import math
import subprocess
import sys
from pathlib import Path

import can
import cantools
import pytest

from groundstation.follow.measurements import ChassisMotion, GnssFix, WheelSpeeds
from protocol.cli import run_cli
from tools.car_drive import generate_drive
from tools.car_sensors import SensorModel, car_measurements
from tools.make_car_log import EPOCH_FRAME_SPACING_US, LOG_START_UTC, main, make_car_log

SEED = 3
DURATION_S = 20.0
SHARED = Path("/work/shared/data")
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def database():
    """cantools' own database of the reference DBC files (not our codec)."""
    db = cantools.database.Database()
    for name in ("vbox3i.dbc", "testcar.dbc"):
        shared = SHARED / name
        db.add_dbc_file(shared if shared.exists() else REPO / "protocol" / "dbc" / name)
    return db


@pytest.fixture(scope="module")
def want():
    return car_measurements(generate_drive(SEED, DURATION_S), SEED)


def by_hand(database, frames):
    """(t_us, frame_id, data) -> the values the car reported, converted here by hand."""
    out = {"gnss": [], "chassis": [], "wheels": []}
    for t_us, frame_id, data in frames:
        s = database.decode_message(frame_id, data)
        if frame_id == 0x301:
            out["gnss"].append((t_us, s["Sats"], s["Latitude"] / 60.0))
        elif frame_id == 0x302:
            out["gnss"][-1] += (-s["Longitude"] / 60.0, s["Velocity_Kts"] * 1852 / 3600,
                                math.radians(s["Heading"]))
        elif frame_id == 0x180:
            out["chassis"].append((t_us, -math.radians(s["YawRate"]), s["AccelX"],
                                   -s["AccelY"], s["Counter"]))
        elif frame_id == 0x181:
            out["wheels"].append((t_us, *(s[k] / 3.6 for k in
                                          ("WheelFL", "WheelFR", "WheelRL", "WheelRR"))))
    return out


def check_against_truth(values, want):
    fixes = [m for m in want if isinstance(m, GnssFix)]
    chassis = [m for m in want if isinstance(m, ChassisMotion)]
    wheels = [m for m in want if isinstance(m, WheelSpeeds)]
    assert len(values["gnss"]) == len(fixes) and len(values["chassis"]) == len(chassis)
    for (t_us, sats, lat, lon, speed, heading), f in zip(values["gnss"], fixes, strict=True):
        assert (t_us, sats) == (f.t_us, f.satellites)
        assert lat == pytest.approx(f.lat_deg, abs=1e-7) and lon == pytest.approx(f.lon_deg,
                                                                                   abs=1e-7)
        assert speed == pytest.approx(f.speed_m_s, abs=0.003)
        assert math.cos(heading - f.heading_rad) == pytest.approx(1.0, abs=1e-7)
    for (t_us, yaw, ax, ay, counter), c in zip(values["chassis"], chassis, strict=True):
        assert (t_us, counter) == (c.t_us, c.counter)
        assert yaw == pytest.approx(c.yaw_rate_rad_s, abs=1e-4)
        assert (ax, ay) == (pytest.approx(c.accel_lon_m_s2, abs=6e-4),
                            pytest.approx(c.accel_lat_m_s2, abs=6e-4))
    for (t_us, *speeds), w in zip(values["wheels"], wheels, strict=True):
        assert t_us == w.t_us and speeds == pytest.approx(
            [w.front_left_m_s, w.front_right_m_s, w.rear_left_m_s, w.rear_right_m_s], abs=2e-3)


@pytest.mark.parametrize("suffix", [".blf", ".asc", ".trc.gz"])
def test_python_can_and_cantools_read_back_what_the_writer_wrote(tmp_path, database, want,
                                                                 suffix):
    path = tmp_path / f"drive{suffix}"
    make_car_log(SEED, path, duration_s=DURATION_S)
    messages = list(can.LogReader(path))
    t0 = messages[0].timestamp  # ASCReader's are relative: count from the first frame
    frames = [(round((m.timestamp - t0) * 1e6), m.arbitration_id, bytes(m.data))
              for m in messages]
    assert not any(m.is_extended_id for m in messages)
    check_against_truth(by_hand(database, frames), want)


@pytest.mark.parametrize("suffix", [".log", ".trc"])
def test_cantools_own_log_parser_reads_the_candump_and_pcan_logs(tmp_path, database, want,
                                                                 suffix):
    path = tmp_path / f"drive{suffix}"
    make_car_log(SEED, path, duration_s=DURATION_S)
    with open(path) as f:
        parsed = [frame for _, frame in cantools.logreader.Parser(f).iterlines()
                  if frame is not None]
    if suffix == ".log":
        t0 = LOG_START_UTC.timestamp()
        times = [round((p.timestamp.timestamp() - t0) * 1e6) for p in parsed]
    else:  # PCAN traces carry offsets from their start time
        times = [round(p.timestamp.total_seconds() * 1e6) for p in parsed]
    frames = [(t, p.frame_id, p.data) for t, p in zip(times, parsed, strict=True)]
    check_against_truth(by_hand(database, frames), want)


def test_an_epoch_is_three_frames_a_few_ms_apart_and_chassis_frames_count(tmp_path):
    path = tmp_path / "drive.log"
    make_car_log(SEED, path, duration_s=2.0)
    t0 = LOG_START_UTC.timestamp()
    msgs = [(round((m.timestamp - t0) * 1e6), m.arbitration_id, bytes(m.data))
            for m in can.LogReader(path)]
    epoch = [(t, i) for t, i, _ in msgs if i >= 0x300][:3]
    step = EPOCH_FRAME_SPACING_US
    assert epoch == [(20_000, 0x301), (20_000 + step, 0x302), (20_000 + 2 * step, 0x303)]
    counters = [d[6] & 0xF for _, i, d in msgs if i == 0x180]
    assert counters == [k % 16 for k in range(201)]
    assert [t for t, i, _ in msgs if i == 0x181] == [k * 10_000 for k in range(201)]


def test_without_a_fix_only_a_zeroed_position_frame_is_sent(tmp_path):
    path = tmp_path / "drive.asc"
    make_car_log(SEED, path, duration_s=10.0,
                 sensors=SensorModel(gnss_outages_s=((3.0, 5.0),)))
    t0 = LOG_START_UTC.timestamp()
    vbox = [(round((m.timestamp - t0) * 1e6), m.arbitration_id, bytes(m.data))
            for m in can.LogReader(path, relative_timestamp=False) if m.arbitration_id > 0x300]
    in_outage = [(i, d) for t, i, d in vbox if 3_020_000 <= t < 5_020_000]
    assert len(in_outage) == 20
    assert all(i == 0x301 and d == bytes(8) for i, d in in_outage)  # 0 satellites, zeroed
    assert len(vbox) == 3 * (100 - 20) + 20


def test_the_same_seed_writes_the_same_frames(tmp_path):
    frames = []
    for name in ("a.blf", "b.blf"):
        make_car_log(SEED, tmp_path / name, duration_s=5.0)
        frames.append([(m.timestamp, m.arbitration_id, bytes(m.data))
                       for m in can.LogReader(tmp_path / name)])
    assert frames[0] == frames[1]


def test_the_command_line_writes_the_log_and_the_truth_and_says_what(tmp_path, capsys):
    out, truth = tmp_path / "drive.blf.gz", tmp_path / "truth.csv"
    status = run_cli("make_car_log", lambda: main(
        ["--seed", "2", "--duration", "3", "--out", str(out), "--truth", str(truth),
         "--foreign-traffic", "--bad-dlc", "2", "--drop", "0.01"]))
    assert status == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"{out}: ") and "2 with a bad DLC" in line and "foreign" in line
    assert truth.read_text().startswith("t_s,north_m,east_m")
    assert len(list(can.LogReader(out))) > 600


@pytest.mark.parametrize("args, match", [
    (["--out", "drive.mf4"], "unknown CAN log format .mf4"),
    (["--out", "x.blf", "--gnss-outage", "5"], "START:END"),
    (["--out", "x.blf", "--drop", "2"], "--drop"),
    (["--out", "x.blf", "--duration", "0.5"], "duration"),
    (["--out", "no/such/dir/x.blf"], "No such file"),
])
def test_bad_arguments_exit_2_with_one_line(tmp_path, monkeypatch, capsys, args, match):
    monkeypatch.chdir(tmp_path)
    assert run_cli("make_car_log", lambda: main(args)) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1


def test_it_runs_as_a_script_from_the_repository(tmp_path):
    out = tmp_path / "drive.csv"
    done = subprocess.run([sys.executable, str(REPO / "tools" / "make_car_log.py"), "--seed",
                           "1", "--duration", "2", "--out", str(out)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"{out}: 462 frames (20 GNSS epochs, 201 chassis")
