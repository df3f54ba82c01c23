"""Every flight is recorded: tlog (read back with pymavlink) and the serial traffic line log."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink import mavutil

from groundstation.cli.main import main
from groundstation.flight import FlightSpec, build_flight
from groundstation.links import registry
from groundstation.links.registry import LinkKind, LinkRequest, OpenedLink
from groundstation.links.serial_link import SerialLink
from groundstation.links.serial_open import open_traffic_log
from groundstation.telemetry.recorder import default_log_path
from groundstation.telemetry.tlog import read_tlog
from groundstation.telemetry.traffic_log import TrafficLog, parse_traffic_line
from groundstation.teleop.script import parse_key_script
from protocol.preset import load_preset
from protocol.serial_frame import FRAME_HEARTBEAT, SerialFramer
from protocol.serial_messages import Heartbeat
from tests.groundstation.fake_peer import FakeGroundMcu

PARAMS = load_preset("kth")
REPO = Path(__file__).resolve().parents[3]
EPOCH_US = 1_700_000_000_000_000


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


def serial_log_of(tlog: Path) -> Path:
    return tlog.with_name(f"{tlog.stem}.serial.log")


def traffic_records(path):
    return [r for r in map(parse_traffic_line, Path(path).read_text().splitlines()) if r]


class FakeMcuClock:
    """The fake ground MCU and the session stepped together on one simulated clock."""

    realtime = False
    POLL_US = 1000

    def __init__(self, mcu: FakeGroundMcu):
        self.mcu = mcu
        self.t_us = 0

    def now_us(self) -> int:
        return self.t_us

    def attach(self, session) -> None:
        pass

    def run(self, session, *, limit_s=None, service=None, wake_fds=()) -> None:
        end_us = round((limit_s or 60.0) * 1e6)
        while self.t_us <= end_us and not session.done:
            self.mcu.step_to(self.t_us)
            session.poll(self.t_us)
            self.t_us += self.POLL_US


def open_fake_mcu(target: str, request: LinkRequest) -> OpenedLink:
    """A serial link (with its traffic log) to a :class:`FakeGroundMcu` over memory lines."""
    mcu = FakeGroundMcu(request.params)
    traffic = open_traffic_log(request)
    link = SerialLink(mcu.host, fmt=request.fmt,
                      expected_rate_hz=float(request.params.rates.mcu_hz), traffic=traffic)
    return OpenedLink(link, "fake ground MCU", FakeMcuClock(mcu),
                      closers=[traffic.close] if traffic is not None else [])


@pytest.fixture
def fake_mcu_kind():
    registry.register(LinkKind("fakemcu", ("fakemcu",), f"{__name__}:open_fake_mcu",
                               "a fake ground MCU over memory lines"))
    yield
    registry.unregister("fakemcu")


def test_a_recorded_flight_reads_back_with_pymavlink_and_matches_the_wire(tmp_path,
                                                                          fake_mcu_kind):
    tlog = tmp_path / "flight.tlog"
    flight = build_flight(FlightSpec(url="fakemcu:", script=parse_key_script("t,w,l,h,l"),
                                     duration_s=20, log_path=tlog))
    flight.recorder.set_epoch(EPOCH_US)
    mcu = flight.clock.mcu
    session = flight.session
    try:
        flight.run(limit_s=20)
    finally:
        flight.close()
    counts, texts = message_types(tlog)
    health = session.health()
    states = health.states_received
    # one ATTITUDE, LOCAL_POSITION_NED and SERVO_OUTPUT_RAW per answered state
    assert counts["ATTITUDE"] == counts["LOCAL_POSITION_NED"] == counts["SERVO_OUTPUT_RAW"] \
        == states > 500
    assert 0 < counts["POSITION_TARGET_LOCAL_NED"] < states      # only while flying
    assert abs(counts["HEARTBEAT"] - states / 100) <= 1         # 1 Hz
    assert "mode HOVER (h)" in texts and "mode LANDED (landed)" in texts
    assert "refused l: land from HOVER: press H first" in texts  # the first L, from FLYING
    assert texts[-1].startswith("end: script done")
    # the traffic log has every frame that crossed, byte for byte
    records = traffic_records(serial_log_of(tlog))
    rx_s = [r for r in records if r.direction == "rx" and r.kind == "S"]
    tx_p = [r for r in records if r.direction == "tx" and r.kind == "P"]
    assert len(rx_s) == states and len(tx_p) == health.sent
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
    assert stamps == sorted(stamps) and EPOCH_US <= stamps[0]
    assert stamps[-1] <= EPOCH_US + session.now_us


def test_the_stream_joined_halfway_is_not_a_crc_error_in_the_traffic_log(tmp_path):
    path = tmp_path / "f.serial.log"
    frame = SerialFramer().encode(FRAME_HEARTBEAT, Heartbeat("ground_mcu").encode())

    class Half:
        def __init__(self):
            self.chunks = [frame[5:], frame]

        def read_available(self):
            return self.chunks.pop(0) if self.chunks else b""

        def write(self, data):
            return len(data)

    traffic = TrafficLog(path)
    link = SerialLink(Half(), traffic=traffic)
    link.poll(1000)
    link.poll(2000)
    link.close()
    traffic.close()
    records = traffic_records(path)
    assert [r.kind for r in records if r.direction == "rx"] == ["H"]
    assert link.drops["startup"] == 1 and link.health(2000).crc_errors == 0


def test_a_killed_writer_leaves_a_log_readable_up_to_its_last_record(tmp_path):
    # a flight process killed with SIGKILL mid-flight: what it wrote is there and parses
    tlog = tmp_path / "crash.tlog"
    code = (
        "import os, signal\n"
        "from groundstation.events import CycleAnswered\n"
        "from groundstation.telemetry.recorder import FlightRecorder\n"
        "from groundstation.telemetry.traffic_log import TrafficLog\n"
        "from protocol.state_packets import StateSample\n"
        f"rec = FlightRecorder({str(tlog)!r}, epoch_us=0)\n"
        f"traffic = TrafficLog({str(serial_log_of(tlog))!r})\n"
        "s = StateSample(roll_rad=0, pitch_rad=0, yaw_rad=0, p_rad_s=0, q_rad_s=0, r_rad_s=0,"
        " u_m_s=0, v_m_s=0, w_m_s=0, z_m=-1.0, armed=True)\n"
        "for k in range(300):\n"
        "    rec(CycleAnswered(k * 10_000, s, (1500,) * 4, None, None))\n"
        "    traffic.frame(k * 10_000, 'rx', 0x53, b'x')\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                          env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=60)
    assert proc.returncode == -9, proc.stderr.decode()
    counts, _ = message_types(tlog)
    assert counts["ATTITUDE"] == 300 and counts["LOCAL_POSITION_NED"] == 300
    assert counts["SERVO_OUTPUT_RAW"] == 300
    assert len(traffic_records(serial_log_of(tlog))) == 300


def test_fly_headless_log_records_the_embedded_flight(tmp_path, capsys):
    tlog = tmp_path / "runs" / "hl.tlog"
    out = tmp_path / "r.json"
    assert main(["fly", "--headless", "--keys", "t,w,l,h,l", "--key-interval", "0.5",
                 "--log", str(tlog), "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["log"] == {"tlog": str(tlog), "traffic": str(serial_log_of(tlog))}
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
    sibling = LinkRequest(PARAMS, log_path=first).sibling_log("serial.log")
    assert sibling == serial_log_of(first) and sibling.name == first.stem + ".serial.log"
