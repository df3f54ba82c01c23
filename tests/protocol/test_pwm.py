"""PWM ACK payloads in the binary, ascii and authenticated formats (PROTOCOL.md §3)."""

import hashlib
import hmac
import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol import PwmCommand, decode_pwm, encode_pwm
from protocol.errors import (
    ChecksumError,
    ConfigError,
    DecodeError,
    EncodeError,
    FieldRangeError,
    TruncatedError,
    UnknownTypeError,
)
from protocol.pwm import (
    PwmSigner,
    PwmVerifier,
    ReplayError,
    decode_pwm_auth,
    trusted_command,
    unpack_pwm_auth,
)

EXAMPLE = PwmCommand(seq=7, pwm_us=(1500, 1510, 1490, 1505), command="none")
EXAMPLE_BYTES = bytes.fromhex("50 07 dc 05 e6 05 d2 05 e1 05 00")
KEY = bytes(range(32))


def test_binary_example_matches_protocol_md():
    assert encode_pwm(EXAMPLE, fmt="binary") == EXAMPLE_BYTES
    assert decode_pwm(EXAMPLE_BYTES, fmt="binary") == EXAMPLE


def test_command_byte_values():
    for value, name in enumerate(["none", "arm", "disarm", "kill"]):
        payload = encode_pwm(PwmCommand(1, (1000,) * 4, name))
        assert payload[-1] == value
        assert decode_pwm(payload).command == name


commands = st.builds(PwmCommand, seq=st.integers(0, 255),
                     pwm_us=st.tuples(*[st.integers(1000, 2000)] * 4),
                     command=st.sampled_from(["none", "arm", "disarm", "kill"]))


@given(commands)
def test_binary_round_trip(cmd):
    assert decode_pwm(encode_pwm(cmd)) == cmd


@given(commands)
def test_a_command_of_checked_values_is_the_one_the_constructor_builds(cmd):
    trusted = trusted_command(cmd.seq, cmd.pwm_us, cmd.command)
    assert trusted == cmd
    assert encode_pwm(trusted) == encode_pwm(cmd)


@given(st.tuples(*[st.integers(1000, 1999)] * 4))
def test_ascii_round_trip(pulses):
    cmd = PwmCommand(seq=None, pwm_us=pulses)
    payload = encode_pwm(cmd, "ascii")
    assert payload == ",".join(f"{p - 1000:03d}" for p in pulses).encode()
    assert decode_pwm(payload, "ascii") == cmd


def test_ascii_saturates_2000_to_999_and_below_1000_to_000():
    cmd = PwmCommand(seq=3, pwm_us=(2000, 999.0, 1500.6, math.inf))
    assert encode_pwm(cmd, "ascii") == b"999,000,501,999"


def test_binary_saturates_to_1000_2000_and_wraps_seq():
    payload = encode_pwm(PwmCommand(seq=257, pwm_us=(900, 2500, -math.inf, 1234.4)))
    assert struct.unpack("<cB4HB", payload)[1:] == (1, 1000, 2000, 1000, 1234, 0)
    # in-range ints go straight through; a bool or an int out of range is saturated
    payload = encode_pwm(PwmCommand(seq=2, pwm_us=(1000, 2000, True, 2001)))
    assert struct.unpack("<cB4HB", payload)[1:] == (2, 1000, 2000, 1000, 2000, 0)


def test_encoders_refuse_what_a_format_cannot_carry():
    with pytest.raises(EncodeError):
        encode_pwm(PwmCommand(seq=None, pwm_us=(1500,) * 4))  # binary needs the seq
    with pytest.raises(EncodeError):
        encode_pwm(PwmCommand(seq=1, pwm_us=(1500,) * 4, command="arm"), "ascii")
    with pytest.raises(EncodeError):
        encode_pwm(PwmCommand(seq=1, pwm_us=(math.nan, 1500, 1500, 1500)))
    with pytest.raises(EncodeError):
        PwmCommand(seq=1, pwm_us=(1500,) * 3)
    with pytest.raises(EncodeError):
        PwmCommand(seq=1, pwm_us=(1500,) * 4, command="launch")


def test_binary_decoder_rejects_bad_length_key_pulse_and_command():
    with pytest.raises(TruncatedError):
        decode_pwm(EXAMPLE_BYTES[:-1])
    with pytest.raises(UnknownTypeError):
        decode_pwm(b"p" + EXAMPLE_BYTES[1:])
    for pulse in (999, 2001):
        with pytest.raises(FieldRangeError):
            decode_pwm(struct.pack("<cB4HB", b"P", 7, 1500, pulse, 1500, 1500, 0))
    with pytest.raises(FieldRangeError):
        decode_pwm(EXAMPLE_BYTES[:-1] + b"\x04")


@pytest.mark.parametrize("payload", [b"000,000,000,00", b"000,000,000,0000", b"000;000,000,000",
                                     b"+00,000,000,000", b" 00,000,000,000", b"000,000,0a0,000",
                                     b"000,000,000,-01", b"0000000,000,000", b"\xd9\xa1\xd9\xa2"
                                     b"0,000,000,000"])
def test_ascii_decoder_is_strict(payload):
    with pytest.raises(DecodeError):
        decode_pwm(payload, "ascii")


def test_auth_layout_and_tag_match_an_independent_hmac():
    payload = encode_pwm(EXAMPLE, "auth", key=KEY, counter=0x01020304)
    assert len(payload) == 19
    assert payload[:11] == b"p" + EXAMPLE_BYTES[1:]
    assert payload[11:15] == bytes([4, 3, 2, 1])
    assert payload[15:] == hmac.new(KEY, payload[:15], hashlib.sha256).digest()[:4]
    signed = decode_pwm_auth(payload, KEY)
    assert (signed.command, signed.counter) == (EXAMPLE, 0x01020304)
    assert decode_pwm(payload, "auth", key=KEY) == EXAMPLE


@given(commands, st.integers(0, 2**32 - 1))
def test_auth_round_trip(cmd, counter):
    assert decode_pwm(encode_pwm(cmd, "auth", key=KEY, counter=counter), "auth", key=KEY) == cmd


def test_any_altered_byte_or_another_key_fails_authentication():
    payload = encode_pwm(EXAMPLE, "auth", key=KEY, counter=5)
    for i in range(1, 19):
        for flip in (0x01, 0x80):
            altered = bytearray(payload)
            altered[i] ^= flip
            with pytest.raises(ChecksumError):  # the tag is checked before the fields
                decode_pwm(bytes(altered), "auth", key=KEY)
    with pytest.raises(ChecksumError):
        decode_pwm(payload, "auth", key=bytes(32))
    assert unpack_pwm_auth(payload).counter == 5  # readable without the key


def test_auth_needs_a_32_byte_key_and_a_u32_counter():
    with pytest.raises(ConfigError):
        encode_pwm(EXAMPLE, "auth", key=b"short", counter=1)
    with pytest.raises(ConfigError):
        decode_pwm(bytes(19), "auth")
    with pytest.raises(EncodeError):
        encode_pwm(EXAMPLE, "auth", key=KEY, counter=2**32)
    with pytest.raises(EncodeError):
        encode_pwm(EXAMPLE, "auth", key=KEY)


def test_verifier_accepts_increasing_counters_and_counts_rejections():
    signer, verifier = PwmSigner(KEY), PwmVerifier(KEY)
    first, second = signer.sign(EXAMPLE), signer.sign(EXAMPLE)
    assert verifier.verify(first) == EXAMPLE and verifier.last_counter == 1
    assert verifier.verify(second) == EXAMPLE and verifier.last_counter == 2
    with pytest.raises(ReplayError):
        verifier.verify(second)
    with pytest.raises(ReplayError):
        verifier.verify(first)
    forged = encode_pwm(EXAMPLE, "auth", key=bytes(32), counter=1000)
    with pytest.raises(ChecksumError):
        verifier.verify(forged)
    with pytest.raises(TruncatedError):
        verifier.verify(EXAMPLE_BYTES)
    assert verifier.last_counter == 2  # a forged far-future counter did not advance it
    assert verifier.verify(signer.sign(EXAMPLE)) == EXAMPLE
    assert (verifier.accepted, verifier.replayed, verifier.bad_tag, verifier.malformed) == (
        3, 2, 1, 1)


def test_signer_refuses_to_reuse_an_exhausted_counter():
    signer = PwmSigner(KEY, last_counter=2**32 - 1)
    with pytest.raises(EncodeError):
        signer.sign(EXAMPLE)


@given(st.binary(max_size=24), st.sampled_from(["binary", "ascii", "auth"]))
def test_random_bytes_raise_only_decode_errors(payload, fmt):
    try:
        decode_pwm(payload, fmt, key=KEY)
    except DecodeError:
        pass


@given(st.binary(min_size=10, max_size=10), st.binary(min_size=18, max_size=18))
def test_right_key_byte_and_length_raise_only_decode_errors(body, auth_body):
    for payload, fmt in ((b"P" + body, "binary"), (b"p" + auth_body, "auth")):
        try:
            decode_pwm(payload, fmt, key=KEY)
        except DecodeError:
            pass
