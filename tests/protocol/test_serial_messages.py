"""Payloads of the serial frame types 'S', 'P', 'T', 'H', 'E' (PROTOCOL.md §4)."""

import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol import SerialFramer, decode_pwm
from protocol.errors import (
    ConfigError,
    DecodeError,
    EncodeError,
    FieldRangeError,
    TruncatedError,
    UnknownTypeError,
)
from protocol.serial_frame import Frame
from protocol.serial_messages import (
    ErrorReport,
    Heartbeat,
    LinkTelemetry,
    decode_message,
    encode_state_payload,
    split_state_payload,
)

BIN_L = bytes.fromhex("4c 07 d2 04 96 00 1a ff 28 23 0c 00 de ff 30 02 05")
BIN_Q = bytes.fromhex("51 07 e8 03 06 ff 1e 00 39 30 00 00 7b e5 ff ff 24 fa ff ff 6a 3b")
ASCII_L = b"L  5-12 271 -12.34 100.50"
ASCII_Q = b"Q   3.20  1.5 -0.3  0.0 -1.2"
u32 = st.integers(0, 2**32 - 1)


def test_telemetry_layout_is_seven_little_endian_u32_in_protocol_order():
    t = LinkTelemetry(t_ms=1, rx_packets=2, duplicates=3, resyncs=4, ack_payloads_queued=5,
                      ack_payloads_replaced=6, rx_fifo_overflows=7)
    assert t.encode() == struct.pack("<7I", 1, 2, 3, 4, 5, 6, 7)
    assert LinkTelemetry.decode(t.encode()) == t


@given(st.tuples(*[u32] * 7))
def test_telemetry_round_trip(values):
    t = LinkTelemetry(*values)
    assert LinkTelemetry.decode(t.encode()) == t


def test_telemetry_refuses_values_a_u32_cannot_hold():
    with pytest.raises(EncodeError):
        LinkTelemetry(t_ms=2**32).encode()
    with pytest.raises(EncodeError):
        LinkTelemetry(t_ms=0, duplicates=-1).encode()
    with pytest.raises(TruncatedError):
        LinkTelemetry.decode(bytes(27))


def test_heartbeat_bytes_and_round_trip():
    assert Heartbeat("laptop", 1, "binary").encode() == b"\x00\x01\x01"
    assert Heartbeat("ground_mcu", 1, "ascii").encode() == b"\x01\x01\x00"
    for hb in (Heartbeat("laptop"), Heartbeat("ground_mcu", 7, "ascii")):
        assert Heartbeat.decode(hb.encode()) == hb
    with pytest.raises(FieldRangeError):
        Heartbeat.decode(b"\x02\x01\x01")
    with pytest.raises(FieldRangeError):
        Heartbeat.decode(b"\x00\x01\x02")
    with pytest.raises(TruncatedError):
        Heartbeat.decode(b"\x00\x01")
    with pytest.raises(EncodeError):
        Heartbeat("drone").encode()


def test_error_report_bytes_and_limits():
    report = ErrorReport(3, "rx fifo overflow")
    assert report.encode() == b"\x03rx fifo overflow"
    assert ErrorReport.decode(report.encode()) == report
    assert ErrorReport.decode(b"\x09") == ErrorReport(9, "")
    assert ErrorReport.decode(b"\x01" + b"x" * 32).text == "x" * 32
    with pytest.raises(EncodeError):
        ErrorReport(1, "x" * 33).encode()
    with pytest.raises(EncodeError):
        ErrorReport(1, "température").encode()
    with pytest.raises(TruncatedError):
        ErrorReport.decode(b"\x01" + b"x" * 33)
    with pytest.raises(TruncatedError):
        ErrorReport.decode(b"")
    with pytest.raises(FieldRangeError):
        ErrorReport.decode(b"\x01caf\xc3\xa9")


def test_state_payload_splits_by_length_for_either_format():
    assert split_state_payload(BIN_L + BIN_Q) == (BIN_L, BIN_Q)
    assert split_state_payload(ASCII_L + ASCII_Q) == (ASCII_L, ASCII_Q)
    assert split_state_payload(ASCII_L + ASCII_Q, "ascii") == (ASCII_L, ASCII_Q)
    with pytest.raises(TruncatedError):
        split_state_payload(BIN_L + BIN_Q, "ascii")
    with pytest.raises(UnknownTypeError):
        split_state_payload(BIN_Q[:17] + BIN_L + BIN_Q[17:])
    with pytest.raises(TruncatedError):
        split_state_payload(BIN_L)
    assert encode_state_payload(BIN_L, BIN_Q) == BIN_L + BIN_Q
    with pytest.raises(EncodeError):
        encode_state_payload(BIN_Q, BIN_L)


def test_decode_message_gives_each_type_its_message():
    framer = SerialFramer()
    framer.feed(framer.encode(0x53, BIN_L + BIN_Q) + framer.encode(0x53, ASCII_L + ASCII_Q)
                + framer.encode(0x50, bytes.fromhex("5007dc05e605d205e10500"))
                + framer.encode(0x54, LinkTelemetry(5).encode())
                + framer.encode(0x48, Heartbeat("ground_mcu").encode())
                + framer.encode(0x45, ErrorReport(2, "boot").encode()))
    messages = [decode_message(framer.next_frame()) for _ in range(6)]
    assert messages[0].seq == 7 and messages[0].vbat_v == 15.21
    assert messages[1].seq is None and messages[1].z_m == -1.2
    assert messages[2] == decode_pwm(bytes.fromhex("5007dc05e605d205e10500"))
    assert messages[3:] == [LinkTelemetry(5), Heartbeat("ground_mcu"), ErrorReport(2, "boot")]
    with pytest.raises(UnknownTypeError):
        decode_message(Frame(0x5A, b""))
    with pytest.raises(ConfigError):
        decode_message(Frame(0x50, bytes(19)))  # authenticated PWM needs the key


@given(st.sampled_from([0x53, 0x50, 0x54, 0x48, 0x45]), st.binary(max_size=61))
def test_random_payloads_raise_only_decode_errors(frame_type, payload):
    try:
        decode_message(Frame(frame_type, payload), key=bytes(32))
    except DecodeError:
        pass
