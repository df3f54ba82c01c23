"""CanLogReader: every suffix python-can's writers produce reads back (the writers are the
reference), and damaged logs give what came before the damage, counted, with one line."""

import gzip

import can
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from groundstation.can.log_reader import CanLogReader, log_format_for
from protocol.errors import ConfigError

SUFFIXES = [".asc", ".blf", ".csv", ".log", ".trc", ".asc.gz", ".blf.gz", ".csv.gz", ".log.gz",
            ".trc.gz"]
T0_S = 1_707_901_200.0  # 2024-02-14 09:00 UTC
N = 600


def sample_messages(n: int = N) -> list[can.Message]:
    """Standard and extended frames, lengths 0-8, 1 ms apart with some jitter."""
    out = []
    for i in range(n):
        length = i % 9
        out.append(can.Message(timestamp=T0_S + i * 1e-3 + (i % 7) * 1e-5,
                               arbitration_id=(0x180 + i % 5) if i % 11 else 0x18FEF100 + i,
                               is_extended_id=not i % 11, dlc=length,
                               data=bytes((i * 7 + k) % 256 for k in range(length))))
    return out


def write(path, messages):
    if path.name.endswith(".blf.gz"):  # python-can cannot write BLF into gzip directly
        plain = path.with_name(path.name[:-3])
        write(plain, messages)
        path.write_bytes(gzip.compress(plain.read_bytes()))
        return
    with can.Logger(path) as writer:
        for msg in messages:
            writer.on_message_received(msg)


def read_all(path):
    with CanLogReader.open(path) as reader:
        return list(reader), reader


def same_frames(got, expected):
    assert len(got) == len(expected)
    t0 = got[0].timestamp
    for g, e in zip(got, expected, strict=True):
        assert (g.arbitration_id, g.is_extended_id, bytes(g.data)) == (
            e.arbitration_id, e.is_extended_id, bytes(e.data))
        assert g.timestamp - t0 == pytest.approx(e.timestamp - expected[0].timestamp, abs=1e-6)


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_every_format_reads_back_what_python_can_wrote(tmp_path, suffix):
    messages = sample_messages()
    path = tmp_path / f"log{suffix}"
    write(path, messages)
    got, reader = read_all(path)
    same_frames(got, messages)
    assert reader.error is None and reader.bad_records == 0
    assert reader.frames == N


@pytest.mark.parametrize("suffix", [".asc", ".blf", ".csv", ".log", ".trc"])
def test_timestamps_are_absolute_in_every_format(tmp_path, suffix):
    # ASCReader's default is relative; the reader asks for absolute ones
    path = tmp_path / f"log{suffix}"
    write(path, sample_messages(20))
    got, _ = read_all(path)
    assert got[0].timestamp == pytest.approx(T0_S, abs=1e-3)


@pytest.mark.parametrize("name, match", [
    ("log.mf5", "unknown CAN log format .mf5"), ("log", "no suffix"), ("log.gz", "unknown"),
    ("log.txt.gz", ".txt.gz"),
])
def test_an_unknown_suffix_is_a_config_error_naming_the_known_ones(name, match):
    with pytest.raises(ConfigError, match=match) as info:
        log_format_for(name)
    assert ".blf" in str(info.value)


def test_suffixes_are_case_insensitive_and_names_may_hold_dots():
    assert log_format_for("Drive.2024-02-14.ASC.GZ")[0].suffix == ".asc"
    assert log_format_for("drive.v2.blf") == (log_format_for("x.blf")[0], False)


@pytest.mark.parametrize("setup, match", [
    (lambda p: None, "No such file"),
    (lambda p: p.mkdir(), "directory"),
    (lambda p: p.write_bytes(b"GARBAGE" * 40), "not a readable .blf log"),
    (lambda p: p.write_bytes(b"LOGG"), "not a readable .blf log"),
])
def test_a_missing_or_unreadable_log_is_a_one_line_config_error(tmp_path, setup, match):
    path = tmp_path / "drive.blf"
    setup(path)
    with pytest.raises(ConfigError, match=match) as info:
        CanLogReader.open(path)
    assert "drive.blf" in str(info.value) and "\n" not in str(info.value)


def test_a_gz_log_that_is_not_gzip_is_a_config_error(tmp_path):
    path = tmp_path / "drive.asc.gz"
    path.write_text("date Wed Feb 14 09:00:00.000 2024\n")
    with pytest.raises(ConfigError, match="cannot read CAN log"):
        CanLogReader.open(path)


GARBAGE = {
    # matches python-can's frame pattern and then fails to parse, or is plain noise
    ".asc": [" 0.150000 1  ZZZ  Rx   d 8 00 00 00 00 00 00 00 00\n", "noise\n",
             " 0.16 1 180 Rx d 8 GG 00 00 00 00 00 00 00\n", "\x00\x01\xff\xfe binary\n"],
    ".csv": ["noise\n", "1.0,0xZZ,0,0,0,8,AAAAAAAAAAA=\n", "1.0,0x180,0,0,0,x,AAAA\n"],
    ".log": ["noise\n", "(1.0) can0 1X3#0011 R\n", "(zz) can0 123#00 R\n"],
    ".trc": ["      7        70.000 DT  1     0ZZ1 Rx -  8    01 01 01 01 01 01 01 01\n",
             "noise\n"],
}


@pytest.mark.parametrize("suffix", sorted(GARBAGE))
def test_garbage_lines_in_a_text_log_are_counted_and_the_rest_is_read(tmp_path, suffix):
    messages = sample_messages()
    clean = tmp_path / f"clean{suffix}"
    write(clean, messages)
    lines = clean.read_text().splitlines(keepends=True)
    header = next(i for i, line in enumerate(lines) if "180" in line or "#" in line[:30])
    cut = header + 40
    dirty = tmp_path / f"dirty{suffix}"
    dirty.write_text("".join(lines[:cut] + GARBAGE[suffix] + lines[cut:] + GARBAGE[suffix]))
    _, clean_reader = read_all(clean)
    got, reader = read_all(dirty)
    same_frames(got, messages)
    assert reader.error is None
    # each garbage line is either a record python-can chokes on or a line it passes over
    extra = 2 * len(GARBAGE[suffix])
    assert reader.bad_records + reader.lines_ignored - clean_reader.lines_ignored == extra
    assert reader.bad_records >= 2
    assert reader.first_bad_record.startswith(f"line {cut + 1}")


def test_garbage_in_the_asc_header_falls_back_to_what_parses(tmp_path):
    clean = tmp_path / "clean.asc"
    write(clean, sample_messages(50))
    text = clean.read_text().replace("date ", "date Xyz Qqq 99 ", 1)
    dirty = tmp_path / "dirty.asc"
    dirty.write_text(text)
    got, reader = read_all(dirty)
    assert len(got) == 50 and reader.bad_records == 1
    assert reader.first_bad_record.startswith("line 1:")


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.9, 0.999])
def test_a_truncated_blf_gives_the_frames_before_the_cut_and_one_line(tmp_path, fraction):
    messages = sample_messages(3000)
    full = tmp_path / "full.blf"
    with can.Logger(full, max_container_size=16 * 1024) as writer:  # several containers
        for msg in messages:
            writer.on_message_received(msg)
    data = full.read_bytes()
    cut = tmp_path / "cut.blf"
    cut.write_bytes(data[:int(len(data) * fraction)])
    got, reader = read_all(cut)
    assert 0 < len(got) < len(messages) if fraction > 0.1 else len(got) < len(messages)
    same_frames(got, messages[:len(got)])
    assert reader.error.startswith("the file ends early: cut off at byte")
    assert f"of the {len(data)} its header declares" in reader.error


def test_a_blf_cut_between_two_containers_is_found_from_its_header(tmp_path):
    messages = sample_messages(3000)
    full = tmp_path / "full.blf"
    with can.Logger(full, max_container_size=16 * 1024) as writer:
        for msg in messages:
            writer.on_message_received(msg)
    data = full.read_bytes()
    last = data.rindex(b"LOBJ")  # the start of the last container
    cut = tmp_path / "cut.blf"
    cut.write_bytes(data[:last])
    got, reader = read_all(cut)
    same_frames(got, messages[:len(got)])
    assert 0 < len(got) < len(messages)
    assert reader.error == (f"the file ends early: {last} bytes of the {len(data)} its header"
                            " declares")


def test_a_corrupt_blf_object_ends_the_log_with_a_message(tmp_path):
    messages = sample_messages(3000)
    full = tmp_path / "full.blf"
    with can.Logger(full, max_container_size=16 * 1024) as writer:
        for msg in messages:
            writer.on_message_received(msg)
    data = bytearray(full.read_bytes())
    second = data.index(b"LOBJ", data.index(b"LOBJ") + 4)
    data[second:second + 4] = b"JUNK"
    bad = tmp_path / "bad.blf"
    bad.write_bytes(bytes(data))
    got, reader = read_all(bad)
    same_frames(got, messages[:len(got)])
    assert 0 < len(got) < len(messages)
    assert reader.error.startswith(f"corrupt at byte {second + 16}")


def test_a_blf_object_shorter_than_its_header_ends_the_log_instead_of_hanging(tmp_path):
    # python-can's inner loop skips an object of unknown header version by its declared size;
    # a size of zero would keep it on the same object for ever
    messages = sample_messages(200)
    full = tmp_path / "full.blf"
    with can.Logger(full, compression_level=0) as writer:   # objects in plain containers
        for msg in messages:
            writer.on_message_received(msg)
    data = bytearray(full.read_bytes())
    container = data.index(b"LOBJ", 144)                      # after the file header
    inner = [i for i in range(container + 32, len(data)) if data[i:i + 4] == b"LOBJ"]
    victim = inner[100]
    data[victim + 6:victim + 8] = (7).to_bytes(2, "little")   # an unknown header version
    data[victim + 8:victim + 12] = (0).to_bytes(4, "little")  # and a size of zero
    bad = tmp_path / "bad.blf"
    bad.write_bytes(bytes(data))
    got, reader = read_all(bad)
    same_frames(got, messages[:len(got)])
    assert len(got) == 100
    assert "an object of under 16 bytes" in reader.error


@pytest.mark.parametrize("suffix", [".asc.gz", ".blf.gz", ".log.gz"])
def test_a_truncated_gzip_log_gives_what_came_before_and_one_line(tmp_path, suffix):
    messages = sample_messages(3000)
    full = tmp_path / f"full{suffix}"
    write(full, messages)
    data = full.read_bytes()
    cut = tmp_path / f"cut{suffix}"
    cut.write_bytes(data[:len(data) // 2])
    got, reader = read_all(cut)
    assert 0 < len(got) < len(messages)
    same_frames(got, messages[:len(got)])
    assert "ends early" in reader.error and "\n" not in reader.error


def _reads_without_raising(path) -> tuple[int, str | None]:
    try:
        reader = CanLogReader.open(path)
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return -1, None
    with reader:
        n = sum(1 for _ in reader)
    assert reader.error is None or "\n" not in reader.error
    return n, reader.error


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(suffix=st.sampled_from([".asc", ".blf", ".csv", ".log", ".trc", ".log.gz"]),
       data=st.binary(max_size=3000))
def test_arbitrary_bytes_under_any_suffix_never_raise_past_the_reader(tmp_path_factory,
                                                                     suffix, data):
    path = tmp_path_factory.mktemp("fuzz") / f"noise{suffix}"
    path.write_bytes(data)
    _reads_without_raising(path)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(suffix=st.sampled_from([".asc", ".blf", ".trc", ".csv"]),
       edits=st.lists(st.tuples(st.floats(0.0, 1.0), st.binary(min_size=1, max_size=8)),
                      min_size=1, max_size=6))
def test_a_damaged_log_gives_frames_or_a_one_line_error_never_an_exception(
        tmp_path_factory, suffix, edits):
    folder = tmp_path_factory.mktemp("damaged")
    clean = folder / f"clean{suffix}"
    write(clean, sample_messages(300))
    data = bytearray(clean.read_bytes())
    for where, junk in edits:
        at = int(where * (len(data) - 1))
        data[at:at + len(junk)] = junk
    damaged = folder / f"damaged{suffix}"
    damaged.write_bytes(bytes(data))
    n, _ = _reads_without_raising(damaged)
    assert n <= 300 + 6 * 8  # junk may itself parse as a few frames in a text format
