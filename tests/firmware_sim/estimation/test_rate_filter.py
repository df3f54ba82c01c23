"""The Butterworth rate filter: scipy's design, the hand-written recursion, gain and phase."""

import math

import numpy as np
import pytest
from scipy import signal

from firmware_sim.estimation.rate_filter import RateFilter


def test_design_is_scipy_butter_2_10_at_100():
    f = RateFilter()
    b, a = signal.butter(2, 10, fs=100)
    assert f.b == pytest.approx(b) and f.a == pytest.approx(a)


def test_per_sample_recursion_equals_lfilter_on_each_axis():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(500, 3))
    f = RateFilter()
    out = np.array([f.step(*row) for row in x])
    ref = signal.lfilter(f.b, f.a, x, axis=0)
    assert out == pytest.approx(ref, abs=1e-12)


def test_minus_3_db_at_the_cutoff_within_half_a_db():
    f = RateFilter()
    _, h = signal.freqz(f.b, f.a, worN=[10.0], fs=100)
    assert 20 * math.log10(abs(h[0])) == pytest.approx(-3.0103, abs=0.5)
    assert f.gain_db(10.0) == pytest.approx(-3.0103, abs=1e-6)
    assert f.gain_db(1.0) == pytest.approx(0.0, abs=0.01)


def test_phase_lag_is_90_degrees_at_the_prewarped_cutoff():
    assert RateFilter().phase_lag_deg(10.0) == pytest.approx(90.0, abs=1e-6)


@pytest.mark.parametrize("f_hz", [1.0, 3.0, 7.0, 20.0])
def test_phase_lag_matches_a_sine_through_the_recursion(f_hz):
    f = RateFilter()
    t = np.arange(2000) / 100.0
    x = np.sin(2 * math.pi * f_hz * t)
    y = np.array([f.step(v, 0.0, 0.0)[0] for v in x])[1000:]
    # Least-squares fit y = A sin(wt) + B cos(wt) over the settled half; lag = -atan2(B, A).
    basis = np.column_stack([np.sin(2 * math.pi * f_hz * t[1000:]),
                             np.cos(2 * math.pi * f_hz * t[1000:])])
    (a, b), *_ = np.linalg.lstsq(basis, y, rcond=None)
    measured = -math.degrees(math.atan2(b, a)) % 360.0
    assert f.phase_lag_deg(f_hz) == pytest.approx(measured, abs=1e-6)
    assert f.delay_s(f_hz) == pytest.approx(measured / 360.0 / f_hz, rel=1e-6)


def test_reset_starts_in_steady_state():
    f = RateFilter()
    f.reset((0.5, -0.2, 1.0))
    for _ in range(3):
        assert f.step(0.5, -0.2, 1.0) == pytest.approx((0.5, -0.2, 1.0), abs=1e-12)


def test_bad_cutoff_is_refused():
    with pytest.raises(ValueError):
        RateFilter(cutoff_hz=60.0, fs_hz=100.0)


def test_a_warm_design_from_the_cache_is_scipys_bit_for_bit(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    b, a = signal.butter(2, 30.0, fs=100.0)
    zi = signal.lfilter_zi(b, a)
    cold = RateFilter(30.0, 100.0)
    assert len(list(tmp_path.glob("design_butter2_*.npz"))) == 1

    def refuse(*_args, **_kwargs):
        raise AssertionError("scipy.signal was called on a warm cache")

    monkeypatch.setattr(signal, "butter", refuse)
    warm = RateFilter(30.0, 100.0)
    for got in (cold, warm):
        assert got.b.tobytes() == b.tobytes() and got.a.tobytes() == a.tobytes()
        assert got._zi.tobytes() == zi.tobytes()
    with pytest.raises(AssertionError, match="warm cache"):
        RateFilter(20.0, 100.0)                  # another cut-off is a miss: designed afresh
