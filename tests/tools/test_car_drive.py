"""The synthetic car drive: kinematics, bounds, geodesy, sensor errors, truth files."""

import math

import numpy as np
import pymap3d
import pytest

from groundstation.follow.measurements import ChassisMotion, GnssFix, WheelSpeeds
from protocol.cli import run_cli
from protocol.errors import ConfigError
from tools import car_drive, car_sensors
from tools.car_drive import generate_drive, read_truth_csv, write_truth_csv
from tools.car_sensors import SensorModel, car_measurements

DT = 0.01


@pytest.fixture(scope="module")
def drives():
    return {seed: generate_drive(seed) for seed in (1, 2, 3)}


def test_same_seed_same_drive_other_seed_other_drive(drives):
    again = generate_drive(1)
    for name in ("north_m", "east_m", "heading_rad", "speed_m_s", "lat_deg"):
        assert np.array_equal(getattr(again, name), getattr(drives[1], name))
    assert not np.allclose(drives[1].north_m, drives[2].north_m)


def test_positions_heading_and_speed_are_each_others_derivatives(drives):
    for truth in drives.values():
        v, psi = truth.speed_m_s, truth.heading_rad
        # central differences against the mean of the ends: exact to O(dt^2)
        dn = (truth.north_m[2:] - truth.north_m[:-2]) / (2 * DT)
        de = (truth.east_m[2:] - truth.east_m[:-2]) / (2 * DT)
        assert np.abs(dn - v[1:-1] * np.cos(psi[1:-1])).max() < 2e-3
        assert np.abs(de - v[1:-1] * np.sin(psi[1:-1])).max() < 2e-3
        dpsi = np.angle(np.exp(1j * (psi[2:] - psi[:-2]))) / (2 * DT)
        assert np.abs(dpsi - truth.yaw_rate_rad_s[1:-1]).max() < 1e-3
        dv = (v[2:] - v[:-2]) / (2 * DT)
        assert np.abs(dv - truth.accel_lon_m_s2[1:-1]).max() < 2e-3


def test_a_fast_sweeping_drive_within_its_bounds(drives):
    for truth in drives.values():
        assert truth.speed_m_s.max() == pytest.approx(30.0, abs=1e-9)
        assert truth.speed_m_s.min() >= 0.0
        assert np.all(truth.speed_m_s[truth.t_s < car_drive.REST_S] == 0.0)
        assert np.abs(truth.accel_lat_m_s2).max() <= car_drive.A_LAT_MAX_M_S2 + 1e-9
        assert np.abs(truth.accel_lon_m_s2).max() <= car_drive.A_LON_MAX_M_S2 + 1e-6
        assert np.abs(truth.yaw_rate_rad_s).max() <= 1.0
        # hard cornering somewhere, and lateral jerk bounded (continuous yaw rate)
        assert np.abs(truth.accel_lat_m_s2).max() > 3.0
        jerk = np.diff(truth.accel_lat_m_s2) / DT
        assert np.abs(jerk).max() <= car_drive.J_LAT_MAX_M_S3 * 1.01
        assert np.hypot(truth.north_m, truth.east_m).max() < 1500.0
        assert truth.t_s[-1] == pytest.approx(120.0) and truth.t_s.size == 12001


def test_lat_lon_are_the_ned_positions_on_the_lake(drives):
    truth = drives[2]
    n, e, d = pymap3d.geodetic2ned(truth.lat_deg, truth.lon_deg, truth.alt_m,
                                   truth.origin_lat_deg, truth.origin_lon_deg,
                                   truth.origin_alt_m)
    assert np.abs(n - truth.north_m).max() < 1e-3
    assert np.abs(e - truth.east_m).max() < 1e-3
    # the lake follows the ellipsoid: it drops below the tangent plane as r^2 / 2R
    r = np.hypot(truth.north_m, truth.east_m)
    assert np.abs(d - r ** 2 / (2 * 6.37e6)).max() < 1e-4 + 0.02 * d.max()
    assert truth.lat_deg[0] == car_drive.ORIGIN_LAT_DEG


@pytest.mark.parametrize("kwargs", [{"duration_s": 0.0}, {"duration_s": math.nan},
                                    {"max_speed_m_s": 2.0}, {"max_speed_m_s": 500.0}])
def test_impossible_drives_are_refused(kwargs):
    with pytest.raises(ConfigError):
        generate_drive(1, **kwargs)
    with pytest.raises(ConfigError):
        generate_drive(-1)


def test_measurements_are_time_ordered_at_their_rates(drives):
    truth = drives[1]
    ms = car_measurements(truth, 7)
    times = [m.t_us for m in ms]
    assert times == sorted(times)
    fixes = [m for m in ms if isinstance(m, GnssFix)]
    chassis = [m for m in ms if isinstance(m, ChassisMotion)]
    assert len(chassis) == len([m for m in ms if isinstance(m, WheelSpeeds)]) == 12001
    assert len(fixes) == 1200          # the fix of t = 120 s would arrive after the end
    # a fix arrives 20 ms after a 10 Hz epoch
    assert {(f.t_us - 20_000) % 100_000 for f in fixes} == {0}
    assert [c.counter for c in chassis[:18]] == [*range(16), 0, 1]
    assert car_measurements(truth, 7) == ms


def _fix_errors(truth, sensors, seeds):
    errs = []
    for seed in seeds:
        fixes = car_sensors._gnss_fixes(truth, sensors, np.random.default_rng(seed))
        k = np.array([(f.t_us - round(sensors.gnss_latency_s * 1e6)) // 10_000 for f in fixes])
        n, e, _ = pymap3d.geodetic2ned([f.lat_deg for f in fixes], [f.lon_deg for f in fixes],
                                       [f.alt_m for f in fixes], truth.origin_lat_deg,
                                       truth.origin_lon_deg, truth.origin_alt_m)
        errs.append(np.column_stack([n - truth.north_m[k], e - truth.east_m[k]]))
    return errs


def test_gnss_error_is_white_plus_gauss_markov_of_the_stated_sizes(drives):
    sensors = SensorModel(gnss_drift_tau_s=5.0)     # short, so 120 s shows its statistics
    errs = _fix_errors(drives[1], sensors, range(20))
    flat = np.concatenate(errs)
    total = math.hypot(sensors.gnss_white_m, sensors.gnss_drift_m)
    assert flat.std(axis=0) == pytest.approx([total, total], rel=0.08)
    # lag-1 correlation: only the Gauss-Markov part remembers, with phi = exp(-0.1 / tau)
    lag1 = np.mean([np.corrcoef(e[:-1, 0], e[1:, 0])[0, 1] for e in errs])
    expected = sensors.gnss_drift_m ** 2 / total ** 2 * math.exp(-0.1 / 5.0)
    assert lag1 == pytest.approx(expected, abs=0.05)


def test_course_and_speed_from_a_noisy_velocity(drives):
    truth = drives[3]
    fixes = [m for m in car_measurements(truth, 2) if isinstance(m, GnssFix)]
    k = np.array([(f.t_us - 20_000) // 10_000 for f in fixes])
    moving = truth.speed_m_s[k] > 10.0
    course_err = np.angle(np.exp(1j * (np.array([f.heading_rad for f in fixes])
                                      - truth.heading_rad[k])))
    assert np.degrees(np.abs(course_err[moving])).max() < 1.0
    speed_err = np.array([f.speed_m_s for f in fixes]) - truth.speed_m_s[k]
    assert np.abs(speed_err).max() < 0.2 and all(0 <= f.heading_rad < 2 * math.pi for f in fixes)


def test_chassis_carries_the_bias_and_wheels_the_scale(drives):
    truth = drives[1]
    sensors = SensorModel(yaw_rate_bias_rad_s=math.radians(-3.0), wheel_scale_error=0.02)
    ms = car_measurements(truth, 4, sensors)
    yaw = np.array([m.yaw_rate_rad_s for m in ms if isinstance(m, ChassisMotion)])
    assert np.mean(yaw - truth.yaw_rate_rad_s) == pytest.approx(math.radians(-3.0), abs=2e-4)
    lat = np.array([m.accel_lat_m_s2 for m in ms if isinstance(m, ChassisMotion)])
    assert lat == pytest.approx(truth.speed_m_s * truth.yaw_rate_rad_s, abs=0.3)
    wheels = [m for m in ms if isinstance(m, WheelSpeeds)]
    speed = np.array([w.speed_m_s for w in wheels])
    moving = truth.speed_m_s > 1.0
    assert np.mean(speed[moving] / truth.speed_m_s[moving]) == pytest.approx(1.02, abs=1e-3)
    # in a right turn the left (outer) wheels are faster
    right = truth.yaw_rate_rad_s > 0.2
    fl_fr = np.array([w.front_left_m_s - w.front_right_m_s for w in wheels])
    assert np.all(fl_fr[right] > 0.0)
    assert all(w.speed_m_s == 0.0 for w, v in zip(wheels, truth.speed_m_s, strict=True)
               if v == 0.0)


def test_an_outage_sends_zeroed_position_frames(drives):
    ms = car_measurements(drives[1], 1, SensorModel(gnss_outages_s=((30.0, 32.0),)))
    fixes = [m for m in ms if isinstance(m, GnssFix)]
    out = [f for f in fixes if 30.0 <= (f.t_us - 20_000) * 1e-6 < 32.0]
    assert len(out) == 20
    assert all(not f.usable and f.lat_deg == 0.0 and f.speed_m_s is None for f in out)
    assert sum(f.usable for f in fixes) == 1180


def test_sensor_models_that_cannot_work_are_refused():
    with pytest.raises(ConfigError):
        SensorModel(gnss_rate_hz=3.0)
    with pytest.raises(ConfigError):
        SensorModel(gnss_drift_tau_s=0.0)


def test_truth_csv_round_trip(tmp_path, drives):
    path = tmp_path / "truth.csv"
    truth = drives[2]
    write_truth_csv(truth, path)
    back = read_truth_csv(path)
    for name, tol in (("t_s", 1e-9), ("north_m", 1e-4), ("heading_rad", 1e-6),
                      ("lat_deg", 1e-8), ("alt_m", 1e-3), ("yaw_rate_rad_s", 1e-6)):
        assert np.abs(getattr(back, name) - getattr(truth, name)).max() <= tol
    assert back.origin_lat_deg == pytest.approx(truth.origin_lat_deg, abs=1e-9)
    assert path.read_text().splitlines()[0].startswith(
        "t_s,north_m,east_m,heading_rad,speed_m_s,yaw_rate_rad_s,lat_deg,lon_deg,alt_m")
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,north_m\n0,1\n")
    with pytest.raises(ConfigError):
        read_truth_csv(bad)


def test_command_line(tmp_path, capsys):
    path = tmp_path / "d.csv"
    assert run_cli("car_drive", lambda: car_drive._main(
        ["--seed", "3", "--duration", "20", "--truth", str(path)])) == 0
    assert "top speed" in capsys.readouterr().out and path.exists()
    assert run_cli("car_drive", lambda: car_drive._main(["--max-speed", "200"])) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "max speed" in err
