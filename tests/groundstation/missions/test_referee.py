"""The rules on the true state: the AE353 pass rule, checkpoint slots, crashes."""

import numpy as np

from groundstation.missions.course import Checkpoint, Gate, Room
from groundstation.missions.referee import CheckpointReferee, CrashRules, CrashWatch, GateReferee

GATE = Gate(np.array([10.0, 0.0, -2.0]), np.array([1.0, 0.0, 0.0]), 1.0)


def _fly(ref, points, dt=0.1):
    out = []
    for i, p in enumerate(points):
        out.append(ref.observe(i * dt, np.array(p, float)))
    return out


def test_crossing_inside_the_radius_counts_at_the_interpolated_time():
    ref = GateReferee((GATE,))
    passes = _fly(ref, [[9.0, 0.5, -2.0], [9.5, 0.5, -2.0], [10.5, 0.5, -2.0]])
    assert passes[2] is not None and ref.finished
    assert passes[2].t_s == np.float64(0.15) or abs(passes[2].t_s - 0.15) < 1e-12
    assert abs(passes[2].miss_m - 0.5) < 1e-12


def test_crossing_outside_the_radius_or_backwards_does_not_count():
    ref = GateReferee((GATE,))
    _fly(ref, [[9.0, 1.5, -2.0], [11.0, 1.5, -2.0], [9.0, 0.0, -2.0]])
    assert not ref.finished and ref.misses == 1
    # the backwards crossing above (11 -> 9) counted nothing; a forward one now does
    assert ref.observe(0.4, np.array([10.2, 0.0, -2.0])) is not None


def test_gates_in_order_and_their_splits():
    g2 = Gate(np.array([20.0, 0.0, -2.0]), np.array([1.0, 0.0, 0.0]), 1.0)
    ref = GateReferee((GATE, g2))
    _fly(ref, [[x, 0.0, -2.0] for x in np.arange(8.0, 23.0, 1.0)], dt=1.0)
    assert [round(s, 6) for s in ref.splits_s()] == [2.0, 10.0]


def test_checkpoint_slot_and_sphere():
    cps = (Checkpoint(np.array([0.0, 0.0, -2.0]), 0.08, 7.0),
           Checkpoint(np.array([0.0, 2.5, -2.0]), 0.08, 7.0))
    ref = CheckpointReferee(cps)
    assert not ref.observe(1.0, np.array([0.0, 0.0, -1.9]))        # 0.1 m: outside
    assert ref.observe(2.0, np.array([0.0, 0.05, -1.95]))
    assert not ref.observe(9.1, np.array([0.0, 1.0, -2.0]))
    assert ref.late == 1 and ref.splits_s() == [2.0]


def test_crash_watch():
    room = Room((-5.0, -5.0, -5.0), (5.0, 5.0, 0.0))
    x = np.zeros(12)
    watch = CrashWatch(CrashRules(room, max_tilt_deg=60.0))
    x[11] = -1.0
    assert not watch.observe(x, 0, 0.0)
    x[0] = np.radians(61.0)
    assert watch.observe(x, 0, 0.0) and watch.reason == "tilt"
    watch = CrashWatch(CrashRules(room))
    x[0], x[9] = 0.0, 6.0
    assert watch.observe(x, 0, 0.0) and watch.reason == "room"
    # the ground: a touchdown after take-off; a soft one is fine where the rules allow it
    soft = CrashWatch(CrashRules(room, ground_speed_m_s=1.0))
    hard = CrashWatch(CrashRules(room))
    x[9] = 0.0
    for w in (soft, hard):
        w.observe(x, 0, 0.0)       # 1 m up: airborne
    x[11] = 0.0
    assert not soft.observe(x, 1, 0.4)
    assert hard.observe(x, 1, 0.4) and hard.reason == "ground"
    x[11] = np.nan
    fresh = CrashWatch(CrashRules(None))
    assert fresh.observe(x, 0, 0.0) and fresh.reason == "diverged"
