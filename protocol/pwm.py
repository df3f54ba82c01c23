"""The PWM command the ground sends back inside the nRF24 ACK payload (PROTOCOL.md §3).

Three formats: ``"binary"`` (11 bytes, 'P'), ``"ascii"`` (15 bytes, the thesis'
``"aaa,bbb,ccc,ddd"``) and ``"auth"`` (19 bytes, 'p': the binary fields, a strictly increasing
u32 counter and a 4-byte HMAC-SHA256 tag).  :class:`PwmSigner` and :class:`PwmVerifier` keep the
counter state of the two ends of an authenticated link.
"""

from __future__ import annotations

import hashlib
import hmac
import math
import struct
from dataclasses import dataclass

from protocol.errors import (
    ChecksumError,
    ConfigError,
    DecodeError,
    EncodeError,
    FieldRangeError,
    TruncatedError,
    UnknownTypeError,
)

PWM_FORMATS = ("binary", "ascii", "auth")
COMMANDS = ("none", "arm", "disarm", "kill")  # wire values 0..3
PWM_MIN_US = 1000
PWM_MAX_US = 2000
KEY_LEN = 32
TAG_LEN = 4
COUNTER_MAX = (1 << 32) - 1

KEY_BINARY = b"P"
KEY_AUTH = b"p"
_BINARY = struct.Struct("<cB4HB")          # 'P' seq pulse*4 command
_AUTH_BODY = struct.Struct("<cB4HBI")      # 'p' seq pulse*4 command counter; then the tag
PAYLOAD_LENGTHS = {"binary": _BINARY.size, "ascii": 15, "auth": _AUTH_BODY.size + TAG_LEN}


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
    pulses = [_pulse(p, PWM_MIN_US, PWM_MAX_US) for p in cmd.pwm_us]
    return (int(cmd.seq) & 0xFF, *pulses, COMMANDS.index(cmd.command))


def _command_from_fields(seq: int, pulses: tuple, command: int) -> PwmCommand:
    for pulse in pulses:
        if not PWM_MIN_US <= pulse <= PWM_MAX_US:
            raise FieldRangeError(f"PWM pulse {pulse} µs is outside {PWM_MIN_US}..{PWM_MAX_US}")
    if command >= len(COMMANDS):
        raise FieldRangeError(f"PWM command byte {command} is not 0..3")
    return PwmCommand(seq=seq, pwm_us=pulses, command=COMMANDS[command])


def _check_length(payload: bytes, fmt: str) -> None:
    if len(payload) != PAYLOAD_LENGTHS[fmt]:
        raise TruncatedError(f"{fmt} PWM payload must be {PAYLOAD_LENGTHS[fmt]} bytes, "
                             f"not {len(payload)}")


def _check_key(key: bytes | None) -> bytes:
    if not isinstance(key, bytes | bytearray) or len(key) != KEY_LEN:
        raise ConfigError(f"the PWM authentication key must be {KEY_LEN} bytes")
    return bytes(key)


def _tag(key: bytes, body: bytes) -> bytes:
    return hmac.digest(key, body, hashlib.sha256)[:TAG_LEN]


def _encode_ascii(cmd: PwmCommand) -> bytes:
    if cmd.command != "none":
        raise EncodeError(f"the ascii PWM format cannot carry the command {cmd.command!r}")
    values = [_pulse(p, PWM_MIN_US, PWM_MIN_US + 999) - PWM_MIN_US for p in cmd.pwm_us]
    return ",".join(f"{v:03d}" for v in values).encode("ascii")


def _decode_ascii(payload: bytes) -> PwmCommand:
    _check_length(payload, "ascii")
    parts = bytes(payload).split(b",")
    if len(parts) != 4 or not all(len(p) == 3 and p.isdigit() for p in parts):
        raise DecodeError(f"ascii PWM payload {bytes(payload)!r} is not 'aaa,bbb,ccc,ddd'")
    return PwmCommand(seq=None, pwm_us=tuple(PWM_MIN_US + int(p) for p in parts))


def encode_pwm(cmd: PwmCommand, fmt: str = "binary", *, key: bytes | None = None,
               counter: int | None = None) -> bytes:
    """Encode a PWM command as an ACK payload; pulses saturate to the format's range.

    Parameters
    ----------
    cmd : PwmCommand
    fmt : str
        ``"binary"``, ``"ascii"`` or ``"auth"``.
    key : bytes, optional
        The 32-byte key (``"auth"`` only).
    counter : int, optional
        The u32 counter, strictly increasing per key (``"auth"`` only); :class:`PwmSigner`
        keeps it for you.

    Raises
    ------
    EncodeError
        No seq (binary, auth), a NaN pulse, a command ascii cannot carry, a bad counter.
    ConfigError
        A missing or malformed key.
    """
    if fmt == "binary":
        return _BINARY.pack(KEY_BINARY, *_binary_fields(cmd))
    if fmt == "ascii":
        return _encode_ascii(cmd)
    if fmt == "auth":
        key = _check_key(key)
        if counter is None or not 0 <= counter <= COUNTER_MAX:
            raise EncodeError(f"the auth PWM counter must be 0..2^32-1, not {counter!r}")
        body = _AUTH_BODY.pack(KEY_AUTH, *_binary_fields(cmd), counter)
        return body + _tag(key, body)
    raise EncodeError(f"PWM format must be one of {PWM_FORMATS}, not {fmt!r}")


def _check_auth_framing(payload: bytes) -> None:
    _check_length(payload, "auth")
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


def decode_pwm(payload: bytes, fmt: str = "binary", *, key: bytes | None = None) -> PwmCommand:
    """Decode an ACK payload into a :class:`PwmCommand`.

    Raises
    ------
    TruncatedError, UnknownTypeError, FieldRangeError, DecodeError, ChecksumError
        Wrong length, wrong key byte, a pulse outside 1000..2000 or a command above 3, a
        malformed ascii payload, a bad authentication tag.
    ConfigError
        ``"auth"`` without a valid key.
    """
    if fmt == "binary":
        _check_length(payload, "binary")
        if payload[:1] != KEY_BINARY:
            raise UnknownTypeError(f"binary PWM payload must start with 'P', not "
                                   f"{bytes(payload[:1])!r}")
        _, seq, *pulses, command = _BINARY.unpack(payload)
        return _command_from_fields(seq, tuple(pulses), command)
    if fmt == "ascii":
        return _decode_ascii(payload)
    if fmt == "auth":
        return decode_pwm_auth(payload, key).command
    raise DecodeError(f"PWM format must be one of {PWM_FORMATS}, not {fmt!r}")


class PwmSigner:
    """The ground end of an authenticated link: signs commands with a fresh counter each.

    Parameters
    ----------
    key : bytes
        The 32-byte shared key.
    last_counter : int
        The counter last used with this key; the next payload carries ``last_counter + 1``.
    """

    def __init__(self, key: bytes, last_counter: int = 0):
        self._key = _check_key(key)
        self.last_counter = last_counter

    def sign(self, cmd: PwmCommand) -> bytes:
        """Encode ``cmd`` in the ``"auth"`` format with the next counter."""
        if self.last_counter >= COUNTER_MAX:
            raise EncodeError("the PWM counter is exhausted for this key: use a new key")
        payload = encode_pwm(cmd, "auth", key=self._key, counter=self.last_counter + 1)
        self.last_counter += 1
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
