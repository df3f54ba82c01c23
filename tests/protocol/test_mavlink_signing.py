"""MAVLink 2 signing: interoperable with pymavlink's, strict where pymavlink is not."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as ref

from protocol.mavlink import (
    SIGNING_EPOCH_UNIX_US,
    MavlinkCodec,
    SigningKey,
    mavlink_messages,
    signing_timestamp,
)

M = mavlink_messages()
KEY = SigningKey.from_passphrase("borgwarner")
T0_US = 1_700_000_000_000_000


def command(codec: MavlinkCodec, now_us: int = T0_US) -> bytes:
    return codec.encode(M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                        now_unix_us=now_us)


def vehicle() -> MavlinkCodec:
    return MavlinkCodec(1, 1, signing=KEY)


def accepted(codec: MavlinkCodec, data: bytes, now_us: int = T0_US) -> bool:
    codec.feed_datagram(data, now_unix_us=now_us)
    return codec.next_message() is not None


def test_timestamps_count_10_us_from_2015():
    assert signing_timestamp(SIGNING_EPOCH_UNIX_US) == 0
    assert signing_timestamp(SIGNING_EPOCH_UNIX_US + 1_000_000) == 100_000
    assert signing_timestamp(0) == 0


def test_our_signed_packets_verify_in_pymavlink_and_theirs_in_ours():
    ours = MavlinkCodec(255, 190, signing=KEY)
    theirs = ref.MAVLink(None, srcSystem=255, srcComponent=190)
    theirs.signing.secret_key = KEY.secret
    msgs = theirs.parse_buffer(command(ours))
    assert msgs[0].get_type() == "COMMAND_LONG" and msgs[0]._signed
    theirs.signing.sign_outgoing = True
    theirs.signing.timestamp = signing_timestamp(T0_US)
    data = M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(theirs)
    assert accepted(vehicle(), data)


def test_outgoing_timestamps_follow_the_clock_and_never_repeat():
    codec = MavlinkCodec(1, 1, signing=KEY)
    stamps = [int.from_bytes(command(codec, T0_US)[-12:-6], "little") for _ in range(3)]
    assert stamps == [signing_timestamp(T0_US) + i for i in range(3)]
    later = int.from_bytes(command(codec, T0_US + 1_000_000)[-12:-6], "little")
    assert later == signing_timestamp(T0_US + 1_000_000)


def test_unsigned_and_wrong_key_packets_are_rejected_and_counted():
    v = vehicle()
    assert not accepted(v, command(MavlinkCodec(255, 190)))
    assert not accepted(v, command(MavlinkCodec(255, 190, signing=SigningKey(b"\x00" * 32))))
    assert accepted(v, command(MavlinkCodec(255, 190, signing=KEY)))
    s = v.stats
    assert (s.unsigned, s.bad_signature, s.replayed, s.packets) == (1, 1, 0, 1)
    assert s.rejected == 2


def test_a_replayed_packet_is_rejected_and_counted():
    gcs, v = MavlinkCodec(255, 190, signing=KEY), vehicle()
    packet = command(gcs)
    assert accepted(v, packet)
    assert not accepted(v, packet)
    assert accepted(v, command(gcs))
    assert v.stats.replayed == 1


def test_unsigned_radio_status_passes_and_is_counted_apart():
    radio = MavlinkCodec(51, 68)
    data = radio.encode(M.MAVLink_radio_status_message(200, 190, 90, 10, 5, 0, 0))
    v = vehicle()
    assert accepted(v, data)
    assert v.stats.unsigned_accepted == 1 and v.stats.rejected == 0


def test_a_new_stream_more_than_a_minute_old_is_rejected():
    v = vehicle()
    v.feed(b"", now_unix_us=T0_US)
    stale = command(MavlinkCodec(255, 190, signing=KEY), T0_US - 61_000_000)
    fresh_enough = command(MavlinkCodec(254, 190, signing=KEY), T0_US - 59_000_000)
    assert not accepted(v, stale, T0_US) and v.stats.replayed == 1
    assert accepted(v, fresh_enough, T0_US)


def forged_far_future(real: bytes) -> bytes:
    """The real ground station's packet with its timestamp moved ten years ahead; whoever
    forged it does not have the key, so the signature no longer matches."""
    forged = bytearray(real)
    stamp = int.from_bytes(real[-12:-6], "little") + 10 * 365 * 86400 * 100_000
    forged[-12:-6] = stamp.to_bytes(6, "little")
    return bytes(forged)


def test_one_forged_far_future_packet_does_not_lock_out_the_real_ground_station():
    gcs, v = MavlinkCodec(255, 190, signing=KEY), vehicle()
    assert accepted(v, command(gcs))
    assert not accepted(v, forged_far_future(command(gcs)))
    for _ in range(5):                               # the real peer carries on as before
        assert accepted(v, command(gcs))
    assert v.stats.bad_signature == 1 and v.stats.replayed == 0
    assert v.stream_timestamp(0, 255, 190) < signing_timestamp(T0_US) + 100


def test_pymavlink_alone_is_locked_out_by_the_same_forgery():
    """Why the codec verifies by itself: pymavlink stores the forged timestamp first."""
    gcs = MavlinkCodec(255, 190, signing=KEY)
    theirs = ref.MAVLink(None, srcSystem=1, srcComponent=1)
    theirs.robust_parsing = True
    theirs.signing.secret_key = KEY.secret
    theirs.parse_buffer(command(gcs))
    theirs.parse_buffer(forged_far_future(command(gcs)))
    after = theirs.parse_buffer(command(gcs))
    if after and after[0].get_type() != "BAD_DATA":
        pytest.skip("this pymavlink checks the signature first")
    assert after[0].get_type() == "BAD_DATA"
