"""ACK-payload latency: when the answer to a packet comes back, and how over-queued payloads
make every answer stale (FIELD-NOTES: RF24's ACK payloads)."""

from __future__ import annotations

from .conftest import Link

CYCLE_US = 10_000


def _run(link: Link, cycles: int, packets_per_cycle: tuple[bytes, ...], on_receive):
    """The drone sends ``packets_per_cycle`` every 10 ms; returns (cycle, packet, reply) seen."""
    seen = []

    def drone():
        for k in range(cycles):
            for key in packets_per_cycle:
                yield from link.tx.write(key + bytes([k]))
                while link.tx.available():
                    seen.append((k, key, link.tx.read()))
            yield CYCLE_US - link.sched.now_us() % CYCLE_US

    def ground():
        while True:
            yield link.rx.rx_signal
            while link.rx.available():
                on_receive(link.rx.read())

    link.sched.spawn(ground())
    link.sched.spawn(drone(), delay_us=CYCLE_US - link.sched.now_us() % CYCLE_US)
    link.sched.run_for((cycles + 1) * CYCLE_US)
    return seen


def test_one_reply_per_cycle_rides_on_the_next_cycles_l(link):
    """The PWM answering state k (queued after Q_k) comes back on the ACK of L_(k+1)."""

    def ground(packet):
        if packet[:1] == b"Q":
            assert link.rx.write_ack_payload(1, b"P" + packet[1:2])

    seen = _run(link, 20, (b"L", b"Q"), ground)
    assert [(k, key, reply[1]) for k, key, reply in seen] == [
        (k, b"L", k - 1) for k in range(1, 20)]


def test_over_queued_replies_are_two_to_three_cycles_stale(link):
    """A receiver that keeps the FIFO full: each ACK carries the answer to a packet two cycles
    back, and that answer is used until the next one arrives, so it is 2–3 cycles old."""
    link.rx.write_ack_payload(1, b"preload 1")         # RF24 examples preload a payload...
    link.rx.write_ack_payload(1, b"preload 2")         # ...here one too many

    def ground(packet):
        link.rx.write_ack_payload(1, b"R" + packet[1:2])

    seen = _run(link, 20, (b"S",), ground)
    answers = [(k, reply[1]) for k, _key, reply in seen if reply[:1] == b"R"]
    assert answers == [(k, k - 2) for k in range(2, 20)]


def test_with_three_preloaded_the_first_answer_is_refused_then_two_cycles_stale(link):
    for _ in range(3):
        link.rx.write_ack_payload(1, b"pre")
    refused = []

    def ground(packet):
        if not link.rx.write_ack_payload(1, b"R" + packet[1:2]):
            refused.append(packet[1])

    seen = _run(link, 20, (b"S",), ground)
    answers = [(k, reply[1]) for k, _key, reply in seen if reply[:1] == b"R"]
    assert refused == [0]                               # TX FIFO full: write_ack_payload False
    assert answers == [(k, k - 2) for k in range(3, 20)]
