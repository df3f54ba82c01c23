"""SerialLink on scripted byte streams: one 'P' per 'S', counted drops, LINK LOST timing,
the link's events, and the wire format learnt from the peer or pinned."""

import numpy as np
import pytest

from groundstation.events import FailsafeReported, LinkBack, LinkLost, Notice, PeerSeen
from groundstation.links.serial_link import PeerFormatError, SerialLink
from protocol.pwm import decode_pwm
from protocol.serial_frame import FRAME_ERROR, FRAME_HEARTBEAT, FRAME_PWM, SerialFramer
from protocol.serial_messages import ErrorReport, Heartbeat
from tests.groundstation.fake_peer import (
    Answerer,
    HostEnd,
    MemoryLine,
    state_frame,
    state_sample,
)

PERIOD_US = 10_000


def make_link(**kw):
    rx, tx = MemoryLine(), MemoryLine()
    host = HostEnd(rx, tx)
    link = SerialLink(host, **kw)
    answer = Answerer(link, pwm_us=(1100, 1200, 1300, 1400))
    return link, rx, tx, answer


def heartbeat_frame(fmt: str) -> bytes:
    return SerialFramer().encode(FRAME_HEARTBEAT, Heartbeat("ground_mcu", format=fmt).encode())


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
    # the listener hears of it once, when it is declared
    assert [e.t_us for e in answer.of_type(LinkLost)] == [declared]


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
    lost, back = answer.of_type(LinkLost), answer.of_type(LinkBack)
    assert len(lost) == 1 and len(back) == 1 and back[0].t_us == 900_000
    assert back[0].lost_s == pytest.approx((900_000 - lost[0].t_us) / 1e6)


def test_heartbeat_at_one_hertz_and_own_echo_is_not_a_peer():
    rx, tx = MemoryLine(), MemoryLine()
    link = SerialLink(HostEnd(rx, tx))
    answer = Answerer(link)
    for t in range(0, 3_500_000, 7_000):
        rx.write(tx.take())  # loop://: everything we send comes back
        link.poll(t)
    assert link.heartbeats_sent == 4  # t = 0, 1, 2, 3 s
    assert link.own_heartbeats_echoed >= 3
    assert not link.peer_seen and answer.of_type(PeerSeen) == []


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
    assert [type(e) for e in answer.events] == [Notice, PeerSeen]  # followed ascii, then up


@pytest.mark.parametrize("fmt, other", [("binary", "ascii"), ("ascii", "binary")])
def test_a_pinned_link_refuses_a_state_in_the_other_format_at_once(fmt, other):
    link, rx, tx, answer = make_link(fmt=fmt)
    rx.write(state_frame(state_sample(seq=1), other))
    with pytest.raises(PeerFormatError) as err:
        link.poll(0)
    assert f"speaks {other} (its state frames)" in str(err.value)
    assert f"asked for {fmt}" in str(err.value)
    assert answer.calls == []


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


def test_peer_seen_is_published_once_and_failsafe_on_its_rising_edge():
    link, rx, tx, answer = make_link()
    flags = [False, False, True, True, False, True]
    for k, failsafe in enumerate(flags):
        rx.write(state_frame(state_sample(seq=k, t_ms=10 * k, armed=True, failsafe=failsafe)))
        link.poll(k * PERIOD_US)
    assert [e.t_us for e in answer.of_type(PeerSeen)] == [0]
    assert [e.t_us for e in answer.of_type(FailsafeReported)] == [2 * PERIOD_US, 5 * PERIOD_US]
    assert link.health(6 * PERIOD_US).failsafe_events == 2


def test_crc_errors_are_noticed_at_most_once_a_second():
    bad = bytearray(state_frame(state_sample(), "ascii"))
    bad[10] ^= 0x40                      # a data byte: the frame holds together, its CRC fails
    link, rx, tx, answer = make_link()
    for t in range(0, 2_500_000, PERIOD_US):
        rx.write(bytes(bad))
        link.poll(t)
    # the first frame is the one the link joined: a startup drop, not a CRC error
    notices = answer.of_type(Notice)
    assert [n.t_us for n in notices] == [10_000, 1_010_000, 2_010_000]
    assert notices[0].text == "serial CRC errors: 1" and notices[0].severity == 4
    assert notices[-1].text == "serial CRC errors: 201"      # the count so far, not per second
    h = link.health(2_500_000)
    assert h.crc_errors == 249 and h.drops["startup"] == 1


def test_an_unpinned_link_learns_the_format_from_the_first_state_and_answers_in_it():
    link, rx, tx, answer = make_link()
    assert link.fmt == "binary"                              # until the peer says otherwise
    rx.write(state_frame(state_sample(z_m=-1.0), "ascii"))
    link.poll(0)
    assert [n.text for n in answer.of_type(Notice)] == [
        "the ground MCU speaks ascii (its state frames): following it"]
    assert len(answer.calls) == 1                     # the state that taught it is answered
    frames = written_frames(tx)
    pwm = [f.payload for f in frames if f.type == FRAME_PWM]
    assert len(pwm) == 1 and decode_pwm(pwm[0], "ascii").pwm_us == (1100, 1200, 1300, 1400)
    # its own heartbeat names the format it now speaks
    assert [Heartbeat.decode(f.payload).format for f in frames
            if f.type == FRAME_HEARTBEAT] == ["ascii"]
    h = link.health(0)
    assert h.format == "ascii" and h.drops["bad_state"] == 0 and h.loss_pct is None


def test_an_unpinned_link_follows_the_heartbeat_and_then_only_the_heartbeat():
    link, rx, tx, answer = make_link()
    rx.write(heartbeat_frame("ascii"))
    link.poll(0)
    assert [type(e) for e in answer.events] == [Notice, PeerSeen]
    assert answer.events[0].text == "the ground MCU speaks ascii (its heartbeat): following it"
    assert answer.events[1].text == "the ground MCU answers (ascii)"
    rx.write(state_frame(state_sample(), "ascii"))
    link.poll(PERIOD_US)
    # the heartbeat has spoken: a state in another format is a drop, not a switch
    rx.write(state_frame(state_sample(seq=2)))
    link.poll(2 * PERIOD_US)
    assert len(answer.calls) == 1 and link.fmt == "ascii"
    assert link.health(2 * PERIOD_US).drops["bad_state"] == 1
    # a ground MCU reconfigured to binary is followed again
    rx.write(heartbeat_frame("binary") + state_frame(state_sample(seq=3)))
    link.poll(3 * PERIOD_US)
    assert link.fmt == "binary" and [seq for _, seq in answer.calls][-1] == 3
    assert answer.of_type(Notice)[-1].text.startswith("the ground MCU speaks binary")
    assert len(answer.of_type(PeerSeen)) == 1


@pytest.mark.parametrize("pinned, peer", [("binary", "ascii"), ("ascii", "binary")])
def test_a_pinned_link_refuses_a_peer_that_speaks_another_format_in_one_line(pinned, peer):
    link, rx, tx, answer = make_link(fmt=pinned)
    rx.write(state_frame(state_sample(seq=1), peer) + heartbeat_frame(peer))
    with pytest.raises(PeerFormatError) as info:
        link.poll(0)
    message = str(info.value)
    assert "\n" not in message
    assert f"speaks {peer}" in message and f"asked for {pinned}" in message
    assert answer.calls == [] and link.fmt == pinned
    assert all(f.type != FRAME_PWM for f in written_frames(tx))


def test_a_pinned_link_takes_a_peer_of_its_own_format_without_a_notice():
    link, rx, tx, answer = make_link(fmt="ascii")
    rx.write(heartbeat_frame("ascii") + state_frame(state_sample(), "ascii"))
    link.poll(0)
    assert [type(e) for e in answer.events] == [PeerSeen] and len(answer.calls) == 1


@pytest.mark.parametrize("taken", [0, 5])
def test_a_command_the_port_does_not_take_whole_is_not_counted_as_sent(taken):
    class Refusing(HostEnd):
        def write(self, data):
            return min(taken, len(data))

    rx, tx = MemoryLine(), MemoryLine()
    link = SerialLink(Refusing(rx, tx))
    answer = Answerer(link)
    rx.write(state_frame(state_sample(seq=1)))
    link.poll(0)
    assert len(answer.calls) == 1 and link.health(0).sent == 0
