"""State packets 'L' and 'Q' in both formats, against PROTOCOL.md §2."""

import math
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol import StateSample, decode_state, encode_state
from protocol.errors import (
    DecodeError,
    EncodeError,
    FieldRangeError,
    TruncatedError,
    UnknownTypeError,
)
from protocol.state_packets import decode_l, decode_q

rad = math.radians

EXAMPLE = StateSample(
    seq=7, t_ms=1234, roll_rad=rad(1.5), pitch_rad=rad(-2.3), yaw_rad=rad(90.0),
    p_rad_s=rad(1.2), q_rad_s=rad(-3.4), r_rad_s=rad(56.0), u_m_s=1.0, v_m_s=-0.25, w_m_s=0.03,
    x_m=12.345, y_m=-6.789, z_m=-1.5, vbat_v=15.21,
    armed=True, failsafe=False, gnss_fix=True, estimator_ok=False,
)
EXAMPLE_L = bytes.fromhex("4c 07 d2 04 96 00 1a ff 28 23 0c 00 de ff 30 02 05")
EXAMPLE_Q = bytes.fromhex("51 07 e8 03 06 ff 1e 00 39 30 00 00 7b e5 ff ff 24 fa ff ff 6a 3b")
ASCII_L = b"L  5-12 271 -12.34 100.50"
ASCII_Q = b"Q   3.20  1.5 -0.3  0.0 -1.2"


def replace(sample, **changes):
    return StateSample(**(sample.__dict__ | changes))


def test_binary_example_encodes_to_the_documented_bytes():
    assert encode_state(EXAMPLE, fmt="binary") == (EXAMPLE_L, EXAMPLE_Q)


def test_binary_example_decodes_to_the_documented_values():
    s = decode_state(EXAMPLE_L, EXAMPLE_Q, fmt="binary")
    assert (s.seq, s.t_ms) == (7, 1234)
    assert [math.degrees(a) for a in (s.roll_rad, s.pitch_rad, s.yaw_rad)] == pytest.approx(
        [1.5, -2.3, 90.0])
    assert [math.degrees(w) for w in (s.p_rad_s, s.q_rad_s, s.r_rad_s)] == pytest.approx(
        [1.2, -3.4, 56.0])
    assert (s.u_m_s, s.v_m_s, s.w_m_s) == (1.0, -0.25, 0.03)
    assert (s.x_m, s.y_m, s.z_m, s.vbat_v) == (12.345, -6.789, -1.5, 15.21)
    assert (s.armed, s.failsafe, s.gnss_fix, s.estimator_ok) == (True, False, True, False)


def test_ascii_example_round_trips_and_means_what_the_protocol_says():
    s = decode_state(ASCII_L, ASCII_Q, fmt="ascii")
    degrees = [round(math.degrees(v), 6) for v in (s.roll_rad, s.pitch_rad, s.yaw_rad,
                                                   s.p_rad_s, s.q_rad_s, s.r_rad_s)]
    assert degrees == [5, -12, 271, -12.34, 100.5, 3.2]
    assert (s.u_m_s, s.v_m_s, s.w_m_s, s.z_m) == (1.5, -0.3, 0.0, -1.2)
    assert (s.seq, s.t_ms, s.x_m, s.y_m, s.vbat_v) == (None,) * 5
    assert (s.armed, s.failsafe, s.gnss_fix, s.estimator_ok) == (None,) * 4
    assert encode_state(s, fmt="ascii") == (ASCII_L, ASCII_Q)


def test_single_packet_decoders_return_the_fields_each_packet_carries():
    assert set(decode_l(EXAMPLE_L)) == {"seq", "t_ms", "roll_rad", "pitch_rad", "yaw_rad",
                                        "p_rad_s", "q_rad_s", "r_rad_s", "armed", "failsafe",
                                        "gnss_fix", "estimator_ok"}
    assert set(decode_q(EXAMPLE_Q)) == {"seq", "u_m_s", "v_m_s", "w_m_s", "x_m", "y_m", "z_m",
                                        "vbat_v"}
    assert set(decode_l(ASCII_L, "ascii")) == {"roll_rad", "pitch_rad", "yaw_rad", "p_rad_s",
                                               "q_rad_s"}
    assert set(decode_q(ASCII_Q, "ascii")) == {"r_rad_s", "u_m_s", "v_m_s", "w_m_s", "z_m"}
    with pytest.raises(UnknownTypeError):
        decode_l(EXAMPLE_Q[:17])  # a Q where an L is expected: the stage machine's reset


# ---------------------------------------------------------------- binary: round trips

i16 = st.integers(-(1 << 15), (1 << 15) - 1)
i32 = st.integers(-(1 << 31), (1 << 31) - 1)
angle = st.integers(-18000, 18000)


@given(st.integers(0, 255), st.integers(0, 65535), angle, angle, angle, i16, i16, i16,
       st.integers(0, 15), i16, i16, i16, i32, i32, i32, st.integers(0, 65535))
def test_binary_bytes_survive_decode_then_encode(seq, t_ms, roll, pitch, yaw, p, q, r, status,
                                                 u, v, w, x, y, z, mv):
    packet_l = struct.pack("<cBH3h3hB", b"L", seq, t_ms, roll, pitch, yaw, p, q, r, status)
    packet_q = struct.pack("<cB3h3iH", b"Q", seq, u, v, w, x, y, z, mv)
    assert encode_state(decode_state(packet_l, packet_q)) == (packet_l, packet_q)


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@given(angle=st.floats(-math.pi, math.pi), rate=st.floats(-50.0, 50.0),
       vel=st.floats(-30.0, 30.0), pos=st.floats(-2e6, 2e6), vbat=st.floats(0.0, 65.0))
def test_binary_values_come_back_within_half_a_quantum(angle, rate, vel, pos, vbat):
    sample = replace(EXAMPLE, roll_rad=angle, q_rad_s=rate, w_m_s=vel, y_m=pos, vbat_v=vbat)
    back = decode_state(*encode_state(sample))
    wrapped = math.remainder(back.roll_rad - angle, 2 * math.pi)
    assert abs(wrapped) <= rad(0.005) + 1e-12
    assert abs(back.q_rad_s - rate) <= rad(0.05) + 1e-12
    assert abs(back.w_m_s - vel) <= 0.0005 + 1e-12
    assert abs(back.y_m - pos) <= 0.0005 + 1e-9
    assert abs(back.vbat_v - vbat) <= 0.0005 + 1e-12


def test_binary_encoder_wraps_angles_then_saturates_everything_else():
    s = replace(EXAMPLE, roll_rad=rad(190.0), pitch_rad=rad(-540.0), yaw_rad=rad(720.25),
                p_rad_s=rad(5000.0), q_rad_s=-math.inf, r_rad_s=rad(-3276.9),
                u_m_s=40.0, v_m_s=-1e9, w_m_s=math.inf, x_m=3e6, y_m=-math.inf, z_m=1e300,
                vbat_v=-1.0, t_ms=70_000, seq=300)
    packet_l, packet_q = encode_state(s)
    _, seq, t_ms, roll, pitch, yaw, p, q, r, _ = struct.unpack("<cBH3h3hB", packet_l)
    assert (seq, t_ms) == (300 - 256, 70_000 - 65_536)
    assert (roll, abs(pitch), yaw) == (-17000, 18000, 25)
    assert (p, q, r) == (32767, -32768, -32768)
    _, _, u, v, w, x, y, z, mv = struct.unpack("<cB3h3iH", packet_q)
    assert (u, v, w) == (32767, -32768, 32767)
    assert (x, y, z) == (2**31 - 1, -(2**31), 2**31 - 1)
    assert mv == 0
    assert struct.unpack("<H", encode_state(replace(EXAMPLE, vbat_v=70.0))[1][20:])[0] == 65535


@pytest.mark.parametrize("field", ["roll_rad", "p_rad_s", "x_m", "vbat_v"])
def test_binary_encoder_refuses_nan(field):
    with pytest.raises(EncodeError):
        encode_state(replace(EXAMPLE, **{field: math.nan}))


@pytest.mark.parametrize("field", ["seq", "t_ms", "x_m", "vbat_v", "armed"])
def test_binary_encoder_needs_the_fields_ascii_lacks(field):
    with pytest.raises(EncodeError):
        encode_state(replace(EXAMPLE, **{field: None}))


# ---------------------------------------------------------------- binary: strict decoding

def with_byte(data, offset, value):
    out = bytearray(data)
    out[offset] = value
    return bytes(out)


def test_binary_decoder_rejects_what_protocol_md_lists():
    with pytest.raises(TruncatedError):
        decode_state(EXAMPLE_L[:-1], EXAMPLE_Q)
    with pytest.raises(TruncatedError):
        decode_state(EXAMPLE_L, EXAMPLE_Q + b"\x00")
    with pytest.raises(UnknownTypeError):
        decode_state(with_byte(EXAMPLE_L, 0, ord("l")), EXAMPLE_Q)
    with pytest.raises(UnknownTypeError):
        decode_state(EXAMPLE_L, with_byte(EXAMPLE_Q, 0, ord("L")))
    for offset in (4, 6, 8):
        for value in (18001, -18001):
            bad = EXAMPLE_L[:offset] + struct.pack("<h", value) + EXAMPLE_L[offset + 2:]
            with pytest.raises(FieldRangeError):
                decode_state(bad, EXAMPLE_Q)
    for bit in range(4, 8):
        with pytest.raises(FieldRangeError):
            decode_state(with_byte(EXAMPLE_L, 16, 0x05 | 1 << bit), EXAMPLE_Q)
    with pytest.raises(DecodeError, match="seq"):
        decode_state(EXAMPLE_L, with_byte(EXAMPLE_Q, 1, 8))


# ---------------------------------------------------------------- ascii

def ascii_field(value, width, decimals):
    return f"{value / 10 ** decimals:{width}.{decimals}f}"


@given(st.integers(-99, 180), st.integers(-99, 180), st.integers(0, 359),
       st.integers(-99999, 999999), st.integers(-99999, 999999), st.integers(-99999, 999999),
       st.integers(-999, 9999), st.integers(-999, 9999), st.integers(-999, 9999),
       st.integers(-999, 9999))
def test_ascii_text_survives_decode_then_encode(roll, pitch, yaw, p, q, r, u, v, w, z):
    packet_l = ("L" + ascii_field(roll, 3, 0) + ascii_field(pitch, 3, 0) + ascii_field(yaw, 4, 0)
                + ascii_field(p, 7, 2) + ascii_field(q, 7, 2)).encode()
    packet_q = ("Q" + ascii_field(r, 7, 2) + "".join(ascii_field(x, 5, 1)
                                                     for x in (u, v, w, z))).encode()
    assert (len(packet_l), len(packet_q)) == (25, 28)
    assert encode_state(decode_state(packet_l, packet_q, "ascii"), "ascii") == (packet_l, packet_q)


@given(roll=st.floats(rad(-99.4), rad(180.0)), yaw=st.floats(-10.0, 10.0),
       rate=st.floats(rad(-999.99), rad(9999.99)), vel=st.floats(-99.9, 999.9))
def test_ascii_values_come_back_within_half_a_quantum(roll, yaw, rate, vel):
    sample = replace(EXAMPLE, roll_rad=roll, yaw_rad=yaw, r_rad_s=rate, u_m_s=vel, z_m=vel)
    packets = encode_state(sample, "ascii")
    back = decode_state(*packets, "ascii")
    assert abs(back.roll_rad - roll) <= rad(0.5) + 1e-9
    assert abs(math.remainder(back.yaw_rad - yaw, 2 * math.pi)) <= rad(0.5) + 1e-9
    assert 0.0 <= back.yaw_rad <= 2 * math.pi
    assert abs(back.r_rad_s - rate) <= rad(0.005) + 1e-9
    assert abs(back.u_m_s - vel) <= 0.05 + 1e-9 and abs(back.z_m - vel) <= 0.05 + 1e-9
    assert encode_state(back, "ascii") == packets


def test_ascii_encoder_saturates_to_the_widest_representable_value():
    # pitch 200° wraps to -160° first, which then saturates to -99
    s = replace(EXAMPLE, roll_rad=rad(-150.0), pitch_rad=rad(200.0), yaw_rad=rad(-10.0),
                p_rad_s=rad(12345.0), q_rad_s=-math.inf, r_rad_s=rad(-0.004),
                u_m_s=1234.0, v_m_s=-150.0, w_m_s=-0.04, z_m=math.inf)
    assert encode_state(s, "ascii") == (b"L-99-99 3509999.99-999.99",
                                        b"Q   0.00999.9-99.9  0.0999.9")


def test_ascii_encoder_refuses_nan():
    with pytest.raises(EncodeError):
        encode_state(replace(EXAMPLE, u_m_s=math.nan), "ascii")


BAD_ASCII_L = [
    b"L  5-12 271 -12.34 100.5",     # short
    b"L  5-12 271 -12.34 100.500",   # long
    b"Q  5-12 271 -12.34 100.50",    # key
    b"L +5-12 271 -12.34 100.50",    # plus sign
    b"L--5-12 271 -12.34 100.50",    # two signs
    b"L 5 -12 271 -12.34 100.50",    # not right-aligned
    b"L 05-12 271 -12.34 100.50",    # leading zero
    b"L  5-12 271 -12.3. 100.50",    # two points
    b"L  5-12 271-12.345 100.50",    # three decimals
    b"L  5-12 271 -1234. 100.50",    # point with no decimals
    b"L  5-12 27. -12.34 100.50",    # point in an integer field
    b"L  5-12 271 -12 34 100.50",    # space inside
    b"L  5-12 271  -12-4 100.50",    # sign inside
    b"L  5-12 271 -12.34 1e0.50",    # letter
    b"L  5-12 271\t-12.34100.50",    # tab
    b"L   -12 271 -12.34 100.50",    # empty field
    "L  5-12 271 -12.34 ١٠٠.٥".encode()[:25],  # non-ASCII
]


@pytest.mark.parametrize("packet", BAD_ASCII_L)
def test_ascii_decoder_rejects_anything_not_exactly_the_shape(packet):
    with pytest.raises(DecodeError):
        decode_state(packet, ASCII_Q, "ascii")


@pytest.mark.parametrize("packet", [b"L181-12 271 -12.34 100.50", b"L  5-12 361 -12.34 100.50",
                                    b"L  5-12  -1 -12.34 100.50"])
def test_ascii_decoder_rejects_angles_out_of_range(packet):
    with pytest.raises(FieldRangeError):
        decode_state(packet, ASCII_Q, "ascii")


# ---------------------------------------------------------------- garbage

@given(st.binary(max_size=40), st.binary(max_size=40), st.sampled_from(["binary", "ascii"]))
def test_random_bytes_raise_only_decode_errors(packet_l, packet_q, fmt):
    try:
        decode_state(packet_l, packet_q, fmt)
    except DecodeError:
        pass


@given(st.binary(min_size=24, max_size=24), st.binary(min_size=27, max_size=27),
       st.binary(min_size=16, max_size=16), st.binary(min_size=21, max_size=21))
def test_right_key_and_length_with_random_body_raise_only_decode_errors(al, aq, bl, bq):
    for packet_l, packet_q, fmt in ((b"L" + al, b"Q" + aq, "ascii"),
                                    (b"L" + bl, b"Q" + bq, "binary")):
        try:
            decode_state(packet_l, packet_q, fmt)
        except DecodeError:
            pass


def test_ascii_yaw_360_is_accepted_but_the_encoder_sends_0_instead():
    s = decode_state(b"L  5-12 360 -12.34 100.50", ASCII_Q, "ascii")
    assert s.yaw_rad == pytest.approx(2 * math.pi)
    packet_l, _ = encode_state(replace(s, yaw_rad=rad(359.7)), "ascii")
    assert packet_l[7:11] == b"   0"
