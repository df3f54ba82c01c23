"""The PWM command the ground sends back inside the nRF24 ACK payload (PROTOCOL.md §3).

Three formats (:class:`~protocol.wire_format.PwmFormat`): ``"binary"`` (11 bytes, 'P'),
``"ascii"`` (15 bytes, the thesis' ``"aaa,bbb,ccc,ddd"``) and ``"auth"`` (19 bytes, 'p': the
binary fields, a strictly increasing u32 counter and a 4-byte HMAC-SHA256 tag), each one
:class:`PwmCodec` in :data:`PWM_CODECS`.  :class:`PwmSigner` and :class:`PwmVerifier` keep the
counter state of the two ends of an authenticated link.
"""

from __future__ import annotations

import hashlib
import hmac
import math
import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import NoReturn

from protocol.errors import (
    ChecksumError,
    ConfigError,
    DecodeError,
    EncodeError,
    FieldRangeError,
    TruncatedError,
    UnknownTypeError,
)
from protocol.wire_format import PwmFormat

COMMANDS = ("none", "arm", "disarm", "kill")  # wire values 0..3
_N_COMMANDS = len(COMMANDS)
PWM_MIN_US = 1000
PWM_MAX_US = 2000
KEY_LEN = 32
TAG_LEN = 4
COUNTER_MAX = (1 << 32) - 1

KEY_BINARY = b"P"
KEY_AUTH = b"p"
_BINARY = struct.Struct("<cB4HB")          # 'P' seq pulse*4 command
_AUTH_BODY = struct.Struct("<cB4HBI")      # 'p' seq pulse*4 command counter; then the tag
_BINARY_LEN = PwmFormat.BINARY.payload_length


class ReplayError(FieldRangeError):
    """An authenticated PWM payload whose counter is not above the last accepted one."""


@dataclass(frozen=True)
class PwmCommand:
    """Four motor pulses and an optional command.

    Attributes
    ----------
    seq : int or None
        The seq of the state packet this answers (None in ascii).
    pwm_us : tuple of 4 int
        Motor pulse widths, µs (1000 = off, 2000 = full).
    command : str
        ``"none"``, ``"arm"``, ``"disarm"`` or ``"kill"``.
    """

    seq: int | None
    pwm_us: tuple[int, int, int, int]
    command: str = "none"

    def __post_init__(self):
        if type(self.pwm_us) is not tuple:
            object.__setattr__(self, "pwm_us", tuple(self.pwm_us))
        if len(self.pwm_us) != 4:
            raise EncodeError(f"a PWM command has 4 pulses, not {len(self.pwm_us)}")
        if self.command not in COMMANDS:
            raise EncodeError(f"command must be one of {COMMANDS}, not {self.command!r}")


@dataclass(frozen=True)
class SignedPwm:
    """An authenticated payload's fields: the command, its counter and its tag."""

    command: PwmCommand
    counter: int
    tag: bytes


def trusted_command(seq: int | None, pwm_us: tuple[int, int, int, int],
                    command: str = "none") -> PwmCommand:
    """A :class:`PwmCommand` of values already known good: a tuple of four pulses and one of
    :data:`COMMANDS` (a decoder's checked fields, a controller's pulses).

    For the per-cycle paths: filling the frozen instance's ``__dict__`` at once skips the
    generated ``__init__`` and its checks, which cost more than the rest of a decode.
    """
    cmd = object.__new__(PwmCommand)
    d = cmd.__dict__
    d["seq"], d["pwm_us"], d["command"] = seq, pwm_us, command
    return cmd


def _pulse(value: float, lo: int, hi: int) -> int:
    if type(value) is int and lo <= value <= hi:  # the common case, every cycle
        return value
    value = float(value)
    if math.isnan(value):
        raise EncodeError("a PWM pulse is NaN")
    return int(min(max(round(value) if math.isfinite(value) else value, lo), hi))


def _binary_fields(cmd: PwmCommand) -> tuple:
    if cmd.seq is None:
        raise EncodeError("the binary PWM format needs the seq of the state it answers")
    # four pulses, as PwmCommand checks; unrolled because the control loop encodes every cycle
    p0, p1, p2, p3 = cmd.pwm_us
    lo, hi = PWM_MIN_US, PWM_MAX_US
    if not (type(p0) is int and type(p1) is int and type(p2) is int and type(p3) is int
            and lo <= p0 <= hi and lo <= p1 <= hi and lo <= p2 <= hi and lo <= p3 <= hi):
        p0, p1, p2, p3 = _pulse(p0, lo, hi), _pulse(p1, lo, hi), _pulse(p2, lo, hi), \
            _pulse(p3, lo, hi)
    return int(cmd.seq) & 0xFF, p0, p1, p2, p3, COMMANDS.index(cmd.command)


def _command_from_fields(seq: int, pulses: tuple, command: int) -> PwmCommand:
    for pulse in pulses:
        if not PWM_MIN_US <= pulse <= PWM_MAX_US:
            raise FieldRangeError(f"PWM pulse {pulse} µs is outside {PWM_MIN_US}..{PWM_MAX_US}")
    if command >= len(COMMANDS):
        raise FieldRangeError(f"PWM command byte {command} is not 0..3")
    return trusted_command(seq, pulses, COMMANDS[command])


def _check_length(payload: bytes, fmt: PwmFormat) -> None:
    if len(payload) != fmt.payload_length:
        raise TruncatedError(f"{fmt} PWM payload must be {fmt.payload_length} bytes, "
                             f"not {len(payload)}")


def _check_key(key: bytes | None) -> bytes:
    if not isinstance(key, bytes | bytearray) or len(key) != KEY_LEN:
        raise ConfigError(f"the PWM authentication key must be {KEY_LEN} bytes")
    return bytes(key)


def _tag(key: bytes, body: bytes) -> bytes:
    return hmac.digest(key, body, hashlib.sha256)[:TAG_LEN]


def _encode_binary(cmd: PwmCommand, key: bytes | None, counter: int | None) -> bytes:
    return _BINARY.pack(KEY_BINARY, *_binary_fields(cmd))


def _decode_binary(payload: bytes, key: bytes | None) -> PwmCommand:
    if len(payload) != _BINARY_LEN:
        _check_length(payload, PwmFormat.BINARY)
    if payload[:1] != KEY_BINARY:
        raise UnknownTypeError(f"binary PWM payload must start with 'P', not "
                               f"{bytes(payload[:1])!r}")
    _, seq, p0, p1, p2, p3, command = _BINARY.unpack(payload)
    lo, hi = PWM_MIN_US, PWM_MAX_US
    if lo <= p0 <= hi and lo <= p1 <= hi and lo <= p2 <= hi and lo <= p3 <= hi \
            and command < _N_COMMANDS:
        return trusted_command(seq, (p0, p1, p2, p3), COMMANDS[command])
    return _command_from_fields(seq, (p0, p1, p2, p3), command)  # raises the precise error


def _encode_ascii(cmd: PwmCommand, key: bytes | None, counter: int | None) -> bytes:
    if cmd.command != "none":
        raise EncodeError(f"the ascii PWM format cannot carry the command {cmd.command!r}")
    values = [_pulse(p, PWM_MIN_US, PWM_MIN_US + 999) - PWM_MIN_US for p in cmd.pwm_us]
    return ",".join(f"{v:03d}" for v in values).encode("ascii")


def _decode_ascii(payload: bytes, key: bytes | None) -> PwmCommand:
    _check_length(payload, PwmFormat.ASCII)
    parts = bytes(payload).split(b",")
    if len(parts) != 4 or not all(len(p) == 3 and p.isdigit() for p in parts):
        raise DecodeError(f"ascii PWM payload {bytes(payload)!r} is not 'aaa,bbb,ccc,ddd'")
    return PwmCommand(seq=None, pwm_us=tuple(PWM_MIN_US + int(p) for p in parts))


def _encode_auth(cmd: PwmCommand, key: bytes | None, counter: int | None) -> bytes:
    key = _check_key(key)
    if counter is None or not 0 <= counter <= COUNTER_MAX:
        raise EncodeError(f"the auth PWM counter must be 0..2^32-1, not {counter!r}")
    body = _AUTH_BODY.pack(KEY_AUTH, *_binary_fields(cmd), counter)
    return body + _tag(key, body)


def _decode_auth(payload: bytes, key: bytes | None) -> PwmCommand:
    return decode_pwm_auth(payload, key).command


def _check_auth_framing(payload: bytes) -> None:
    _check_length(payload, PwmFormat.AUTH)
    if payload[:1] != KEY_AUTH:
        raise UnknownTypeError(f"authenticated PWM payload must start with 'p', not "
                               f"{bytes(payload[:1])!r}")


def unpack_pwm_auth(payload: bytes) -> SignedPwm:
    """The fields of an authenticated payload, **without** checking its tag (for sniffers)."""
    _check_auth_framing(payload)
    payload = bytes(payload)
    _, seq, *pulses, command, counter = _AUTH_BODY.unpack(payload[:_AUTH_BODY.size])
    return SignedPwm(_command_from_fields(seq, tuple(pulses), command), counter,
                     payload[_AUTH_BODY.size:])


def decode_pwm_auth(payload: bytes, key: bytes) -> SignedPwm:
    """Decode an authenticated payload and check its tag (not its counter: see PwmVerifier).

    Raises
    ------
    ChecksumError
        The tag does not match.
    """
    key = _check_key(key)
    _check_auth_framing(payload)
    body, tag = bytes(payload[:_AUTH_BODY.size]), bytes(payload[_AUTH_BODY.size:])
    # The tag is checked before any field is interpreted: forged bytes are a bad tag.
    if not hmac.compare_digest(_tag(key, body), tag):
        raise ChecksumError("PWM authentication tag does not match")
    return unpack_pwm_auth(payload)


@dataclass(frozen=True)
class PwmCodec:
    """One PWM payload format's encoder and decoder.

    Attributes
    ----------
    encode : callable
        ``encode(cmd, key, counter) -> bytes``; pulses saturate to the format's range.
    decode : callable
        ``decode(payload, key) -> PwmCommand``.
    """

    encode: Callable[[PwmCommand, bytes | None, int | None], bytes]
    decode: Callable[[bytes, bytes | None], PwmCommand]


#: The codec of each PWM format: a new format is one entry here (and one in PwmFormat).
PWM_CODECS: Mapping[PwmFormat, PwmCodec] = MappingProxyType({
    PwmFormat.BINARY: PwmCodec(_encode_binary, _decode_binary),
    PwmFormat.ASCII: PwmCodec(_encode_ascii, _decode_ascii),
    PwmFormat.AUTH: PwmCodec(_encode_auth, _decode_auth),
})


def _unknown_format(fmt, error: type[Exception]) -> NoReturn:
    """Raise ``error`` for a value that names no PWM format."""
    PwmFormat.parse(fmt, error=error)
    raise AssertionError(f"no PWM codec for {fmt!r}")  # a format without its entry


# The lookups are inlined (not a helper call): encode_pwm and decode_pwm run every cycle.

def encode_pwm(cmd: PwmCommand, fmt: PwmFormat | str = PwmFormat.BINARY, *,
               key: bytes | None = None, counter: int | None = None) -> bytes:
    """Encode a PWM command as an ACK payload; pulses saturate to the format's range.

    Parameters
    ----------
    cmd : PwmCommand
    fmt : PwmFormat or str
        ``"binary"``, ``"ascii"`` or ``"auth"``.
    key : bytes, optional
        The 32-byte key (``"auth"`` only).
    counter : int, optional
        The u32 counter, strictly increasing per key (``"auth"`` only); :class:`PwmSigner`
        keeps it for you.

    Raises
    ------
    EncodeError
        No seq (binary, auth), a NaN pulse, a command ascii cannot carry, a bad counter, or
        ``fmt`` names no format.
    ConfigError
        A missing or malformed key.
    """
    try:
        codec = PWM_CODECS[fmt]
    except (KeyError, TypeError):
        _unknown_format(fmt, EncodeError)
    return codec.encode(cmd, key, counter)


def decode_pwm(payload: bytes, fmt: PwmFormat | str = PwmFormat.BINARY, *,
               key: bytes | None = None) -> PwmCommand:
    """Decode an ACK payload into a :class:`PwmCommand`.

    Raises
    ------
    TruncatedError, UnknownTypeError, FieldRangeError, DecodeError, ChecksumError
        Wrong length, wrong key byte, a pulse outside 1000..2000 or a command above 3, a
        malformed ascii payload, a bad authentication tag, or ``fmt`` names no format.
    ConfigError
        ``"auth"`` without a valid key.
    """
    try:
        codec = PWM_CODECS[fmt]
    except (KeyError, TypeError):
        _unknown_format(fmt, DecodeError)
    return codec.decode(payload, key)


class PwmSigner:
    """The ground end of an authenticated link: signs commands with a fresh counter each.

    Parameters
    ----------
    key : bytes
        The 32-byte shared key.
    last_counter : int
        The counter last used with this key; the next payload carries ``last_counter + 1``.
    reserve : callable, optional
        ``reserve(counter) -> int``: record, before ``counter`` is used, that counters up to the
        returned one may be in use (:class:`protocol.pwm_key.CounterStore` keeps it in a file,
        so that a restarted ground station goes on above them).  Called again only once the
        counter passes what it returned.
    """

    def __init__(self, key: bytes, last_counter: int = 0, *,
                 reserve: Callable[[int], int] | None = None):
        self._key = _check_key(key)
        self.last_counter = last_counter
        self._reserve = reserve
        self.reserved = COUNTER_MAX if reserve is None else last_counter

    def reserve_ahead(self) -> None:
        """Reserve the next counter now (at start-up: a counter file that cannot be written
        fails before the first command, not in the middle of a flight)."""
        if self._reserve is not None and self.last_counter < COUNTER_MAX:
            self.reserved = self._reserve(self.last_counter + 1)

    def sign(self, cmd: PwmCommand) -> bytes:
        """Encode ``cmd`` in the ``"auth"`` format with the next counter."""
        counter = self.last_counter + 1
        if counter > COUNTER_MAX:
            raise EncodeError("the PWM counter is exhausted for this key: use a new key")
        if counter > self.reserved:
            self.reserved = self._reserve(counter)
        payload = encode_pwm(cmd, PwmFormat.AUTH, key=self._key, counter=counter)
        self.last_counter = counter
        return payload


class PwmVerifier:
    """The drone end of an authenticated link: accepts a payload only with a good tag and a
    counter above the last accepted one, and counts what it rejects.

    Attributes
    ----------
    last_counter : int or None
        The counter of the last accepted payload (None before the first).
    accepted, bad_tag, replayed, malformed : int
        How many payloads were accepted, and rejected by cause.
    """

    def __init__(self, key: bytes, last_counter: int | None = None):
        self._key = _check_key(key)
        self.last_counter = last_counter
        self.accepted = self.bad_tag = self.replayed = self.malformed = 0

    def verify(self, payload: bytes) -> PwmCommand:
        """Check and accept one payload.

        Raises
        ------
        ChecksumError
            Bad tag.
        ReplayError
            Counter not above the last accepted one.
        DecodeError
            Anything else malformed.
        """
        try:
            signed = decode_pwm_auth(payload, self._key)
        except ChecksumError:
            self.bad_tag += 1
            raise
        except DecodeError:
            self.malformed += 1
            raise
        if self.last_counter is not None and signed.counter <= self.last_counter:
            self.replayed += 1
            raise ReplayError(f"PWM counter {signed.counter} is not above the last accepted "
                              f"{self.last_counter}")
        self.last_counter = signed.counter
        self.accepted += 1
        return signed.command
