"""PositionKf.translate: moving a running filter is the same as having started it moved, even
for a delayed fix replayed across the move (the replay log moves with it)."""

import numpy as np

from firmware_sim.estimation import PositionKf, zoh_design

SHIFT = np.array([4.0, -3.0, -2.0])
VEL = np.array([0.5, 0.0, -0.2])


def _feed(kf, accel, t0_us):
    for k in range(1, 31):
        kf.predict(accel, t0_us + 10_000 * k)


def test_translate_then_a_delayed_fix_equals_a_filter_started_there():
    moved, ref = PositionKf(zoh_design()), PositionKf(zoh_design())
    moved.start(0)
    ref.start(0, pos_ned_m=SHIFT, vel_ned_m_s=VEL)
    # the reference flies with VEL from the start, so the moved one must move by VEL * t as well
    accel = np.array([0.01, -0.02, 0.0])
    _feed(moved, accel, 0)
    _feed(ref, accel, 0)
    moved.translate(SHIFT + VEL * 0.3, VEL)
    fix_ne = ref.estimate().pos_ned_m[:2] + np.array([0.5, -0.4])
    # a fix taken 150 ms ago: both filters replay the same events from the same (moved) states
    for kf in (moved, ref):
        kf.update_gnss(fix_ne, np.array([0.45, 0.05]), t_fix_us=150_000)
    a, b = moved.estimate(), ref.estimate()
    np.testing.assert_allclose(a.pos_ned_m, b.pos_ned_m, atol=1e-9)
    np.testing.assert_allclose(a.vel_ned_m_s, b.vel_ned_m_s, atol=1e-9)
    np.testing.assert_allclose(a.pos_sigma_m, b.pos_sigma_m, atol=1e-12)
    assert moved.stale_fixes == ref.stale_fixes == 0
