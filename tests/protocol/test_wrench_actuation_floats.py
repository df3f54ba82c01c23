"""The wrench actuation's scalar code gives the bits of its numpy form.

:meth:`WrenchActuation.realise` runs every cycle of a race in plain floats; its array form
(``realise_array``, numpy's clip, rint and comparisons) is what it must equal, pulses, produced
wrench and saturation alike.  numpy's clip keeps a value equal to a scalar bound but takes an
array bound in its place, which only a signed zero shows: the tests pin both.
"""

import itertools
import math

import numpy as np
import pytest

from protocol.mixer import actuation_for, clamp, clip_like_array_bounds
from protocol.preset import load_preset

SIGNED = (-0.0, 0.0, 5e-324, -5e-324, 1.0, -1.0, 2.0, -2.0, math.inf, -math.inf, math.nan)


def _bits(v: float) -> str:
    return float(v).hex() if not math.isnan(v) else "nan"


def test_clip_like_array_bounds_is_numpys_clip_with_array_bounds():
    for x, lo, hi in itertools.product(SIGNED, SIGNED[:8], SIGNED[:8]):
        if not lo < hi:
            continue
        ref = np.clip(np.full(4, x), np.full(4, lo), np.full(4, hi))[0]
        assert _bits(clip_like_array_bounds(x, lo, hi)) == _bits(ref), (x, lo, hi)


def test_clamp_is_numpys_clip_with_scalar_bounds():
    for x, lo, hi in itertools.product(SIGNED, SIGNED[:8], SIGNED[:8]):
        if not lo < hi:
            continue
        assert _bits(clamp(x, lo, hi)) == _bits(np.clip(np.full(3, x), lo, hi)[0]), (x, lo, hi)


def test_the_two_clips_differ_on_a_negative_zero_at_a_zero_bound():
    # the case that tells them apart: swapping one for the other would change a bit
    assert math.copysign(1.0, clip_like_array_bounds(-0.0, 0.0, 1.0)) == 1.0
    assert math.copysign(1.0, clamp(-0.0, 0.0, 1.0)) == -1.0


def _wrenches(act, rng):
    """Wrenches inside, on and beyond every limit, with signed zeros."""
    top = act._wrench_max
    lo = act._lo
    for _ in range(3000):
        yield rng.uniform(-1.3, 1.3, 4) * top
    for a, b, c, d in itertools.product((-0.0, 0.0, 1.0, -1.0, 1.5), repeat=4):
        yield np.array([a * top[0], b * top[1], c * top[2], d * top[3]])
    yield lo.copy()
    yield top.copy()
    yield np.nextafter(top, np.inf)
    yield np.nextafter(lo, -np.inf)
    # pulses within a few ulps of half-way between two microseconds: where an operation in
    # another order (one ulp off) rounds to the other pulse
    for k in range(0, 1000, 7):
        half = (k + 0.5) / 1000.0
        centre = np.array([half * top[0]] + [(half - 0.5) * 2.0 * t for t in top[1:]])
        for ulps in range(-4, 5):
            yield centre + ulps * np.spacing(centre)


@pytest.mark.parametrize("as_list", [False, True])
def test_realise_gives_the_bits_of_its_array_form(as_list):
    act = actuation_for(load_preset("ae353"))
    rng = np.random.default_rng(11)
    for w in _wrenches(act, rng):
        pwm, produced, saturated = act.realise(w.tolist() if as_list else w)
        ref_pwm, ref_produced, ref_saturated = act.realise_array(w)
        assert pwm == ref_pwm, w
        assert all(type(p) is int for p in pwm)
        assert produced.tobytes() == ref_produced.tobytes(), w
        assert saturated is ref_saturated, w


def test_a_negative_zero_thrust_is_produced_as_the_bound_and_is_not_saturation():
    act = actuation_for(load_preset("ae353"))
    _, produced, saturated = act.realise(np.array([-0.0, 0.0, -0.0, 0.0]))
    assert math.copysign(1.0, produced[0]) == 1.0      # the array bound, 0.0
    assert math.copysign(1.0, produced[2]) == -1.0     # inside its range: kept
    assert saturated is False


def test_a_nan_wrench_takes_the_array_form():
    act = actuation_for(load_preset("ae353"))
    w = np.array([math.nan, 0.0, 0.0, 0.0])
    with np.errstate(invalid="ignore"):
        pwm, produced, saturated = act.realise(w)
        ref = act.realise_array(w)
    assert pwm == ref[0] and saturated is True and math.isnan(produced[0])


def test_command_of_pulses_gives_the_bits_of_its_clamped_form():
    act = actuation_for(load_preset("ae353"))
    lo, hi, span = act.pwm_min_us, act.pwm_max_us, act.pwm_max_us - act.pwm_min_us
    wmax = act._wrench_max.tolist()
    rng = np.random.default_rng(3)
    for pwm in [rng.integers(900, 2100, 4).tolist() for _ in range(500)] + [
            [1000, 1500, 2000, 999], [2001, 1000.5, 1499.999, -0.0]]:
        frac = [(clamp(float(p), lo, hi) - lo) / span for p in pwm]
        want = [frac[0] * wmax[0]] + [(2.0 * f - 1.0) * w
                                      for f, w in zip(frac[1:], wmax[1:], strict=True)]
        got = act.command_list_from_pwm(pwm)
        assert [v.hex() for v in got] == [float(v).hex() for v in want], pwm
