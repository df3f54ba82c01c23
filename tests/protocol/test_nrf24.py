"""Enhanced ShockBurst packet model: CRC vectors, bit layout, corruption detection, airtime."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol.errors import ChecksumError, ConfigError, DecodeError, EncodeError, TruncatedError
from protocol.nrf24 import (
    DATA_RATES_BPS,
    EsbPacket,
    airtime_us,
    decode_on_air,
    encode_on_air,
    esb_crc,
    from_on_air_bytes,
    on_air_bytes,
    preamble_for,
    split_on_air_bytes,
)


def reference_crc(address: bytes, pcf: int, payload: bytes, size: int) -> int:
    """Textbook bit-serial CRC, written independently of the table-driven module code."""
    bits = [(byte >> (7 - i)) & 1 for byte in address for i in range(8)]
    bits += [(pcf >> (8 - i)) & 1 for i in range(9)]
    bits += [(byte >> (7 - i)) & 1 for byte in payload for i in range(8)]
    width = 8 * size
    poly = 0x1021 if size == 2 else 0x07
    register = (1 << width) - 1
    for bit in bits:
        feedback = ((register >> (width - 1)) & 1) ^ bit
        register = (register << 1) & ((1 << width) - 1)
        if feedback:
            register ^= poly
    return register


def test_protocol_vector_crc8():
    assert esb_crc(bytes.fromhex("EE03080B47"), 0b000100100, bytes.fromhex("AAAAAAAA"), 1) == 0x1D


def test_protocol_vector_crc16():
    assert esb_crc(bytes.fromhex("406815"), 0b000000000, b"", 2) == 0x4820


packets = st.builds(
    EsbPacket,
    address=st.binary(min_size=3, max_size=5),
    pid=st.integers(0, 3),
    no_ack=st.booleans(),
    payload=st.binary(max_size=32),
)


@given(packets, st.sampled_from([1, 2]))
def test_crc_matches_bit_serial_reference(packet, size):
    assert (esb_crc(packet.address, packet.pcf(), packet.payload, size)
            == reference_crc(packet.address, packet.pcf(), packet.payload, size))


def test_pcf_is_length_then_pid_then_no_ack():
    packet = EsbPacket(address=b"QGND1", pid=2, no_ack=True, payload=bytes(4))
    assert packet.pcf() == 0b000100_10_1


def test_bit_string_layout_of_the_crc8_vector():
    packet = EsbPacket(address=bytes.fromhex("EE03080B47"), pid=2, no_ack=False,
                       payload=bytes.fromhex("AAAAAAAA"))
    bits, n_bits = encode_on_air(packet, crc_size=1)
    assert n_bits == 40 + 9 + 32 + 8
    expected = int("EE03080B47", 16)
    expected = (expected << 9) | 0b000100100
    expected = (expected << 32) | 0xAAAAAAAA
    expected = (expected << 8) | 0x1D
    assert bits == expected
    assert on_air_bytes(packet, 1) == (expected << 7).to_bytes(12, "big")


@given(packets, st.sampled_from([1, 2]))
def test_encode_decode_round_trip(packet, crc_size):
    bits, n_bits = encode_on_air(packet, crc_size)
    assert n_bits == 8 * (len(packet.address) + len(packet.payload) + crc_size) + 9
    assert decode_on_air(bits, n_bits, address_width=len(packet.address),
                         crc_size=crc_size) == packet
    data = on_air_bytes(packet, crc_size)
    assert from_on_air_bytes(data, len(packet.address), crc_size) == packet



@given(packets)
def test_every_single_bit_flip_is_detected_by_crc16(packet):
    bits, n_bits = encode_on_air(packet, 2)
    address_bits = 8 * len(packet.address)
    for position in range(n_bits):  # position 0 = first bit on air
        corrupted = bits ^ (1 << (n_bits - 1 - position))
        in_length_field = address_bits <= position < address_bits + 6
        expected = DecodeError if in_length_field else ChecksumError
        with pytest.raises(expected):
            decode_on_air(corrupted, n_bits, address_width=len(packet.address), crc_size=2)


def test_a_truncated_packet_is_a_truncated_error():
    packet = EsbPacket(address=b"QGND1", pid=1, no_ack=False, payload=b"hello")
    bits, n_bits = encode_on_air(packet)
    with pytest.raises(TruncatedError):
        decode_on_air(bits >> 8, n_bits - 8)
    with pytest.raises(TruncatedError):
        decode_on_air(bits, n_bits - 1)  # more bits than announced
    with pytest.raises(TruncatedError):
        from_on_air_bytes(b"QGN")


def test_trailing_bits_after_the_crc_are_ignored_like_the_receiver_does():
    packet = EsbPacket(address=b"QGND1", pid=3, no_ack=True, payload=b"\x00\xff")
    data = on_air_bytes(packet) + b"\xde\xad"
    assert from_on_air_bytes(data) == packet


def test_split_reports_a_bad_crc_instead_of_raising():
    data = bytearray(on_air_bytes(EsbPacket(b"QGND1", 0, False, b"abc")))
    data[-2] ^= 0x01
    fields = split_on_air_bytes(bytes(data))
    assert not fields.crc_ok
    assert fields.packet.payload == b"abc"
    with pytest.raises(ChecksumError):
        from_on_air_bytes(bytes(data))


@given(st.binary(max_size=45), st.sampled_from([3, 4, 5]), st.sampled_from([1, 2]))
def test_random_bytes_raise_only_decode_errors(data, address_width, crc_size):
    try:
        from_on_air_bytes(data, address_width, crc_size)
    except DecodeError:
        pass


def test_preamble_follows_the_first_address_bit():
    assert preamble_for(b"\x80\x00\x00") == 0xAA
    assert preamble_for(b"\x7f\xff\xff") == 0x55
    assert preamble_for(b"QGND1") == 0x55  # 'Q' = 0x51


def test_airtime_matches_the_datasheet_formula():
    assert DATA_RATES_BPS == {"250k": 250_000, "1M": 1_000_000, "2M": 2_000_000}
    assert airtime_us(32) == pytest.approx(329.0)  # 8·(1+5+32+2)+9 bits at 1 Mbps
    assert airtime_us(0, data_rate_bps=250_000) == pytest.approx((8 * 8 + 9) * 4.0)
    assert airtime_us(15, address_width=3, crc_len=1,
                      data_rate_bps=2_000_000) == pytest.approx((8 * 20 + 9) / 2)


def test_invalid_packets_and_settings_are_refused():
    with pytest.raises(EncodeError):
        EsbPacket(address=b"QG", pid=0, no_ack=False, payload=b"")
    with pytest.raises(EncodeError):
        EsbPacket(address=b"QGND1", pid=4, no_ack=False, payload=b"")
    with pytest.raises(EncodeError):
        EsbPacket(address=b"QGND1", pid=0, no_ack=False, payload=bytes(33))
    with pytest.raises(EncodeError):
        esb_crc(b"QGND1", 0, b"", size=3)
    with pytest.raises(ConfigError):
        decode_on_air(0, 100, crc_size=0)
