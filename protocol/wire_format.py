"""The radio link's wire formats as types: what each format's packets can tell (PROTOCOL.md §2-3).

A link is configured with one :class:`WireFormat` for both directions:

* :attr:`WireFormat.BINARY`: fixed-point integers with a cycle counter (seq), the drone's
  clock, the NED position, the battery voltage and four status flags; its PWM answer has a
  command byte, and may be authenticated (:attr:`PwmFormat.AUTH`).
* :attr:`WireFormat.ASCII`: the KTH thesis' printf fields, which carry none of those.

The PWM answer has three payload formats, :class:`PwmFormat`: the link's own two and the
authenticated one, which only a binary link can use.

Both enums are :class:`enum.StrEnum`: a member equals (and hashes as) its string, so every
function that takes a format accepts ``"binary"`` as well as :attr:`WireFormat.BINARY`, and a
registry keyed by members answers a plain string too.  ``parse`` turns a value into a member or
raises the caller's typed error with a one-line message.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields

from protocol.errors import QuadstackError


@dataclass(frozen=True)
class _PwmSpec:
    value: str
    payload_length: int
    carries_seq: bool
    carries_command: bool
    authenticated: bool


@dataclass(frozen=True)
class _WireSpec:
    value: str
    carries_seq: bool
    carries_clock: bool
    carries_position: bool
    carries_battery: bool
    carries_status: bool
    state_packet_lengths: tuple[int, int]
    pwm_format: PwmFormat
    signed_pwm_format: PwmFormat | None
    heartbeat_code: int


def _member(cls, spec):
    """An enum member whose value is ``spec.value`` and whose attributes are spec's fields."""
    member = str.__new__(cls, spec.value)
    member._value_ = spec.value
    for f in fields(spec)[1:]:
        setattr(member, f.name, getattr(spec, f.name))
    return member


def _parse(cls, value, error: type[QuadstackError], message: str, context: dict):
    try:
        return cls(value)
    except ValueError:
        raise error(message, **context) from None


class PwmFormat(enum.StrEnum):
    """One of the three ACK payload formats of the PWM answer (PROTOCOL.md §3).

    Attributes
    ----------
    payload_length : int
        Payload size, bytes.
    carries_seq : bool
        The payload names the state cycle it answers.
    carries_command : bool
        The payload has a command byte (arm, disarm, kill); without one the drone arms on a
        pulse rise after a held zero.
    authenticated : bool
        The payload carries a counter and an HMAC tag.
    """

    BINARY = _PwmSpec("binary", payload_length=11, carries_seq=True, carries_command=True,
                      authenticated=False)
    ASCII = _PwmSpec("ascii", payload_length=15, carries_seq=False, carries_command=False,
                     authenticated=False)
    AUTH = _PwmSpec("auth", payload_length=19, carries_seq=True, carries_command=True,
                    authenticated=True)

    payload_length: int
    carries_seq: bool
    carries_command: bool
    authenticated: bool

    __new__ = _member

    @classmethod
    def parse(cls, value, *, error: type[QuadstackError], **context) -> PwmFormat:
        """The member ``value`` names (a member or its string).

        Raises
        ------
        error
            ``value`` names no PWM format; ``context`` goes to the error (e.g. ConfigError's
            ``source`` and ``key``).
        """
        names = tuple(member.value for member in cls)
        return _parse(cls, value, error, f"PWM format must be one of {names}, not {value!r}",
                      context)


class WireFormat(enum.StrEnum):
    """The state/PWM format of a link (PROTOCOL.md §2-3).

    Attributes
    ----------
    carries_seq : bool
        The state packets carry the cycle counter, so L and Q of one cycle can be paired and a
        missed cycle counted.
    carries_clock : bool
        The 'L' packet carries the drone's millisecond clock.
    carries_position : bool
        The 'Q' packet carries the north and east position (down is in every format).
    carries_battery : bool
        The 'Q' packet carries the battery voltage.
    carries_status : bool
        The 'L' packet carries the armed, failsafe, GNSS-fix and estimator flags.
    state_packet_lengths : tuple of (int, int)
        Sizes of the 'L' and 'Q' packets, bytes.
    pwm_format : PwmFormat
        The format of the PWM answer on this link.
    signed_pwm_format : PwmFormat or None
        The authenticated PWM format this link can use instead, if any.
    heartbeat_code : int
        The value of the format byte in a serial heartbeat (PROTOCOL.md §4).
    """

    BINARY = _WireSpec("binary", carries_seq=True, carries_clock=True, carries_position=True,
                       carries_battery=True, carries_status=True, state_packet_lengths=(17, 22),
                       pwm_format=PwmFormat.BINARY, signed_pwm_format=PwmFormat.AUTH,
                       heartbeat_code=1)
    ASCII = _WireSpec("ascii", carries_seq=False, carries_clock=False, carries_position=False,
                      carries_battery=False, carries_status=False, state_packet_lengths=(25, 28),
                      pwm_format=PwmFormat.ASCII, signed_pwm_format=None, heartbeat_code=0)

    carries_seq: bool
    carries_clock: bool
    carries_position: bool
    carries_battery: bool
    carries_status: bool
    state_packet_lengths: tuple[int, int]
    pwm_format: PwmFormat
    signed_pwm_format: PwmFormat | None
    heartbeat_code: int

    __new__ = _member

    @property
    def state_payload_length(self) -> int:
        """Size of both state packets together (a serial 'S' payload), bytes."""
        return sum(self.state_packet_lengths)

    @property
    def carries_command(self) -> bool:
        """The PWM answer has a command byte (arm, disarm, kill)."""
        return self.pwm_format.carries_command

    @classmethod
    def parse(cls, value, *, error: type[QuadstackError], what: str = "state format",
              **context) -> WireFormat:
        """The member ``value`` names (a member or its string).

        Raises
        ------
        error
            ``value`` names no wire format: "``what`` must be 'binary' or 'ascii', not ...";
            ``context`` goes to the error (e.g. ConfigError's ``source`` and ``key``).
        """
        names = " or ".join(repr(member.value) for member in cls)
        return _parse(cls, value, error, f"{what} must be {names}, not {value!r}", context)

    @classmethod
    def of_state_payload(cls, payload: bytes) -> WireFormat | None:
        """The format whose two state packets together are as long as ``payload`` (or None)."""
        return _BY_STATE_PAYLOAD_LENGTH.get(len(payload))


_BY_STATE_PAYLOAD_LENGTH = {f.state_payload_length: f for f in WireFormat}
