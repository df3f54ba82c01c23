"""SerialLink on scripted byte streams: one 'P' per 'S', counted drops, LINK LOST timing."""

import numpy as np
import pytest

from groundstation.links.serial_link import SerialLink
from protocol.pwm import PwmCommand, decode_pwm, encode_pwm
from protocol.serial_frame import FRAME_ERROR, FRAME_HEARTBEAT, FRAME_PWM, SerialFramer
from protocol.serial_messages import ErrorReport, Heartbeat
from tests.groundstation.fake_peer import HostEnd, MemoryLine, state_frame, state_sample

PERIOD_US = 10_000


class Answerer:
    """on_state double: answers each state with a PWM payload carrying its seq."""

    def __init__(self, command="none"):
        self.calls = []
        self.command = command

    def __call__(self, l_pkt, q_pkt, now_us):
        seq = l_pkt[1]
        self.calls.append((now_us, seq))
        return encode_pwm(PwmCommand(seq=seq, pwm_us=(1100, 1200, 1300, 1400),
                                     command=self.command))


def make_link(**kw):
    rx, tx = MemoryLine(), MemoryLine()
    host = HostEnd(rx, tx)
    answer = Answerer()
    link = SerialLink(host, answer, **kw)
    return link, rx, tx, answer


def written_frames(tx: MemoryLine):
    framer = SerialFramer()
    framer.feed(tx.take())
    frames = []
    while (f := framer.next_frame()) is not None:
        frames.append(f)
    return frames


def test_every_state_frame_is_answered_by_one_pwm_frame_for_its_seq():
    link, rx, tx, answer = make_link()
    for k in range(20):
        rx.write(state_frame(state_sample(seq=k, t_ms=10 * k)))
        link.poll(k * PERIOD_US)
    frames = written_frames(tx)
    pwm = [decode_pwm(f.payload) for f in frames if f.type == FRAME_PWM]
    assert [c.seq for c in pwm] == list(range(20))
    assert all(c.pwm_us == (1100, 1200, 1300, 1400) for c in pwm)
    assert link.health(20 * PERIOD_US).sent == 20


def test_several_states_in_one_read_get_one_answer_each_in_order():
    link, rx, tx, answer = make_link()
    for k in range(5):
        rx.write(state_frame(state_sample(seq=k, t_ms=10 * k)))
    link.poll(0)
    assert [seq for _, seq in answer.calls] == [0, 1, 2, 3, 4]
    assert sum(f.type == FRAME_PWM for f in written_frames(tx)) == 5


def test_garbage_and_one_percent_corruption_are_counted_drops_never_exceptions():
    rng = np.random.default_rng(7)
    frames = [state_frame(state_sample(seq=k % 256, t_ms=(10 * k) & 0xFFFF))
              for k in range(2000)]
    wire = bytearray(b"".join(frames))
    starts = np.cumsum([0] + [len(f) for f in frames])
    hit = rng.random(len(wire)) < 0.01
    for i in np.flatnonzero(hit):
        wire[i] ^= int(rng.integers(1, 256))
    # garbage between frames: 500 random bytes and a delimiter in front of frame 1000
    garbage = rng.integers(0, 256, 500, dtype=np.uint8).tobytes() + b"\x00"
    cut = int(starts[1000])
    wire = wire[:cut] + garbage + wire[cut:]
    link, rx, tx, answer = make_link()
    for i in range(0, len(wire), 37):  # arbitrary chunking
        rx.write(bytes(wire[i:i + 37]))
        link.poll(i)
    # a frame survives if none of its bytes, nor the delimiter before it, was hit
    clean = [k for k in range(2000)
             if not hit[starts[k]:starts[k + 1]].any() and (k == 0 or not hit[starts[k] - 1])]
    assert [seq for _, seq in answer.calls] == [k % 256 for k in clean]
    # every run of lost frames is at least one counted drop (merged frames may be one)
    lost = sorted(set(range(2000)) - set(clean))
    runs = sum(1 for i, k in enumerate(lost) if i == 0 or lost[i - 1] != k - 1)
    h = link.health(len(wire))
    drops = dict(h.drops)
    assert len(lost) > 500  # 1 % of bytes hits about a third of 44-byte frames
    assert sum(drops.values()) >= runs + 1  # + the garbage
    assert drops["crc"] > 0 and drops["cobs"] > 0 and h.crc_errors == drops["crc"]
    assert h.serial_resyncs == sum(v for k, v in drops.items()
                                   if k in ("crc", "cobs", "oversize", "unknown_type",
                                            "bad_payload"))


def test_link_lost_between_quarter_second_and_one_poll_period_after_the_last_state():
    poll_us = 3_000
    link, rx, tx, answer = make_link()
    t_last = None
    declared = None
    t = 0
    k = 0
    while t < 1_500_000:
        if t <= 400_000 and t % PERIOD_US == 0:
            rx.write(state_frame(state_sample(seq=k, t_ms=t // 1000)))
            k += 1
            t_last = t
        link.poll(t)
        if link.lost and declared is None:
            declared = t
        t += 1_000 if t < 400_000 else poll_us
    assert declared is not None
    assert t_last + 250_000 <= declared < t_last + 250_000 + poll_us
    h = link.health(declared)
    assert h.link_lost and h.status == "lost" and h.lost_events == 1


def test_no_pwm_while_lost_and_recovery_is_flagged():
    link, rx, tx, answer = make_link()
    for k in range(10):
        rx.write(state_frame(state_sample(seq=k, t_ms=10 * k)))
        link.poll(k * PERIOD_US)
    tx.take()
    for t in range(100_000, 800_000, 5_000):  # silence: 0.7 s without a state
        link.poll(t)
    assert link.lost
    assert all(f.type != FRAME_PWM for f in written_frames(tx))
    rx.write(state_frame(state_sample(seq=90, t_ms=900)))
    link.poll(900_000)
    h = link.health(900_000)
    assert not link.lost and h.recoveries == 1 and h.status == "up"
    assert h.states_missed == 80  # seq 9 -> 90
    assert [decode_pwm(f.payload).seq for f in written_frames(tx) if f.type == FRAME_PWM] == [90]


def test_heartbeat_at_one_hertz_and_own_echo_is_not_a_peer():
    rx, tx = MemoryLine(), MemoryLine()
    link = SerialLink(HostEnd(rx, tx), Answerer())
    for t in range(0, 3_500_000, 7_000):
        rx.write(tx.take())  # loop://: everything we send comes back
        link.poll(t)
    assert link.heartbeats_sent == 4  # t = 0, 1, 2, 3 s
    assert link.own_heartbeats_echoed >= 3
    assert not link.peer_seen


def test_mcu_heartbeat_error_and_telemetry_are_taken_in():
    link, rx, tx, answer = make_link()
    framer = SerialFramer()
    rx.write(framer.encode(FRAME_HEARTBEAT, Heartbeat("ground_mcu", format="ascii").encode()))
    rx.write(framer.encode(FRAME_ERROR, ErrorReport(3, "radio not found").encode()))
    rx.write(framer.encode(FRAME_PWM, b"P" + bytes(10)))  # wrong direction
    link.poll(0)
    h = link.health(0)
    assert link.peer_seen and h.peer_format == "ascii"
    assert h.errors_received == 1 and h.last_error == "3: radio not found"
    assert h.drops["unexpected"] == 1


@pytest.mark.parametrize("fmt, other", [("binary", "ascii"), ("ascii", "binary")])
def test_a_state_in_the_other_format_is_a_bad_state_drop(fmt, other):
    link, rx, tx, answer = make_link(fmt=fmt)
    rx.write(state_frame(state_sample(seq=1), other))
    link.poll(0)
    assert link.health(0).drops["bad_state"] == 1 and answer.calls == []


@pytest.mark.parametrize("cut", [0, 1, 5, 20])
def test_joining_a_running_stream_halfway_is_a_startup_drop_not_a_crc_error(cut):
    link, rx, tx, answer = make_link()
    wire = b"".join(state_frame(state_sample(seq=k, t_ms=10 * k)) for k in range(3))
    rx.write(wire[cut:cut + 7])   # the first read ends before any delimiter
    link.poll(0)
    rx.write(wire[cut + 7:])
    link.poll(1_000)
    h = link.health(1_000)
    assert [seq for _, seq in answer.calls] == ([0, 1, 2] if cut == 0 else [1, 2])
    assert h.crc_errors == 0 and h.serial_resyncs == 0
    assert h.drops["startup"] == (0 if cut == 0 else 1)
