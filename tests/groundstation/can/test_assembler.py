"""MeasurementAssembler: VBOX epochs into fixes, what is missing or stray, and time order."""

import math

import pytest

from groundstation.can.assembler import MeasurementAssembler
from groundstation.follow.measurements import ChassisMotion, GnssFix, WheelSpeeds
from protocol.can_dbc import (
    ChassisYawAccelFrame,
    OtherDbcFrame,
    VboxAltitudeFrame,
    VboxLatitudeFrame,
    VboxLongitudeFrame,
    WheelSpeedFrame,
)

LAT = VboxLatitudeFrame(11, 32400.0, 55.87)
LON = VboxLongitudeFrame(12.86, 20.0, math.radians(90.0))
ALT = VboxAltitudeFrame(38.5)


def chassis(counter):
    return ChassisYawAccelFrame(0.1, 0.2, -0.3, counter)


def feed(asm, frames):
    out = []
    for t_us, frame in frames:
        asm.push(frame, t_us)
        out += asm.pop_ready(t_us)
    return out


def test_an_epoch_of_three_frames_is_one_fix_at_its_position_frames_time():
    asm = MeasurementAssembler()
    out = feed(asm, [(1_000, LAT), (3_000, LON), (5_000, ALT)])
    assert out == [GnssFix(1_000, 55.87, 12.86, 38.5, 20.0, math.radians(90.0), 11)]
    assert asm.stats.gnss_epochs == 1 and asm.pending == 0


def test_chassis_frames_during_an_epoch_wait_for_it_so_that_time_order_holds():
    asm = MeasurementAssembler()
    first = feed(asm, [(0, chassis(0)), (1_000, LAT), (2_000, chassis(1)),
                       (2_500, WheelSpeedFrame(1, 1, 1, 1))])
    assert [type(m) for m in first] == [ChassisMotion]     # the later two are held
    rest = feed(asm, [(3_000, LON), (5_000, ALT)])
    assert [(type(m), m.t_us) for m in rest] == [(GnssFix, 1_000), (ChassisMotion, 2_000),
                                                 (WheelSpeeds, 2_500)]


def test_an_epoch_missing_its_altitude_closes_at_its_window_with_no_altitude():
    asm = MeasurementAssembler(epoch_window_us=20_000)
    out = feed(asm, [(0, LAT), (2_000, LON), (10_000, chassis(0))])
    assert out == []
    assert asm.pop_ready(19_999) == []
    late = asm.pop_ready(20_000)
    assert [(type(m), m.t_us) for m in late] == [(GnssFix, 0), (ChassisMotion, 10_000)]
    assert late[0].alt_m is None and asm.stats.gnss_no_altitude == 1


def test_an_epoch_without_its_longitude_gives_no_fix_and_is_counted():
    asm = MeasurementAssembler()
    out = feed(asm, [(0, LAT), (4_000, ALT), (100_000, LAT), (102_000, LON), (104_000, ALT)])
    assert [m.t_us for m in out] == [100_000]
    assert asm.stats.gnss_incomplete == 1 and asm.stats.gnss_epochs == 1


def test_fewer_than_three_satellites_is_an_unusable_fix_at_once():
    asm = MeasurementAssembler()
    out = feed(asm, [(0, VboxLatitudeFrame(2, 0.0, None))])
    assert out == [GnssFix(0, 0.0, 0.0, None, None, None, 2)] and not out[0].usable
    assert asm.stats.gnss_no_fix == 1


def test_longitude_or_altitude_frames_outside_an_epoch_are_orphans():
    asm = MeasurementAssembler()
    out = feed(asm, [(0, LON), (1_000, ALT), (2_000, LAT), (3_000, LON), (3_500, LON)])
    out += asm.flush()
    assert asm.stats.vbox_orphans == 3
    assert [type(m) for m in out] == [GnssFix]


def test_counter_jumps_count_the_chassis_frames_lost():
    asm = MeasurementAssembler()
    feed(asm, [(i * 10_000, chassis(c)) for i, c in enumerate([14, 15, 0, 3, 4, 4])])
    # 15 -> 0 wraps; 0 -> 3 skips 1 and 2; 4 -> 4 is a repeat, not 15 lost
    assert asm.stats.counter_gaps == 1
    assert asm.stats.chassis_frames_missed == 2
    assert asm.stats.counter_repeats == 1
    assert asm.stats.chassis_frames == 6


def test_frames_no_measurement_uses_are_counted_and_dropped():
    asm = MeasurementAssembler()
    assert feed(asm, [(0, OtherDbcFrame(0x305, "VBOX_5", {}))]) == []
    assert asm.stats.other_frames == 1


def test_flush_closes_the_open_epoch_and_releases_everything_in_order():
    asm = MeasurementAssembler()
    feed(asm, [(0, LAT), (2_000, LON), (3_000, chassis(0))])
    out = asm.flush()
    assert [(type(m), m.t_us) for m in out] == [(GnssFix, 0), (ChassisMotion, 3_000)]
    assert asm.pending == 0 and asm.flush() == []


def test_a_new_position_frame_closes_the_previous_epoch():
    asm = MeasurementAssembler(epoch_window_us=1_000_000)
    out = feed(asm, [(0, LAT), (2_000, LON), (100_000, LAT)])
    assert [m.t_us for m in out] == [0]


@pytest.mark.parametrize("window_us", [5_000, 20_000])
def test_every_list_and_the_sequence_of_lists_is_in_time_order(window_us):
    asm = MeasurementAssembler(epoch_window_us=window_us)
    frames = []
    for k in range(50):
        t = k * 10_000
        frames += [(t, chassis(k % 16)), (t, WheelSpeedFrame(1, 1, 1, 1))]
        if k % 10 == 2:
            frames += [(t, LAT), (t + 2_000, LON)] + ([(t + 4_000, ALT)] if k % 20 else [])
    frames.sort(key=lambda f: f[0])
    out = feed(asm, frames) + asm.flush()
    times = [m.t_us for m in out]
    assert times == sorted(times) and len(out) == 100 + 5
