"""The short seeded pass of every fuzz harness (``tools/fuzz``) that the suite runs, and the
engines' own behaviour: a foreign exception, a broken check and a slow input are caught."""

import pytest

from tools.fuzz import all_harnesses, harness_named
from tools.fuzz.__main__ import main as fuzz_main
from tools.fuzz.engines import run_random
from tools.fuzz.harness import Harness, InvariantViolation, check

HARNESSES = all_harnesses()
#: Inputs per harness in the suite: enough to pass every mutation kind over the whole corpus;
#: the file readers open a file per input, so they get fewer.
CASES = {"file": 150, "codec": 1500}


def _cases(h: Harness) -> int:
    return CASES["file"] if h.budget_s > 1.0 or h.max_len > 2048 else CASES["codec"]


def test_every_decoder_and_reader_has_a_harness():
    names = {h.name for h in HARNESSES}
    assert len(names) == len(HARNESSES)  # one name each (the corpus folder)
    for wanted in ("esb.packet", "state.binary", "state.ascii", "pwm.payload", "pwm.verifier",
                   "serial.framer", "serial.message", "mavlink.stream", "mavlink.datagram",
                   "can.frame", "can.log.asc", "can.log.blf", "can.log.csv", "can.log.log",
                   "can.log.trc", "can.log.gz", "preset.file", "course.file", "key.pwm"):
        assert wanted in names


@pytest.mark.parametrize("harness", HARNESSES, ids=lambda h: h.name)
def test_a_short_seeded_pass_keeps_the_invariant(harness):
    corpus = harness.corpus()
    assert harness.corpus_dir.is_dir(), "the seed corpus is kept in the repository"
    assert 0 < sum(map(len, corpus)) < 64 * 1024
    report = run_random(harness, cases=_cases(harness), seed=1)
    assert report.violation is None, report.violation
    assert report.execs == len(corpus) + _cases(harness)


def test_a_foreign_exception_is_a_violation_and_our_error_is_not():
    from protocol.errors import DecodeError

    def sloppy(data: bytes):
        if data[:1] == b"\x00":
            raise DecodeError("ours")
        return data[7]  # IndexError on a short input

    h = Harness("test.sloppy", sloppy, lambda: [b"\x00", b"12345678"], (DecodeError,))
    assert check(h, b"\x00") is None and check(h, b"12345678") is None
    assert "IndexError" in check(h, b"1")
    report = run_random(h, cases=500, seed=3)
    assert report.violation is not None and "IndexError" in report.violation
    assert report.violation.startswith("input ")  # the input is printed to reproduce it


def test_a_broken_check_and_a_slow_input_are_violations():
    def lossy(data: bytes):
        if len(data) > 3:
            raise InvariantViolation("does not round-trip")

    assert "round-trip" in check(Harness("test.lossy", lossy, lambda: [b"ab"]), b"abcd")
    spin = Harness("test.slow", lambda d: sum(range(200_000)), lambda: [b"x"], budget_s=1e-6)
    assert "CPU" in run_random(spin, cases=0, seed=0).violation


def test_the_same_seed_gives_the_same_inputs():
    seen = []
    h = Harness("test.record", seen.append, harness_named("pwm.payload").seeds)
    run_random(h, cases=200, seed=5)
    first, seen[:] = list(seen), []
    run_random(h, cases=200, seed=5)
    assert seen == first and len(set(first)) > 100


def test_the_command_line_lists_targets_and_refuses_an_unknown_one(capsys):
    assert fuzz_main(["--list"]) == 0
    assert "can.log.blf" in capsys.readouterr().out
    assert fuzz_main(["--engine", "random", "--runs", "50", "--target", "pwm.payload"]) == 0
    assert "1 of 1 targets run kept the invariant (random)" in capsys.readouterr().out


def test_writing_the_seeds_replaces_the_generated_ones_and_keeps_the_hand_kept(tmp_path,
                                                                              monkeypatch):
    from tools.fuzz import harness as harness_module

    monkeypatch.setattr(harness_module, "CORPUS_DIR", tmp_path)
    h = Harness("test.seeds", lambda data: None, lambda: [b"a", b"b", b"a"])
    h.corpus_dir.mkdir()
    (h.corpus_dir / "seed-007").write_bytes(b"stale")
    (h.corpus_dir / "crash-of-size-zero").write_bytes(b"")      # a finding kept by hand
    assert harness_module.write_seeds(h) == 2
    assert sorted(p.name for p in h.corpus_dir.iterdir()) == [
        "crash-of-size-zero", "seed-000", "seed-001"]
    assert sorted(h.corpus()) == [b"", b"a", b"b"]


def test_the_asc_seeds_carry_the_drives_date_not_the_wall_clocks():
    import can

    from tools.fuzz import file_targets

    seed = harness_named("can.log.asc").seeds()[0]
    assert seed.startswith(file_targets.ASC_SEED_DATE + b"\n")
    # python-can still reads the drive's first frames from it after its header was replaced
    path = file_targets._scratch("seed.asc", seed)
    with can.ASCReader(path) as reader:
        frames = [(m.arbitration_id, bytes(m.data)) for m in reader]
    drive = [(m.arbitration_id, bytes(m.data)) for m in file_targets._seed_drive()]
    assert len(frames) > 10 and frames == drive[:len(frames)]
