"""Regression tests of what the fuzzers found, each the smallest input that showed it."""

import time

from groundstation.can.source import open_car_source
from tools.fuzz import harness_named
from tools.fuzz.harness import check


def test_a_garbled_far_future_timestamp_does_not_hold_a_log_back_for_ever(tmp_path):
    """A CSV log whose fifth frame's timestamp lost its separator (1.7e20 s): the replay
    stalled at that frame whatever the caller's clock said (found by can.log.csv)."""
    lines = harness_named("can.log.csv").corpus()[0].decode().splitlines(keepends=True)
    fields = lines[5].split(",")
    fields[0] = "17079012" + fields[0]
    lines[5] = ",".join(fields)
    log = tmp_path / "leap.csv"
    log.write_text("".join(lines))
    source = open_car_source(log)
    for _ in range(3):
        source.poll(1 << 62)
    assert source.done
    stats = source.stats
    assert stats.time_regressions == 1 and stats.frames_read == len(lines) - 1
    start = time.process_time()
    assert check(harness_named("can.log.csv"), log.read_bytes()) is None
    assert time.process_time() - start < 1.0


def test_a_corrupt_deflate_stream_in_a_gzip_log_ends_the_replay_with_a_line(tmp_path):
    """A .csv.gz whose compressed bytes are damaged: zlib.error ("invalid distance too far
    back") came out of the replay (found by can.log.gz; the suite's seeded pass of that
    harness hits it too)."""
    import gzip

    harness = harness_named("can.log.gz")
    plain = harness_named("can.log.csv").corpus()[0]
    packed = bytearray(gzip.compress(plain, mtime=0))
    errors = []
    for pos in range(20, len(packed) - 12, 5):
        damaged = bytearray(packed)
        damaged[pos] ^= 0x5A
        assert check(harness, bytes([2]) + bytes(damaged)) is None  # format 2: .csv
        log = tmp_path / "damaged.csv.gz"
        log.write_bytes(bytes(damaged))
        try:
            source = open_car_source(log)
        except Exception as exc:  # noqa: BLE001 - only our one-line refusal is allowed
            assert type(exc).__name__ == "ConfigError" and "\n" not in str(exc)
            continue
        while not source.done:
            source.poll(1 << 62)
        errors.append(source.error or "")
    assert errors and all("\n" not in e for e in errors)


def test_an_infinite_timestamp_is_counted_not_raised(tmp_path):
    """``inf`` as a CSV log's timestamp: OverflowError out of the replay (found by
    can.log.gz on a .csv inside)."""
    lines = harness_named("can.log.csv").corpus()[0].decode().splitlines(keepends=True)
    for row, text in ((1, "inf"), (4, "nan"), (6, "-inf")):
        fields = lines[row].split(",")
        fields[0] = text
        lines[row] = ",".join(fields)
    log = tmp_path / "inf.csv"
    log.write_text("".join(lines))
    source = open_car_source(log)
    while not source.done:
        source.poll(1 << 62)
    assert source.stats.time_regressions == 3 and source.stats.frames_read == len(lines) - 1
