"""The drone's state as two radio packets, 'L' then 'Q' (PROTOCOL.md §2).

Two formats carry the same :class:`StateSample` (:class:`~protocol.wire_format.WireFormat`):
``"binary"`` (default, fixed-point integers, §2.1) and ``"ascii"`` (the KTH thesis' printf
fields, §2.2, which carry no seq, clock, x, y, battery or flags).  Encoders saturate values that
do not fit; decoders are strict and raise only :mod:`protocol.errors` errors.

Each format is one :class:`StateCodec` in :data:`STATE_CODECS`; the public functions look the
format up there, so they take a :class:`~protocol.wire_format.WireFormat` or its string.

The single-packet decoders :func:`decode_l` and :func:`decode_q` return the :class:`StateSample`
fields one packet carries, so a receiver can look at one packet at a time.
"""

from __future__ import annotations

import math
import operator
import re
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import NoReturn

from protocol.errors import (
    DecodeError,
    EncodeError,
    FieldRangeError,
    TruncatedError,
    UnknownTypeError,
)
from protocol.wire_format import WireFormat

#: Packet lengths in bytes per format: (L, Q).
PACKET_LENGTHS: Mapping[WireFormat, tuple[int, int]] = MappingProxyType(
    {fmt: fmt.state_packet_lengths for fmt in WireFormat})

KEY_L = b"L"
KEY_Q = b"Q"


@dataclass(frozen=True, kw_only=True)
class StateSample:
    """One control cycle's state as the drone reports it (SI units, NED world, FRD body).

    Attributes
    ----------
    seq : int or None
        Cycle counter, 0..255 (None in ascii).
    t_ms : int or None
        Drone clock, ms, wraps at 65536 (None in ascii).
    roll_rad, pitch_rad, yaw_rad : float
        Euler ZYX angles, rad.
    p_rad_s, q_rad_s, r_rad_s : float
        Body FRD rates, rad/s.
    u_m_s, v_m_s, w_m_s : float
        Body FRD velocity, m/s.
    x_m, y_m : float or None
        NED position from the arming point, m (None in ascii).
    z_m : float
        NED down position, m.
    vbat_v : float or None
        Battery voltage, V (None in ascii).
    armed, failsafe, gnss_fix, estimator_ok : bool or None
        Status flags (None in ascii).
    """

    seq: int | None = None
    t_ms: int | None = None
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    p_rad_s: float
    q_rad_s: float
    r_rad_s: float
    u_m_s: float
    v_m_s: float
    w_m_s: float
    x_m: float | None = None
    y_m: float | None = None
    z_m: float
    vbat_v: float | None = None
    armed: bool | None = None
    failsafe: bool | None = None
    gnss_fix: bool | None = None
    estimator_ok: bool | None = None


FIELD_NAMES = tuple(f.name for f in fields(StateSample))


def sample_from_values(values) -> StateSample:
    """A :class:`StateSample` from all its field values in :data:`FIELD_NAMES` order.

    For the per-cycle paths (the binary decoder, a simulated drone's report): filling the
    frozen instance's ``__dict__`` at once costs a third of the generated ``__init__``, which
    sets 19 fields one ``object.__setattr__`` at a time.  The values are taken as given.
    """
    sample = object.__new__(StateSample)
    sample.__dict__.update(zip(FIELD_NAMES, values, strict=True))
    return sample


STATUS_FLAGS = ("armed", "failsafe", "gnss_fix", "estimator_ok")  # bit 0 upwards


def _check_packet(data: bytes, key: bytes, length: int, what: str) -> None:
    if len(data) != length:
        raise TruncatedError(f"{what} packet {key.decode()} must be {length} bytes, "
                             f"not {len(data)}")
    if data[:1] != key:
        raise UnknownTypeError(f"{what} packet must start with {key!r}, not {bytes(data[:1])!r}")


def _finite(value: float | None, name: str) -> float:
    if value is None or isinstance(value, bool):
        raise EncodeError(f"{name} is required for this format")
    value = float(value)
    if math.isnan(value):
        raise EncodeError(f"{name} is NaN")
    return value


def _wrap_deg(rad: float, name: str) -> float:
    """Degrees in [-180, 180]."""
    deg = math.degrees(_finite(rad, name))
    if math.isinf(deg):
        raise EncodeError(f"{name} is infinite; an angle cannot be wrapped")
    return math.remainder(deg, 360.0)


# --------------------------------------------------------------------------- binary (§2.1)

_L_BIN = struct.Struct("<cBH3h3hB")
_Q_BIN = struct.Struct("<cB3h3iH")
_I16 = (-(1 << 15), (1 << 15) - 1)
_I32 = (-(1 << 31), (1 << 31) - 1)
_U16 = (0, (1 << 16) - 1)
_ANGLE_LIMIT = 18000


def _fixed(value: float, scale: float, limits: tuple[int, int], name: str) -> int:
    """``value·scale`` rounded to an integer, saturated to ``limits``."""
    scaled = _finite(value, name) * scale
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


def _encode_binary_fast(s: StateSample) -> tuple[bytes, bytes] | None:
    try:
        seq = s.seq & 0xFF
        t_ms = s.t_ms & 0xFFFF
        status = bool(s.armed) | bool(s.failsafe) << 1 | bool(s.gnss_fix) << 2 \
            | bool(s.estimator_ok) << 3
        if None in (s.armed, s.failsafe, s.gnss_fix, s.estimator_ok) \
                or type(s.seq) is bool or type(s.t_ms) is bool:
            return None
        deg, rem = math.degrees, math.remainder
        ints = (round(rem(deg(s.roll_rad), 360.0) * 100.0),
                round(rem(deg(s.pitch_rad), 360.0) * 100.0),
                round(rem(deg(s.yaw_rad), 360.0) * 100.0),
                round(deg(s.p_rad_s) * 10.0), round(deg(s.q_rad_s) * 10.0),
                round(deg(s.r_rad_s) * 10.0),
                round(s.u_m_s * 1000.0), round(s.v_m_s * 1000.0), round(s.w_m_s * 1000.0),
                round(s.x_m * 1000.0), round(s.y_m * 1000.0), round(s.z_m * 1000.0),
                round(s.vbat_v * 1000.0))
    except (TypeError, ValueError, OverflowError, AttributeError):
        return None  # None, NaN or inf somewhere: the checked path explains or saturates
    lo16, hi16 = _I16
    for v in ints[3:9]:
        if not lo16 <= v <= hi16:
            return None
    for v in ints[9:12]:
        if not _I32[0] <= v <= _I32[1]:
            return None
    if not 0 <= ints[12] <= _U16[1]:
        return None
    return (_L_BIN.pack(KEY_L, seq, t_ms, *ints[0:6], status),
            _Q_BIN.pack(KEY_Q, seq, *ints[6:13]))


def _encode_binary_checked(s: StateSample) -> tuple[bytes, bytes]:
    seq = _integer(s.seq, "seq") & 0xFF
    angles = [_fixed(_wrap_deg(getattr(s, n), n), 100.0, (-_ANGLE_LIMIT, _ANGLE_LIMIT), n)
              for n in ("roll_rad", "pitch_rad", "yaw_rad")]
    rates = [_fixed(math.degrees(_finite(getattr(s, n), n)), 10.0, _I16, n)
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
    _check_packet(data, KEY_L, _L_BIN.size, "binary")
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
    _check_packet(data, KEY_Q, _Q_BIN.size, "binary")
    _, seq, u, v, w, x, y, z, vbat = _Q_BIN.unpack(data)
    return {"seq": seq, "u_m_s": u / 1000, "v_m_s": v / 1000, "w_m_s": w / 1000,
            "x_m": x / 1000, "y_m": y / 1000, "z_m": z / 1000, "vbat_v": vbat / 1000}


def _decode_state_binary(l_packet: bytes, q_packet: bytes) -> StateSample:
    # one pass, no intermediate dicts: the ground station decodes every cycle
    if len(l_packet) != _L_BIN.size or l_packet[:1] != KEY_L or len(q_packet) != _Q_BIN.size \
            or q_packet[:1] != KEY_Q:
        _check_packet(l_packet, KEY_L, _L_BIN.size, "binary")  # raise the precise error
        _check_packet(q_packet, KEY_Q, _Q_BIN.size, "binary")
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


# --------------------------------------------------------------------------- ascii (§2.2)

@dataclass(frozen=True)
class _AsciiField:
    name: str        # StateSample attribute
    width: int       # characters
    decimals: int
    unit: str        # "deg" (wrapped ±180), "yaw" (wrapped 0..360), "deg_s", "m_s", "m"

    def to_wire(self, value: float) -> float:
        if self.unit == "deg":
            return _wrap_deg(value, self.name)
        if self.unit == "yaw":
            deg = _wrap_deg(value, self.name) % 360.0
            return 0.0 if deg >= 359.5 else deg  # would print as "360": send its twin, 0
        value = _finite(value, self.name)
        return math.degrees(value) if self.unit == "deg_s" else value

    def from_wire(self, value: float) -> float:
        return math.radians(value) if self.unit in ("deg", "yaw", "deg_s") else value

    @property
    def pattern(self) -> re.Pattern[bytes]:
        fraction = rb"\.[0-9]{%d}" % self.decimals if self.decimals else b""
        return re.compile(rb" *-?(?:0|[1-9][0-9]*)" + fraction)

    @property
    def extremes(self) -> tuple[str, str]:
        """The widest representable (smallest, largest) values, as text."""
        fraction = "." + "9" * self.decimals if self.decimals else ""
        int_digits = self.width - len(fraction)
        return "-" + "9" * (int_digits - 1) + fraction, "9" * int_digits + fraction


_ASCII_L = (_AsciiField("roll_rad", 3, 0, "deg"), _AsciiField("pitch_rad", 3, 0, "deg"),
            _AsciiField("yaw_rad", 4, 0, "yaw"), _AsciiField("p_rad_s", 7, 2, "deg_s"),
            _AsciiField("q_rad_s", 7, 2, "deg_s"))
_ASCII_Q = (_AsciiField("r_rad_s", 7, 2, "deg_s"), _AsciiField("u_m_s", 5, 1, "m_s"),
            _AsciiField("v_m_s", 5, 1, "m_s"), _AsciiField("w_m_s", 5, 1, "m_s"),
            _AsciiField("z_m", 5, 1, "m"))
_PATTERNS = {f: f.pattern for f in _ASCII_L + _ASCII_Q}
#: Decoded ranges that the shape alone does not enforce, in wire units.
_ASCII_RANGES = {"roll_rad": (-180, 180), "pitch_rad": (-180, 180), "yaw_rad": (0, 360)}


def _ascii_text(field: _AsciiField, value: float) -> bytes:
    value = field.to_wire(value)
    lowest, highest = field.extremes
    text = highest if value > 0 else lowest
    if not math.isinf(value):
        formatted = f"{value:.{field.decimals}f}"
        if len(formatted) <= field.width:
            text = formatted
    if float(text) == 0.0:
        text = f"{0.0:.{field.decimals}f}"  # printf would write "-0.0"; keep zero unsigned
    return text.rjust(field.width).encode("ascii")


def _encode_ascii_packet(key: bytes, layout: tuple[_AsciiField, ...], s: StateSample) -> bytes:
    return key + b"".join(_ascii_text(f, getattr(s, f.name)) for f in layout)


def _decode_ascii_packet(data: bytes, key: bytes, layout: tuple[_AsciiField, ...]) -> dict:
    _check_packet(data, key, 1 + sum(f.width for f in layout), "ascii")
    out, offset = {}, 1
    for field in layout:
        text = bytes(data[offset:offset + field.width])
        offset += field.width
        if not _PATTERNS[field].fullmatch(text):
            raise DecodeError(f"ascii field {field.name} {text!r} is not a right-aligned "
                              f"%{field.width}.{field.decimals}f number")
        value = float(text)
        lo, hi = _ASCII_RANGES.get(field.name, (-math.inf, math.inf))
        if not lo <= value <= hi:
            raise FieldRangeError(f"ascii field {field.name} {value:g} is outside {lo}..{hi}")
        out[field.name] = field.from_wire(value)
    return out


def _encode_ascii(s: StateSample) -> tuple[bytes, bytes]:
    return _encode_ascii_packet(KEY_L, _ASCII_L, s), _encode_ascii_packet(KEY_Q, _ASCII_Q, s)


def _decode_l_ascii(data: bytes) -> dict:
    return _decode_ascii_packet(data, KEY_L, _ASCII_L)


def _decode_q_ascii(data: bytes) -> dict:
    return _decode_ascii_packet(data, KEY_Q, _ASCII_Q)


def _decode_state_ascii(l_packet: bytes, q_packet: bytes) -> StateSample:
    # no seq in ascii: any L and Q make a pair (the ground MCU pairs them by key alone)
    return StateSample(**(_decode_l_ascii(l_packet) | _decode_q_ascii(q_packet)))


# --------------------------------------------------------------------------- formats

@dataclass(frozen=True)
class StateCodec:
    """One wire format's encoder and decoders of the two state packets.

    Attributes
    ----------
    encode : callable
        ``encode(sample) -> (L, Q)``; out-of-range values saturate.
    decode_l, decode_q : callable
        ``decode_l(data) -> dict``: the :class:`StateSample` fields one packet carries.
    decode : callable
        ``decode(l_packet, q_packet) -> StateSample``: one cycle's pair.
    """

    encode: Callable[[StateSample], tuple[bytes, bytes]]
    decode_l: Callable[[bytes], dict]
    decode_q: Callable[[bytes], dict]
    decode: Callable[[bytes, bytes], StateSample]


#: The codec of each wire format: a new format is one entry here (and one in WireFormat).
STATE_CODECS: Mapping[WireFormat, StateCodec] = MappingProxyType({
    WireFormat.BINARY: StateCodec(_encode_binary, _decode_l_binary, _decode_q_binary,
                                  _decode_state_binary),
    WireFormat.ASCII: StateCodec(_encode_ascii, _decode_l_ascii, _decode_q_ascii,
                                 _decode_state_ascii),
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
