"""write() blocks exactly as long as the datasheet timing says (PROTOCOL.md §1).

Expected durations are spelled out from the datasheet equation
``T_ESB = T_UL + 2·Tstby2a + T_OA + T_ACK + T_IRQ`` plus RF24's STATUS write, with
T_UL = 2·5 µs csDelay + 8·(1 + n) bits at 8 MHz SPI, ToA = (8·(1 + 5 + n + 2) + 9) / rate.
"""

from __future__ import annotations

import pytest

from firmware_sim.radio import RadioConfig
from firmware_sim.radio.timing import dead_link_write_time_us, write_time_us

# 1 Mbps, 17-byte L: upload 10 + 18, settle 130, ToA 209, turnaround 130, empty ACK 73,
# IRQ 8.2, STATUS write 10 + 2
L_EMPTY_ACK_1M_US = 28 + 130 + 209 + 130 + 73 + 8.2 + 12
L_ACK11_1M_US = 28 + 130 + 209 + 130 + 161 + 8.2 + 12
RETRY_1M_US = 1500 + 130 + 209          # ARD, settling, the packet again


def test_first_attempt_write_takes_the_datasheet_esb_cycle(link):
    ok, us = link.write(b"L" * 17)
    assert ok
    assert us == round(L_EMPTY_ACK_1M_US) == round(write_time_us(17, 0, RadioConfig()))


def test_an_ack_payload_lengthens_the_write_by_its_airtime(link):
    link.rx.write_ack_payload(1, b"P" * 11)
    ok, us = link.write(b"L" * 17)
    assert ok
    assert us == round(L_ACK11_1M_US)
    assert link.drain_tx() == [b"P" * 11]


@pytest.mark.parametrize("rate, expected_us", [
    # 2 Mbps: ToA 104.5 and 36.5, IRQ 6.0
    (2_000_000, 28 + 130 + 104.5 + 130 + 36.5 + 6.0 + 12),
    # 250 kbps: ToA 836 and 292, IRQ extrapolated 21.4
    (250_000, 28 + 130 + 836 + 130 + 292 + 21.4 + 12),
])
def test_write_time_scales_with_the_data_rate(make_link, rate, expected_us):
    link = make_link(RadioConfig(data_rate_bps=rate))
    ok, us = link.write(b"L" * 17)
    assert ok and us == round(expected_us)


def test_a_lost_packet_costs_one_ard_plus_settling_plus_airtime(link):
    t0 = link.sched.now_us()
    link.air.cut(t0)
    link.air.restore(t0 + 500)               # only the first attempt falls in the cut
    ok, us = link.write(b"L" * 17)
    assert ok
    assert us == round(L_EMPTY_ACK_1M_US + RETRY_1M_US)
    assert link.tx.stats.retransmits == 1
    assert link.rx.stats.received == 1 and link.rx.stats.duplicates == 0


def test_a_lost_ack_makes_a_duplicate_that_is_acked_but_not_delivered_twice(link):
    t0 = link.sched.now_us()
    link.air.cut(t0 + 400)                   # packet ends at +367, its ACK starts at +497
    link.air.restore(t0 + 700)
    ok, us = link.write(b"L" * 17)
    assert ok and us == round(L_EMPTY_ACK_1M_US + RETRY_1M_US)
    assert link.rx.stats.received == 1 and link.rx.stats.duplicates == 1
    assert link.drain_rx() == [b"L" * 17]


def test_dead_link_write_blocks_for_all_retries_then_returns_false(link):
    link.rx.stop_listening()
    ok, us = link.write(b"L" * 17)
    # upload, 16 × (settle + ToA + ARD), IRQ, STATUS write, flush_tx
    expected = 28 + 16 * (130 + 209 + 1500) + 8.2 + 12 + 11
    assert not ok
    assert us == round(expected) == round(dead_link_write_time_us(17, RadioConfig()))
    assert link.tx.stats.retransmits == 15 and link.tx.stats.lost == 1


def test_dead_link_with_32_byte_payloads_is_about_31_ms_as_field_notes_say(make_link):
    link = make_link()
    link.rx.stop_listening()
    ok, us = link.write(bytes(32))
    assert not ok
    assert us == round(43 + 16 * (130 + 329 + 1500) + 31.2)
    assert 30_000 < us < 32_000


def test_at_250k_the_ack_wait_is_500_us_even_with_a_shorter_ard(make_link):
    link = make_link(RadioConfig(data_rate_bps=250_000, retry_delay=0, retry_count=3))
    link.rx.stop_listening()
    ok, us = link.write(b"L" * 17)
    assert not ok
    assert us == round(28 + 4 * (130 + 836 + 500) + 21.4 + 12 + 11)


def test_at_250k_an_ard_of_250_us_never_sees_the_ack(make_link):
    # datasheet: "In 250kbps mode ... the ARD must be 500µS or more" (130 + 292 µs empty ACK)
    short = make_link(RadioConfig(data_rate_bps=250_000, retry_delay=0))
    ok, _ = short.write(b"L" * 17)
    assert not ok
    assert short.rx.stats.received == 1 and short.rx.stats.duplicates == 15
    longer = make_link(RadioConfig(data_rate_bps=250_000, retry_delay=1))
    assert longer.write(b"L" * 17)[0]


@pytest.mark.parametrize("retry_delay, ok", [(2, False), (3, True)])
def test_at_250k_a_15_byte_ack_payload_needs_ard_1000_us(make_link, retry_delay, ok):
    link = make_link(RadioConfig(data_rate_bps=250_000, retry_delay=retry_delay))
    link.rx.write_ack_payload(1, b"A" * 15)  # 130 + 772 µs: more than 750, less than 1000
    assert link.write(b"L" * 17)[0] is ok


def test_a_receiver_cannot_hear_during_its_130_us_rx_settling(link):
    link.rx.stop_listening()
    # the packet starts 28 + 130 = 158 µs into the write; RX ready 100 + 130 = 230 µs in
    link.sched.after(100, lambda t: link.rx.start_listening())
    ok, us = link.write(b"L" * 17)
    assert ok and link.tx.stats.retransmits == 1
    assert us == round(L_EMPTY_ACK_1M_US + RETRY_1M_US)


def test_rx_signal_wakes_the_receiver_when_the_packet_ends_on_air(link):
    woke = []

    def ground():
        yield link.rx.rx_signal
        woke.append((link.sched.now_us(), link.rx.read()))

    link.sched.spawn(ground())
    t0 = link.sched.now_us()
    link.write(b"hello")
    assert woke == [(t0 + 16 + 130 + round(8 * (8 + 5) + 9), b"hello")]
