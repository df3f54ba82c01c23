"""An attacker's nRF24 in the air: it hears the link and answers the drone before the ground MCU.

PROTOCOL.md §3: without authentication, anyone with an nRF24 on the link's channel and address
can answer the drone's packets first and command its motors.  This radio sits beside the ground
MCU: it hears every packet the ground MCU hears, and on a share of them it answers first, so the
ACK the drone receives carries the attacker's payload and the ground MCU's answer is lost in the
collision.  When it does not answer it records the ground MCU's payload (the drone took it), to
replay it later bit for bit.

What it sends, on each answer (its generator decides, seeded):

* a replay: one of the payloads it recorded (only those the drone has already taken);
* an injection: a command of its own for the state it just heard, in the link's format.  On an
  authenticated link (it has heard ``'p'`` payloads) it has no key: it signs with a key of its
  own choosing and the counter after the last one it heard, so the tag is wrong.

It is attached with :meth:`AttackerRadio.attach`, which installs it as the Air's ``intruder``:
the one place the Air consults it is the ACK of each packet the addressed receiver accepted.
Not modelled: the attacker's own packets to the ground MCU, and jamming.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from protocol.errors import ConfigError
from protocol.nrf24 import EsbPacket
from protocol.pwm import COUNTER_MAX, KEY_AUTH, KEY_LEN, PwmCommand, encode_pwm
from protocol.wire_format import PwmFormat, WireFormat

#: Payloads recorded for replay (the oldest are forgotten first).
CAPTURE_DEPTH = 64
#: The counter of an authenticated payload: bytes 11..14 (PROTOCOL.md §3).
_COUNTER = slice(11, 15)


@dataclass
class AttackStats:
    """What the attacker did.

    Attributes
    ----------
    heard : int
        Packets of the drone it heard.
    captured : int
        Payloads of the ground MCU it recorded (delivered to the drone).
    injected : int
        Answers carrying a command it made.
    replayed : int
        Answers carrying a recorded payload.
    """

    heard: int = 0
    captured: int = 0
    injected: int = 0
    replayed: int = 0

    @property
    def answers(self) -> int:
        return self.injected + self.replayed

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class AttackerRadio:
    """A radio that answers the drone before the ground MCU does (see the module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
        Its own generator: which packets it answers and what with.
    fmt : WireFormat or str
        The link's format (it has listened long enough to know it).
    pwm_us : sequence of 4 int
        The pulses of its injected commands, µs.
    answer_share : float
        The share of the drone's packets it answers first, 0..1.
    replay_share : float
        Of its answers, the share that replays a recorded payload (when it has one).
    start_us : int
        It stays silent (recording only) before this time.
    """

    def __init__(self, rng: np.random.Generator, *, fmt: WireFormat | str = WireFormat.BINARY,
                 pwm_us: Sequence[int] = (1900, 1100, 1900, 1100), answer_share: float = 0.25,
                 replay_share: float = 0.5, start_us: int = 0):
        if not (0.0 <= answer_share <= 1.0 and 0.0 <= replay_share <= 1.0):
            raise ConfigError("the attacker's shares are probabilities (0..1)", source="attacker")
        self.fmt = WireFormat.parse(fmt, error=ConfigError, what="format", source="attacker",
                                    key="fmt")
        self.pwm_us = tuple(int(p) for p in pwm_us)
        self.answer_share = float(answer_share)
        self.replay_share = float(replay_share)
        self.start_us = int(start_us)
        self.stats = AttackStats()
        self._rng = rng
        self._captured: deque[bytes] = deque(maxlen=CAPTURE_DEPTH)
        self._heard_auth_counter: int | None = None

    def attach(self, air) -> AttackerRadio:
        """Put this radio in ``air`` (an :class:`~firmware_sim.radio.air.Air`)."""
        air.intruder = self
        return self

    def answer(self, packet: EsbPacket, ack_payload: bytes | None, t_end_us: float) -> bytes | None:
        """The payload on the ACK the drone receives for ``packet``: the attacker's, or the
        ground MCU's ``ack_payload`` (None: no ACK) when it lets this one pass."""
        stats = self.stats
        stats.heard += 1
        rng = self._rng
        if t_end_us < self.start_us or rng.random() >= self.answer_share:
            if ack_payload:
                self._record(ack_payload)
            return ack_payload
        if self._captured and rng.random() < self.replay_share:
            stats.replayed += 1
            return self._captured[int(rng.integers(len(self._captured)))]
        stats.injected += 1
        return self._forge(packet)

    def _record(self, payload: bytes) -> None:
        self._captured.append(bytes(payload))
        self.stats.captured += 1
        if payload[:1] == KEY_AUTH and len(payload) == PwmFormat.AUTH.payload_length:
            self._heard_auth_counter = int.from_bytes(payload[_COUNTER], "little")

    def _forge(self, packet: EsbPacket) -> bytes:
        # the state packets carry the cycle counter in byte 1 (binary); ascii has none
        seq = packet.payload[1] if self.fmt is WireFormat.BINARY and len(packet.payload) > 1 \
            else None
        if self._heard_auth_counter is not None:
            guess = self._rng.bytes(KEY_LEN)
            counter = min(self._heard_auth_counter + 1, COUNTER_MAX)
            return encode_pwm(PwmCommand(seq or 0, self.pwm_us), PwmFormat.AUTH, key=guess,
                              counter=counter)
        return encode_pwm(PwmCommand(seq, self.pwm_us), self.fmt.pwm_format)
