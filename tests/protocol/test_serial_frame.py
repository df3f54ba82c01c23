"""COBS + CRC-16 serial framing (PROTOCOL.md §4): vectors, resynchronisation, drop counters."""

import binascii

import pytest
from cobs import cobs
from hypothesis import given
from hypothesis import strategies as st

from protocol import Frame, SerialFramer
from protocol.errors import ChecksumError, DecodeError, EncodeError, UnknownTypeError
from protocol.serial_frame import MAX_ENCODED_LEN, PAYLOAD_LENGTHS, crc16_ccitt_false, decode_frame

PWM_PAYLOAD = bytes.fromhex("50 07 dc 05 e6 05 d2 05 e1 05 00")
PWM_WIRE = bytes.fromhex("0c 50 50 07 dc 05 e6 05 d2 05 e1 05 03 d7 70 00")


def drain(framer):
    out = []
    while (frame := framer.next_frame()) is not None:
        out.append(frame)
    return out


def raw_frame(body_without_crc: bytes) -> bytes:
    """A frame built by hand, for types and lengths the encoder refuses."""
    body = body_without_crc + binascii.crc_hqx(body_without_crc, 0xFFFF).to_bytes(2, "little")
    return cobs.encode(body) + b"\x00"


def test_crc_check_value():
    assert crc16_ccitt_false(b"123456789") == 0x29B1


def test_protocol_example_byte_for_byte():
    framer = SerialFramer()
    assert framer.encode(0x50, PWM_PAYLOAD) == PWM_WIRE
    framer.feed(PWM_WIRE)
    assert framer.next_frame() == Frame(0x50, PWM_PAYLOAD)
    assert framer.next_frame() is None
    assert dict(framer.stats) == {"frames": 1, "crc": 0, "cobs": 0, "oversize": 0,
                                  "unknown_type": 0, "bad_payload": 0}


@st.composite
def frames(draw):
    frame_type = draw(st.sampled_from(sorted(PAYLOAD_LENGTHS)))
    length = draw(st.sampled_from(sorted(PAYLOAD_LENGTHS[frame_type])))
    return Frame(frame_type, draw(st.binary(min_size=length, max_size=length)))


def wire_of(frame_list):
    return b"".join(SerialFramer().encode(f.type, f.payload) for f in frame_list)


@given(st.lists(frames(), max_size=8), st.data())
def test_same_frames_whole_byte_by_byte_or_in_random_chunks(frame_list, data):
    wire = wire_of(frame_list)
    whole = SerialFramer()
    whole.feed(wire)
    assert drain(whole) == frame_list
    bytewise = SerialFramer()
    for i in range(len(wire)):
        bytewise.feed(wire[i:i + 1])
    assert drain(bytewise) == frame_list
    cuts = sorted(data.draw(st.lists(st.integers(0, len(wire)), max_size=10)))
    chunked = SerialFramer()
    for start, end in zip([0, *cuts], [*cuts, len(wire)], strict=True):
        chunked.feed(wire[start:end])
    assert drain(chunked) == frame_list
    assert chunked.stats["frames"] == len(frame_list)


@given(st.binary(max_size=300))
def test_random_garbage_never_raises_and_stays_bounded(garbage):
    framer = SerialFramer()
    framer.feed(garbage)
    drain(framer)
    assert framer.pending_bytes <= MAX_ENCODED_LEN


@given(st.lists(frames(), min_size=1, max_size=6), st.binary(min_size=1, max_size=120),
       st.data())
def test_garbage_between_frames_loses_at_most_the_frame_it_touches(frame_list, garbage, data):
    wire = wire_of(frame_list)
    at = data.draw(st.integers(0, len(wire)))
    framer = SerialFramer()
    framer.feed(wire[:at] + garbage + wire[at:])
    out = drain(framer)
    assert len(out) >= len(frame_list) - 1
    remaining = iter(frame_list)  # out must be frame_list with at most one frame missing
    assert all(any(f == g for g in remaining) for f in out)


def test_each_drop_is_counted_by_cause_and_the_next_frame_survives():
    good = SerialFramer().encode(0x48, b"\x01\x01\x01")
    bad_crc = bytearray(PWM_WIRE)
    bad_crc[5] ^= 0x01
    stream = (bytes(bad_crc) + good
              + b"\x05\x11\x22\x00" + good                       # code overruns the block
              + b"\x07" * 200 + b"\x00" + good                   # oversize
              + raw_frame(b"Z" + b"abc") + good                  # unknown type
              + raw_frame(b"H" + b"\x01\x01") + good             # 'H' is 3 bytes
              + b"\x01\x00" + good                               # body too short for a CRC
              + b"\x00\x00\x00" + good)                          # idle delimiters: not drops
    framer = SerialFramer()
    framer.feed(stream)
    assert drain(framer) == [Frame(0x48, b"\x01\x01\x01")] * 7
    assert dict(framer.stats) == {"frames": 7, "crc": 2, "cobs": 1, "oversize": 1,
                                  "unknown_type": 1, "bad_payload": 1}


def test_frame_sized_chunks_count_every_drop_as_one_whole_stream_does():
    # a serial line hands the framer one frame per chunk: that path must drop and count alike
    stream = (raw_frame(b"Z" + b"abc") + b"\x07" * 200 + b"\x00" + PWM_WIRE
              + b"\x05\x11\x22\x00" + b"\x00\x00" + raw_frame(b"H" + b"\x01\x01")
              + b"\x01\x00" + PWM_WIRE)
    whole = SerialFramer()
    whole.feed(stream)
    per_frame = SerialFramer()
    for piece in stream.split(b"\x00")[:-1]:
        per_frame.feed(piece + b"\x00")
    assert drain(per_frame) == drain(whole) == [Frame(0x50, PWM_PAYLOAD)] * 2
    assert dict(per_frame.stats) == dict(whole.stats) == {
        "frames": 2, "crc": 1, "cobs": 1, "oversize": 1, "unknown_type": 1, "bad_payload": 1}
    assert per_frame.pending_bytes == 0


def test_a_stream_without_zero_bytes_does_not_grow_memory():
    framer = SerialFramer()
    for _ in range(1000):
        framer.feed(b"\x55" * 1000)
    assert framer.pending_bytes <= MAX_ENCODED_LEN
    assert framer.stats["oversize"] == 1
    framer.feed(b"\x00" + PWM_WIRE)  # the 0x00 ends the oversize frame; then all is well
    assert drain(framer) == [Frame(0x50, PWM_PAYLOAD)]
    assert framer.stats["oversize"] == 1


def test_a_maximal_body_passes_and_one_byte_more_is_oversize():
    framer = SerialFramer()
    error_payload = b"\x07" + b"x" * 32  # the longest legal payload: 'E', 33 bytes
    wire = framer.encode(0x45, error_payload)
    framer.feed(wire)
    assert drain(framer) == [Frame(0x45, error_payload)]
    wide = {0x45: frozenset({62})}  # a type that allows a 65-byte body
    with pytest.raises(EncodeError):
        SerialFramer(wide).encode(0x45, bytes(62))
    framer = SerialFramer({0x45: frozenset(range(70))})
    framer.feed(raw_frame(b"E" + b"y" * 61))  # body 64 bytes: fine
    framer.feed(raw_frame(b"E" + b"y" * 62))  # body 65 bytes: invalid
    assert drain(framer) == [Frame(0x45, b"y" * 61)]
    assert framer.stats["oversize"] == 1


def test_encoder_refuses_unknown_types_and_bad_lengths():
    with pytest.raises(EncodeError):
        SerialFramer().encode(0x5A, b"abc")
    with pytest.raises(EncodeError):
        SerialFramer().encode(0x48, b"\x01\x01")


def test_decode_frame_raises_the_cause_as_a_typed_error():
    assert decode_frame(PWM_WIRE) == Frame(0x50, PWM_PAYLOAD)
    assert decode_frame(PWM_WIRE[:-1]) == Frame(0x50, PWM_PAYLOAD)
    with pytest.raises(ChecksumError):
        decode_frame(PWM_WIRE[:5] + b"\x01" + PWM_WIRE[6:])
    with pytest.raises(UnknownTypeError):
        decode_frame(raw_frame(b"Z123"))
    with pytest.raises(DecodeError):
        decode_frame(PWM_WIRE + PWM_WIRE)
    with pytest.raises(DecodeError):
        decode_frame(b"")


@given(st.binary(max_size=80))
def test_decode_frame_on_random_bytes_raises_only_decode_errors(data):
    try:
        decode_frame(data)
    except DecodeError:
        pass
