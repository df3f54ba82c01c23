"""The drone's state as two radio packets, 'L' then 'Q' (PROTOCOL.md §2).

Two formats carry the same :class:`StateSample` (:class:`~protocol.wire_format.WireFormat`):
``"binary"`` (default, fixed-point integers, §2.1) and ``"ascii"`` (the KTH thesis' printf
fields, §2.2, which carry no seq, clock, x, y, battery or flags; :mod:`protocol.state_ascii`).
The sample and the checks both share are in :mod:`protocol.state_sample`.  Encoders saturate
values that do not fit; decoders are strict and raise only :mod:`protocol.errors` errors.

Each format is one :class:`StateCodec` in :data:`STATE_CODECS`; the public functions look the
format up there, so they take a :class:`~protocol.wire_format.WireFormat` or its string.

The single-packet decoders :func:`decode_l` and :func:`decode_q` return the :class:`StateSample`
fields one packet carries, so a receiver can look at one packet at a time.
"""

from __future__ import annotations

import math
import operator
import struct
from collections.abc import Mapping
from types import MappingProxyType
from typing import NoReturn

from protocol.errors import (
    DecodeError,
    EncodeError,
    FieldRangeError,
)
from protocol.state_ascii import ASCII_CODEC
from protocol.state_sample import (
    KEY_L,
    KEY_Q,
    STATUS_FLAGS,
    StateCodec,
    StateSample,
    check_packet,
    finite_value,
    sample_from_values,
    wrap_deg,
)
from protocol.wire_format import WireFormat

# --------------------------------------------------------------------------- binary (§2.1)

_L_BIN = struct.Struct("<cBH3h3hB")
_Q_BIN = struct.Struct("<cB3h3iH")
_I16 = (-(1 << 15), (1 << 15) - 1)
_I32 = (-(1 << 31), (1 << 31) - 1)
_U16 = (0, (1 << 16) - 1)
_ANGLE_LIMIT = 18000


def _fixed(value: float, scale: float, limits: tuple[int, int], name: str) -> int:
    """``value·scale`` rounded to an integer, saturated to ``limits``."""
    scaled = finite_value(value, name) * scale
    lo, hi = limits
    if scaled >= hi:
        return hi
    if scaled <= lo:
        return lo
    return round(scaled)


def _integer(value: int | None, name: str) -> int:
    if isinstance(value, bool):
        raise EncodeError(f"{name} must be an integer for the binary format, not {value!r}")
    try:
        return operator.index(value)
    except TypeError:
        raise EncodeError(f"{name} must be an integer for the binary format, "
                          f"not {value!r}") from None


def _flag(value: bool | None, name: str) -> bool:
    if value is None:
        raise EncodeError(f"{name} is required for the binary format")
    return bool(value)


def _encode_binary(s: StateSample) -> tuple[bytes, bytes]:
    # the drone encodes every cycle: try the straight path first and fall back to the checked
    # one (which saturates and names bad fields) only when a value needs it
    fast = _encode_binary_fast(s)
    return fast if fast is not None else _encode_binary_checked(s)


def _encode_binary_values(values) -> tuple[bytes, bytes]:
    """:func:`_encode_binary` of the sample whose field values these are (FIELD_NAMES order),
    building the sample only if the checked path needs it."""
    fast = _pack_binary(*values)
    return fast if fast is not None else _encode_binary_checked(sample_from_values(values))


#: ``math.degrees`` is ``x * (180.0 / pi)`` in one double multiply: inlined it is the same bits
_DEG_PER_RAD = 180.0 / math.pi


def _encode_binary_fast(s: StateSample) -> tuple[bytes, bytes] | None:
    try:
        return _pack_binary(s.seq, s.t_ms, s.roll_rad, s.pitch_rad, s.yaw_rad, s.p_rad_s,
                            s.q_rad_s, s.r_rad_s, s.u_m_s, s.v_m_s, s.w_m_s, s.x_m, s.y_m,
                            s.z_m, s.vbat_v, s.armed, s.failsafe, s.gnss_fix, s.estimator_ok)
    except AttributeError:
        return None


def _pack_binary(seq, t_ms, roll_rad, pitch_rad, yaw_rad, p_rad_s, q_rad_s, r_rad_s, u_m_s,
                 v_m_s, w_m_s, x_m, y_m, z_m, vbat_v, armed, failsafe, fix,
                 est_ok) -> tuple[bytes, bytes] | None:
    """The two packets of these field values, or None where the checked path must decide."""
    try:
        if armed is None or failsafe is None or fix is None or est_ok is None \
                or type(seq) is bool or type(t_ms) is bool:
            return None
        seq &= 0xFF
        t_ms &= 0xFFFF
        status = bool(armed) | bool(failsafe) << 1 | bool(fix) << 2 | bool(est_ok) << 3
        k, rem = _DEG_PER_RAD, math.remainder
        roll = round(rem(roll_rad * k, 360.0) * 100.0)
        pitch = round(rem(pitch_rad * k, 360.0) * 100.0)
        yaw = round(rem(yaw_rad * k, 360.0) * 100.0)
        p, q, r = round(p_rad_s * k * 10.0), round(q_rad_s * k * 10.0), round(r_rad_s * k * 10.0)
        u, v, w = round(u_m_s * 1000.0), round(v_m_s * 1000.0), round(w_m_s * 1000.0)
        x, y, z = round(x_m * 1000.0), round(y_m * 1000.0), round(z_m * 1000.0)
        vbat = round(vbat_v * 1000.0)
    except (TypeError, ValueError, OverflowError):
        return None  # None, NaN or inf somewhere: the checked path explains or saturates
    lo16, hi16 = _I16
    lo32, hi32 = _I32
    if not (lo16 <= p <= hi16 and lo16 <= q <= hi16 and lo16 <= r <= hi16
            and lo16 <= u <= hi16 and lo16 <= v <= hi16 and lo16 <= w <= hi16
            and lo32 <= x <= hi32 and lo32 <= y <= hi32 and lo32 <= z <= hi32
            and 0 <= vbat <= _U16[1]):
        return None
    return (_L_BIN.pack(KEY_L, seq, t_ms, roll, pitch, yaw, p, q, r, status),
            _Q_BIN.pack(KEY_Q, seq, u, v, w, x, y, z, vbat))


def _encode_binary_checked(s: StateSample) -> tuple[bytes, bytes]:
    seq = _integer(s.seq, "seq") & 0xFF
    angles = [_fixed(wrap_deg(getattr(s, n), n), 100.0, (-_ANGLE_LIMIT, _ANGLE_LIMIT), n)
              for n in ("roll_rad", "pitch_rad", "yaw_rad")]
    rates = [_fixed(math.degrees(finite_value(getattr(s, n), n)), 10.0, _I16, n)
             for n in ("p_rad_s", "q_rad_s", "r_rad_s")]
    status = sum(_flag(getattr(s, n), n) << bit for bit, n in enumerate(STATUS_FLAGS))
    packet_l = _L_BIN.pack(KEY_L, seq, _integer(s.t_ms, "t_ms") & 0xFFFF, *angles, *rates,
                           status)
    velocity = [_fixed(getattr(s, n), 1000.0, _I16, n) for n in ("u_m_s", "v_m_s", "w_m_s")]
    position = [_fixed(getattr(s, n), 1000.0, _I32, n) for n in ("x_m", "y_m", "z_m")]
    packet_q = _Q_BIN.pack(KEY_Q, seq, *velocity, *position,
                           _fixed(s.vbat_v, 1000.0, _U16, "vbat_v"))
    return packet_l, packet_q


def _decode_l_binary(data: bytes) -> dict:
    check_packet(data, KEY_L, _L_BIN.size, "binary")
    _, seq, t_ms, roll, pitch, yaw, p, q, r, status = _L_BIN.unpack(data)
    for name, value in (("roll", roll), ("pitch", pitch), ("yaw", yaw)):
        if not -_ANGLE_LIMIT <= value <= _ANGLE_LIMIT:
            raise FieldRangeError(f"{name} {value} is outside ±{_ANGLE_LIMIT} (0.01°)")
    if status & 0xF0:
        raise FieldRangeError(f"status byte 0x{status:02X} has reserved bits 4-7 set")
    out = {"seq": seq, "t_ms": t_ms,
           "roll_rad": math.radians(roll / 100), "pitch_rad": math.radians(pitch / 100),
           "yaw_rad": math.radians(yaw / 100), "p_rad_s": math.radians(p / 10),
           "q_rad_s": math.radians(q / 10), "r_rad_s": math.radians(r / 10)}
    out.update({name: bool(status >> bit & 1) for bit, name in enumerate(STATUS_FLAGS)})
    return out


def _decode_q_binary(data: bytes) -> dict:
    check_packet(data, KEY_Q, _Q_BIN.size, "binary")
    _, seq, u, v, w, x, y, z, vbat = _Q_BIN.unpack(data)
    return {"seq": seq, "u_m_s": u / 1000, "v_m_s": v / 1000, "w_m_s": w / 1000,
            "x_m": x / 1000, "y_m": y / 1000, "z_m": z / 1000, "vbat_v": vbat / 1000}


def _decode_state_binary(l_packet: bytes, q_packet: bytes) -> StateSample:
    # one pass, no intermediate dicts: the ground station decodes every cycle
    if len(l_packet) != _L_BIN.size or l_packet[:1] != KEY_L or len(q_packet) != _Q_BIN.size \
            or q_packet[:1] != KEY_Q:
        check_packet(l_packet, KEY_L, _L_BIN.size, "binary")  # raise the precise error
        check_packet(q_packet, KEY_Q, _Q_BIN.size, "binary")
    _, seq, t_ms, roll, pitch, yaw, p, q, r, status = _L_BIN.unpack(l_packet)
    _, seq_q, u, v, w, x, y, z, vbat = _Q_BIN.unpack(q_packet)
    if not (-_ANGLE_LIMIT <= roll <= _ANGLE_LIMIT and -_ANGLE_LIMIT <= pitch <= _ANGLE_LIMIT
            and -_ANGLE_LIMIT <= yaw <= _ANGLE_LIMIT) or status & 0xF0:
        _decode_l_binary(l_packet)  # raises the precise error
    if seq != seq_q:
        raise DecodeError(f"L seq {seq} and Q seq {seq_q} differ: not the same cycle")
    k_deg, k_rate = math.pi / 18000.0, math.pi / 1800.0
    return sample_from_values((
        seq, t_ms, roll * k_deg, pitch * k_deg, yaw * k_deg, p * k_rate, q * k_rate,
        r * k_rate, u / 1000, v / 1000, w / 1000, x / 1000, y / 1000, z / 1000, vbat / 1000,
        bool(status & 1), bool(status & 2), bool(status & 4), bool(status & 8)))


#: The codec of each wire format: a new format is one entry here (and one in WireFormat).
STATE_CODECS: Mapping[WireFormat, StateCodec] = MappingProxyType({
    WireFormat.BINARY: StateCodec(_encode_binary, _decode_l_binary, _decode_q_binary,
                                  _decode_state_binary, _encode_binary_values),
    WireFormat.ASCII: ASCII_CODEC,
})


def _unknown_format(fmt, error: type[Exception]) -> NoReturn:
    """Raise ``error`` for a value that names no wire format."""
    WireFormat.parse(fmt, error=error)
    raise AssertionError(f"no state codec for {fmt!r}")  # a format without its entry


# --------------------------------------------------------------------------- public API
# The lookups are inlined (not a helper call): encode_state and decode_state run every cycle.

def decode_l(data: bytes, fmt: WireFormat | str = WireFormat.BINARY) -> dict:
    """Decode one 'L' packet into the :class:`StateSample` fields it carries.

    Raises
    ------
    TruncatedError, UnknownTypeError, FieldRangeError, DecodeError
        Wrong length, wrong key, a field out of range, a malformed ascii field, or ``fmt``
        names no format.
    """
    try:
        codec = STATE_CODECS[fmt]
    except (KeyError, TypeError):
        _unknown_format(fmt, DecodeError)
    return codec.decode_l(data)


def decode_q(data: bytes, fmt: WireFormat | str = WireFormat.BINARY) -> dict:
    """Decode one 'Q' packet into the :class:`StateSample` fields it carries (as decode_l)."""
    try:
        codec = STATE_CODECS[fmt]
    except (KeyError, TypeError):
        _unknown_format(fmt, DecodeError)
    return codec.decode_q(data)


def encode_state(sample: StateSample,
                 fmt: WireFormat | str = WireFormat.BINARY) -> tuple[bytes, bytes]:
    """Encode one cycle's state as packets ``(L, Q)``; out-of-range values saturate.

    Raises
    ------
    EncodeError
        A field the format needs is missing or NaN, an angle is infinite, or ``fmt`` names no
        format.
    """
    try:
        codec = STATE_CODECS[fmt]
    except (KeyError, TypeError):
        _unknown_format(fmt, EncodeError)
    return codec.encode(sample)


def encode_state_values(values, fmt: WireFormat | str = WireFormat.BINARY
                        ) -> tuple[bytes, bytes]:
    """:func:`encode_state` of the sample whose field values ``values`` are, in
    :data:`~protocol.state_sample.FIELD_NAMES` order (a simulated drone's report: no
    intermediate :class:`StateSample` where the format does not need one).

    Raises
    ------
    EncodeError
        As :func:`encode_state`.
    """
    try:
        codec = STATE_CODECS[fmt]
    except (KeyError, TypeError):
        _unknown_format(fmt, EncodeError)
    return codec.encode_values(values)


def decode_state(l_packet: bytes, q_packet: bytes,
                 fmt: WireFormat | str = WireFormat.BINARY) -> StateSample:
    """Decode the two packets of one cycle.

    Raises
    ------
    DecodeError
        Either packet is malformed, (binary) their seq differ, or ``fmt`` names no format.
    """
    try:
        codec = STATE_CODECS[fmt]
    except (KeyError, TypeError):
        _unknown_format(fmt, DecodeError)
    return codec.decode(l_packet, q_packet)
