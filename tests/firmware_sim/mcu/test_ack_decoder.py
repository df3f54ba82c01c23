"""ACK payloads the drone reads: decoded, or rejected and counted by cause, never raised."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from firmware_sim.mcu.ack_decoder import REJECT_CAUSES, AckPayloadDecoder
from protocol.errors import ConfigError
from protocol.pwm import PwmCommand, PwmSigner, encode_pwm

VECTOR = bytes.fromhex("5007dc05e605d205e10500")     # PROTOCOL.md §3 example
KEY = bytes(range(32))


def test_protocol_vector_is_accepted():
    dec = AckPayloadDecoder("binary")
    cmd = dec.decode(VECTOR)
    assert cmd == PwmCommand(7, (1500, 1510, 1490, 1505), "none")
    assert dec.valid == 1 and sum(dec.rejected.values()) == 0


@pytest.mark.parametrize("payload, cause", [
    (VECTOR[:-1], "length"),
    (b"X" + VECTOR[1:], "key"),
    (bytes.fromhex("5007d007e605d205e10500"), "range"),      # 2000 → 0x07d0 ok; next below
    (bytes.fromhex("5007e703e605d205e10500"), "range"),      # 999 µs
    (bytes.fromhex("5007dc05e605d205e10504"), "range"),      # command byte 4
])
def test_binary_rejects_by_cause(payload, cause):
    dec = AckPayloadDecoder("binary")
    got = dec.decode(payload)
    if payload[2:4] == bytes.fromhex("d007"):
        assert got is not None                     # 2000 µs is in range: a control case
        return
    assert got is None
    assert dec.rejected[cause] == 1 and dec.valid == 0


def test_ascii_accepts_the_thesis_string_and_rejects_a_malformed_one():
    dec = AckPayloadDecoder("ascii")
    assert dec.decode(b"500,510,490,505").pwm_us == (1500, 1510, 1490, 1505)
    assert dec.decode(b"500;510,490,505") is None
    assert dec.rejected["malformed"] == 1


def test_authenticated_link_rejects_plain_bad_tag_and_replay():
    dec = AckPayloadDecoder("binary", auth_key=KEY)
    signer = PwmSigner(KEY)
    first = signer.sign(PwmCommand(1, (1200,) * 4))
    assert dec.decode(first) is not None
    assert dec.decode(first) is None                                   # replayed counter
    assert dec.decode(VECTOR) is None                                  # unauthenticated 'P'
    forged = PwmSigner(bytes(32), last_counter=100).sign(PwmCommand(1, (2000,) * 4))
    assert dec.decode(forged) is None                                  # wrong key → bad tag
    assert dec.rejected["replay"] == 1
    assert dec.rejected["unauthenticated"] == 1
    assert dec.rejected["tag"] == 1
    assert dec.decode(signer.sign(PwmCommand(2, (1300,) * 4))).seq == 2


def test_auth_needs_binary():
    with pytest.raises(ConfigError):
        AckPayloadDecoder("ascii", auth_key=KEY)


@given(st.binary(max_size=32), st.sampled_from(["binary", "ascii", "auth"]))
def test_any_bytes_decode_or_count_never_raise(payload, mode):
    dec = AckPayloadDecoder("binary" if mode == "auth" else mode,
                            KEY if mode == "auth" else None)
    result = dec.decode(payload)
    assert dec.valid + sum(dec.rejected.values()) == 1
    assert set(dec.rejected) == set(REJECT_CAUSES)
    if result is not None and mode == "binary":
        assert encode_pwm(result, "binary") == payload    # accepted means it round-trips


def captured_flight(n: int) -> list[bytes]:
    signer = PwmSigner(KEY)
    return [signer.sign(PwmCommand(i % 256, (1400,) * 4)) for i in range(n)]


def test_a_rebooted_drone_takes_replays_of_at_most_its_last_block(tmp_path):
    from protocol.pwm_key import AcceptedCounterStore

    flight = captured_flight(250)                     # counters 1..250, all seen by an attacker
    store = AcceptedCounterStore(tmp_path / "pwm.key.accepted", KEY, block=100)
    before = AckPayloadDecoder("binary", auth_key=KEY, counter_memory=store)
    assert all(before.decode(p) is not None for p in flight)
    assert store.writes == 3 and store.written == 201   # written at 1, 101 and 201
    # the drone reboots while the ground station is silent; the attacker replays everything
    after = AckPayloadDecoder("binary", auth_key=KEY, counter_memory=AcceptedCounterStore(
        tmp_path / "pwm.key.accepted", KEY, block=100))
    taken = [p for p in flight if after.decode(p) is not None]
    assert taken == flight[201:]                      # the 49 past the counter on file
    assert after.rejected["replay"] == 201
    # a drone that forgets takes the whole captured flight
    forgetful = AckPayloadDecoder("binary", auth_key=KEY)
    assert sum(forgetful.decode(p) is not None for p in flight) == 250


def test_the_remembered_counter_is_the_keys_own_and_a_damaged_file_is_refused(tmp_path):
    from protocol.pwm_key import AcceptedCounterStore

    path = tmp_path / "pwm.key.accepted"
    first = AckPayloadDecoder("binary", auth_key=KEY,
                              counter_memory=AcceptedCounterStore(path, KEY, block=10))
    assert first.decode(captured_flight(1)[0]) is not None
    other_key = bytes(range(1, 33))
    # a new key's counters start at 1: another key's memory must not refuse them
    fresh = AckPayloadDecoder("binary", auth_key=other_key,
                              counter_memory=AcceptedCounterStore(path, other_key))
    assert fresh.decode(PwmSigner(other_key).sign(PwmCommand(1, (1400,) * 4))) is not None
    path.write_text("garbage\n")
    with pytest.raises(ConfigError, match="damaged"):
        AckPayloadDecoder("binary", auth_key=KEY, counter_memory=AcceptedCounterStore(path, KEY))


def test_a_memory_that_cannot_be_written_is_counted_and_the_drone_flies_on(tmp_path):
    from protocol.pwm_key import AcceptedCounterStore

    (tmp_path / "gone").mkdir()
    store = AcceptedCounterStore(tmp_path / "gone" / "pwm.key.accepted", KEY, block=1)
    dec = AckPayloadDecoder("binary", auth_key=KEY, counter_memory=store)
    (tmp_path / "gone").rmdir()                     # the memory fails after the boot
    assert all(dec.decode(p) is not None for p in captured_flight(3))
    assert store.write_errors == 3 and store.writes == 0 and dec.valid == 3
