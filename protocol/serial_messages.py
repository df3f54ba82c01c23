"""Typed payloads of the serial frame types (PROTOCOL.md §4).

'T' :class:`LinkTelemetry`, 'H' :class:`Heartbeat` and 'E' :class:`ErrorReport` each have
``encode() -> bytes`` (the payload) and ``decode(payload)``; 'S' carries the two state packets
(:func:`encode_state_payload`, :func:`split_state_payload`) and 'P' a PWM ACK payload
(:mod:`protocol.pwm`).  :func:`decode_message` turns any good :class:`Frame` into its message.
"""

from __future__ import annotations

import operator
import struct
from dataclasses import dataclass, fields
from typing import ClassVar

from protocol import pwm, state_packets
from protocol.errors import (
    DecodeError,
    EncodeError,
    FieldRangeError,
    TruncatedError,
    UnknownTypeError,
)
from protocol.serial_frame import (
    ERROR_TEXT_MAX,
    FRAME_ERROR,
    FRAME_HEARTBEAT,
    FRAME_PWM,
    FRAME_STATE,
    FRAME_TELEMETRY,
    Frame,
)
from protocol.wire_format import PwmFormat, WireFormat

PROTOCOL_VERSION = 1
ROLES = ("laptop", "ground_mcu")        # wire values 0, 1
_HEARTBEAT_FORMATS = {fmt.heartbeat_code: fmt for fmt in WireFormat}

_U32_MAX = (1 << 32) - 1


def _check_length(payload: bytes, length: int, what: str) -> None:
    if len(payload) != length:
        raise TruncatedError(f"{what} payload must be {length} bytes, not {len(payload)}")


def _uint(value: int, maximum: int, name: str) -> int:
    try:
        value = operator.index(value)
    except TypeError:
        raise EncodeError(f"{name} must be an integer, not {value!r}") from None
    if not 0 <= value <= maximum:
        raise EncodeError(f"{name} {value} is outside 0..{maximum}")
    return value


@dataclass(frozen=True)
class LinkTelemetry:
    """The ground MCU's link counters, sent at 1 Hz ('T'); counters are cumulative u32."""

    frame_type: ClassVar[int] = FRAME_TELEMETRY
    _struct: ClassVar[struct.Struct] = struct.Struct("<7I")

    t_ms: int
    rx_packets: int = 0
    duplicates: int = 0
    resyncs: int = 0
    ack_payloads_queued: int = 0
    ack_payloads_replaced: int = 0
    rx_fifo_overflows: int = 0

    def encode(self) -> bytes:
        values = [_uint(getattr(self, f.name), _U32_MAX, f.name) for f in fields(self)]
        return self._struct.pack(*values)

    @classmethod
    def decode(cls, payload: bytes) -> LinkTelemetry:
        _check_length(payload, cls._struct.size, "link telemetry")
        return cls(*cls._struct.unpack(payload))


@dataclass(frozen=True)
class Heartbeat:
    """Sent by both ends at 1 Hz ('H').

    Attributes
    ----------
    role : str
        ``"laptop"`` or ``"ground_mcu"``.
    version : int
        Protocol version (u8); this document is version 1.
    format : WireFormat or str
        The state/PWM format the sender is configured for, ``"ascii"`` or ``"binary"``
        (decoded heartbeats give a :class:`~protocol.wire_format.WireFormat`).
    """

    frame_type: ClassVar[int] = FRAME_HEARTBEAT

    role: str
    version: int = PROTOCOL_VERSION
    format: WireFormat | str = WireFormat.BINARY

    def encode(self) -> bytes:
        if self.role not in ROLES:
            raise EncodeError(f"heartbeat role must be one of {ROLES}, not {self.role!r}")
        fmt = WireFormat.parse(self.format, error=EncodeError, what="heartbeat format")
        return bytes([ROLES.index(self.role), _uint(self.version, 0xFF, "version"),
                      fmt.heartbeat_code])

    @classmethod
    def decode(cls, payload: bytes) -> Heartbeat:
        _check_length(payload, 3, "heartbeat")
        role, version, fmt = payload
        if role >= len(ROLES):
            raise FieldRangeError(f"heartbeat role {role} is not 0 (laptop) or 1 (ground MCU)")
        if fmt not in _HEARTBEAT_FORMATS:
            raise FieldRangeError(f"heartbeat format {fmt} is not " + " or ".join(
                f"{code} ({name})" for code, name in sorted(_HEARTBEAT_FORMATS.items())))
        return cls(ROLES[role], version, _HEARTBEAT_FORMATS[fmt])


@dataclass(frozen=True)
class ErrorReport:
    """An error the ground MCU reports ('E'): a u8 code and up to 32 ASCII characters."""

    frame_type: ClassVar[int] = FRAME_ERROR

    code: int
    text: str = ""

    def encode(self) -> bytes:
        if not self.text.isascii() or len(self.text) > ERROR_TEXT_MAX:
            raise EncodeError(f"error text must be at most {ERROR_TEXT_MAX} ASCII characters")
        return bytes([_uint(self.code, 0xFF, "code")]) + self.text.encode("ascii")

    @classmethod
    def decode(cls, payload: bytes) -> ErrorReport:
        if not 1 <= len(payload) <= 1 + ERROR_TEXT_MAX:
            raise TruncatedError(f"error report payload must be 1..{1 + ERROR_TEXT_MAX} bytes, "
                                 f"not {len(payload)}")
        text = bytes(payload[1:])
        if not text.isascii():
            raise FieldRangeError("error report text is not ASCII")
        return cls(payload[0], text.decode("ascii"))


def state_payload_format(payload: bytes) -> WireFormat:
    """The state format ('binary' or 'ascii') an 'S' payload's length implies."""
    fmt = WireFormat.of_state_payload(payload)
    if fmt is None:
        known = " nor ".join(f"{f} ({f.state_payload_length})" for f in WireFormat)
        raise TruncatedError(f"a state payload of {len(payload)} bytes is neither {known}")
    return fmt


def split_state_payload(payload: bytes,
                        fmt: WireFormat | str | None = None) -> tuple[bytes, bytes]:
    """Split an 'S' payload into packets L and Q (format inferred from the length if None).

    Raises
    ------
    TruncatedError
        A length that is not the format's L + Q.
    UnknownTypeError
        The packets do not start with 'L' and 'Q'.
    DecodeError
        ``fmt`` names no format.
    """
    if fmt is None:
        fmt = state_payload_format(payload)
    else:
        fmt = WireFormat.parse(fmt, error=DecodeError)
    len_l, len_q = fmt.state_packet_lengths
    if len(payload) != len_l + len_q:
        raise TruncatedError(f"a {fmt} state payload is {len_l + len_q} bytes, "
                             f"not {len(payload)}")
    packet_l, packet_q = bytes(payload[:len_l]), bytes(payload[len_l:])
    if packet_l[:1] != state_packets.KEY_L or packet_q[:1] != state_packets.KEY_Q:
        raise UnknownTypeError("a state payload is packet 'L' followed by packet 'Q'")
    return packet_l, packet_q


def encode_state_payload(packet_l: bytes, packet_q: bytes) -> bytes:
    """The 'S' payload: packet L then packet Q, exactly as received over the air."""
    payload = bytes(packet_l) + bytes(packet_q)
    try:
        split_state_payload(payload)
    except DecodeError as exc:
        raise EncodeError(str(exc)) from None
    return payload


_PWM_FORMAT_OF_LENGTH = {fmt.payload_length: fmt for fmt in PwmFormat}


def pwm_payload_format(payload: bytes) -> PwmFormat:
    """The PWM format ('binary', 'ascii' or 'auth') a 'P' payload's length implies."""
    fmt = _PWM_FORMAT_OF_LENGTH.get(len(payload))
    if fmt is None:
        raise TruncatedError(f"a PWM payload of {len(payload)} bytes is no known format")
    return fmt


_MESSAGE_TYPES = {cls.frame_type: cls for cls in (LinkTelemetry, Heartbeat, ErrorReport)}


def decode_message(frame: Frame, *, fmt: str | None = None, key: bytes | None = None):
    """The typed message a good frame carries.

    'S' gives a :class:`~protocol.state_packets.StateSample`, 'P' a
    :class:`~protocol.pwm.PwmCommand` (``key`` is needed for the authenticated format), 'T',
    'H', 'E' their message classes.  ``fmt`` (state or PWM format) is inferred from the payload
    length when None.
    """
    if frame.type == FRAME_STATE:
        packet_l, packet_q = split_state_payload(frame.payload, fmt)
        return state_packets.decode_state(packet_l, packet_q,
                                          fmt or state_payload_format(frame.payload))
    if frame.type == FRAME_PWM:
        return pwm.decode_pwm(frame.payload, fmt or pwm_payload_format(frame.payload), key=key)
    if frame.type in _MESSAGE_TYPES:
        return _MESSAGE_TYPES[frame.type].decode(frame.payload)
    raise UnknownTypeError(f"unknown serial frame type 0x{frame.type:02X}")

