"""COBS + CRC-16 framing of the ground MCU ↔ laptop serial link (PROTOCOL.md §4).

A frame on the wire is ``COBS(body) || 0x00`` with ``body = type | payload | CRC-16`` (the
CRC-16/CCITT-FALSE of type and payload, little-endian).  :class:`SerialFramer` is sans-IO: feed it
bytes as they arrive, take frames out with :meth:`SerialFramer.next_frame`.  A bad frame is
dropped and counted by cause, and decoding resumes after the next 0x00, so one damaged frame costs
exactly that frame.  The receive buffer never holds more than one maximal frame.
"""

from __future__ import annotations

import binascii
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from cobs import cobs

from protocol.errors import (
    ChecksumError,
    DecodeError,
    EncodeError,
    TruncatedError,
    UnknownTypeError,
)
from protocol.wire_format import PwmFormat, WireFormat

FRAME_STATE = 0x53      # 'S'  MCU → laptop: packet L then packet Q
FRAME_PWM = 0x50        # 'P'  laptop → MCU: the ACK payload to queue
FRAME_TELEMETRY = 0x54  # 'T'  MCU → laptop, 1 Hz
FRAME_HEARTBEAT = 0x48  # 'H'  both, 1 Hz
FRAME_ERROR = 0x45      # 'E'  MCU → laptop

MAX_BODY_LEN = 64
CRC_LEN = 2
MAX_PAYLOAD_LEN = MAX_BODY_LEN - 1 - CRC_LEN
#: COBS adds one code byte per 254 data bytes (and one at the start).
MAX_ENCODED_LEN = MAX_BODY_LEN + 1 + MAX_BODY_LEN // 254
TELEMETRY_LEN = 28
HEARTBEAT_LEN = 3
ERROR_TEXT_MAX = 32

#: Allowed payload lengths per frame type; a frame of a known type with another length is
#: dropped as ``bad_payload``.
PAYLOAD_LENGTHS: Mapping[int, frozenset[int]] = MappingProxyType({
    FRAME_STATE: frozenset(fmt.state_payload_length for fmt in WireFormat),
    FRAME_PWM: frozenset(fmt.payload_length for fmt in PwmFormat),
    FRAME_TELEMETRY: frozenset({TELEMETRY_LEN}),
    FRAME_HEARTBEAT: frozenset({HEARTBEAT_LEN}),
    FRAME_ERROR: frozenset(range(1, 2 + ERROR_TEXT_MAX)),
})

DROP_CAUSES = ("crc", "cobs", "oversize", "unknown_type", "bad_payload")


@dataclass(frozen=True, slots=True)
class Frame:
    """One good serial frame: its type byte and its payload (without CRC)."""

    type: int
    payload: bytes


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR)."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode_frame(frame_type: int, payload: bytes,
                 payload_lengths: Mapping[int, frozenset[int]] = PAYLOAD_LENGTHS) -> bytes:
    """The wire bytes of one frame, delimiter included.

    Raises
    ------
    EncodeError
        An unknown type, or a payload length that type does not allow.
    """
    if frame_type not in payload_lengths:
        raise EncodeError(f"unknown serial frame type 0x{frame_type:02X}"
                          if isinstance(frame_type, int) else f"bad frame type {frame_type!r}")
    if len(payload) not in payload_lengths[frame_type]:
        raise EncodeError(f"a {chr(frame_type)!r} frame cannot carry {len(payload)} bytes")
    body = bytes([frame_type]) + bytes(payload)
    body += crc16_ccitt_false(body).to_bytes(CRC_LEN, "little")
    if len(body) > MAX_BODY_LEN:
        raise EncodeError(f"frame body of {len(body)} bytes exceeds {MAX_BODY_LEN}")
    return cobs.encode(body) + b"\x00"


def _parse(encoded: bytes, payload_lengths: Mapping[int, frozenset[int]]):
    """``Frame`` or ``(cause, error class, message)`` for one COBS block without delimiter."""
    if len(encoded) > MAX_ENCODED_LEN:
        return "oversize", TruncatedError, f"encoded frame of {len(encoded)} bytes is too long"
    try:
        body = cobs.decode(encoded)
    except cobs.DecodeError as exc:
        return "cobs", DecodeError, f"bad COBS encoding: {exc}"
    if len(body) > MAX_BODY_LEN:
        return "oversize", TruncatedError, f"frame body of {len(body)} bytes exceeds 64"
    if len(body) < 1 + CRC_LEN:
        return "crc", ChecksumError, f"frame body of {len(body)} bytes has no room for a CRC"
    received = int.from_bytes(body[-CRC_LEN:], "little")
    computed = crc16_ccitt_false(body[:-CRC_LEN])
    if received != computed:
        return "crc", ChecksumError, (f"frame CRC 0x{received:04X} does not match "
                                      f"0x{computed:04X}")
    frame_type, payload = body[0], body[1:-CRC_LEN]
    if frame_type not in payload_lengths:
        return "unknown_type", UnknownTypeError, f"unknown serial frame type 0x{frame_type:02X}"
    if len(payload) not in payload_lengths[frame_type]:
        return "bad_payload", TruncatedError, (f"a {chr(frame_type)!r} frame cannot carry "
                                               f"{len(payload)} bytes")
    return Frame(frame_type, payload)


def decode_frame(wire: bytes,
                 payload_lengths: Mapping[int, frozenset[int]] = PAYLOAD_LENGTHS) -> Frame:
    """Decode exactly one frame (the trailing 0x00 may be omitted).

    Raises
    ------
    DecodeError
        A :class:`ChecksumError` (CRC), :class:`UnknownTypeError`, :class:`TruncatedError`
        (oversize or a payload length the type does not allow) or a plain DecodeError (COBS, or
        not exactly one frame).
    """
    wire = bytes(wire)
    if wire.endswith(b"\x00"):
        wire = wire[:-1]
    if b"\x00" in wire or not wire:
        raise DecodeError("expected exactly one frame ending in a single 0x00")
    result = _parse(wire, payload_lengths)
    if isinstance(result, Frame):
        return result
    _, error, message = result
    raise error(message)


class SerialFramer:
    """Sans-IO encoder and resynchronising decoder of serial frames.

    Parameters
    ----------
    payload_lengths : mapping, optional
        Frame types this end knows and the payload lengths each allows.

    Attributes
    ----------
    stats : mapping of str to int
        ``frames`` (good frames decoded) and the drop counters ``crc``, ``cobs``, ``oversize``,
        ``unknown_type``, ``bad_payload``.  A read-only live view.
    """

    def __init__(self, payload_lengths: Mapping[int, frozenset[int]] = PAYLOAD_LENGTHS):
        self._payload_lengths = payload_lengths
        self._partial = bytearray()
        self._overflowed = False  # dropping bytes up to the next delimiter
        self._ready: deque[Frame] = deque()
        self._stats = dict.fromkeys(("frames", *DROP_CAUSES), 0)
        self.stats: Mapping[str, int] = MappingProxyType(self._stats)

    def encode(self, frame_type: int, payload: bytes) -> bytes:
        """The wire bytes of one frame (see :func:`encode_frame`)."""
        return encode_frame(frame_type, payload, self._payload_lengths)

    def feed(self, data: bytes) -> None:
        """Take bytes as they arrive, in chunks of any size."""
        data = bytes(data)
        end = len(data) - 1
        if end > 0 and not self._partial and not self._overflowed and data.find(0) == end:
            # the usual chunk, exactly one frame and its delimiter: no split, no buffering
            # (an oversize one is dropped by the parser, counted once, as the general path does)
            self._take(data[:end])
            return
        *complete, tail = data.split(b"\x00")
        for piece in complete:
            self._append(piece)
            self._end_of_frame()
        self._append(tail)

    def next_frame(self) -> Frame | None:
        """The oldest complete good frame not yet taken, or None."""
        return self._ready.popleft() if self._ready else None

    @property
    def pending_bytes(self) -> int:
        """Bytes held for an incomplete frame (never more than one maximal encoded frame)."""
        return len(self._partial)

    def _append(self, piece: bytes) -> None:
        if self._overflowed or not piece:
            return
        if len(self._partial) + len(piece) > MAX_ENCODED_LEN:
            self._overflowed = True
            self._partial.clear()
            self._stats["oversize"] += 1
            return
        self._partial += piece

    def _end_of_frame(self) -> None:
        if self._overflowed:
            self._overflowed = False
            return
        if not self._partial:
            return  # back-to-back delimiters: idle line, not a frame
        encoded = bytes(self._partial)
        self._partial.clear()
        self._take(encoded)

    def _take(self, encoded: bytes) -> None:
        result = _parse(encoded, self._payload_lengths)
        if type(result) is Frame:
            self._stats["frames"] += 1
            self._ready.append(result)
        else:
            self._stats[result[0]] += 1
