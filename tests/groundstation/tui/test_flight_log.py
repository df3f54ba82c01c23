"""Every flight is recorded: tlog (read back with pymavlink) and the serial traffic line log."""

import json
import os
import subprocess
import sys
from pathlib import Path

from pymavlink import mavutil

from groundstation.cli.main import main
from groundstation.session import build_session
from groundstation.telemetry import parse_traffic_line, read_tlog
from groundstation.telemetry.recorder import FlightRecorder, default_log_path, traffic_path_for
from groundstation.teleop.script import parse_key_script
from protocol.preset import load_preset
from protocol.serial_frame import FRAME_HEARTBEAT, SerialFramer
from protocol.serial_messages import Heartbeat
from tests.groundstation.fake_peer import FakeGroundMcu, run_lockstep

PARAMS = load_preset("kth")
REPO = Path(__file__).resolve().parents[3]


def message_types(path):
    conn = mavutil.mavlink_connection(str(path))
    counts = {}
    texts = []
    while (msg := conn.recv_match()) is not None:
        kind = msg.get_type()
        counts[kind] = counts.get(kind, 0) + 1
        if kind == "STATUSTEXT":
            texts.append(msg.text)
    return counts, texts


def traffic_records(path):
    return [r for r in map(parse_traffic_line, Path(path).read_text().splitlines()) if r]


def test_a_recorded_flight_reads_back_with_pymavlink_and_matches_the_wire(tmp_path):
    tlog = tmp_path / "flight.tlog"
    recorder = FlightRecorder(tlog, epoch_us=1_700_000_000_000_000)
    mcu = FakeGroundMcu(PARAMS)
    session = build_session(mcu.host, PARAMS, script=parse_key_script("t,w,l,h,l"),
                            duration_s=20, recorder=recorder)
    run_lockstep(session, mcu, until_s=20)
    recorder.close(session)
    counts, texts = message_types(tlog)
    states = session.link.health(session.now_us).states_received
    # one ATTITUDE, LOCAL_POSITION_NED and SERVO_OUTPUT_RAW per answered state
    assert counts["ATTITUDE"] == counts["LOCAL_POSITION_NED"] == counts["SERVO_OUTPUT_RAW"] \
        == states > 500
    assert 0 < counts["POSITION_TARGET_LOCAL_NED"] < states      # only while flying
    assert abs(counts["HEARTBEAT"] - states / 100) <= 1         # 1 Hz
    assert "mode HOVER (h)" in texts and "mode LANDED (landed)" in texts
    assert "refused l: land from HOVER: press H first" in texts  # the first L, from FLYING
    assert texts[-1].startswith("end: script done")
    # the traffic log has every frame that crossed, byte for byte
    records = traffic_records(traffic_path_for(tlog))
    rx_s = [r for r in records if r.direction == "rx" and r.kind == "S"]
    tx_p = [r for r in records if r.direction == "tx" and r.kind == "P"]
    assert len(rx_s) == states and len(tx_p) == session.link.health_estimator.sent
    assert sum(1 for r in records if r.kind == "H") > 0
    wire = b"".join(mcu.host.written)
    framer = SerialFramer()
    framer.feed(wire)
    sent = []
    while (f := framer.next_frame()) is not None:
        sent.append((f.type, f.payload))
    assert [(ord(r.kind), r.payload) for r in records if r.direction == "tx"] == sent
    assert all(r.t_us <= session.now_us for r in records)
    # timestamps: the epoch plus flight time
    stamps = [t for t, _ in read_tlog(tlog)]
    assert stamps == sorted(stamps) and stamps[0] >= 1_700_000_000_000_000


def test_the_stream_joined_halfway_is_not_a_crc_error_in_the_traffic_log(tmp_path):
    recorder = FlightRecorder(tmp_path / "f.tlog")
    frame = SerialFramer().encode(FRAME_HEARTBEAT, Heartbeat("ground_mcu").encode())

    class Half:
        def __init__(self):
            self.chunks = [frame[5:], frame]

        def read_available(self):
            return self.chunks.pop(0) if self.chunks else b""

        def write(self, data):
            return len(data)

    tapped = recorder.tap(Half())
    tapped.read_available()
    tapped.read_available()
    recorder._traffic(1000)
    recorder.close()
    records = traffic_records(recorder.traffic_path)
    assert [r.kind for r in records] == ["H"]


def test_a_killed_writer_leaves_a_log_readable_up_to_its_last_record(tmp_path):
    # a flight process killed with SIGKILL mid-flight: what it wrote is there and parses
    tlog = tmp_path / "crash.tlog"
    code = (
        "import os, signal\n"
        "from groundstation.telemetry.recorder import FlightRecorder\n"
        "from protocol.state_packets import StateSample\n"
        f"rec = FlightRecorder({str(tlog)!r}, epoch_us=0)\n"
        "s = StateSample(roll_rad=0, pitch_rad=0, yaw_rad=0, p_rad_s=0, q_rad_s=0, r_rad_s=0,"
        " u_m_s=0, v_m_s=0, w_m_s=0, z_m=-1.0)\n"
        "for k in range(300):\n"
        "    rec.telemetry.state(k * 10_000, s, armed=True)\n"
        "    rec.traffic.frame(k * 10_000, 'rx', 0x53, b'x')\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                          env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=60)
    assert proc.returncode == -9
    counts, _ = message_types(tlog)
    assert counts["ATTITUDE"] == 300 and counts["LOCAL_POSITION_NED"] == 300
    assert len(traffic_records(traffic_path_for(tlog))) == 300


def test_fly_headless_log_records_the_embedded_flight(tmp_path, capsys):
    tlog = tmp_path / "runs" / "hl.tlog"
    out = tmp_path / "r.json"
    assert main(["fly", "--headless", "--keys", "t,w,l,h,l", "--key-interval", "0.5",
                 "--log", str(tlog), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["log"] == {"tlog": str(tlog), "traffic": str(traffic_path_for(tlog))}
    counts, texts = message_types(tlog)
    assert counts["ATTITUDE"] == result["link"]["states_received"]
    assert texts[-1] == "end: script done, LANDED"
    assert any(t.startswith("refused l:") for t in texts)


def test_default_log_paths_are_under_runs_and_unique(tmp_path):
    first = default_log_path(tmp_path / "runs")
    assert first.parent == tmp_path / "runs" and first.suffix == ".tlog"
    first.parent.mkdir()
    first.touch()
    assert default_log_path(tmp_path / "runs") != first
    assert traffic_path_for(first).name == first.stem + ".serial.log"
