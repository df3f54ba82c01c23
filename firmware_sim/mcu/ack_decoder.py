"""The drone's reading of ACK payloads: decode or reject (counted by cause), never raise.

Any bytes can arrive in an ACK payload (a ground MCU on the wrong format, a corrupted frame
whose CRC happened to pass, a stranger on the same channel and address), so every payload either
becomes a :class:`~protocol.pwm.PwmCommand` or is counted under one cause and treated as no
command at all.

An authenticated decoder may be given a counter memory (the MCU's EEPROM; on the emulated drone
:class:`protocol.pwm_key.AcceptedCounterStore`): it starts above the counter remembered there,
and tells it each counter it accepts, so a reboot does not reopen the drone to replays.
"""

from __future__ import annotations

from typing import Protocol

from protocol.errors import (
    ChecksumError,
    ConfigError,
    DecodeError,
    FieldRangeError,
    TruncatedError,
    UnknownTypeError,
)
from protocol.pwm import KEY_BINARY, PwmCommand, PwmVerifier, ReplayError, decode_pwm
from protocol.wire_format import WireFormat


class CounterMemory(Protocol):
    """Where an authenticated drone keeps the last PWM counter it accepted across reboots."""

    def load(self) -> int | None:
        """The counter remembered, None when there is none."""

    def remember(self, counter: int) -> None:
        """Note an accepted counter (kept at the memory's own pace; never raises)."""

#: Reject causes, in the order they are checked (subclasses before their bases).
REJECT_CAUSES = ("unauthenticated", "replay", "tag", "length", "key", "range", "malformed")
_CAUSE_OF = ((ReplayError, "replay"), (ChecksumError, "tag"), (TruncatedError, "length"),
             (UnknownTypeError, "key"), (FieldRangeError, "range"), (DecodeError, "malformed"))


class AckPayloadDecoder:
    """Decodes the PWM payloads of one link configuration.

    Parameters
    ----------
    fmt : WireFormat or str
        The link's format.
    auth_key : bytes, optional
        A 32-byte key: only authenticated payloads ('p', PROTOCOL.md §3) are accepted, with a
        good tag and a counter above the last accepted one.  Needs a format that has an
        authenticated PWM payload (binary).
    counter_memory : CounterMemory, optional
        With ``auth_key``: the counter accepted before this boot, and where each accepted one
        is noted.

    Attributes
    ----------
    valid : int
        Payloads accepted.
    rejected : dict of str to int
        Payloads refused, by cause (:data:`REJECT_CAUSES`).
    """

    def __init__(self, fmt: WireFormat | str = WireFormat.BINARY,
                 auth_key: bytes | None = None, counter_memory: CounterMemory | None = None):
        self.fmt = WireFormat.parse(fmt, error=ConfigError, what="format", source="drone",
                                    key="fmt")
        if auth_key is not None and self.fmt.signed_pwm_format is None:
            raise ConfigError("authenticated PWM payloads need the binary format",
                              source="drone", key="auth_key")
        if counter_memory is not None and auth_key is None:
            raise ConfigError("a counter memory is for authenticated payloads (give a key)",
                              source="drone", key="counter_memory")
        self._verifier = (None if auth_key is None else PwmVerifier(
            auth_key, None if counter_memory is None else counter_memory.load()))
        self._memory = counter_memory
        self.valid = 0
        self.rejected = dict.fromkeys(REJECT_CAUSES, 0)

    @property
    def authenticated(self) -> bool:
        return self._verifier is not None

    def decode(self, payload: bytes) -> PwmCommand | None:
        """The command in ``payload``, or None (counted) when it must be ignored."""
        try:
            if self._verifier is not None:
                if payload[:1] == KEY_BINARY:
                    self.rejected["unauthenticated"] += 1
                    return None
                cmd = self._verifier.verify(payload)
                if self._memory is not None:
                    self._memory.remember(self._verifier.last_counter)
            else:
                cmd = decode_pwm(payload, self.fmt.pwm_format)
        except DecodeError as exc:
            self.rejected[_cause(exc)] += 1
            return None
        self.valid += 1
        return cmd


def _cause(exc: DecodeError) -> str:
    for kind, cause in _CAUSE_OF:
        if isinstance(exc, kind):
            return cause
    return "malformed"
