"""What the drone's estimator must achieve, measured offline on 120 s runs.

Velocity RMSE < 0.1 m/s per axis without drift, z RMSE < 0.3 m, horizontal position better than
raw GNSS, on a seeded hover and on the ellipse the pilot flies; the thesis's filter side by side
on the same sensor streams.  "No drift" is checked as
last-20-s RMSE <= first-20-s RMSE + 0.01 m/s: for a stationary error the strict inequality is a
coin toss, while the thesis filter's drift is tenfold that margin.
"""

import numpy as np
import pytest

from firmware_sim.estimation import NavConfig, Navigator
from firmware_sim.estimation.kf_designs import thesis_design, zoh_design
from tools.offline_eval import replay_tick, run_filter, simulate_sensors, trajectory_for
from tools.trajectories import TrackTrajectory

SEED = 1


@pytest.fixture(scope="module", params=["hover", "ellipse"])
def results(request):
    log = simulate_sensors(trajectory_for(request.param, SEED), 120.0, SEED)
    return run_filter(log, zoh_design()), run_filter(log, thesis_design())


def test_zoh_velocity_rmse_is_below_0_1_m_s_per_axis_without_drift(results):
    ours, _ = results
    assert max(ours.vel_rmse_m_s) < 0.1
    for first, last in zip(ours.vel_rmse_first20, ours.vel_rmse_last20, strict=True):
        assert last <= first + 0.01


def test_zoh_altitude_rmse_is_below_0_3_m(results):
    assert results[0].pos_rmse_m[2] < 0.3


def test_zoh_horizontal_position_beats_raw_gnss(results):
    ours, _ = results
    assert ours.horiz_rmse_m < ours.raw_gnss_horiz_rmse_m
    assert ours.stale_fixes == 0


def test_thesis_filter_on_the_same_data_is_several_times_worse_in_velocity(results):
    ours, thesis = results
    for axis in (0, 1):
        assert thesis.vel_rmse_m_s[axis] > 3 * ours.vel_rmse_m_s[axis]
    assert thesis.raw_gnss_horiz_rmse_m == ours.raw_gnss_horiz_rmse_m


def test_on_the_flown_ellipse_the_navigator_reports_the_body_velocity():
    trajectory = TrackTrajectory()
    log = simulate_sensors(trajectory, 30.0, seed=4)
    nav = Navigator(NavConfig(declination_deg=log.declination_deg))
    for t_us, reading, baro, fixes in log.ticks:
        replay_tick(nav, reading, baro, fixes)
        if t_us == log.arm_us:
            nav.arm()
    x = nav.state12()
    truth = trajectory.truth(log.ticks[-1][0])
    assert np.linalg.norm(truth.vel_frd_m_s) == pytest.approx(2.0, abs=1e-3)   # cruising
    assert x[6:9] == pytest.approx(truth.vel_frd_m_s, abs=0.1)
    assert x[11] == pytest.approx(-2.0, abs=0.5)
    assert nav.healthy(log.ticks[-1][0])
