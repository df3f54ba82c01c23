"""Telemetry logs: standard tools' parser reads our tlog; logs survive a torn last record."""

import math

import pytest
from pymavlink import mavutil

from groundstation.telemetry import (
    TelemetryLogger,
    TlogWriter,
    TrafficLog,
    parse_traffic_line,
    read_tlog,
)
from protocol.errors import DecodeError
from protocol.state_packets import StateSample

SAMPLE = StateSample(seq=3, t_ms=100, roll_rad=0.1, pitch_rad=-0.05, yaw_rad=1.0, p_rad_s=0.01,
                     q_rad_s=0.02, r_rad_s=0.03, u_m_s=1.0, v_m_s=0.0, w_m_s=0.0, x_m=1.5,
                     y_m=-2.0, z_m=-3.0, vbat_v=14.8, armed=True, failsafe=False, gnss_fix=True,
                     estimator_ok=True)


def write_log(path, cycles=25):
    log = TelemetryLogger(TlogWriter(path), epoch_us=1_700_000_000_000_000)
    for k in range(cycles):
        t = k * 100_000
        log.state(t, SAMPLE, mode_index=3, armed=True)
        log.pwm(t, (1500, 1510, 1490, 1505))
    log.text(cycles * 100_000, "HOVER")
    log.close()


def test_pymavlink_reads_our_tlog(tmp_path):
    path = tmp_path / "flight.tlog"
    write_log(path)
    conn = mavutil.mavlink_connection(str(path))
    types = {}
    first_att = None
    while True:
        msg = conn.recv_match()
        if msg is None:
            break
        types[msg.get_type()] = types.get(msg.get_type(), 0) + 1
        if msg.get_type() == "ATTITUDE" and first_att is None:
            first_att = msg
    assert types["ATTITUDE"] == 25 and types["SERVO_OUTPUT_RAW"] == 25
    assert types["HEARTBEAT"] == 3  # 1 Hz over 2.5 s
    assert types["STATUSTEXT"] == 1
    assert first_att.roll == pytest.approx(0.1) and first_att.yaw == pytest.approx(1.0)
    # the timestamps are real Unix times (what mavlogdump prints)
    assert conn.timestamp == pytest.approx(1_700_000_000 + 2.5, abs=0.01)


def test_local_position_velocity_is_rotated_to_ned(tmp_path):
    path = tmp_path / "f.tlog"
    write_log(path, cycles=1)
    pos = [m for _, m in read_tlog(path) if m.get_type() == "LOCAL_POSITION_NED"][0]
    # body u = 1 m/s at yaw 1 rad, small roll/pitch: mostly north-east
    assert pos.vx == pytest.approx(math.cos(1.0) * math.cos(0.05), rel=1e-3)
    assert pos.x == pytest.approx(1.5) and pos.z == pytest.approx(-3.0)


def test_a_torn_last_record_loses_only_that_record(tmp_path):
    path = tmp_path / "torn.tlog"
    write_log(path, cycles=10)
    data = path.read_bytes()
    path.write_bytes(data[:-7])  # a crash mid-write
    records = read_tlog(path)
    # per cycle ATTITUDE, LOCAL_POSITION_NED, SERVO_OUTPUT_RAW; one HEARTBEAT; the STATUSTEXT torn
    assert len(records) == 10 * 3 + 1
    assert all(stamp >= 1_700_000_000_000_000 for stamp, _ in records)


def test_traffic_log_round_trip_and_strict_parse(tmp_path):
    path = tmp_path / "traffic.log"
    log = TrafficLog(path)
    log.frame(1200, "rx", ord("S"), bytes(range(39)))
    log.frame(1300, "tx", ord("P"), b"\x50\x07")
    log.drop(1400, "crc")
    log.close()
    records = [r for r in map(parse_traffic_line, path.read_text().splitlines()) if r]
    assert [(r.t_us, r.direction, r.kind) for r in records] == [
        (1200, "rx", "S"), (1300, "tx", "P"), (1400, "rx", "drop:crc")]
    assert records[0].payload == bytes(range(39))
    for bad in ("12 rx S", "x rx S 00", "12 up S 00", "12 rx Z 00", "12 rx S 0g"):
        with pytest.raises(DecodeError):
            parse_traffic_line(bad)
