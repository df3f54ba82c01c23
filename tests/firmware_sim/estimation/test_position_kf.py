"""The position/velocity filter: shapes, integration, delayed fixes, gating, bias estimation."""

import math
from dataclasses import replace

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from firmware_sim.estimation.kf_designs import thesis_design, zoh_design
from firmware_sim.estimation.position_kf import PositionKf, body_velocity_frd

DT_US = 10_000


def test_filterpy_pitfall_a_1d_u_turns_the_state_into_a_matrix():
    # Why every vector we hand filterpy is a column (FIELD-NOTES): the library itself does this.
    kf = KalmanFilter(dim_x=6, dim_z=1, dim_u=3)
    kf.B = np.vstack([np.zeros((3, 3)), np.eye(3)])
    kf.predict(u=np.array([1.0, 0.0, 0.0]))
    assert kf.x.shape == (6, 6)


@pytest.mark.parametrize("design", [thesis_design(), zoh_design()], ids=["thesis", "zoh"])
def test_state_stays_a_column_whatever_shape_the_inputs_have(design):
    kf = PositionKf(design)
    kf.start(0)
    kf.predict([0.1, 0.2, 0.3], DT_US)
    kf.predict(np.array([[0.1], [0.2], [0.3]]), 2 * DT_US)
    kf.update_baro(-0.5)
    kf.update_gnss(np.array([0.1, 0.2, 9.9]), [0.0, 0.1], 2 * DT_US)
    assert kf._x.shape == (design.n_states, 1)
    assert kf.estimate().pos_ned_m.shape == (3,)


def integrate(design, accel, n):
    kf = PositionKf(design)
    kf.start(0)
    for k in range(1, n + 1):
        kf.predict(accel, k * DT_US)
    return kf.estimate()


def test_zoh_integrates_constant_acceleration_exactly():
    a = np.array([0.5, -1.0, 2.0])
    est = integrate(zoh_design(), a, 300)
    t = 300 * DT_US * 1e-6
    assert est.pos_ned_m == pytest.approx(a * t * t / 2, rel=1e-12)
    assert est.vel_ned_m_s == pytest.approx(a * t, rel=1e-12)


def test_thesis_backward_euler_overshoots_position_by_n_plus_1_over_n():
    # KTH eq. 19: p_n = T^2 a n (n + 1) / 2, not (n T)^2 a / 2.
    a = np.array([0.5, -1.0, 2.0])
    n, t = 300, DT_US * 1e-6
    est = integrate(thesis_design(), a, n)
    assert est.pos_ned_m == pytest.approx(a * t * t * n * (n + 1) / 2, rel=1e-12)
    assert est.vel_ned_m_s == pytest.approx(a * n * t, rel=1e-12)


def run_with_fixes(design, delay_us, n_ticks=400):
    """Same IMU, baro and GNSS data; fixes delivered ``delay_us`` after the instant they
    describe (on the IMU tick at or after that)."""
    rng = np.random.default_rng(11)
    accel = rng.normal(0, 0.3, (n_ticks + 1, 3))
    fixes = {k * 100_000: (rng.normal(0, 1.5, 2), rng.normal(0, 0.05, 2))
             for k in range(1, n_ticks // 10)}
    kf = PositionKf(design)
    kf.start(0)
    for k in range(1, n_ticks + 1):
        t = k * DT_US
        kf.predict(accel[k], t)
        if t % 40_000 == 0:
            kf.update_baro(float(accel[k, 2]))
        for t_fix, (pos, vel) in fixes.items():
            if t_fix + delay_us <= t < t_fix + delay_us + DT_US:
                kf.update_gnss(pos, vel, t_fix)
    return kf.estimate()


def test_a_delayed_fix_gives_exactly_the_undelayed_estimate():
    prompt = run_with_fixes(zoh_design(), 0)
    late = run_with_fixes(zoh_design(), 100_000)
    assert late.pos_ned_m == pytest.approx(prompt.pos_ned_m, abs=1e-9)
    assert late.vel_ned_m_s == pytest.approx(prompt.vel_ned_m_s, abs=1e-9)
    assert late.accel_bias_ned_m_s2 == pytest.approx(prompt.accel_bias_ned_m_s2, abs=1e-9)
    assert late.pos_sigma_m == pytest.approx(prompt.pos_sigma_m, abs=1e-12)
    # Without the replay the same late data gives a different answer.
    naive = run_with_fixes(replace(zoh_design(), compensate_latency=False), 100_000)
    assert np.max(np.abs(naive.pos_ned_m - prompt.pos_ned_m)) > 1e-3
    assert np.max(np.abs(naive.vel_sigma_m_s - prompt.vel_sigma_m_s)) > 1e-3


def test_a_fix_older_than_the_history_is_used_late_and_counted():
    kf = PositionKf(zoh_design(), history_s=0.2)
    kf.start(0)
    for k in range(1, 101):
        kf.predict([0, 0, 0], k * DT_US)
    kf.update_gnss([0.0, 0.0], [0.0, 0.0], 500_000)
    assert kf.stale_fixes == 1
    kf.update_gnss([0.0, 0.0], [0.0, 0.0], 950_000)
    assert kf.stale_fixes == 1
    # A fix from before start() (taken while disarmed, delivered after arming) is late too.
    kf.start(2_000_000)
    kf.update_gnss([0.0, 0.0], [0.0, 0.0], 1_950_000)
    assert kf.stale_fixes == 2


def test_a_fix_from_the_start_instant_is_not_stale():
    kf = PositionKf(zoh_design())
    kf.start(0)
    for k in range(1, 11):
        kf.predict([0, 0, 0], k * DT_US)
    kf.update_gnss([1.0, 0.0], [0.0, 0.0], 0)
    assert kf.stale_fixes == 0 and kf.estimate().pos_ned_m[0] > 0.05


def test_an_outlier_is_gated_and_counted_and_does_not_move_the_estimate():
    kf = PositionKf(zoh_design())
    kf.start(0)
    kf.predict([0, 0, 0], DT_US)
    before = kf.estimate()
    assert kf.update_gnss([60.0, 0.0], None, DT_US) is False
    assert kf.update_baro(-40.0) is False
    assert kf.rejected == {"gnss_pos": 1, "gnss_vel": 0, "baro": 1}
    assert kf.estimate().pos_ned_m == pytest.approx(before.pos_ned_m)


def test_bad_call_order_is_refused():
    kf = PositionKf(zoh_design())
    with pytest.raises(RuntimeError):
        kf.predict([0, 0, 0], DT_US)
    kf.start(0)
    kf.predict([0, 0, 0], DT_US)
    with pytest.raises(ValueError):
        kf.predict([0, 0, 0], DT_US)


def test_non_finite_inputs_are_refused_before_they_reach_the_state():
    kf = PositionKf(zoh_design())
    kf.start(0)
    with pytest.raises(ValueError):
        kf.predict([0.0, math.nan, 0.0], DT_US)
    with pytest.raises(ValueError):
        kf.update_gnss([math.nan, math.nan], None, 0)
    with pytest.raises(ValueError):
        kf.update_baro(math.inf)
    assert np.all(np.isfinite(kf._x)) and kf.t_us == 0


def test_healthy_needs_a_recent_fix():
    kf = PositionKf(zoh_design())
    assert not kf.healthy(0)
    kf.start(0)
    assert not kf.healthy(0)
    kf.predict([0, 0, 0], DT_US)
    kf.update_gnss([0, 0], [0, 0], DT_US)
    assert kf.healthy(DT_US)
    assert not kf.healthy(DT_US + 1_100_000)
    kf.predict([0, 0, 0], 2 * DT_US)
    kf.update_gnss([80.0, 0], [0, 0], 2 * DT_US)           # rejected: does not refresh health
    assert kf.last_gnss_t_us == DT_US


def test_bias_states_learn_a_constant_accelerometer_bias():
    bias = np.array([0.1, -0.05, 0.03])
    kf = PositionKf(zoh_design())
    kf.start(0)
    for k in range(1, 9001):                       # 90 s standing still, biased accelerometer
        t = k * DT_US
        kf.predict(bias, t)
        if t % 40_000 == 0:
            kf.update_baro(0.0)
        if t % 100_000 == 0:
            kf.update_gnss([0.0, 0.0], [0.0, 0.0], t)
    est = kf.estimate()
    assert est.accel_bias_ned_m_s2 == pytest.approx(bias, abs=0.01)
    assert np.abs(est.vel_ned_m_s).max() < 0.01


def test_body_velocity_uses_the_current_attitude():
    # Facing east, moving north: the motion is to the vehicle's left (FRD -y).
    assert body_velocity_frd((0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0)) == pytest.approx(
        [0.0, -1.0, 0.0])
