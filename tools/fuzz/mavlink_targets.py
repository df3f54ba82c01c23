"""Fuzz harnesses of the MAVLink adapter: a byte stream (unsigned and signed) and datagrams.

pymavlink's parser is Python and costs per byte, so an input is capped at two of the longest
packets and a little more, and a stream is fed in chunks of 1..64 bytes; the
invariant beyond "parse or count" is that the parser never holds more than one packet.
"""

from __future__ import annotations

import functools

from protocol.mavlink import MavlinkCodec, SigningKey, mavlink_messages

from .codec_targets import KEY, chunks
from .harness import Harness, InvariantViolation


@functools.cache
def _mavlink_seed_packets() -> list[bytes]:
    """A few packets of what a vehicle sends, unsigned and signed."""
    m = mavlink_messages()
    out = []
    for signing in (None, SigningKey(KEY)):
        codec = MavlinkCodec(1, 1, signing=signing)
        mav = codec.mav
        for msg in (mav.heartbeat_encode(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_GENERIC, 0, 4, 3),
                    mav.attitude_encode(1000, 0.1, -0.2, 1.5, 0.01, 0.02, 0.03),
                    mav.local_position_ned_encode(1000, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3),
                    mav.statustext_encode(4, b"failsafe: LAND"),
                    mav.command_ack_encode(400, 0),
                    mav.param_value_encode(b"FS_GCS_TIMEOUT", 5.0, 9, 43, 7)):
            out.append(codec.encode(msg, now_unix_us=1_760_000_000_000_000))
    return out


def _mavlink_stream(signed: bool, data: bytes) -> None:
    """Bytes of a stream in uneven chunks: packets out or garbage counted, the parser's
    buffer bounded by one maximal packet."""
    codec = MavlinkCodec(255, 190, signing=SigningKey(KEY) if signed else None)
    for chunk in chunks(data, MAVLINK_MOST_CHUNK):
        codec.feed(chunk, now_unix_us=1_760_000_000_000_000)
        while codec.next_message() is not None:
            pass
        _check_mavlink_buffer(codec)


def _mavlink_datagrams(data: bytes) -> None:
    """Datagrams (a length byte, then that many bytes) to a signing endpoint."""
    codec = MavlinkCodec(255, 190, signing=SigningKey(KEY))
    pos = 0
    while pos < len(data):
        size = data[pos]
        codec.feed_datagram(data[pos + 1:pos + 1 + size], now_unix_us=1_760_000_000_000_000)
        pos += 1 + size
        while codec.next_message() is not None:
            pass
        if codec.pending_bytes != 0:
            raise InvariantViolation("a datagram's partial packet was kept for the next one")


#: The longest MAVLink 2 packet: header 10, payload 255, CRC 2, signature 13.
MAVLINK_MAX_PACKET = 280
#: A MAVLink input holds two of the longest packets and a little more: past that, a longer
#: input only repeats what two packets and the garbage between them exercise, at a cost
#: per byte (pymavlink's parser is Python).
MAVLINK_MAX_INPUT = 640
#: A stream's chunks (1..this many bytes): most packets still arrive split across feeds,
#: in a tenth of the feeds 1..8-byte pieces would take.
MAVLINK_MOST_CHUNK = 64


def _check_mavlink_buffer(codec: MavlinkCodec) -> None:
    held = codec.pending_bytes
    if held > MAVLINK_MAX_PACKET:
        raise InvariantViolation(f"the MAVLink parser holds {held} bytes")


def _mavlink_stream_seeds() -> list[bytes]:
    packets = _mavlink_seed_packets()
    half = len(packets) // 2
    return [b"".join(packets[:half]), b"".join(packets[half:]), packets[0] + b"\xfd\x00junk"]


def _mavlink_datagram_seeds() -> list[bytes]:
    packets = _mavlink_seed_packets()
    return [b"".join(bytes([len(p)]) + p for p in packets[i:i + 3])
            for i in range(0, len(packets), 3)]


def harnesses() -> list[Harness]:
    return [
        Harness("mavlink.stream", functools.partial(_mavlink_stream, False),
                _mavlink_stream_seeds, max_len=MAVLINK_MAX_INPUT,
                what="protocol.mavlink.MavlinkCodec.feed, unsigned: bounded parser"),
        Harness("mavlink.stream.signed", functools.partial(_mavlink_stream, True),
                _mavlink_stream_seeds, max_len=MAVLINK_MAX_INPUT,
                what="MavlinkCodec.feed with a signing key (verifier on every packet)"),
        Harness("mavlink.datagram", _mavlink_datagrams, _mavlink_datagram_seeds,
                max_len=MAVLINK_MAX_INPUT,
                what="MavlinkCodec.feed_datagram, signed: nothing kept across datagrams"),
    ]
