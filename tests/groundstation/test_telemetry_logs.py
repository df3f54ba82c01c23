"""Telemetry logs: standard tools' parser reads our tlog; logs survive a torn last record; the
flight recorder turns the session's events into records; the serial link keeps its traffic log."""

import math

import pytest
from pymavlink import mavutil

from groundstation.events import (
    CycleAnswered,
    FailsafeReported,
    FlightEnded,
    KeyPressed,
    LinkBack,
    LinkLost,
    LoopReport,
    ModeChanged,
    Notice,
    PeerSeen,
)
from groundstation.links.serial_link import SerialLink
from groundstation.telemetry.recorder import MODE_INDEX, FlightRecorder
from groundstation.telemetry.tlog import TelemetryLogger, TlogWriter, read_tlog
from groundstation.telemetry.traffic_log import TrafficLog, parse_traffic_line
from groundstation.teleop.modes import Mode
from groundstation.teleop.pilot import KeyResult
from protocol.errors import DecodeError
from protocol.state_packets import StateSample, encode_state
from tests.groundstation.fake_peer import Answerer, HostEnd, MemoryLine, state_frame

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


def read_messages(path):
    conn = mavutil.mavlink_connection(str(path))
    out = []
    while (msg := conn.recv_match()) is not None:
        out.append(msg)
    return out


def test_the_recorder_turns_the_sessions_events_into_records(tmp_path):
    path = tmp_path / "events.tlog"
    rec = FlightRecorder(path, epoch_us=1_700_000_000_000_000)
    pwm = (1500, 1510, 1490, 1505)
    summary = {"interval_ms": {"p50": 10.0, "p99": 11.5, "max": 14.0},
               "latency_ms": {"p50": 0.2, "p99": 0.6, "max": 1.5},
               "late_cycles": 2, "outages": 0}
    for event in (
            PeerSeen(0, "the ground MCU answers (binary)"),
            CycleAnswered(0, SAMPLE, pwm, None, None),
            ModeChanged(500_000, Mode.HOVER, "h", "hovering"),
            CycleAnswered(1_000_000, SAMPLE, pwm, (1.0, 2.0, -1.5), 0.5),
            KeyPressed(1_100_000, KeyResult("l", "refused", "land from HOVER: press H first",
                                            Mode.FLYING)),
            KeyPressed(1_150_000, KeyResult("h", "ok", "hovering", Mode.HOVER)),
            LoopReport(1_200_000, summary),
            LinkLost(1_300_000),
            LinkBack(1_500_000, 0.2),
            FailsafeReported(1_600_000),
            Notice(1_700_000, "Ctrl+C: landing", 4, "key"),
            FlightEnded(1_800_000, "quit", Mode.LANDED)):
        rec(event)
    rec.close()
    rec(LinkLost(2_000_000))                    # after close: ignored, not an error
    messages = read_messages(path)
    texts = [m.text for m in messages if m.get_type() == "STATUSTEXT"]
    assert texts == ["link up: the ground MCU answers (binary)", "mode HOVER (h)",
                     "refused l: land from HOVER: press H first",
                     "LINK LOST: no state from the drone", "link back: states again after 0.2 s",
                     "drone reports failsafe: motors off", "Ctrl+C: landing",
                     "end: quit, LANDED"]
    # the heartbeat carries the mode the flight is in
    beats = [m for m in messages if m.get_type() == "HEARTBEAT"]
    assert [b.custom_mode for b in beats] == [MODE_INDEX[Mode.DISARMED], MODE_INDEX[Mode.HOVER]]
    targets = [m for m in messages if m.get_type() == "POSITION_TARGET_LOCAL_NED"]
    assert len(targets) == 1 and (targets[0].x, targets[0].z) == (1.0, -1.5)
    assert sum(m.get_type() == "SERVO_OUTPUT_RAW" for m in messages) == 2
    values = {m.name: m.value for m in messages if m.get_type() == "NAMED_VALUE_FLOAT"}
    assert values == {"loop_p99": 11.5, "loop_max": 14.0, "lat_p99": pytest.approx(0.6),
                      "lat_max": 1.5, "late_cyc": 2.0, "outages": 0.0}


def test_the_serial_link_logs_what_it_read_wrote_and_dropped(tmp_path):
    path = tmp_path / "f.serial.log"
    rx, tx = MemoryLine(), MemoryLine()
    link = SerialLink(HostEnd(rx, tx), traffic=TrafficLog(path))
    Answerer(link)
    good = state_frame(SAMPLE)
    bad = bytearray(good)
    bad[20] ^= 0x40                             # a data byte: the CRC fails
    rx.write(good)
    link.poll(1000)
    rx.write(bytes(bad) + good)
    link.poll(11_000)
    link.close()
    records = [r for r in map(parse_traffic_line, path.read_text().splitlines()) if r]
    frames = [r for r in records if not r.kind.startswith("drop:")]
    assert [(r.t_us, r.direction, r.kind) for r in frames] == [
        (1000, "rx", "S"), (1000, "tx", "P"), (1000, "tx", "H"),
        (11_000, "rx", "S"), (11_000, "tx", "P")]
    assert [(r.t_us, r.kind) for r in records if r.kind.startswith("drop:")] == [
        (11_000, "drop:crc")]
    l_pkt, q_pkt = encode_state(SAMPLE)
    assert frames[0].payload == l_pkt + q_pkt   # packet L then packet Q, as received
