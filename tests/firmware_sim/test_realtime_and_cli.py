"""Bridges and the quadsim command in-process, on a fake wall clock (no sleeping, no wall time)."""

import json
import os
import tty
from types import SimpleNamespace

import pytest

from firmware_sim import cli, realtime
from firmware_sim.scheduler import Scheduler, WallPacer
from firmware_sim.vehicle import ArduinoVehicle
from protocol.pwm import PwmCommand, encode_pwm
from protocol.serial_frame import FRAME_PWM, FRAME_STATE, SerialFramer
from protocol.serial_messages import decode_message

from .mcu.conftest import KTH


class FakeWall:
    """A monotonic clock that only moves when the pacer sleeps."""

    def __init__(self):
        self.ns = 0

    def sleep(self, s):
        self.ns += int(s * 1e9)

    def monotonic_ns(self):
        return self.ns


def fake_pacer():
    wall = FakeWall()
    return WallPacer(sleep=wall.sleep, monotonic_ns=wall.monotonic_ns)


def read_all(fd) -> bytes:
    out = b""
    while True:
        try:
            chunk = os.read(fd, 4096)
        except BlockingIOError:
            return out
        if not chunk:
            return out
        out += chunk


def test_pty_bridge_carries_frames_both_ways_and_a_closed_peer_stops_the_run():
    sched = Scheduler()
    vehicle = ArduinoVehicle(sched, KTH, estimator="truth")  # arms at once: no fix to wait for
    bridge = realtime.PtyBridge()
    realtime.attach_bridge(sched, vehicle.host, bridge)
    sched.run_until(100_000, fake_pacer())          # nobody has the pty open: bytes dropped
    assert bridge.bytes_dropped > 0 and bridge.bytes_out == 0
    peer = os.open(bridge.endpoint, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(peer)
    framer = SerialFramer()
    try:
        for _ in range(30):
            sched.run_for(10_000, fake_pacer())
            framer.feed(read_all(peer))
            while (frame := framer.next_frame()) is not None:
                if frame.type == FRAME_STATE:
                    seq = decode_message(frame).seq
                    os.write(peer, framer.encode(FRAME_PWM, encode_pwm(
                        PwmCommand(seq, (1000,) * 4, "arm"))))
        assert vehicle.drone.failsafe.armed
        assert bridge.bytes_in > 0 and bridge.bytes_out > 0
    finally:
        os.close(peer)
    report = realtime.run_realtime(sched, bridge, 5.0, pacer=fake_pacer())
    assert report.reason == "peer closed" and report.sim_s < 0.01
    bridge.close()


def test_run_realtime_reports_lateness_from_the_pacer():
    sched = Scheduler()
    ArduinoVehicle(sched, KTH)
    wall = FakeWall()

    def slow_sleep(s):                                # oversleeps by 2 ms each time
        wall.ns += int(s * 1e9) + 2_000_000

    pacer = WallPacer(sleep=slow_sleep, monotonic_ns=wall.monotonic_ns)
    bridge = realtime.TcpBridge(0)
    try:
        report = realtime.run_realtime(sched, bridge, 0.2, pacer=pacer)
    finally:
        bridge.close()
    assert report.reason == "duration" and report.sim_s == pytest.approx(0.2)
    assert report.late_us_max >= 2_000 and report.late_events > 0
    assert sum(report.late_histogram) == sched.stats.events
    assert sum(report.late_histogram[1:]) == report.late_events
    assert 0.0 < report.late_max_at_s <= 0.2           # when, within the run


def test_the_summary_keeps_the_late_events_and_ends_with_the_lateness_histogram():
    sched = Scheduler()
    vehicle = ArduinoVehicle(sched, KTH)
    bridge = SimpleNamespace(bytes_in=10, bytes_out=20, bytes_dropped=0)
    report = realtime.RunReport(sim_s=2.0, wall_s=2.0, reason="duration", late_us_max=12_345,
                                late_events=6, bridge=bridge,
                                late_histogram=(994, 3, 2, 0, 1, 0, 0, 0), late_max_at_s=1.25)
    stats = vehicle.stats()
    line = cli.summary_line(stats, report)
    assert line.startswith("quadsim: stopped (duration) after 2.0 s: radio sent 0")
    assert "pwm_valid 0, pwm_rejected 0;" in line
    stats["drone"]["pwm_rejected"] = {"tag": 1, "replay": 2, "malformed": 0}
    assert "pwm_rejected 3 (replay 2, tag 1);" in cli.summary_line(stats, report)
    assert "peer in 10 B out 20 B dropped 0 B" in line
    assert line.endswith("max late 12345 us at 1.25 s (6 late events); late histogram ms "
                         "<=1:994 1-2:3 "
                         "2-5:2 5-10:0 10-20:1 20-50:0 50-100:0 >100:0")
    assert "\n" not in line


def test_lockstep_prints_the_vehicle_stats_as_json(capsys):
    assert cli.main(["--vehicle", "arduino", "--lockstep", "--duration", "1",
                     "--loss", "iid:p=0.1", "--seed", "5"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["drone"]["cycles"] == 100 and stats["radio"]["retransmits"] > 0
    assert stats["drone"]["armed"] is False


@pytest.mark.parametrize("argv, text", [
    (["--vehicle", "pixhawk", "--pty"], "pixhawk vehicle speaks MAVLink over UDP"),
    (["--mavlink", "udpout:127.0.0.1:14550"], "are for --vehicle pixhawk"),
    (["--lockstep", "--duration", "1", "--pty"], "cannot bridge"),
    (["--failsafe-timeout", "0"], "must be > 0"),
    (["--baud", "12"], "must be >= 300 and <= 4000000"),
    (["--serial-error-rate", "1.5"], "must be >= 0 and <= 1"),
    (["--lockstep", "--duration", "0.1", "--seed", "-1"], "--seed: must be >= 0"),
    (["--tcp", "70000"], "must be >= 0 and <= 65535"),
    (["--preset", "nope", "--lockstep", "--duration", "1"], "no such preset"),
    (["--format", "ascii", "--pwm-key", "k"], "needs --format binary"),
    (["--serial", "nosuchscheme://x"], "cannot open"),
])
def test_bad_arguments_give_one_line_and_status_2(argv, text, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert text in err and err.count("\n") == 1


def test_key_files_must_hold_64_hex_characters(tmp_path, capsys):
    bad = tmp_path / "bad.key"
    bad.write_text("abcd")
    bad.chmod(0o600)
    assert cli.main(["--pwm-key", str(bad), "--lockstep", "--duration", "0.1"]) == 2
    assert "64 hexadecimal characters" in capsys.readouterr().err
    good = tmp_path / "good.key"
    good.write_text("11" * 32 + "\n")
    good.chmod(0o644)
    assert cli.main(["--pwm-key", str(good), "--lockstep", "--duration", "0.1"]) == 2
    assert "chmod 600" in capsys.readouterr().err  # a secret others can read is refused
    good.chmod(0o600)
    assert cli.read_pwm_key(good) == b"\x11" * 32
    assert cli.main(["--pwm-key", str(tmp_path / "missing"), "--lockstep",
                     "--duration", "0.1"]) == 2


def test_a_damaged_memory_of_accepted_counters_is_refused_in_one_line(tmp_path, capsys):
    key = tmp_path / "pwm.key"
    key.write_text("11" * 32 + "\n")
    key.chmod(0o600)
    (tmp_path / "pwm.key.accepted").write_text("not a counter\n")
    assert cli.main(["--pwm-key", str(key), "--lockstep", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err
    assert "damaged" in err and "pwm.key.accepted" in err and err.count("\n") == 1
    (tmp_path / "pwm.key.accepted").unlink()
    assert cli.main(["--pwm-key", str(key), "--lockstep", "--duration", "0.1"]) == 0
