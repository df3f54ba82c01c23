"""The sans-IO MAVLink codec against pymavlink's own parser and packer, and its link counters."""

from __future__ import annotations

import hashlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as ref

from protocol.mavlink import MavlinkCodec, SigningKey, mavlink_messages

M = mavlink_messages()
T0_US = 1_700_000_000_000_000


def heartbeat():
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


def reference_parser(key: bytes | None = None):
    mav = ref.MAVLink(None, srcSystem=9, srcComponent=9)
    mav.robust_parsing = True
    if key is not None:
        mav.signing.secret_key = key
    return mav


def test_encoded_packets_parse_in_pymavlink_with_our_ids_and_a_seq_per_component():
    codec = MavlinkCodec(1, 1)
    wire = [codec.encode(heartbeat()) for _ in range(3)]
    wire.append(codec.encode(heartbeat(), component_id=154))
    msgs = reference_parser().parse_buffer(b"".join(wire))
    assert [(m.get_srcSystem(), m.get_srcComponent(), m.get_seq()) for m in msgs] == [
        (1, 1, 0), (1, 1, 1), (1, 1, 2), (1, 154, 0)]
    assert all(w[0] == 0xFD for w in wire)                       # MAVLink 2 on the wire


def test_pymavlink_packets_are_parsed_and_split_packets_joined_in_a_stream():
    sender = ref.MAVLink(None, srcSystem=255, srcComponent=190)
    data = sender.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(sender)
    codec = MavlinkCodec(1, 1)
    codec.feed(data[:7])
    assert codec.next_message() is None
    codec.feed(data[7:])
    msg = codec.next_message()
    assert msg.get_type() == "COMMAND_LONG" and msg.command == 400 and msg.param1 == 1.0
    assert codec.stats.packets == 1 and codec.stats.bytes_in == len(data)


def test_a_datagram_ending_inside_a_packet_is_dropped_not_joined_to_the_next():
    codec = MavlinkCodec(1, 1)
    peer = MavlinkCodec(255, 190)
    first, second = peer.encode(heartbeat()), peer.encode(heartbeat())
    codec.feed_datagram(first + second[:6])
    codec.feed_datagram(second)
    got = codec.parse(b"")
    assert [m.get_seq() for m in got] == [0, 1]
    assert codec.stats.truncated == 1 and codec.stats.bad_crc == 0


def test_garbage_and_bad_crc_are_counted_and_the_stream_recovers():
    peer = MavlinkCodec(255, 190)
    good = peer.encode(heartbeat())
    bad = bytearray(peer.encode(heartbeat()))
    bad[-1] ^= 0xFF                                              # CRC byte
    codec = MavlinkCodec(1, 1)
    got = codec.parse(b"\x00\x11\x22\x33" + bytes(bad) + good)
    assert len(got) == 1 and got[0].get_seq() == 0
    s = codec.stats
    assert s.garbage_bytes == 4 and s.bad_crc == 1 and s.packets == 1


def test_sequence_gaps_are_losses_per_sender_and_a_repeat_is_a_duplicate():
    a, b = MavlinkCodec(255, 190), MavlinkCodec(254, 190)
    codec = MavlinkCodec(1, 1)
    a_pkts = [a.encode(heartbeat()) for _ in range(10)]
    for i in (0, 1, 4, 5, 9):                                    # 2, 3, 6, 7, 8 lost
        codec.feed_datagram(a_pkts[i])
    codec.feed_datagram(a_pkts[9])                               # the same packet again
    for _ in range(3):
        codec.feed_datagram(b.encode(heartbeat()))
    s = codec.stats
    assert s.senders[(255, 190)].lost == 5 and s.senders[(255, 190)].duplicates == 1
    assert s.senders[(254, 190)].lost == 0 and s.seq_lost == 5
    assert s.senders[(255, 190)].loss_pct == pytest.approx(100 * 5 / 11)


def test_the_sequence_number_wraps_without_counting_a_loss():
    peer, codec = MavlinkCodec(255, 190), MavlinkCodec(1, 1)
    for _ in range(300):
        codec.feed_datagram(peer.encode(heartbeat()))
    assert codec.stats.seq_lost == 0 and codec.stats.packets == 300


def test_pack_and_parse_keep_working_for_the_telemetry_log():
    codec = MavlinkCodec(1, 1)
    msg = codec.mav.attitude_encode(5, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0)
    back = MavlinkCodec(255, 190).parse(codec.pack(msg))
    assert back[0].get_type() == "ATTITUDE" and back[0].pitch == pytest.approx(-0.2)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.binary(max_size=300), max_size=6))
def test_any_bytes_are_parsed_or_counted_never_raised(chunks):
    codec = MavlinkCodec(1, 1, signing=SigningKey(b"\x01" * 32))
    for chunk in chunks:
        codec.feed_datagram(chunk, now_unix_us=T0_US)
        codec.feed(chunk)
    while codec.next_message() is not None:
        pass
    s = codec.stats
    assert s.bytes_in == 2 * sum(len(c) for c in chunks)


def test_passphrase_keys_are_mavproxys_and_hex_keys_are_taken_as_they_are(tmp_path):
    assert SigningKey.from_passphrase("film the car").secret == \
        hashlib.sha256(b"film the car").digest()
    hexfile = tmp_path / "k.key"
    hexfile.write_text("ab" * 32 + "\n")
    assert SigningKey.read(hexfile).secret == b"\xab" * 32
    phrase = tmp_path / "p.key"
    phrase.write_text("film the car\n")
    assert SigningKey.read(phrase) == SigningKey.from_passphrase("film the car")


@pytest.mark.parametrize("content", ["", "   \n"])
def test_an_empty_key_file_is_a_config_error(tmp_path, content):
    from protocol.errors import ConfigError

    path = tmp_path / "k"
    path.write_text(content)
    with pytest.raises(ConfigError, match="empty"):
        SigningKey.read(path)
    with pytest.raises(ConfigError, match="cannot read"):
        SigningKey.read(tmp_path / "missing")
