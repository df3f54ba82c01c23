"""MAVLink 2 message signing: the secret, the timestamp clock and the verifier of incoming packets.

A signed MAVLink 2 packet ends with a 13-byte block: ``link_id (1) | timestamp (6, little-endian,
10 µs units since 2015-01-01 00:00 UTC) | signature (6)``, where the signature is the first six
bytes of ``SHA-256(secret || packet up to and including the timestamp)``.

:class:`SignatureVerifier` decides, for one packet, whether it is accepted.  It checks the
signature *before* it looks at the timestamp and records a stream's timestamp only for a packet
whose signature is right.  pymavlink records the timestamp first, so one forged packet (any
bytes, a bad signature) carrying a far-future timestamp makes every later genuine packet of that
stream look replayed and locks the real peer out; here a forged packet changes nothing.

Replay protection follows the MAVLink signing specification: a stream is
``(link_id, system_id, component_id)``; a packet is accepted only if its timestamp is above the
last accepted one of its stream; the first packet of a new stream is accepted only if its
timestamp is at most one minute behind the receiver's own timestamp, which is the larger of its
clock and every timestamp it has accepted.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ConfigError

#: 2015-01-01T00:00:00Z, the signing epoch, in Unix µs.
SIGNING_EPOCH_UNIX_US = 1_420_070_400_000_000
#: Signing timestamps tick in 10 µs.
SIGNING_TICK_US = 10
#: A new stream may start at most this far behind our timestamp (one minute), in ticks.
NEW_STREAM_WINDOW_TICKS = 60 * 1_000_000 // SIGNING_TICK_US
SIGNATURE_BLOCK_LEN = 13
SECRET_LEN = 32


def signing_timestamp(unix_us: int) -> int:
    """The signing timestamp (10 µs ticks since 2015) of a Unix time in µs (0 before 2015)."""
    return max(0, (int(unix_us) - SIGNING_EPOCH_UNIX_US) // SIGNING_TICK_US)


@dataclass(frozen=True)
class SigningKey:
    """A 32-byte MAVLink signing secret.

    Build it from 64 hex characters or from a passphrase, hashed with SHA-256 exactly as
    MAVProxy's ``signing setup PASSPHRASE`` does, so both ends can be configured alike.
    """

    secret: bytes = field(repr=False)

    def __post_init__(self):
        if not isinstance(self.secret, bytes | bytearray) or len(self.secret) != SECRET_LEN:
            raise ConfigError("a signing key is 32 bytes", key="signing")
        object.__setattr__(self, "secret", bytes(self.secret))

    @classmethod
    def from_passphrase(cls, passphrase: str) -> SigningKey:
        """SHA-256 of the passphrase's UTF-8 bytes (MAVProxy: ASCII, the same for ASCII)."""
        if not passphrase:
            raise ConfigError("an empty passphrase is no signing key", key="signing")
        return cls(hashlib.sha256(passphrase.encode("utf-8")).digest())

    @classmethod
    def from_text(cls, text: str) -> SigningKey:
        """64 hex characters are the secret itself; any other text is a passphrase.

        Surrounding white space (a trailing newline in a key file) is ignored.
        """
        text = text.strip()
        if len(text) == 2 * SECRET_LEN:
            try:
                return cls(bytes.fromhex(text))
            except ValueError:
                pass
        return cls.from_passphrase(text)

    @classmethod
    def read(cls, path: str | os.PathLike) -> SigningKey:
        """A key file: one line of 64 hex characters, or a passphrase (see :meth:`from_text`).

        Raises
        ------
        ConfigError
            The file cannot be read, or is empty.
        """
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            reason = getattr(exc, "strerror", None) or exc.__class__.__name__
            raise ConfigError(f"cannot read the signing key ({reason})",
                              source=str(path)) from None
        if not text.strip():
            raise ConfigError("the signing key file is empty (64 hex characters or a "
                              "passphrase)", source=str(path))
        return cls.from_text(text)

    def signature(self, signed_part: bytes | bytearray) -> bytes:
        """The 6-byte signature of a packet's bytes up to and including its timestamp."""
        return hashlib.sha256(self.secret + bytes(signed_part)).digest()[:6]


class Verdict(enum.Enum):
    """What the verifier made of one packet."""

    ACCEPTED = "accepted"                  # signed, right signature, fresh timestamp
    EXEMPT = "exempt"                      # unsigned, but of a type accepted unsigned
    UNSIGNED = "unsigned"                  # rejected: no signature
    BAD_SIGNATURE = "bad_signature"        # rejected: the signature does not match
    REPLAYED = "replayed"                  # rejected: right signature, stale timestamp

    @property
    def accepted(self) -> bool:
        return self in (Verdict.ACCEPTED, Verdict.EXEMPT)


class SignatureVerifier:
    """Signature and replay checks for packets arriving at one endpoint (module docstring).

    Parameters
    ----------
    key : SigningKey
    accept_unsigned : frozenset of int
        Message ids accepted without a signature (RADIO_STATUS: radios inject it unsigned).
        A packet of such a type that *is* signed must still be signed right.
    """

    def __init__(self, key: SigningKey, accept_unsigned: frozenset[int] = frozenset()):
        self.key = key
        self.accept_unsigned = frozenset(accept_unsigned)
        self.timestamp = 0                     # our own: clock and accepted timestamps
        self._streams: dict[tuple[int, int, int], int] = {}

    def observe_clock(self, unix_us: int | None) -> None:
        """Let our timestamp follow the local clock (it never goes back)."""
        if unix_us is not None:
            self.timestamp = max(self.timestamp, signing_timestamp(unix_us))

    def stream_timestamp(self, link_id: int, system_id: int, component_id: int) -> int | None:
        """The last accepted timestamp of a stream (None: never seen)."""
        return self._streams.get((link_id, system_id, component_id))

    def check(self, packet: bytes | bytearray, msg_id: int, system_id: int,
              component_id: int) -> Verdict:
        """Accept or reject one whole packet (its CRC already checked)."""
        signed = packet[0] == 0xFD and len(packet) > SIGNATURE_BLOCK_LEN and packet[2] & 0x01
        if not signed:
            return Verdict.EXEMPT if msg_id in self.accept_unsigned else Verdict.UNSIGNED
        # 1. the signature, over everything but itself; nothing is recorded before it passes
        if not hmac.compare_digest(self.key.signature(packet[:-6]), bytes(packet[-6:])):
            return Verdict.BAD_SIGNATURE
        # 2. only then the timestamp
        link_id = packet[-SIGNATURE_BLOCK_LEN]
        stamp = int.from_bytes(packet[-12:-6], "little")
        stream = (link_id, system_id, component_id)
        last = self._streams.get(stream)
        if last is not None:
            if stamp <= last:
                return Verdict.REPLAYED
        elif stamp + NEW_STREAM_WINDOW_TICKS < self.timestamp:
            return Verdict.REPLAYED
        self._streams[stream] = stamp
        self.timestamp = max(self.timestamp, stamp)
        return Verdict.ACCEPTED
