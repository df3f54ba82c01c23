"""``MavlinkCodec``: MAVLink 2 bytes in and out, with signing and link counters; no I/O.

pymavlink's generated ``common`` dialect does the framing, CRC and payload work; this adapter
adds what a link needs around it:

* ``feed(bytes)`` / ``feed_datagram(datagram)`` then ``next_message()`` (or ``parse``), and
  ``encode(message) -> bytes`` with a sequence number per sending component;
* signing with a :class:`~protocol.mavlink.signing.SigningKey`: outgoing packets are signed,
  incoming ones go through :class:`~protocol.mavlink.signing.SignatureVerifier` (signature
  first, then the timestamp).  pymavlink's own parser is kept keyless so that its
  timestamp-first check never runs;
* counters (:class:`MavlinkStats`): packets, garbage bytes, bad CRCs, truncated datagrams,
  rejections by cause, and per-sender sequence-number loss from MAVLink's 8-bit ``seq``.

Time is passed in (``now_unix_us``): it drives the signing timestamps, nothing else.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from pymavlink.dialects.v20 import common as _common

from .signing import SignatureVerifier, SigningKey, Verdict

#: Message ids a signing endpoint accepts unsigned (radios inject RADIO_STATUS themselves).
DEFAULT_UNSIGNED_OK = frozenset({_common.MAVLINK_MSG_ID_RADIO_STATUS})


def mavlink_messages():
    """The generated ``common`` dialect module (message classes and enums)."""
    return _common


@dataclass(frozen=True)
class SenderStats:
    """What arrived from one (system, component): accepted packets and sequence gaps."""

    received: int
    lost: int
    duplicates: int
    last_seq: int

    @property
    def loss_pct(self) -> float:
        total = self.received + self.lost
        return 100.0 * self.lost / total if total else 0.0


@dataclass(frozen=True)
class MavlinkStats:
    """A snapshot of a codec's receive counters (what a link-health view shows).

    Attributes
    ----------
    packets : int
        Packets accepted and handed out.
    bytes_in : int
    garbage_bytes : int
        Bytes skipped while looking for a packet start.
    bad_crc : int
        Packets dropped for a bad checksum or a malformed header.
    truncated : int
        Datagrams that ended inside a packet (the partial packet is dropped).
    unknown : int
        Well-formed packets of a message id the dialect does not know (dropped).
    unsigned, bad_signature, replayed : int
        Packets rejected by signing, by cause.
    unsigned_accepted : int
        Unsigned packets let through because of their type (RADIO_STATUS).
    seq_lost, duplicates : int
        Sum over senders of the gaps in their sequence numbers, and of repeats.
    senders : mapping of (system, component) to SenderStats
    """

    packets: int = 0
    bytes_in: int = 0
    garbage_bytes: int = 0
    bad_crc: int = 0
    truncated: int = 0
    unknown: int = 0
    unsigned: int = 0
    bad_signature: int = 0
    replayed: int = 0
    unsigned_accepted: int = 0
    seq_lost: int = 0
    duplicates: int = 0
    senders: Mapping[tuple[int, int], SenderStats] = field(
        default_factory=lambda: MappingProxyType({}))

    @property
    def rejected(self) -> int:
        """Packets rejected by signing, every cause."""
        return self.unsigned + self.bad_signature + self.replayed

    def as_dict(self) -> dict:
        """Plain JSON values (senders keyed ``"SYS/COMP"``)."""
        out = {name: getattr(self, name) for name in self.__dataclass_fields__
               if name != "senders"}
        out["rejected"] = self.rejected
        out["senders"] = {f"{s}/{c}": {"received": v.received, "lost": v.lost,
                                       "duplicates": v.duplicates}
                          for (s, c), v in sorted(self.senders.items())}
        return out


class _SenderTrack:
    __slots__ = ("received", "lost", "duplicates", "last_seq")

    def __init__(self, seq: int):
        self.received, self.lost, self.duplicates, self.last_seq = 1, 0, 0, seq

    def update(self, seq: int) -> tuple[int, int]:
        gap = (seq - self.last_seq - 1) & 0xFF
        self.received += 1
        self.last_seq = seq
        if gap == 0xFF:                  # the same seq again: a repeat, not 255 losses
            self.duplicates += 1
            return 0, 1
        self.lost += gap
        return gap, 0


class MavlinkCodec:
    """One MAVLink 2 endpoint: a system with one or more components, and its receive state.

    Parameters
    ----------
    system_id, component_id : int
        Who we are on the link (PROTOCOL.md §5: vehicle 1/1, ground station 255/190);
        :meth:`encode` can also send as another component of the same system (the vehicle's
        gimbal device, 154).
    signing : SigningKey, optional
        Sign every outgoing packet and accept only correctly signed, fresh incoming ones
        (and unsigned ones of the ``accept_unsigned`` types).
    link_id : int
        The link id written into our signatures (0-255).
    accept_unsigned : frozenset of int
        Message ids accepted unsigned when signing (RADIO_STATUS by default).
    """

    def __init__(self, system_id: int, component_id: int, *, signing: SigningKey | None = None,
                 link_id: int = 0, accept_unsigned: frozenset[int] = DEFAULT_UNSIGNED_OK):
        self.system_id = int(system_id)
        self.component_id = int(component_id)
        self.signing = signing
        self.link_id = int(link_id) & 0xFF
        self._parser = _common.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._parser.robust_parsing = True
        self._encoders: dict[int, _common.MAVLink] = {}
        self._mav = self._encoder(self.component_id)
        self._verifier = (SignatureVerifier(signing, accept_unsigned)
                          if signing is not None else None)
        self._tx_stamp = 0
        self._out: deque = deque()
        self._counts = dict.fromkeys(MavlinkStats.__dataclass_fields__, 0)
        del self._counts["senders"]
        self._senders: dict[tuple[int, int], _SenderTrack] = {}
        self._bad_events = 0

    # -- sending --------------------------------------------------------------------------
    @property
    def mav(self):
        """The pymavlink object of our own component: ``codec.mav.attitude_encode(...)``
        builds a message (nothing is sent or packed by it)."""
        return self._mav

    def _encoder(self, component_id: int):
        enc = self._encoders.get(component_id)
        if enc is None:
            enc = _common.MAVLink(None, srcSystem=self.system_id, srcComponent=component_id)
            if self.signing is not None:
                enc.signing.secret_key = self.signing.secret
                enc.signing.sign_outgoing = True
                enc.signing.link_id = self.link_id
            self._encoders[component_id] = enc
        return enc

    def encode(self, message, *, component_id: int | None = None,
               now_unix_us: int | None = None) -> bytes:
        """The wire bytes of ``message`` from our system and ``component_id`` (ours by
        default), with that component's next sequence number; signed when a key is set, with
        a timestamp that follows ``now_unix_us`` and never repeats."""
        enc = self._encoder(self.component_id if component_id is None else int(component_id))
        if self._verifier is not None:
            self._verifier.observe_clock(now_unix_us)
            enc.signing.timestamp = max(self._tx_stamp, self._verifier.timestamp)
        data = message.pack(enc)
        enc.seq = (enc.seq + 1) & 0xFF
        if self._verifier is not None:
            self._tx_stamp = enc.signing.timestamp    # pymavlink advanced it by one
        return data

    def pack(self, message) -> bytes:
        """:meth:`encode` from our own component (the older name)."""
        return self.encode(message)

    # -- receiving ------------------------------------------------------------------------
    def feed(self, data: bytes, *, now_unix_us: int | None = None) -> None:
        """Take bytes of a stream; a packet split across calls is completed by the next."""
        if self._verifier is not None:
            self._verifier.observe_clock(now_unix_us)
        self._counts["bytes_in"] += len(data)
        for msg in self._parser.parse_buffer(bytes(data)) or ():
            self._sort(msg)

    def feed_datagram(self, datagram: bytes, *, now_unix_us: int | None = None) -> None:
        """Take one datagram: whole packets only; a partial packet at its end is dropped
        (and counted), never joined to the next datagram, which may come from anyone."""
        self.feed(datagram, now_unix_us=now_unix_us)
        parser = self._parser
        if parser.buf_len() > 0:
            self._counts["truncated"] += 1
            # reset pymavlink's parse state to "expecting a new packet"
            parser.buf = bytearray()
            parser.buf_index = 0
            parser.expected_length = _common.HEADER_LEN_V1 + 2

    @property
    def pending_bytes(self) -> int:
        """Bytes held for a packet not yet complete (a stream's next packet has begun)."""
        return self._parser.buf_len()

    def next_message(self):
        """The next accepted message (a pymavlink message object), or None."""
        return self._out.popleft() if self._out else None

    def parse(self, data: bytes, *, now_unix_us: int | None = None) -> list:
        """:meth:`feed` then every accepted message so far."""
        self.feed(data, now_unix_us=now_unix_us)
        out = list(self._out)
        self._out.clear()
        return out

    def _sort(self, msg) -> None:
        counts = self._counts
        kind = msg.get_type()
        if kind == "BAD_DATA":
            self._bad_events += 1
            if msg.reason == "Bad prefix":
                counts["garbage_bytes"] += len(msg.data)
            else:
                counts["bad_crc"] += 1
            return
        if isinstance(msg, _common.MAVLink_unknown):
            counts["unknown"] += 1
            return
        header = msg.get_header()
        if self._verifier is not None:
            verdict = self._verifier.check(msg.get_msgbuf(), header.msgId, header.srcSystem,
                                           header.srcComponent)
            if not verdict.accepted:
                counts[verdict.value] += 1
                return
            if verdict is Verdict.EXEMPT:
                counts["unsigned_accepted"] += 1
        key = (header.srcSystem, header.srcComponent)
        track = self._senders.get(key)
        if track is None:
            self._senders[key] = _SenderTrack(header.seq)
        else:
            lost, dup = track.update(header.seq)
            counts["seq_lost"] += lost
            counts["duplicates"] += dup
        counts["packets"] += 1
        self._out.append(msg)

    # -- counters -------------------------------------------------------------------------
    @property
    def stats(self) -> MavlinkStats:
        senders = {k: SenderStats(t.received, t.lost, t.duplicates, t.last_seq)
                   for k, t in self._senders.items()}
        return MavlinkStats(**self._counts, senders=MappingProxyType(senders))

    @property
    def bad_data(self) -> int:
        """Corrupt packets and runs of garbage bytes dropped (each counts once)."""
        return self._bad_events

    def stream_timestamp(self, link_id: int, system_id: int, component_id: int) -> int | None:
        """The last accepted signing timestamp of a stream (None: unsigned, or never seen)."""
        if self._verifier is None:
            return None
        return self._verifier.stream_timestamp(link_id, system_id, component_id)
