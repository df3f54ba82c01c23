"""The KTH thesis' printf state packets (PROTOCOL.md §2.2): fixed-width text fields that carry
no seq, clock, x, y, battery or flags."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from protocol.errors import DecodeError, FieldRangeError
from protocol.state_sample import (
    KEY_L,
    KEY_Q,
    StateCodec,
    StateSample,
    check_packet,
    finite_value,
    wrap_deg,
)

# --------------------------------------------------------------------------- ascii (§2.2)

@dataclass(frozen=True)
class _AsciiField:
    name: str        # StateSample attribute
    width: int       # characters
    decimals: int
    unit: str        # "deg" (wrapped ±180), "yaw" (wrapped 0..360), "deg_s", "m_s", "m"

    def to_wire(self, value: float) -> float:
        if self.unit == "deg":
            return wrap_deg(value, self.name)
        if self.unit == "yaw":
            deg = wrap_deg(value, self.name) % 360.0
            return 0.0 if deg >= 359.5 else deg  # would print as "360": send its twin, 0
        value = finite_value(value, self.name)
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
    check_packet(data, key, 1 + sum(f.width for f in layout), "ascii")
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


#: The ascii format's codec, one entry of :data:`protocol.state_packets.STATE_CODECS`.
ASCII_CODEC = StateCodec(_encode_ascii, _decode_l_ascii, _decode_q_ascii, _decode_state_ascii)
