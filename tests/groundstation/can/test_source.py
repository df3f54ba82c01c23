"""The car source on logs: a 120 s drive written by tools/make_car_log.py comes back as the
measurements it was made from, on the caller's clock, and damaged logs are counted, said in
one line, and the rest used."""

import math

import can
import pytest

from groundstation.can import CanLogReader, open_car_source
from groundstation.follow.measurements import ChassisMotion, GnssFix, WheelSpeeds
from protocol.errors import ConfigError
from tools.make_car_log import Blemishes

from .conftest import LONG_S, SHORT_S
from .helpers import mismatches, replay


def frames_of(duration_s):
    """Chassis and wheels at 100 Hz from t = 0, three frames per 10 Hz GNSS epoch (the last
    one's fix, 20 ms late, falls after the end)."""
    return 2 * (round(duration_s * 100) + 1) + 3 * round(duration_s * 10)


FRAMES = frames_of(SHORT_S)
CHASSIS = round(SHORT_S * 100) + 1


def invariant(stats):
    return stats.frames_read == (stats.frames_decoded + stats.frames_rejected
                                 + stats.unknown_ids + stats.error_frames)


@pytest.mark.parametrize("suffix, duration_s", [
    (".blf", LONG_S), (".asc", SHORT_S), (".csv", SHORT_S), (".log", SHORT_S), (".trc", SHORT_S),
    (".blf.gz", SHORT_S), (".asc.gz", SHORT_S)])
def test_a_replayed_log_gives_back_the_measurements_it_was_made_from(car_logs, measurements_of,
                                                                      suffix, duration_s):
    path, written = car_logs(suffix, duration_s)
    source = open_car_source(path)
    got = replay(source)
    assert mismatches(got, measurements_of(duration_s)) == []
    stats = source.stats
    frames = frames_of(duration_s)
    assert (stats.frames_read, stats.frames_decoded, written.frames) == (frames,) * 3
    chassis = round(duration_s * 100) + 1
    assert (stats.gnss_epochs, stats.chassis_frames, stats.wheel_frames) == (
        round(duration_s * 10), chassis, chassis)
    assert stats.counter_gaps == stats.frames_rejected == stats.unknown_ids == 0
    assert source.error is None and source.done
    source.close()


def test_the_log_starts_at_the_drives_zero_so_replayed_times_are_the_truths(car_logs):
    path, _ = car_logs(".blf")
    source = open_car_source(path)
    first = source.poll(0)
    assert [type(m) for m in first] == [ChassisMotion, WheelSpeeds]
    assert source.first_frame_s == pytest.approx(1_707_901_200.0)
    # the first fix describes t = 0 and arrives with the VBOX's 20 ms latency; it is complete
    # once its 0x303 is in, 4 ms later, and carries its 0x301's time
    assert not [m for m in source.poll(23_999) if isinstance(m, GnssFix)]
    assert [m.t_us for m in source.poll(24_000) if isinstance(m, GnssFix)] == [20_000]


def test_poll_hands_out_each_measurement_once_and_nothing_after_now(car_logs,
                                                                   measurements_of):
    path, _ = car_logs(".blf")
    source = open_car_source(path)
    got, now = [], 0
    for step in [1, 9_999, 3, 250_000, 7, 1_234_567, 10**8, 10**9]:
        now += step
        batch = source.poll(now)
        assert all(m.t_us <= now for m in batch)
        got += batch
    assert source.done and source.poll(now + 1) == []
    assert mismatches(got, measurements_of()) == []


@pytest.mark.parametrize("speed, start_us", [(2.0, 0), (0.5, 1_000_000), (10.0, -5_000)])
def test_speed_and_start_map_log_time_onto_the_callers_clock(car_logs, measurements_of,
                                                            speed, start_us):
    path, _ = car_logs(".blf")
    want = measurements_of()
    source = open_car_source(path, speed=speed, start_us=start_us)
    # 5.01 s into the log: the epoch of 5.0 s (its 0x301 at 5.02 s) is not complete yet
    early = source.poll(start_us + round(5_010_000 / speed))
    assert [m.t_us for m in early] == [start_us + round(m.t_us / speed) for m in want
                                       if m.t_us <= 5_010_000]
    got = early + source.poll(10**12)
    assert [m.t_us for m in got] == [start_us + round(m.t_us / speed) for m in want]
    assert source.done


@pytest.mark.parametrize("speed", [0, -1.0, math.nan, math.inf, "max"])
def test_a_speed_that_is_not_a_positive_number_is_a_config_error(car_logs, speed):
    path, _ = car_logs(".blf")
    with pytest.raises(ConfigError, match="speed"):
        open_car_source(path, speed=speed)


def test_a_missing_log_or_unknown_suffix_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read CAN log"):
        open_car_source(tmp_path / "none.asc")
    with pytest.raises(ConfigError, match="unknown CAN log format"):
        open_car_source(tmp_path / "drive.mf4")


def test_other_ecus_frames_are_counted_as_unknown_ids_and_change_nothing(car_logs,
                                                                       measurements_of):
    path, written = car_logs(".asc", blemishes=Blemishes(foreign_traffic=True))
    source = open_car_source(path)
    got = replay(source)
    assert mismatches(got, measurements_of()) == []
    stats = source.stats
    assert stats.unknown_ids == written.foreign > 0
    assert set(stats.unknown_by_id) == {0x0C9, 0x3E9, 0x18FEF100}
    assert invariant(stats) and f"{written.foreign} unknown ids" in source.summary()


def test_frames_with_a_wrong_dlc_are_rejected_and_only_they_are_lost(car_logs,
                                                                   measurements_of):
    path, written = car_logs(".blf", blemishes=Blemishes(bad_dlc_frames=5))
    source = open_car_source(path)
    got = replay(source)
    stats = source.stats
    assert written.bad_dlc == 5
    assert stats.rejected == {"wrong_length": 5} and stats.frames_rejected == 5
    assert stats.chassis_frames == CHASSIS - 5 and stats.counter_gaps == 5
    assert "(rejected: wrong_length 5)" in source.summary()
    chassis_times = {m.t_us for m in got if isinstance(m, ChassisMotion)}
    kept = [m for m in measurements_of()
            if not isinstance(m, ChassisMotion) or m.t_us in chassis_times]
    assert len(kept) == len(measurements_of()) - 5
    assert mismatches(got, kept) == []


def test_dropped_frames_show_as_counter_gaps_and_incomplete_epochs(car_logs):
    path, written = car_logs(".blf", blemishes=Blemishes(drop_fraction=0.02))
    source = open_car_source(path)
    replay(source)
    stats = source.stats
    assert stats.frames_read == written.frames == FRAMES - written.dropped
    assert 0.01 * FRAMES < written.dropped < 0.03 * FRAMES
    assert stats.chassis_frames + stats.chassis_frames_missed == CHASSIS
    assert stats.gnss_incomplete + stats.gnss_no_altitude > 0
    assert stats.gnss_epochs + stats.gnss_incomplete <= round(SHORT_S * 10)
    assert invariant(stats) and source.error is None


def test_a_truncated_blf_ends_the_replay_with_one_line_and_keeps_what_came_before(
        car_logs, measurements_of, tmp_path):
    path, _ = car_logs(".blf")
    data = path.read_bytes()
    cut = tmp_path / "cut.blf"
    cut.write_bytes(data[:len(data) * 2 // 3])
    source = open_car_source(cut)
    got = replay(source)
    assert source.done
    assert 0.5 * len(measurements_of()) < len(got) < 0.8 * len(measurements_of())
    # all but the last epoch (which may have lost its altitude frame to the cut) are intact
    assert mismatches(got[:-5], measurements_of()[:len(got) - 5]) == []
    error = source.error
    assert error.startswith(f"{cut}: the file ends early: cut off at byte")
    assert f"the {source.stats.frames_read} frames before it were used" in error
    assert "\n" not in error


def test_garbage_lines_in_an_asc_log_are_skipped_counted_and_named(car_logs,
                                                                  measurements_of,
                                                                  tmp_path):
    path, _ = car_logs(".asc")
    lines = path.read_text().splitlines(keepends=True)
    dirty = tmp_path / "dirty.asc"
    dirty.write_text("".join(lines[:1000] + [" 9.99 1 ZZZ Rx d 8 00\n", "garbage\n"]
                             + lines[1000:20000] + [" 99.9 1 180 Rx d 8 GG\n"]
                             + lines[20000:]))
    source = open_car_source(dirty)
    got = replay(source)
    assert mismatches(got, measurements_of()) == []
    stats = source.stats
    assert stats.rejected == {"unparsable_record": 2} and invariant(stats)
    assert source.error == (f"{dirty}: 2 unparsable record(s) skipped (first at line 1001: "
                            "ValueError: invalid literal for int() with base 16: 'ZZZ')")


def test_error_and_remote_frames_and_clock_steps_back_are_counted(tmp_path):
    path = tmp_path / "odd.blf"
    t0 = 1_707_901_200.0
    with can.Logger(path) as log:
        for msg in [
            can.Message(timestamp=t0, arbitration_id=0x180, is_extended_id=False,
                        data=bytes(8)),
            can.Message(timestamp=t0 + 0.01, is_error_frame=True),
            can.Message(timestamp=t0 + 0.02, arbitration_id=0x180, is_extended_id=False,
                        is_remote_frame=True, dlc=8),
            can.Message(timestamp=t0 + 0.005, arbitration_id=0x180, is_extended_id=False,
                        data=bytes([0, 0, 0, 0, 0, 0, 1, 0])),
        ]:
            log.on_message_received(msg)
    source = open_car_source(path)
    got = source.poll(10**9)
    stats = source.stats
    assert (stats.frames_read, stats.error_frames, stats.time_regressions) == (4, 1, 1)
    assert stats.rejected == {"remote_frame": 1} and invariant(stats)
    assert [m.t_us for m in got] == [0, 20_000]  # the step back is held at the last time


def test_an_empty_log_is_done_at_once(tmp_path):
    path = tmp_path / "empty.log"
    path.write_text("")
    source = open_car_source(path)
    assert source.poll(0) == [] and source.done and source.stats.frames_read == 0


def test_the_reader_alone_reads_the_writers_log_as_python_can_does(car_logs):
    # python-can's own LogReader is the reference for the frames themselves
    path, _ = car_logs(".blf")
    with CanLogReader.open(path) as ours:
        mine = [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in ours]
    theirs = [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in can.LogReader(path)]
    assert mine == theirs and len(mine) == FRAMES
