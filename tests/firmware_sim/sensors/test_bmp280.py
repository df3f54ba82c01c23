"""BMP280: the barometric formula, relative altitude from the arming pressure, error sizing."""

from dataclasses import replace

import numpy as np
import pytest

from firmware_sim.sensors.bmp280 import Bmp280, Bmp280Config, altitude_m, isa_pressure_pa


def test_isa_pressure_matches_standard_atmosphere_values():
    # ICAO standard atmosphere: 89 874.6 Pa at 1000 m, 101 325 Pa at 0 m.
    assert isa_pressure_pa(0.0) == pytest.approx(101325.0)
    assert isa_pressure_pa(1000.0) == pytest.approx(89874.6, rel=2e-4)


def test_altitude_inverts_pressure_relative_to_any_reference():
    ref = isa_pressure_pa(30.0)
    for h in (-5.0, 0.0, 2.5, 40.0):
        assert altitude_m(isa_pressure_pa(30.0 + h), ref) == pytest.approx(h, abs=1e-6)


def test_noise_free_reading_gives_height_above_the_reference(make_truth):
    cfg = Bmp280Config(noise_m=0.0, drift_m=0.0)
    baro = Bmp280(cfg, np.random.default_rng(0))
    ref = baro.sample(make_truth(pos=(0, 0, 0))).pressure_pa
    up = baro.sample(make_truth(t_us=40_000, pos=(0, 0, -2.0))).pressure_pa
    assert up < ref                                           # higher = lower pressure
    assert altitude_m(up, ref) == pytest.approx(2.0, abs=0.02)  # 0.16 Pa LSB = 1.3 cm
    assert baro.period_us == 40_000


def test_relative_altitude_error_is_about_1_m_at_95_percent(make_truth):
    errs = []
    for seed in range(30):
        baro = Bmp280(Bmp280Config(), np.random.default_rng(seed))
        # The reference is the mean of the 2 s before arming, as OriginCollector takes it.
        ref = np.mean([baro.sample(make_truth(t_us=k * 40_000)).pressure_pa for k in range(50)])
        errs += [altitude_m(baro.sample(make_truth(t_us=k * 2_000_000)).pressure_pa, ref)
                 for k in range(1, 61)]
    assert np.quantile(np.abs(errs), 0.95) == pytest.approx(1.0, abs=0.2)


def test_drift_is_slow_white_noise_is_not(make_truth):
    baro = Bmp280(replace(Bmp280Config(), noise_m=0.0), np.random.default_rng(4))
    ref = isa_pressure_pa(30.0)
    alts = [altitude_m(baro.sample(make_truth(t_us=k * 40_000)).pressure_pa, ref)
            for k in range(250)]
    # 10 s of drift alone (sigma 0.2 m, tau 120 s) moves only a few centimetres per sample.
    assert np.max(np.abs(np.diff(alts))) < 0.05
