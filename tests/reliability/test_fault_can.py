"""A CAN bus that stops, as the follow mode's car source sees it: a bus that falls silent
(the sender stopped: no error, nothing new, the counters frozen and consistent), and a bus that
fails (one clear line, the source done, so the follow flight lands)."""

import can
import pytest

from groundstation.can.source import open_car_source
from tools.car_drive import generate_drive
from tools.car_sensors import car_measurements
from tools.make_car_log import measurement_frames


@pytest.fixture
def bus_pair():
    channel = "quadstack-fault-can"
    sender = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    receiver = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    yield sender, receiver
    sender.shutdown()
    receiver.shutdown()


def send_drive(sender, codec, seconds: float) -> int:
    sent = 0
    for measurement in car_measurements(generate_drive(2, duration_s=seconds), 2):
        for _, frame in measurement_frames(measurement, latency_s=0.0):
            arbitration_id, payload = codec.encode(frame)
            sender.send(can.Message(arbitration_id=arbitration_id, data=payload,
                                    is_extended_id=False))
            sent += 1
    return sent


def accounted(stats) -> int:
    return stats.frames_decoded + stats.frames_rejected + stats.unknown_ids + stats.error_frames


def test_a_bus_that_falls_silent_and_one_that_fails(bus_pair):
    from protocol.can_dbc import CanDbcCodec

    sender, receiver = bus_pair
    codec = CanDbcCodec.load()
    source = open_car_source(receiver, codec=codec)
    sent = send_drive(sender, codec, 1.0)
    got = []
    for t_us in range(0, 2_000_000, 10_000):
        got += source.poll(t_us)
    stats = source.stats
    assert got and stats.frames_read == sent and accounted(stats) == sent
    # the sender stops: a silent bus is no error (a parked car sends on; a stopped logger
    # does not), the source goes on waiting, its counters frozen
    for t_us in range(2_000_000, 4_000_000, 10_000):
        assert source.poll(t_us) == []
    assert not source.done and source.error is None and source.stats == stats
    # the bus itself fails: one line, and the source is done (the follow flight then lands)
    receiver.shutdown()
    assert source.poll(4_010_000) == []
    assert source.done and source.error is not None and "\n" not in source.error
    print(f"\nCAN bus silent: no error, {stats.frames_read} frames all accounted for; "
          f"bus failed: {source.error}")
