"""Receiver and transmitter rules of the chip and of RF24 (PROTOCOL.md §1, FIELD-NOTES)."""

from __future__ import annotations

import pytest

from firmware_sim.radio import RadioConfig, RadioUsageError
from protocol.errors import ConfigError

from .conftest import ADDRESS


def test_rx_fifo_is_three_deep_and_a_full_fifo_means_no_ack(link):
    assert [link.write(bytes([i]))[0] for i in range(3)] == [True] * 3
    ok, _ = link.write(b"\x03")
    assert not ok                                       # 1 + 15 attempts, none ACKed
    assert link.rx.stats.rx_fifo_overflows == 16
    assert link.drain_rx() == [b"\x00", b"\x01", b"\x02"]
    assert link.write(b"\x04")[0]                       # drained: received again
    assert link.drain_rx() == [b"\x04"]


def test_duplicate_is_acked_again_with_the_same_ack_payload(link):
    link.rx.write_ack_payload(1, b"first")
    link.rx.write_ack_payload(1, b"second")
    t0 = link.sched.now_us()
    link.air.cut(t0 + 400)                              # lose the first ACK only
    link.air.restore(t0 + 700)
    assert link.write(b"n0")[0]
    assert link.rx.stats.duplicates == 1
    assert link.drain_tx() == [b"first"]
    assert link.write(b"n1")[0]
    assert link.drain_tx() == [b"second"]


def test_an_ack_payload_keeps_its_slot_until_the_next_new_packet(link):
    assert all(link.rx.write_ack_payload(1, bytes([65 + i])) for i in range(3))
    assert not link.rx.write_ack_payload(1, b"D")       # TX FIFO full
    assert link.rx.stats.tx_fifo_full == 1
    link.write(b"n0")                                   # ACK carries A, A stays in flight
    assert link.drain_tx() == [b"A"]
    assert not link.rx.write_ack_payload(1, b"D")       # A still holds its slot
    link.write(b"n1")                                   # retires A, sends B
    assert link.drain_tx() == [b"B"]
    assert link.rx.write_ack_payload(1, b"D")


def test_an_ack_payload_only_rides_on_packets_of_its_pipe(link):
    link.rx.open_reading_pipe(2, b"2GND1")
    link.rx.write_ack_payload(2, b"for pipe 2")
    link.write(b"to pipe 1")
    assert link.drain_tx() == []
    link.tx.open_writing_pipe(b"2GND1")
    link.write(b"to pipe 2")
    assert link.drain_tx() == [b"for pipe 2"]
    assert link.rx.available_pipe() == 1
    link.rx.read()
    assert link.rx.available_pipe() == 2


def test_pipes_2_to_5_share_the_high_bytes_of_pipe_1(link):
    link.rx.open_reading_pipe(3, b"3xxxx")              # only '3' is used
    link.tx.open_writing_pipe(b"3GND1")
    assert link.write(b"x")[0] and link.rx.available_pipe() == 3
    link.drain_rx()
    link.tx.open_writing_pipe(b"3xxxx")
    assert not link.write(b"x")[0]


def test_addresses_go_on_air_last_byte_first_like_rf24(link):
    link.tx.open_writing_pipe(ADDRESS[::-1])
    assert not link.write(b"x")[0]


def test_stop_listening_flushes_queued_ack_payloads(link):
    link.rx.write_ack_payload(1, b"gone")
    link.rx.stop_listening()
    link.rx.start_listening()
    link.sched.run_for(200)
    link.write(b"x")
    assert link.drain_tx() == []


def test_ack_payloads_disabled_refuses_to_queue(make_link):
    link = make_link(RadioConfig(ack_payloads=False))
    assert not link.rx.write_ack_payload(1, b"x")


def test_max_rt_flushes_the_payload_and_the_next_write_is_a_new_packet(make_link):
    # ARD 250 µs at 250 kbps: every packet arrives, every ACK is too late for the sender
    link = make_link(RadioConfig(data_rate_bps=250_000, retry_delay=0))
    assert not link.write(b"same")[0]
    assert (link.rx.stats.received, link.rx.stats.duplicates) == (1, 15)
    assert not link.tx.tx_fifo_full() and link.tx.stats.lost == 1
    assert not link.write(b"same")[0]                   # new PID: taken as new
    assert (link.rx.stats.received, link.rx.stats.duplicates) == (2, 30)


def test_same_pid_and_crc_after_transmitter_reset_is_dropped_yet_acked(link):
    assert link.write(b"hello")[0]
    link.tx.power_cycle()                               # PID counter restarts
    link.tx.open_writing_pipe(ADDRESS)
    assert link.write(b"hello")[0]                      # write() says delivered...
    assert link.rx.stats.received == 1                  # ...but the receiver dropped it
    assert link.rx.stats.duplicates == 1
    assert link.write(b"hello")[0]                      # next PID: new again
    assert link.rx.stats.received == 2


def test_empty_write_sends_one_zero_byte_like_rf24(link):
    assert link.write(b"")[0]
    assert link.drain_rx() == [b"\x00"]


def test_payloads_longer_than_32_bytes_are_truncated(link):
    link.rx.write_ack_payload(1, bytes(range(40)))
    assert link.write(bytes(range(40)))[0]
    assert link.drain_rx() == [bytes(range(32))]
    assert link.write(b"x")[0]
    assert link.drain_tx() == [bytes(range(32))]


def test_a_full_rx_fifo_on_the_transmitter_makes_ack_payloads_fail(link):
    for reply in (b"A", b"B", b"C"):
        link.rx.write_ack_payload(1, reply)
    for i in range(3):
        assert link.write(bytes([i]))[0]
        link.drain_rx()
    assert link.tx.rx_fifo_full()                       # A, B, C unread on the drone
    link.rx.write_ack_payload(1, b"D")
    assert not link.write(b"x")[0]
    assert link.tx.stats.rx_fifo_overflows == 16


def test_usage_errors_are_typed(link):
    with pytest.raises(RadioUsageError):
        link.rx.read()
    with pytest.raises(RadioUsageError):
        next(link.rx.write(b"x"))                       # still listening
    with pytest.raises(RadioUsageError):
        link.tx.open_writing_pipe(b"abc")
    with pytest.raises(RadioUsageError):
        link.rx.open_reading_pipe(6, ADDRESS)
    fresh = type(link)()
    fresh.tx.power_cycle()
    with pytest.raises(RadioUsageError):
        next(fresh.tx.write(b"x"))                      # no writing pipe


def test_stats_count_what_happened(link):
    link.rx.write_ack_payload(1, b"p")
    link.write(b"a")
    link.rx.stop_listening()
    link.write(b"b")
    assert link.tx.stats.as_dict() == {
        "sent": 2, "acked": 1, "lost": 1, "retransmits": 15, "received": 0, "crc_errors": 0,
        "duplicates": 0, "rx_fifo_overflows": 0, "ack_payloads_sent": 0, "tx_fifo_full": 0}
    assert link.rx.stats.received == 1 and link.rx.stats.ack_payloads_sent == 1


def test_a_second_write_while_one_blocks_is_a_usage_error(link):
    errors = []

    def second():
        try:
            yield from link.tx.write(b"b")
        except RadioUsageError as err:
            errors.append(err)

    link.sched.spawn(second(), delay_us=100)
    assert link.write(b"a")[0]
    assert len(errors) == 1 and link.tx.stats.sent == 1


def test_config_is_validated_and_built_from_rate_names():
    assert RadioConfig.for_rate("250k").data_rate_bps == 250_000
    assert RadioConfig(retry_delay=5).ard_us == 1500
    with pytest.raises(ConfigError) as err:
        RadioConfig.for_rate("3M")
    assert err.value.key == "data_rate"
    with pytest.raises(ConfigError) as err:
        RadioConfig(retry_count=16)
    assert err.value.key == "retry_count"


def test_same_pid_with_a_different_crc_is_a_new_packet(link):
    assert link.write(b"hello")[0]
    link.tx.power_cycle()
    link.tx.open_writing_pipe(ADDRESS)
    assert link.write(b"world")[0]                      # PID equal, CRC differs
    assert link.rx.stats.duplicates == 0
    assert link.drain_rx() == [b"hello", b"world"]
