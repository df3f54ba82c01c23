"""Truth trajectories: derivatives, attitude, and the ellipse being the one the pilot flies."""

import math

import numpy as np
import pytest

from groundstation.teleop.pilot import kth_ellipse
from protocol.frames import rot_body_to_ned
from tools.trajectories import HoverTrajectory, TrackTrajectory

G = 9.80665


@pytest.fixture(params=["hover", "ellipse"])
def trajectory(request):
    if request.param == "hover":
        return HoverTrajectory(np.random.default_rng(3))
    return TrackTrajectory()


def test_velocity_and_acceleration_are_the_derivatives(trajectory):
    h = 1e-5
    for t in np.linspace(0.1, 80.0, 97):
        p0, v0, a0 = trajectory.pva(t - h)
        p1, v1, a1 = trajectory.pva(t + h)
        _, v, a = trajectory.pva(t)
        assert (p1 - p0) / (2 * h) == pytest.approx(v, abs=1e-6)
        assert (v1 - v0) / (2 * h) == pytest.approx(a, abs=1e-5)


def test_truth_is_a_consistent_multirotor_state(trajectory):
    for t_us in range(0, 80_000_001, 3_700_000):
        tr = trajectory.truth(t_us)
        rot = rot_body_to_ned(*tr.euler_rad)
        # Specific force back in NED plus gravity is the acceleration, and it lies along body z.
        assert rot @ tr.specific_force_frd_m_s2 + [0, 0, G] == pytest.approx(tr.accel_ned_m_s2)
        assert tr.specific_force_frd_m_s2[:2] == pytest.approx([0, 0], abs=1e-9)
        assert rot @ tr.vel_frd_m_s == pytest.approx(tr.vel_ned_m_s)
    assert trajectory.truth(1_000_000).on_ground and not trajectory.truth(6_000_000).on_ground


def test_rates_integrate_to_the_attitude_change(trajectory):
    # Over 10 ms the rotation R(t)^T R(t + dt) is exp([w]x dt) to second order.
    for t_us in (12_000_000, 25_000_000, 47_000_000):
        tr0, tr1 = trajectory.truth(t_us), trajectory.truth(t_us + 10_000)
        d = rot_body_to_ned(*tr0.euler_rad).T @ rot_body_to_ned(*tr1.euler_rad)
        w = np.array([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]) / 2 / 0.01
        assert w == pytest.approx((tr0.rates_frd_rad_s + tr1.rates_frd_rad_s) / 2, abs=1e-4)


def test_the_ellipse_is_the_pilots_20_by_10_m_at_2_m_s_heading_held():
    e = TrackTrajectory()
    track = kth_ellipse()
    hover = np.array([0.0, 0.0, -2.0])
    for tau in np.arange(0.0, track.duration_s() + 5.0, 0.37):
        flown = track.sample(tau)
        pos, vel, _ = e.pva(e.start_s + tau)
        assert pos == pytest.approx(hover + flown.pos_ned_m, abs=3e-3)
        assert vel == pytest.approx(flown.vel_ned_m_s, abs=0.02)
    ts = np.arange(e.start_s + 5.0, e.start_s + 45.0, 0.05)
    pts = np.array([e.pva(t)[0] for t in ts])
    assert np.ptp(pts[:, 0]) == pytest.approx(20.0, abs=0.01)
    assert np.ptp(pts[:, 1]) == pytest.approx(10.0, abs=0.01)
    for t in ts[::37]:
        tr = e.truth(round(t * 1e6))
        assert np.linalg.norm(tr.vel_ned_m_s) == pytest.approx(2.0, abs=2e-3)
        assert tr.euler_rad[2] == pytest.approx(0.0, abs=1e-12)
    # Centripetal acceleration at the sharp ends: v^2 / (b^2 / a) = 4 / 2.5 m/s^2.
    assert max(np.linalg.norm(e.pva(t)[2]) for t in ts) == pytest.approx(1.6, abs=0.01)


def test_the_ellipses_attitude_never_jumps():
    # The flown reference steps its acceleration where braking starts and ends; the truth must
    # still turn smoothly, or the gyro would see spikes: over every 10 ms of the flight the
    # rates integrate to the attitude change (the looser bound: the braking's quick pitch).
    e = TrackTrajectory()
    for t_us in range(10_000_000, 66_000_000, 10_000):
        tr0, tr1 = e.truth(t_us), e.truth(t_us + 10_000)
        d = rot_body_to_ned(*tr0.euler_rad).T @ rot_body_to_ned(*tr1.euler_rad)
        w = np.array([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]) / 2 / 0.01
        assert w == pytest.approx((tr0.rates_frd_rad_s + tr1.rates_frd_rad_s) / 2, abs=3e-3)


def test_hover_motion_is_small_and_seeded():
    a = HoverTrajectory(np.random.default_rng(8))
    b = HoverTrajectory(np.random.default_rng(8))
    c = HoverTrajectory(np.random.default_rng(9))
    ts = np.arange(10.0, 130.0, 0.5)
    pa = np.array([a.pva(t)[0] for t in ts])
    assert np.abs(pa[:, :2]).max() < 2.0 and np.abs(pa[:, 2] + 2.0).max() < 1.0
    assert pa == pytest.approx(np.array([b.pva(t)[0] for t in ts]))
    assert not np.allclose(pa, [c.pva(t)[0] for t in ts])
    assert math.degrees(a.truth(50_000_000).euler_rad[2]) == pytest.approx(30.0)
