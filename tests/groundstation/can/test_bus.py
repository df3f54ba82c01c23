"""The live bus on python-can's ``virtual`` interface (buses meet only inside one process):
a sender thread plays a log onto it, the car source reads it without blocking; the paced
replay on a fake clock; bus names and failures."""

import itertools
import math
import threading

import can
import pytest

from groundstation.can import BusSpec, open_bus, open_car_source, replay_to_bus
from groundstation.follow.measurements import ChassisMotion, GnssFix
from protocol.errors import ConfigError

from .helpers import mismatches

_channels = itertools.count()


@pytest.fixture
def channel():
    """A virtual channel of this test's own."""
    return f"quadstack-test-{next(_channels)}"


def test_frames_a_sender_thread_plays_onto_the_bus_arrive_as_measurements(car_logs,
                                                                        measurements_of,
                                                                        channel):
    path, written = car_logs(".blf")
    source = open_car_source(BusSpec("virtual", channel))
    with can.Bus(interface="virtual", channel=channel) as tx:
        report = {}
        sender = threading.Thread(
            target=lambda: report.update(r=replay_to_bus(path, tx, speed=math.inf)))
        sender.start()
        got, now_us = [], 0
        while sender.is_alive():  # poll while it sends: a live reader sees partial epochs
            now_us += 1
            got += source.poll(now_us)
        sender.join(timeout=60)
        got += source.poll(now_us + 1) + source.poll(now_us + 1_000_000)
    assert report["r"].frames_sent == written.frames and report["r"].send_errors == 0
    stats = source.stats
    assert stats.frames_read == stats.frames_decoded == written.frames
    want = measurements_of()
    assert len(got) == len(want)
    # a live bus stamps at poll time: compare everything but the times
    restamped = [type(w)(g.t_us, *[getattr(w, f) for f in w.__dataclass_fields__][1:])
                 for g, w in zip(got, want, strict=True)]
    assert mismatches(got, restamped) == []
    times = [m.t_us for m in got]
    assert times == sorted(times)
    source.close()
    assert source.done and source.poll(now_us + 2) == []


def test_a_live_bus_stamps_what_it_receives_with_the_polls_time(channel):
    source = open_car_source(BusSpec("virtual", channel))
    with can.Bus(interface="virtual", channel=channel) as tx:
        for counter in range(3):
            tx.send(can.Message(arbitration_id=0x180, is_extended_id=False,
                                data=bytes([0, 0, 0, 0, 0, 0, counter, 0])))
        tx.send(can.Message(arbitration_id=0x301, is_extended_id=False, data=bytes(8)))
        tx.send(can.Message(arbitration_id=0x5AA, is_extended_id=False, data=b"\x01"))
        assert source.poll(777) == [ChassisMotion(777, 0.0, 0.0, 0.0, c) for c in range(3)] + [
            GnssFix(777, 0.0, 0.0, None, None, None, 0)]
        assert source.poll(800) == []
    assert source.stats.unknown_ids == 1 and source.stats.gnss_no_fix == 1
    source.close()


def test_an_open_bus_passed_in_is_not_shut_down_by_the_source(channel):
    with can.Bus(interface="virtual", channel=channel) as bus:
        source = open_car_source(bus)
        source.close()
        bus.send(can.Message(arbitration_id=0x180, is_extended_id=False, data=bytes(8)))


def test_a_live_bus_cannot_be_replayed_at_another_speed(channel):
    with pytest.raises(ConfigError, match="live CAN bus"):
        open_car_source(BusSpec("virtual", channel), speed=2.0)


def test_a_bus_that_fails_ends_the_source_with_one_line(channel):
    bus = can.Bus(interface="virtual", channel=channel)
    source = open_car_source(bus)
    bus.shutdown()  # recv on a shut-down virtual bus raises CanOperationError
    assert source.poll(0) == []
    assert source.done and "the bus failed" in source.error


@pytest.mark.parametrize("text, spec", [
    ("virtual:car", BusSpec("virtual", "car")),
    ("socketcan:can0", BusSpec("socketcan", "can0")),
    ("PCAN:PCAN_USBBUS1@250000", BusSpec("pcan", "PCAN_USBBUS1", 250_000)),
])
def test_bus_names_parse(text, spec):
    assert BusSpec.parse(text) == spec


@pytest.mark.parametrize("text", ["virtual", ":can0", "socketcan:", "pcan:x@fast",
                                  "pcan:x@-5"])
def test_a_bad_bus_name_is_a_config_error(text):
    with pytest.raises(ConfigError):
        BusSpec.parse(text)


def test_an_unknown_interface_is_a_one_line_config_error():
    with pytest.raises(ConfigError, match="cannot open CAN bus") as info:
        open_bus(BusSpec("no-such-interface", "x"))
    assert "no-such-interface:x" in str(info.value) and "\n" not in str(info.value)


class FakeClock:
    def __init__(self):
        self.now_s = 100.0
        self.sleeps = []

    def __call__(self):
        return self.now_s

    def sleep(self, seconds):
        self.sleeps.append(seconds)
        self.now_s += seconds


@pytest.mark.parametrize("speed", [1.0, 4.0])
def test_the_paced_replay_sends_each_frame_at_its_time_over_the_speed(tmp_path, channel,
                                                                     speed):
    path = tmp_path / "three.log"
    with can.Logger(path) as log:
        for t in (10.0, 10.5, 12.0):
            log.on_message_received(can.Message(timestamp=t, arbitration_id=0x181,
                                                is_extended_id=False, data=bytes(8)))
    clock = FakeClock()
    sent_at = []
    with can.Bus(interface="virtual", channel=channel) as tx:
        tx.send = lambda msg, timeout=None: sent_at.append(clock())
        report = replay_to_bus(path, tx, speed=speed, clock_s=clock, sleep=clock.sleep)
    assert report.frames_sent == 3 and not report.stopped and report.error is None
    assert [t - 100.0 for t in sent_at] == pytest.approx([0.0, 0.5 / speed, 2.0 / speed])


def test_the_paced_replay_stops_when_asked(tmp_path, channel, car_logs):
    path, _ = car_logs(".blf")
    stop = threading.Event()
    stop.set()
    with can.Bus(interface="virtual", channel=channel) as tx:
        report = replay_to_bus(path, tx, speed=math.inf, stop=stop)
    assert report.stopped and report.frames_sent == 0
