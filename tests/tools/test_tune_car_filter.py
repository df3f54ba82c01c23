"""The figures the follow mode is judged by, on seeded 30 m/s drives (see the tool's docstring)."""

from dataclasses import replace

import pytest

from groundstation.follow.complementary import CarComplementaryFilter, CfGains
from groundstation.follow.ekf import CarEkf
from protocol.cli import run_cli
from tools import tune_car_filter as tune
from tools.car_sensors import SensorModel

SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def cases():
    return [tune.make_case(seed) for seed in SEEDS]


@pytest.fixture(scope="module")
def cf_runs(cases):
    return [tune.run_filter(CarComplementaryFilter(origin=c.origin), c) for c in cases]


def test_the_filter_beats_raw_gnss_and_steps_smoothly(cases, cf_runs):
    for case, est in zip(cases, cf_runs, strict=True):
        f = tune.figures(case, est)
        assert f.fused_rmse_m <= 0.75 * f.raw_rmse_m
        assert f.jitter_p99_m < 0.05
        assert abs(f.bias_error_deg_s) < 0.05
        assert f.heading_rmse_deg < 0.2
        assert case.truth.speed_m_s.max() == pytest.approx(30.0)


def test_the_ekf_on_the_same_drives(cases):
    for case in cases[:2]:
        f = tune.figures(case, tune.run_filter(CarEkf(origin=case.origin), case))
        assert f.fused_rmse_m <= 0.75 * f.raw_rmse_m
        assert abs(f.bias_error_deg_s) < 0.05


@pytest.mark.parametrize("drone", [tune.IdealDrone, tune.LaggedDrone])
def test_following_keeps_the_standoff_and_the_car_in_frame(cases, cf_runs, drone):
    for case, est in zip(cases[:2], cf_runs[:2], strict=True):
        f = tune.follow_figures(case, est, drone)
        assert f.dist_err_rms_m < 1.0 and f.dist_err_max_m < 3.0
        assert f.point_err_rms_deg < 3.0
        # what pointing asks of the gimbal stays within its rates (25 and 75 deg/s)
        assert f.pitch_rate_max_deg_s < 25.0 and f.yaw_rate_max_deg_s < 75.0
        assert f.gimbal_rate_limited < 0.01


def test_raw_figures_measure_what_they_say():
    perfect = SensorModel(gnss_white_m=0.0, gnss_drift_m=0.0, gnss_velocity_m_s=0.0,
                          gnss_latency_s=0.1)
    case = tune.make_case(4, perfect, duration_s=40.0)
    raw, held = tune._fix_errors(case, 10.0)
    assert raw.max() < 1e-6                      # a perfect fix, at the instant it describes
    # held, it is 0.1 to 0.2 s old: the speed times that, on average
    speed = case.truth.speed_m_s[case.truth.t_s >= 10.0]
    assert tune.rms(held) == pytest.approx(tune.rms(speed * 0.15), rel=0.1)


def test_choose_takes_the_smoothest_heading_among_near_best_rows():
    def figs(fused, jitter, heading):
        return [tune.FilterFigures(fused, 1.0, 1.5, jitter, heading, 0.0)]

    g = CfGains()
    rows = [(replace(g, alpha_position=0.9), figs(0.50, 0.10, 0.01)),   # too jittery
            (replace(g, alpha_position=0.98), figs(0.600, 0.03, 0.06)),
            (replace(g, alpha_position=0.99), figs(0.604, 0.02, 0.04)),
            (replace(g, alpha_position=0.995), figs(0.700, 0.01, 0.01))]
    assert tune.choose(rows)[0].alpha_position == 0.99


def test_command_line_refuses_bad_arguments(capsys):
    assert run_cli("tune_car_filter", lambda: tune._main(["--seeds", "-1"])) == 2
    assert capsys.readouterr().err.count("\n") == 1
