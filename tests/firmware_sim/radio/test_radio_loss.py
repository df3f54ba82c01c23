"""Loss models: the --loss parser, Gilbert–Elliott statistics, bit errors judged by the real CRC."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_sim.radio import LossProcess, LossSpec, RadioConfig, parse_loss
from firmware_sim.radio.air import CORRUPT, Air
from protocol.errors import ConfigError
from protocol.nrf24 import EsbPacket

from .conftest import Link

GE = "ge:p_good=0.01,p_bad=0.95,good_ms=450,bad_ms=50"


@pytest.mark.parametrize("text, spec", [
    ("none", LossSpec()),
    ("iid:p=0.1", LossSpec(kind="iid", p_good=0.1, p_bad=0.1)),
    ("iid:p=0.1,ber=1e-05", LossSpec(kind="iid", p_good=0.1, p_bad=0.1, ber=1e-5)),
    ("ber:0.0001", LossSpec(kind="ber", ber=1e-4)),
    (GE, LossSpec(kind="ge", p_good=0.01, p_bad=0.95, good_ms=450, bad_ms=50)),
    (GE + ",ber=1e-05", LossSpec(kind="ge", p_good=0.01, p_bad=0.95, good_ms=450, bad_ms=50,
                                 ber=1e-5)),
])
def test_loss_strings_parse_and_print_back(text, spec):
    assert parse_loss(text) == spec
    assert parse_loss(str(spec)) == spec
    assert str(spec) == text


@pytest.mark.parametrize("text, key", [
    ("ge:p_gud=0.01,p_bad=0.95,good_ms=450,bad_ms=50", "p_gud"),
    ("ge:p_bad=0.95,good_ms=450,bad_ms=50", "p_good"),
    ("ge:p_good=0.01,p_bad=1.5,good_ms=450,bad_ms=50", "p_bad"),
    ("ge:p_good=0.01,p_bad=0.9,good_ms=0,bad_ms=50", "good_ms"),
    ("ge:p_good=x,p_bad=0.9,good_ms=450,bad_ms=50", "p_good"),
    (GE + ",ber=0.7", "ber"),
    ("iid:q=0.1", "q"),
    ("iid:p=0.1,p=0.2", "p"),
    ("ber:lots", "ber"),
    ("burst:p=1", "model"),
])
def test_bad_loss_strings_raise_config_error_naming_the_key(text, key):
    with pytest.raises(ConfigError) as err:
        parse_loss(text)
    assert err.value.key == key
    assert key in str(err.value) and "\n" not in str(err.value)


def test_gilbert_elliott_long_run_loss_matches_its_parameters():
    spec = parse_loss(GE)
    loss = LossProcess(spec, np.random.default_rng(7))
    duration_ms, step_ms = 400_000, 1
    n = duration_ms // step_ms
    lost = sum(loss.frame_lost(i * step_ms * 1e3) for i in range(n))
    # spread of the time share in the bad state over n_cycles alternating renewal cycles
    # (delta method, exponential dwells), plus the Bernoulli draws
    pi_b = spec.bad_fraction
    n_cycles = duration_ms / (spec.good_ms + spec.bad_ms)
    var_frac = ((1 - pi_b) ** 2 * spec.bad_ms ** 2 + pi_b ** 2 * spec.good_ms ** 2) / (
        n_cycles * (spec.good_ms + spec.bad_ms) ** 2)
    sigma = math.hypot((spec.p_bad - spec.p_good) * math.sqrt(var_frac),
                       math.sqrt(spec.mean_loss * (1 - spec.mean_loss) / n))
    assert spec.mean_loss == pytest.approx(0.104)
    assert abs(lost / n - spec.mean_loss) < 4 * sigma


def test_gilbert_elliott_bad_spells_last_bad_ms_on_average():
    loss = LossProcess(parse_loss("ge:p_good=0,p_bad=1,good_ms=450,bad_ms=50"),
                       np.random.default_rng(11))
    spells, run = [], 0
    for i in range(400_000):                        # 1 ms probes for 400 s
        if loss.frame_lost(i * 1e3):
            run += 1
        elif run:
            spells.append(run)
            run = 0
    # a spell of D ms covers D probes on average; spells under 1 ms (≈2 %) are missed
    assert len(spells) == pytest.approx(400_000 / 500, rel=4 / math.sqrt(800))
    assert np.mean(spells) == pytest.approx(50, abs=4 * 50 / math.sqrt(len(spells)) + 1)


def test_iid_loss_rate_and_none():
    iid = LossProcess(parse_loss("iid:p=0.3"), np.random.default_rng(3))
    n = 20_000
    rate = sum(iid.frame_lost(i * 100.0) for i in range(n)) / n
    assert abs(rate - 0.3) < 4 * math.sqrt(0.3 * 0.7 / n)
    none = LossProcess(LossSpec(), np.random.default_rng(3))
    assert not any(none.frame_lost(i * 100.0) for i in range(1000))


def test_channel_state_may_be_queried_slightly_back_in_time():
    ge = LossProcess(parse_loss("ge:p_good=0,p_bad=1,good_ms=2,bad_ms=2"),
                     np.random.default_rng(5))
    forward = [ge.is_bad(t * 100.0) for t in range(400)]
    again = [ge.is_bad(t * 100.0) for t in range(390, 400)]
    assert again == forward[390:] and 0 < sum(forward) < 400


def _exchange(loss: str, n: int, seed: int = 1, crc_bytes: int = 2):
    link = Link(RadioConfig(crc_bytes=crc_bytes), loss=loss, seed=seed)
    rng = np.random.default_rng(seed + 100)
    sent, got, acks, replies = [], [], [], []

    def drone():
        for i in range(n):
            data = rng.integers(0, 256, 20, dtype=np.uint8).tobytes()
            sent.append(data)
            reply = bytes([i & 0xFF]) + data[:10]
            link.rx.flush_tx()
            link.rx.write_ack_payload(1, reply)
            replies.append(reply)
            yield from link.tx.write(data)
            while link.tx.available():
                acks.append(link.tx.read())
            got.extend(link.drain_rx())
            yield 2_000

    link.sched.spawn(drone())
    link.sched.run_for(n * 40_000)
    return link, sent, got, acks, replies


def test_bit_errors_are_caught_by_crc16_and_never_deliver_corrupted_payloads():
    link, sent, got, acks, replies = _exchange("ber:1e-3", 1500)
    assert link.rx.stats.crc_errors > 50            # ≈ 25 % of 241-bit frames take a hit
    assert link.tx.stats.crc_errors > 5             # corrupted ACKs count at the sender
    assert link.tx.stats.retransmits > link.rx.stats.crc_errors
    assert set(got) <= set(sent) and len(got) == len(set(got))
    assert set(acks) <= set(replies)


def test_with_crc8_and_a_high_ber_some_corruption_slips_through_as_on_a_real_chip():
    # A coin-flip loss model would never deliver a wrong payload; the real CRC-8 misses ≈ 1/256
    link, sent, got, _acks, _replies = _exchange("ber:2e-2", 1500, crc_bytes=1)
    assert link.rx.stats.crc_errors > 1000
    assert set(got) - set(sent)


def test_address_hits_are_unheard_and_other_hits_fail_the_crc():
    air = Air(np.random.default_rng(0), "ber:0.1")
    packet = EsbPacket(address=b"1DNGQ", pid=1, no_ack=False, payload=b"abc")
    n_bits = 8 * (5 + 3 + 2) + 9
    air.loss.error_mask = lambda n: 1 << (n - 1)    # first address bit
    assert air.deliver_frame(packet, 0, 100, 2, 2, 5) is None
    air.loss.error_mask = lambda n: 1 << 20         # inside the payload
    assert air.deliver_frame(packet, 0, 100, 2, 2, 5) is CORRUPT
    air.loss.error_mask = lambda n: 0
    assert air.deliver_frame(packet, 0, 100, 2, 2, 5) is packet
    assert n_bits == 89


def test_mismatched_crc_length_fails_at_the_receiver():
    link = Link(RadioConfig(crc_bytes=2), rx_config=RadioConfig(crc_bytes=1))
    assert not link.write(b"hello")[0]
    assert link.rx.stats.crc_errors == 16 and not link.rx.available()


def test_everything_is_lost_while_the_link_is_cut():
    link = Link(loss="iid:p=0")
    t0 = link.sched.now_us()
    link.air.cut(t0 + 10_000)
    link.air.restore(t0 + 500_000)
    assert link.write(b"before")[0]                 # clock now +200 ms: inside the cut
    assert not link.write(b"during")[0]
    link.sched.run_for(200_000)
    assert link.write(b"after")[0]
    assert link.drain_rx() == [b"before", b"after"]


def test_same_seed_same_run_and_different_seed_different_run():
    def stats(seed):
        link, *_ = _exchange(GE + ",ber=1e-4", 300, seed=seed)
        return link.tx.stats.as_dict(), link.rx.stats.as_dict()

    assert stats(4) == stats(4)
    assert stats(4) != stats(5)


def test_link_changes_must_come_in_time_order():
    air = Air(np.random.default_rng(0))
    air.cut(1_000)
    air.restore(2_000)
    assert not air.link_up(1_500, 1_600) and not air.link_up(500, 1_200)
    assert air.link_up(2_000, 9_000) and air.link_up(0, 999)
    with pytest.raises(ConfigError):
        air.cut(1_500)


def test_without_bit_errors_the_air_decides_as_the_bit_level_path_does():
    # a frame that no bit can flip skips the bit strings; a BER too small to ever flip one
    # forces the bit-level path, which must draw and decide exactly alike (loss, cut, ACKs)
    def outcomes(ber: float) -> list:
        link = Link(loss="iid:p=0.3", seed=11)
        link.air.loss.ber = ber
        link.air.cut(20_000_000)
        link.air.restore(30_000_000)
        got = []
        for i in range(300):
            if i % 7 == 0:
                link.rx.write_ack_payload(1, bytes([i % 256, 1, 2]))
            ok, blocked_us = link.write(bytes([i % 256]) * 9)
            got.append((ok, blocked_us, link.drain_rx(), link.drain_tx(),
                        link.tx.stats.as_dict(), link.rx.stats.as_dict()))
        return got

    fast, bit_level = outcomes(0.0), outcomes(1e-300)
    assert fast == bit_level
    assert {o[0] for o in fast} == {True, False}          # both ACKs and MAX_RT happened
    assert any(o[3] for o in fast)                         # ACK payloads came back
