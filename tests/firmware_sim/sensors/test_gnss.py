"""GNSS: geodetic output through pymap3d, NMEA rounding, latency, fix flag, error sizing."""

import math
from dataclasses import replace

import numpy as np
import pymap3d
import pytest

from firmware_sim.sensors.gnss import Gnss, GnssConfig

IDEAL = GnssConfig(horiz_white_m=0.0, horiz_drift_m=0.0, vel_sigma_m_s=0.0, time_to_fix_s=0.0)


def test_fix_converts_back_to_the_true_ned_within_nmea_rounding(make_truth):
    rx = Gnss(IDEAL, np.random.default_rng(0))
    pos = (123.4, -56.7, -8.9)
    r = rx.sample(make_truth(t_us=0, pos=pos))
    ned = pymap3d.geodetic2ned(r.lat_deg, r.lon_deg, r.alt_m, IDEAL.origin_lat_deg,
                               IDEAL.origin_lon_deg, IDEAL.origin_alt_m)
    # ddmm.mmmm: 1e-4 arcmin = 0.185 m of latitude, 0.094 m of longitude at 59.35 N.
    assert abs(ned[0] - pos[0]) <= 0.5 * 0.1853 + 1e-6
    assert abs(ned[1] - pos[1]) <= 0.5 * 0.1853 * math.cos(math.radians(59.35)) + 1e-3
    assert abs(ned[2] - pos[2]) <= 0.05 + 1e-6


def test_speed_and_course_rebuild_the_horizontal_velocity(make_truth):
    rx = Gnss(IDEAL, np.random.default_rng(0))
    r = rx.sample(make_truth(vel=(-1.2, 1.6, 0.3)))
    assert r.speed_m_s == pytest.approx(2.0, abs=0.003)           # 0.01 knot
    assert r.course_deg == pytest.approx(math.degrees(math.atan2(1.6, -1.2)) % 360, abs=0.005)
    assert r.vel_ne_m_s() == pytest.approx([-1.2, 1.6], abs=0.003)


def test_a_fix_describes_t_fix_and_arrives_latency_later(make_truth):
    rx = Gnss(replace(IDEAL, latency_s=0.12), np.random.default_rng(0))
    r = rx.sample(make_truth(t_us=2_000_000))
    assert (r.t_fix_us, r.t_us) == (2_000_000, 2_120_000)
    assert rx.period_us == 100_000


def test_no_fix_before_first_fix_and_during_outages(make_truth):
    cfg = replace(IDEAL, time_to_fix_s=1.0, outages_s=((5.0, 6.0),))
    rx = Gnss(cfg, np.random.default_rng(0))
    fixes = {t: rx.sample(make_truth(t_us=round(t * 1e6))) for t in (0.5, 1.0, 5.5, 6.0)}
    assert [fixes[t].fix for t in (0.5, 1.0, 5.5, 6.0)] == [False, True, False, True]
    assert math.isnan(fixes[0.5].lat_deg) and math.isnan(fixes[5.5].speed_m_s)


def test_position_error_is_3_m_at_95_percent_per_axis(make_truth):
    # Many receivers, each sampled sparsely over its run: close to independent draws.
    errs = []
    for seed in range(40):
        rx = Gnss(GnssConfig(time_to_fix_s=0.0), np.random.default_rng(seed))
        for k in range(60):
            r = rx.sample(make_truth(t_us=k * 3_000_000))
            n, e, _ = pymap3d.geodetic2ned(r.lat_deg, r.lon_deg, r.alt_m, 59.3498, 18.0707, 30.0)
            errs.append((n, e))
    inside = np.mean(np.abs(np.array(errs)) <= 3.0, axis=0)
    assert inside == pytest.approx([0.95, 0.95], abs=0.03)


def test_the_error_is_time_correlated(make_truth):
    def north(r):
        return pymap3d.geodetic2ned(r.lat_deg, r.lon_deg, r.alt_m, 59.3498, 18.0707, 30.0)[0]

    pairs = []
    for seed in range(300):
        rx = Gnss(GnssConfig(time_to_fix_s=0.0), np.random.default_rng(seed))
        pairs.append((north(rx.sample(make_truth(t_us=0))),
                      north(rx.sample(make_truth(t_us=100_000)))))
    a, b = np.array(pairs).T
    # Across receivers: neighbouring fixes share the Gauss-Markov part (1.3 m, tau 60 s) but
    # not the white part (0.8 m), so they correlate by 1.3^2 / (0.8^2 + 1.3^2) = 0.73, and
    # the fix-to-fix step is the white part alone, 0.8 m x sqrt(2).
    assert np.corrcoef(a, b)[0, 1] == pytest.approx(1.3 ** 2 / (0.8 ** 2 + 1.3 ** 2), abs=0.08)
    assert np.std(b - a) == pytest.approx(0.8 * math.sqrt(2), rel=0.12)


def test_velocity_noise_matches_the_datasheet_reading(make_truth):
    rx = Gnss(GnssConfig(time_to_fix_s=0.0), np.random.default_rng(2))
    vel = np.array([rx.sample(make_truth(t_us=k * 100_000, vel=(2.0, 0, 0))).vel_ne_m_s()
                    for k in range(3000)])
    assert np.std(vel, axis=0) == pytest.approx([0.1 / 1.96] * 2, rel=0.1)
    assert np.mean(vel, axis=0) == pytest.approx([2.0, 0.0], abs=0.005)
