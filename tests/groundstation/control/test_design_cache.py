"""The design cache: a warm design is the cold one bit for bit, and computes nothing with scipy."""

import numpy as np
import pytest

from groundstation.control import discretise, lqr
from groundstation.control.lqr import design_lqr
from protocol import design_cache
from protocol.preset import load_preset


@pytest.fixture
def cache(tmp_path, monkeypatch):
    directory = tmp_path / "cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(directory))
    return directory


@pytest.fixture
def no_scipy(monkeypatch):
    """Make any call into scipy's design functions fail (a warm design must make none)."""
    def refuse(*_args):
        raise AssertionError("scipy was called on a warm cache")

    def install():
        monkeypatch.setattr(discretise, "_expm", refuse)
        monkeypatch.setattr(lqr, "_dlqr_scipy", refuse)

    return install


def _arrays(design):
    return {"K": design.K, "poles": design.poles, "Nx": design.Nx, "Nu": design.Nu}


def _assert_same_bits(got, want):
    for name in want:
        assert got[name].dtype == want[name].dtype, name
        assert got[name].shape == want[name].shape, name
        assert got[name].tobytes() == want[name].tobytes(), name


def _entries(directory):
    return sorted(directory.glob("design_*.npz"))


@pytest.mark.parametrize("integral", [False, True])
def test_a_warm_design_is_the_cold_one_bit_for_bit_without_scipy(cache, no_scipy, integral):
    params = load_preset("kth")
    cold = _arrays(design_lqr(params, integral=integral))
    assert _entries(cache)                 # the cold design stored its results
    no_scipy()
    warm = _arrays(design_lqr(params, integral=integral))
    _assert_same_bits(warm, cold)


def test_a_warm_zoh_keeps_the_cold_ones_memory_layout(cache):
    # matmul may sum in another order on another layout: the views must match too
    model = lqr.actuated_model(load_preset("kth"))
    cold = discretise.zoh(model.A, model.B, 0.01)
    warm = discretise.zoh(model.A, model.B, 0.01)
    for c, w in zip(cold, warm, strict=True):
        assert w.strides == c.strides
        assert w.flags["C_CONTIGUOUS"] == c.flags["C_CONTIGUOUS"]
        assert w.tobytes() == c.tobytes()


def test_a_changed_weight_or_preset_is_a_miss(cache):
    kth = load_preset("kth")
    base = design_lqr(kth)
    stored = len(_entries(cache))
    q = np.asarray(kth.control.q_diag, float).copy()
    q[0] *= 2.0
    heavier = design_lqr(kth, q_diag=q)
    assert len(_entries(cache)) == stored + 1          # a new dlqr entry, the same ZOH ones
    assert not np.array_equal(heavier.K, base.K)
    other = design_lqr(load_preset("leuven"))
    assert len(_entries(cache)) > stored + 1
    assert not np.array_equal(other.K, base.K)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty"])
def test_a_damaged_entry_is_a_miss_and_is_written_again(cache, damage):
    params = load_preset("kth")
    cold = _arrays(design_lqr(params))
    for entry in _entries(cache):
        whole = entry.read_bytes()
        entry.write_bytes({"garbage": b"not an npz" * 10, "truncated": whole[:len(whole) // 2],
                           "empty": b""}[damage])
    again = _arrays(design_lqr(params))
    _assert_same_bits(again, cold)
    for entry in _entries(cache):                      # each rewritten whole
        with np.load(entry, allow_pickle=False) as stored:
            assert int(stored["count"]) >= 1


def test_an_unwritable_cache_only_costs_the_cache(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("the cache directory cannot be made here")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocker / "cache"))
    params = load_preset("kth")
    got = _arrays(design_lqr(params))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "ok"))
    _assert_same_bits(got, _arrays(design_lqr(params)))


def test_the_digest_tells_dtype_and_shape_apart_from_the_same_bytes():
    flat = np.zeros(4)
    digests = {design_cache.entry_digest("k", [flat]),
               design_cache.entry_digest("k", [flat.reshape(2, 2)]),
               design_cache.entry_digest("k", [flat.view(np.int64)]),
               design_cache.entry_digest("other", [flat])}
    assert len(digests) == 4


def test_no_temp_file_is_left_beside_the_entries(cache):
    design_lqr(load_preset("kth"))
    assert [p.name for p in cache.iterdir() if not p.name.startswith("design_")] == []


def test_an_entry_made_on_other_blas_threads_is_not_taken(cache, monkeypatch):
    # OpenBLAS rounds a 20 x 20 product differently on one thread and on two: a design cached
    # by a one-thread process (quadgs) must not be what a two-thread process reads back
    monkeypatch.setattr(design_cache, "blas_thread_counts", lambda: [1])
    computed = []

    def compute(tag):
        computed.append(tag)
        return [np.full(2, float(len(computed)))]

    inputs = [np.eye(2)]
    one = design_cache.cached_arrays("k", inputs, lambda: compute("one thread"))
    monkeypatch.setattr(design_cache, "blas_thread_counts", lambda: [2])
    two = design_cache.cached_arrays("k", inputs, lambda: compute("two threads"))
    assert computed == ["one thread", "two threads"] and one[0][0] != two[0][0]
    monkeypatch.setattr(design_cache, "blas_thread_counts", lambda: [1])
    assert design_cache.cached_arrays("k", inputs, lambda: compute("again"))[0][0] == one[0][0]
    assert computed == ["one thread", "two threads"]      # each found again on its own count
