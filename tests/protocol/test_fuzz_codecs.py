"""The fuzz harness behind ``make fuzz``: it runs clean on our decoders and catches a bad one."""

import importlib.util
import io
import sys
from pathlib import Path

import numpy as np

spec = importlib.util.spec_from_file_location(
    "fuzz_codecs", Path(__file__).resolve().parents[2] / "tools" / "fuzz_codecs.py")
fuzz_codecs = importlib.util.module_from_spec(spec)
sys.modules.setdefault("fuzz_codecs", fuzz_codecs)  # dataclasses look their module up there
spec.loader.exec_module(fuzz_codecs)


def test_a_short_deterministic_run_finds_no_violation():
    out = io.StringIO()
    assert fuzz_codecs.fuzz(seconds=0, cases=3000, seed=1, out=out) == 0
    assert "no violation" in out.getvalue()


def test_a_decoder_raising_a_foreign_exception_is_reported(monkeypatch):
    def sloppy(data):
        return data[5]  # IndexError on short input: what the harness must catch

    real = fuzz_codecs.build_targets
    monkeypatch.setattr(fuzz_codecs, "build_targets",
                        lambda rng: [*real(rng), fuzz_codecs.Target("sloppy", sloppy, [b"\x00"])])
    out = io.StringIO()
    assert fuzz_codecs.fuzz(seconds=0, cases=5000, seed=2, out=out) == 1
    assert "VIOLATION in sloppy" in out.getvalue() and "IndexError" in out.getvalue()


def test_a_value_that_does_not_re_encode_to_its_bytes_is_reported():
    target = fuzz_codecs.Target("lossy", lambda d: d, [b"ab"], reencode=lambda v: v[:1])
    assert fuzz_codecs.run_case(target, b"ab") is not None
    assert fuzz_codecs.run_case(target, b"a") is None


def test_mutation_is_reproducible_from_the_seed():
    seeds = [b"hello world", b"\x00\x01\x02"]
    first = [fuzz_codecs.mutate(np.random.default_rng(7), s, seeds) for s in seeds * 20]
    second = [fuzz_codecs.mutate(np.random.default_rng(7), s, seeds) for s in seeds * 20]
    assert first == second
