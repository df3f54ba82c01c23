"""The Linköping complementary filter: its equations, bias, scale, latency, and bad input."""

import math
from dataclasses import replace

import pytest

from groundstation.follow.complementary import CarComplementaryFilter, CfGains
from groundstation.follow.geodesy import GeodeticOrigin
from groundstation.follow.measurements import ChassisMotion, GnssFix, WheelSpeeds
from protocol.errors import ConfigError
from tests.groundstation.follow.helpers import PERFECT, fused_errors
from tools.car_sensors import SensorModel
from tools.tune_car_filter import make_case, rms, run_filter

ORIGIN = GeodeticOrigin(55.8712, 12.864, 38.0)


def cf(case, gains=None, latency_s=None, **kw):
    gains = gains or CfGains()
    latency = case.sensors.gnss_latency_s if latency_s is None else latency_s
    return CarComplementaryFilter(gains, gnss_latency_s=latency, origin=case.origin, **kw)


def fix_at(t_us, north, east, heading_deg=None, speed=None):
    lat, lon, alt = ORIGIN.to_geodetic(north, east, 0.0)
    return GnssFix(t_us, lat, lon, alt, speed,
                   None if heading_deg is None else math.radians(heading_deg), 10)


def inputs(t_us, yaw_rate, speed):
    return [ChassisMotion(t_us, yaw_rate, 0.0, 0.0, 0),
            WheelSpeeds(t_us, speed, speed, speed, speed)]


def test_perfect_sensors_track_the_drive_to_centimetres():
    case = make_case(4, PERFECT)
    err, _ = fused_errors(case, cf(case))
    assert err.max() < 0.02


def test_bias_and_wheel_scale_are_learned_from_the_fixes():
    sensors = replace(PERFECT, yaw_rate_bias_rad_s=math.radians(3.75), wheel_scale_error=0.03)
    case = make_case(5, sensors)
    err, est = fused_errors(case, cf(case))
    assert math.degrees(est[-1].yaw_rate_bias_rad_s) == pytest.approx(3.75, abs=0.01)
    truth = case.truth
    assert est[-1].speed_m_s == pytest.approx(truth.speed_m_s[-1], rel=2e-3)
    assert est[-1].yaw_rate_rad_s == pytest.approx(truth.yaw_rate_rad_s[-1], abs=2e-4)
    assert rms(err) < 0.1


def test_without_bias_estimation_dead_reckoning_drifts_off():
    sensors = SensorModel(yaw_rate_bias_rad_s=math.radians(3.75))
    case = make_case(6, sensors)
    with_bias, _ = fused_errors(case, cf(case))
    no_bias, _ = fused_errors(case, cf(case, replace(CfGains(), bias_gain_1_s=0.0,
                                                     standstill_bias_gain_1_s=0.0)))
    assert rms(no_bias) > 3 * rms(with_bias)
    assert rms(with_bias) < 0.8


def test_standstill_reads_the_bias_and_holds_the_heading():
    filt = CarComplementaryFilter(origin=ORIGIN, gnss_latency_s=0.0)
    filt.update(fix_at(0, 5.0, 5.0, 90.0, 0.0))
    bias = math.radians(2.0)
    for k in range(1, 301):                          # 3 s at rest with a biased yaw rate
        for m in inputs(k * 10_000, bias, 0.0):
            filt.update(m)
    est = filt.estimate(3_000_000)
    assert est.yaw_rate_bias_rad_s == pytest.approx(bias * (1 - math.exp(-2.99)), rel=0.02)
    assert (est.north_m, est.east_m) == pytest.approx((5.0, 5.0), abs=1e-9)


def test_a_fix_blends_heading_and_position_as_eq_4_8_and_4_12():
    gains = CfGains(alpha_heading=0.9, alpha_position=0.98, bias_gain_1_s=0.02)
    filt = CarComplementaryFilter(gains, origin=ORIGIN, gnss_latency_s=0.0)
    filt.update(fix_at(0, 1.0, 2.0, 359.0, 5.0))           # starts here, course taken
    for m in inputs(10_000, 0.0, 0.0):
        filt.update(m)
    before = filt.estimate(10_000)
    assert math.degrees(before.heading_rad) == pytest.approx(359.0)
    filt.update(fix_at(10_000, 11.0, -3.0, 1.0, 5.0))       # 2 deg to the right, 10 m off
    after = filt.estimate(10_000)
    # across north: 359 deg + 0.1 * 2 deg, not towards 180
    assert math.degrees(after.heading_rad) == pytest.approx(359.2, abs=1e-6)
    assert after.north_m == pytest.approx(0.98 * 1.0 + 0.02 * 11.0, abs=1e-6)
    assert after.east_m == pytest.approx(0.98 * 2.0 + 0.02 * -3.0, abs=1e-6)
    assert after.yaw_rate_bias_rad_s == pytest.approx(-0.02 * math.radians(2.0), rel=1e-6)


def test_between_fixes_the_position_runs_along_the_arc():
    v, r = 12.0, 0.25                                   # a 48 m radius right turn
    filt = CarComplementaryFilter(origin=ORIGIN, gnss_latency_s=0.0)
    for m in inputs(0, r, v):
        filt.update(m)
    filt.update(fix_at(0, 0.0, 0.0, 0.0, v))
    for k in range(1, 501):
        for m in inputs(k * 10_000, r, v):
            filt.update(m)
    est = filt.estimate(5_000_000)
    radius, angle = v / r, r * 5.0                      # closed form: centre at (0, R)
    assert est.north_m == pytest.approx(radius * math.sin(angle), abs=0.01)
    assert est.east_m == pytest.approx(radius * (1 - math.cos(angle)), abs=0.01)
    assert est.heading_rad == pytest.approx(angle, abs=1e-9)
    later = filt.estimate(5_100_000)                    # extrapolated with the held inputs
    assert later.heading_rad == pytest.approx(angle + 0.1 * r, abs=1e-9)


def test_latency_compensation_puts_the_fix_where_the_car_was():
    sensors = replace(PERFECT, gnss_latency_s=0.1)
    case = make_case(2, sensors)
    compensated, _ = fused_errors(case, cf(case))
    ignored, _ = fused_errors(case, cf(case, latency_s=0.0))
    assert compensated.max() < 0.03
    assert rms(ignored) > 1.0                           # ~ speed x 0.1 s behind


def test_chassis_and_wheel_frames_at_different_instants():
    case = make_case(3)
    shifted = [replace(m, t_us=m.t_us + 300) if isinstance(m, WheelSpeeds) else m
               for m in case.measurements]
    shifted.sort(key=lambda m: m.t_us)
    same, _ = fused_errors(case, cf(case))
    apart, _ = fused_errors(replace(case, measurements=shifted), cf(case))
    # a speed sample now steps at once rather than ramping over its 10 ms: 5 ms earlier on
    # average, a few centimetres of dead reckoning that the fixes take out
    assert rms(apart) == pytest.approx(rms(same), abs=0.03)


def test_asking_for_estimates_changes_nothing():
    case = make_case(1)
    quiet, busy = cf(case), cf(case)
    for m in case.measurements[:6000]:
        quiet.update(m)
        busy.update(m)
        busy.estimate(m.t_us + 5_000)
        busy.estimate(m.t_us - 50_000)
    t = case.measurements[5999].t_us
    assert quiet.estimate(t) == busy.estimate(t)


def test_default_origin_is_the_first_usable_fix_and_lat_lon_match_ned():
    case = make_case(1)
    filt = CarComplementaryFilter()
    est = run_filter(filt, case)
    first = next(m for m in case.measurements if isinstance(m, GnssFix))
    assert (filt.origin.lat_deg, filt.origin.lon_deg) == (first.lat_deg, first.lon_deg)
    for e in est[1000::2500]:
        lat, lon, _ = filt.origin.to_geodetic(e.north_m, e.east_m, 0.0)
        assert (e.lat_deg, e.lon_deg) == pytest.approx((lat, lon), abs=1e-8)   # ~1 mm


def test_outages_and_bad_input_are_counted_not_fatal():
    case = make_case(2, SensorModel(gnss_outages_s=((60.0, 62.0),)))
    filt = cf(case)
    assert filt.estimate(0) is None                      # nothing yet
    err, _ = fused_errors(case, filt)
    assert filt.stats["fixes_unusable"] == 20 and rms(err) < 1.0
    filt.update(ChassisMotion(1_000, 0.1, 0.0, 0.0, 0))             # from the past
    filt.update(ChassisMotion(200_000_000, math.nan, 0.0, 0.0, 0))  # NaN
    filt.update(GnssFix(1_000_000, 55.87, 12.86, 38.0, 5.0, 0.0, 9))  # older than history
    filt.update(GnssFix(200_000_000, math.inf, 12.86, None, None, None, 9))
    assert (filt.stats["out_of_order"], filt.stats["inputs_invalid"],
            filt.stats["fixes_too_old"], filt.stats["fixes_unusable"]) == (1, 1, 1, 21)
    with pytest.raises(TypeError):
        filt.update("0x180 00 00")


def test_gains_out_of_range_are_refused():
    with pytest.raises(ConfigError):
        CfGains(alpha_position=1.0)
    with pytest.raises(ConfigError):
        CfGains(bias_gain_1_s=-0.1)
    with pytest.raises(ConfigError):
        CarComplementaryFilter(gnss_latency_s=-0.01)


def test_a_fix_far_off_is_rejected_and_a_run_of_them_restarts():
    filt = CarComplementaryFilter(origin=ORIGIN, gnss_latency_s=0.0)
    filt.update(fix_at(0, 0.0, 0.0, 0.0, 0.0))
    for k in range(1, 40):
        for m in inputs(k * 100_000, 0.0, 0.0):
            filt.update(m)
        filt.update(fix_at(k * 100_000, 0.0, 0.0 if k < 5 else 900.0, 0.0, 0.0))
        if k == 5:
            assert filt.estimate(k * 100_000).east_m == pytest.approx(0.0)   # ignored
    assert filt.stats["fixes_rejected"] == 19 and filt.stats["resets"] == 1
    assert filt.estimate(39 * 100_000).east_m == pytest.approx(900.0, abs=1e-6)
