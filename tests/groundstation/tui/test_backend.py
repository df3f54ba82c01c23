"""RealtimeBackend (the control thread) on a fake wall clock, LinkCut, and the loop timer."""

import pytest

from groundstation.loop_timing import LoopTimer, timing_line
from groundstation.session import build_session
from groundstation.teleop.modes import Mode
from groundstation.teleop.script import parse_key_script
from groundstation.tui.backend import KILL_HOLD_US, LinkCut, RealtimeBackend
from protocol.preset import load_preset
from protocol.serial_frame import FRAME_HEARTBEAT, SerialFramer
from protocol.serial_messages import Heartbeat
from tests.groundstation.fake_peer import FakeGroundMcu, FakeWallClock

PARAMS = load_preset("kth")


def backend_for(mcu, keys=None, *, wall=None, **kw):
    wall = wall or FakeWallClock(mcu)
    timer = LoopTimer(clock_ns=wall.now_ns)
    session = build_session(mcu.host, PARAMS, timer=timer, duration_s=kw.pop("duration_s", 30),
                            script=None if keys is None else parse_key_script(keys))
    return RealtimeBackend(session, url="fake://", timer=timer, clock_ns=wall.now_ns,
                           sleep=wall.sleep, **kw), wall


def run_thread(backend):
    backend.start()
    backend._thread.join(60)
    assert not backend.running


def test_the_control_thread_flies_a_script_on_the_wall_clock():
    backend, wall = backend_for(FakeGroundMcu(PARAMS), "t,wait:2,l,h,l")
    run_thread(backend)
    s = backend.session
    assert s.end_reason == "script done" and s.pilot.mode is Mode.LANDED
    assert backend.error is None and backend.exception is None
    timing = backend.driver.timer.summary()
    # the fake vehicle sends a state every 10 ms; the loop polls every 1 ms
    assert timing["interval_ms"]["p50"] == pytest.approx(10.0, abs=0.01)
    assert timing["poll_gap_ms"]["max"] == pytest.approx(1.0, abs=0.01)
    assert timing["frames"] == s.link.health_estimator.states_received
    assert "interval p50 10.00 ms" in timing_line(timing)
    snap = backend.snapshot()
    assert snap.done and snap.mode is Mode.LANDED
    assert [e.text for e in snap.events][:2] == ["link up: the ground MCU answers", "ARMED (t)"]


def test_nobody_answering_ends_with_an_error():
    class Silent:
        def read_available(self):
            return b""

        def write(self, data):
            return len(data)

    wall = FakeWallClock()
    session = build_session(Silent(), PARAMS)
    backend = RealtimeBackend(session, url="loop://", peer_timeout_s=1.5, clock_ns=wall.now_ns,
                              sleep=wall.sleep)
    run_thread(backend)
    assert session.end_reason == "no answer"
    assert backend.error.startswith("no answer from loop:// within 1.5 s")
    assert 1.5 <= wall.t_ns / 1e9 < 1.51


def test_a_closed_port_ends_with_the_reason():
    mcu = FakeGroundMcu(PARAMS)
    backend, wall = backend_for(mcu, "t", wall=FakeWallClock(mcu, close_at_s=1.0))
    run_thread(backend)
    assert backend.session.end_reason == "peer closed" and "peer closed" in backend.error


def test_a_crash_in_the_thread_is_kept_for_the_caller():
    mcu = FakeGroundMcu(PARAMS)
    backend, _ = backend_for(mcu)

    def broken(*args):
        raise RuntimeError("controller bug")

    backend.session.link.on_state = broken
    run_thread(backend)
    assert isinstance(backend.exception, RuntimeError) and backend.session.end_reason == "error"


def test_quit_now_kills_and_keeps_answering_until_the_kill_went_out():
    mcu = FakeGroundMcu(PARAMS)
    backend, wall = backend_for(mcu, "t,wait:3", duration_s=None)
    driver = backend.driver
    # fly on the calling thread (same code path, no thread needed to check the sequence)
    t_us = 0
    while backend.session.pilot.mode is not Mode.HOVER:
        t_us += 1000
        mcu.step_to(t_us)
        driver.poll(t_us)
    driver.quit_now(t_us, "Ctrl+C")
    assert backend.session.done and backend.session.end_reason == "Ctrl+C"
    assert backend.session.pilot.mode is Mode.KILL
    assert not driver.finished(t_us) and driver.finished(t_us + KILL_HOLD_US)
    while not driver.finished(t_us):
        t_us += 1000
        mcu.step_to(t_us)
        driver.poll(t_us)
    mcu.step_to(t_us + 20_000)
    assert not mcu.armed and mcu.commands[-1][1] == "kill"


def test_link_cut_drops_both_ways_and_resumes_at_a_frame_boundary():
    frame = SerialFramer().encode(FRAME_HEARTBEAT, Heartbeat("ground_mcu").encode())

    class Line:
        def __init__(self):
            self.incoming, self.sent = [], []

        def read_available(self):
            return self.incoming.pop(0) if self.incoming else b""

        def write(self, data):
            self.sent.append(data)
            return len(data)

    line = Line()
    cut = LinkCut(line)
    cut.set(True)
    line.incoming = [frame]
    assert cut.read_available() == b"" and cut.write(b"abc") == 3 and line.sent == []
    cut.set(False)
    line.incoming = [frame[4:], frame]          # the cable goes back in mid-frame
    assert cut.read_available() == b"\x00"       # the tail is dropped, the delimiter kept
    assert cut.read_available() == frame
    framer = SerialFramer()
    framer.feed(b"\x00" + frame)
    assert framer.next_frame().type == FRAME_HEARTBEAT and framer.stats["crc"] == 0
    assert cut.bytes_dropped == len(frame) + 3 + len(frame[4:]) - 1


def test_loop_timer_statistics_and_outages():
    clock = iter([0, 100_000, 10_000_000, 10_200_000, 20_000_000, 20_100_000,
                  520_000_000, 520_300_000, 530_000_000, 530_100_000])
    timer = LoopTimer(clock_ns=lambda: next(clock))
    handler = timer.wrap(lambda l_pkt, q_pkt, now_us: b"answer")
    for _ in range(5):
        assert handler(b"l", b"q", 0) == b"answer"
    summary = timer.summary()
    assert summary["frames"] == 5 and summary["outages"] == 1      # the 500 ms gap
    assert summary["interval_ms"]["p50"] == 10.0 and summary["interval_ms"]["max"] == 10.0
    assert summary["compute_ms"]["max"] == 0.3 and summary["compute_ms"]["min"] == 0.1
