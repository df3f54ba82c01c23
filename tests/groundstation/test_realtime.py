"""The wall-clock loop (WallClock) flying a FlightSession on a fake wall clock, the debug link
cut, and the loop timer's figures.

The fake clock moves only when the loop sleeps, and the fake ground MCU steps with it: the loop
runs exactly as in real time, deterministically and without waiting.
"""

import gc
import signal

import pytest

from groundstation.events import (
    CycleAnswered,
    FlightEnded,
    KeyPressed,
    LinkBack,
    LinkLost,
    LoopReport,
    ModeChanged,
    Notice,
    PeerSeen,
)
from groundstation.links.cut import LinkCut
from groundstation.loop_timing import LoopTimer, timing_line
from groundstation.session import KILL_HOLD_US
from groundstation.teleop.modes import Mode
from groundstation.teleop.script import parse_key_script
from protocol.preset import load_preset
from protocol.serial_frame import FRAME_HEARTBEAT, SerialFramer
from protocol.serial_messages import Heartbeat
from tests.groundstation.fake_peer import FakeGroundMcu, FakeWallClock, fake_session

PARAMS = load_preset("kth")


class Silent:
    """A port nobody answers on."""

    def read_available(self):
        return b""

    def write(self, data):
        return len(data)


def flight(keys=None, *, mcu=None, transport=None, peer_timeout_s=3.0, duration_s=30.0,
           **clock):
    """A session on a serial link to ``mcu`` (or ``transport``), its fake wall clock, the
    loop on it, and the list the session's events go to."""
    mcu = mcu if mcu is not None or transport is not None else FakeGroundMcu(PARAMS)
    fake = FakeWallClock(mcu, **clock)
    session = fake_session(transport or mcu.host, PARAMS,
                           None if keys is None else parse_key_script(keys),
                           duration_s=duration_s, peer_timeout_s=peer_timeout_s,
                           timer=LoopTimer(PARAMS.rates.mcu_period_us, clock_ns=fake.now_ns),
                           link_label="loop://")
    events = []
    session.subscribe(events.append)
    return session, fake, fake.wall_clock(), events


def of_type(events, kind):
    return [e for e in events if isinstance(e, kind)]


def test_a_script_flown_on_the_wall_clock_loop():
    session, fake, wall, events = flight("t,wait:2,l,h,l")
    wall.run(session)
    assert session.end_reason == "script done" and session.pilot.mode is Mode.LANDED
    assert session.error is None and fake.mcu.plant.on_ground
    timing = session.timer.summary()
    # the fake vehicle sends a state every 10 ms; the loop polls every 1 ms
    assert timing["interval_ms"]["p50"] == pytest.approx(10.0, abs=0.01)
    assert timing["interval_ms"]["max"] == pytest.approx(10.0, abs=0.01)
    assert timing["poll_gap_ms"]["max"] == pytest.approx(1.0, abs=0.01)
    assert timing["late_cycles"] == 0 and timing["outages"] == 0
    assert timing["answers"] == session.health().states_received > 500
    assert "interval p50 10.00 ms" in timing_line(timing)
    # what the session told its listeners, in order
    assert isinstance(events[0], PeerSeen) and events[0].text == "the ground MCU answers (binary)"
    modes = of_type(events, ModeChanged)
    assert (modes[0].mode, modes[0].cause) == (Mode.ARMED, "t")
    assert isinstance(events[-1], FlightEnded) and events[-1].reason == "script done"
    # the loop's timing once a second of flight
    reports = of_type(events, LoopReport)
    assert [r.t_us for r in reports[:3]] == [1_000_000, 2_000_000, 3_000_000]
    assert len(reports) == session.now_us // 1_000_000
    assert reports[-1].summary["interval_ms"]["p50"] == pytest.approx(10.0, abs=0.01)


def test_the_collector_runs_off_the_loop_and_the_loop_leaves_things_as_they_were():
    session, fake, wall, _ = flight("t,l", duration_s=2.0)
    handler = signal.getsignal(signal.SIGINT)
    seen = []
    wall.run(session, service=lambda now_us: seen.append(gc.isenabled()))
    assert seen and not any(seen)            # automatic collection off during the flight
    assert session.timer.gc_collections >= 20  # young generation every 100 ms, by the loop
    assert gc.isenabled() and gc.get_freeze_count() == 0
    assert signal.getsignal(signal.SIGINT) is handler


def test_nobody_answering_ends_with_a_one_line_error_after_the_peer_timeout():
    session, fake, wall, events = flight("t", transport=Silent(), peer_timeout_s=1.5)
    wall.run(session)
    assert session.end_reason == "no answer"
    assert session.error.startswith("no answer from loop:// within 1.5 s")
    assert "\n" not in session.error
    assert 1.5 <= fake.t_ns / 1e9 < 1.51
    assert events[-1] == FlightEnded(session.now_us, "no answer", Mode.DISARMED, session.error)


def test_a_closed_port_ends_the_flight_with_the_reason():
    session, fake, wall, events = flight("t", close_at_s=1.0)
    wall.run(session)
    assert session.end_reason == "peer closed" and "peer closed" in session.error
    assert 1.0 <= fake.t_ns / 1e9 < 1.01       # at the first poll after the port went away
    assert events[-1].reason == "peer closed" and events[-1].error == session.error


def test_a_crash_in_the_loop_reaches_the_caller_and_the_process_is_left_as_it_was():
    session, fake, wall, _ = flight("t")
    handler = signal.getsignal(signal.SIGINT)

    def broken(sample, now_us):
        raise RuntimeError("controller bug")

    session.autopilot.answer = broken
    with pytest.raises(RuntimeError, match="controller bug"):
        wall.run(session)
    assert fake.t_ns < 10_000_000               # at the first state, not later
    assert gc.isenabled() and gc.get_freeze_count() == 0
    assert signal.getsignal(signal.SIGINT) is handler


def test_the_time_limit_stops_a_flight_that_would_go_on():
    session, fake, wall, _ = flight("t", duration_s=None)
    wall.run(session, limit_s=2.0)
    assert session.end_reason == "time limit" and 2.0 <= fake.t_ns / 1e9 < 2.002


def test_the_first_ctrl_c_lands_and_quits():
    session, fake, wall, events = flight("t", interrupt_at_s=[4.0])
    wall.run(session)
    assert session.end_reason == "quit" and session.pilot.mode is Mode.LANDED
    assert fake.mcu.plant.on_ground and not fake.mcu.armed
    notes = [e for e in of_type(events, Notice) if e.source == "key"]
    assert notes[0].text.startswith("Ctrl+C: landing (Ctrl+C again")
    assert notes[0].t_us == 4_000_000
    assert [e.result.key for e in of_type(events, KeyPressed)] == ["t", "esc"]


def test_a_second_ctrl_c_kills_the_motors_and_keeps_answering_before_it_stops():
    session, fake, wall, events = flight("t", interrupt_at_s=[4.0, 4.5])
    wall.run(session)
    assert session.end_reason == "Ctrl+C" and session.pilot.mode is Mode.KILL
    keys = of_type(events, KeyPressed)
    assert [e.result.key for e in keys] == ["t", "esc", "k", "k"]
    t_kill = keys[-1].t_us
    assert t_kill == 4_500_000
    ended = events[-1]
    assert isinstance(ended, FlightEnded) and ended.reason == "Ctrl+C"
    assert ended.t_us >= t_kill + KILL_HOLD_US
    answered = [e.t_us for e in of_type(events, CycleAnswered) if e.t_us > t_kill]
    assert answered[-1] >= t_kill + KILL_HOLD_US - 10_000     # answered all through the hold
    assert fake.mcu.commands[-1][1] == "kill" and not fake.mcu.armed
    assert "motors killed, stopping" in of_type(events, Notice)[-1].text


def test_ctrl_c_before_the_vehicle_answered_stops_at_once():
    session, fake, wall, events = flight("t", transport=Silent(), interrupt_at_s=[0.5])
    wall.run(session)
    assert session.end_reason == "Ctrl+C" and session.keys == []
    assert 0.5 <= fake.t_ns / 1e9 < 0.502


def test_a_debug_cut_under_the_link_is_link_lost_then_back_without_crc_errors():
    mcu = FakeGroundMcu(PARAMS)
    cut = LinkCut(mcu.host)
    session, fake, wall, events = flight("t,wait:4,h,l", mcu=mcu, transport=cut)

    def switch(now_us):
        cut.set(3_000_000 <= now_us < 3_300_000)   # pulled for 0.3 s, under the failsafe time

    wall.run(session, service=switch)
    lost, back = of_type(events, LinkLost), of_type(events, LinkBack)
    assert len(lost) == 1 and 3_250_000 <= lost[0].t_us <= 3_251_000
    assert len(back) == 1 and 3_300_000 < back[0].t_us <= 3_330_000  # within a few states
    modes = [e.mode for e in of_type(events, ModeChanged)]
    assert modes[:5] == [Mode.ARMED, Mode.FLYING, Mode.HOVER, Mode.LINK_LOST, Mode.HOVER]
    assert session.pilot.mode is Mode.LANDED
    h = session.health()
    assert h.crc_errors == 0 and h.failsafe_events == 0 and cut.bytes_dropped > 0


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
    line.incoming = [frame[:4]]                 # the cable comes out mid-frame
    assert cut.read_available() == b"" and cut.write(b"abc") == 3 and line.sent == []
    cut.set(False)
    line.incoming = [frame[4:], frame]          # ... and goes back in with its tail
    assert cut.read_available() == b"\x00"       # the tail is dropped, the delimiter kept
    assert cut.read_available() == frame
    cut.set(True)
    line.incoming = [frame]                     # out between two frames
    assert cut.read_available() == b""
    cut.set(False)
    line.incoming = [frame]
    assert cut.read_available() == frame        # the next frame is not lost
    framer = SerialFramer()
    framer.feed(b"\x00" + frame)
    assert framer.next_frame().type == FRAME_HEARTBEAT and framer.stats["crc"] == 0
    # counted: the head while cut, the write, the tail after, and the frame of the second cut
    assert cut.bytes_dropped == 4 + 3 + len(frame[4:]) - 1 + len(frame)


def test_loop_timer_statistics_late_cycles_and_outages():
    # per answer: the poll that read the state, the answer's start, and its end (ns)
    cycles = [(0, 0, 100_000), (9_950_000, 10_000_000, 10_200_000),
              (19_900_000, 20_000_000, 20_100_000), (519_950_000, 520_000_000, 520_300_000),
              (529_950_000, 530_000_000, 530_100_000)]
    readings = []
    timer = LoopTimer(10_000, clock_ns=lambda: readings.pop(0))

    def answer(poll_ns, start_ns, end_ns):
        readings[:] = [poll_ns, end_ns]
        timer.poll_started()
        timer.answered(start_ns)

    for cycle in cycles:
        answer(*cycle)
    summary = timer.summary()
    assert summary["answers"] == 5 and summary["outages"] == 1      # the 500 ms gap
    assert summary["interval_ms"]["p50"] == 10.0 and summary["interval_ms"]["max"] == 10.0
    assert summary["compute_ms"]["max"] == 0.3 and summary["compute_ms"]["min"] == 0.1
    assert summary["latency_ms"]["max"] == 0.35                      # from the poll's start
    assert summary["late_cycles"] == 0 and summary["polls"] == 5
    answer(545_000_000, 546_000_000, 546_100_000)                    # 16 ms: over 1.5 periods
    summary = timer.summary()
    assert summary["late_cycles"] == 1 and summary["interval_ms"]["max"] == 16.0
    assert summary["poll_gap_ms"]["max"] == 500.05
    assert "late cycles 1, outages 1" in timing_line(summary)
    # the last answers alone: the newest compute time (0.1 ms) and interval (16 ms)
    newest = timer.summary(last=1)
    assert newest["compute_ms"]["max"] == 0.1 and newest["interval_ms"]["min"] == 16.0
    assert timer.summary(last=100)["compute_ms"]["max"] == 0.3     # more than kept: all kept
