"""Minimum-snap trajectories: through the waypoints, continuous up to jerk, timed to the
limits; the rest-to-rest leg's peaks against its closed-form profile."""

import numpy as np
import pytest

from groundstation.missions.planner import Limits, RestToRest, min_snap, plan_through

PTS = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, -2.0], [15.0, 8.0, -3.0], [5.0, 12.0, -2.0]])


def test_passes_the_waypoints_at_rest_at_both_ends():
    traj = min_snap(PTS, [3.0, 2.5, 3.5])
    t = np.concatenate([[0.0], np.cumsum(traj.times_s)])
    for ti, p in zip(t, PTS, strict=True):
        np.testing.assert_allclose(traj.derivatives(ti)[0], p, atol=1e-9)
    for end in (0.0, traj.duration_s - 1e-9):
        np.testing.assert_allclose(traj.derivatives(end)[1:4], 0.0, atol=1e-6)


def test_continuous_up_to_jerk_at_the_inner_waypoints():
    traj = min_snap(PTS, [3.0, 2.5, 3.5])
    for t in np.cumsum(traj.times_s)[:-1]:
        before, after = traj.derivatives(t - 1e-7), traj.derivatives(t + 1e-7)
        np.testing.assert_allclose(before[:4], after[:4], atol=1e-4)


def test_single_segment_is_the_textbook_polynomial():
    # 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7: the rest-to-rest minimum-snap shape
    traj = min_snap([[0, 0, 0], [1, 0, 0]], [1.0])
    np.testing.assert_allclose(traj.coeffs[0, 0], [0, 0, 0, 0, 35, -84, 70, -20], atol=1e-9)


def test_timing_meets_the_limits_and_binds_one():
    lim = Limits(6.0, 5.0, 20.0)
    traj = plan_through(PTS, lim)
    peaks = traj.peaks(200).max(axis=0)
    assert peaks[0] <= 6.0 * 1.01 and peaks[1] <= 5.0 * 1.01 and peaks[2] <= 20.0 * 1.01
    assert max(peaks[0] / 6.0, peaks[1] / 5.0, peaks[2] / 20.0) > 0.97
    assert plan_through(PTS, Limits(12.0, 10.0, 40.0)).duration_s < traj.duration_s


@pytest.mark.parametrize("dist", [1.0, 5.0])
def test_rest_to_rest_peaks_match_its_closed_form(dist):
    lim = Limits(2.0, 3.0, 10.0)
    leg = RestToRest([0, 0, 0], [dist, 0, 0], lim)
    peaks = leg.poly.peaks(2000)[0]
    assert max(peaks[0] / 2.0, peaks[1] / 3.0, peaks[2] / 10.0) == pytest.approx(1.0, rel=2e-3)
