"""A plan's samples and their snap references are computed once and shared, read-only.

Every trial of a batch samples one plan at the same instants; the second sample at an instant
must be the first's very object (so the feed-forward computed for it is reused), hold the
values a fresh computation gives, and refuse to be written (a trial that wrote into it would
change every later trial).
"""

import numpy as np
import pytest

from groundstation.missions import feedforward, planner
from groundstation.missions.feedforward import shared_snap_reference, snap_reference
from groundstation.missions.planner import Limits, plan_through
from protocol.preset import load_preset


@pytest.fixture(scope="module")
def plan():
    pts = np.array([[0.0, 0.0, -1.0], [4.0, 1.0, -2.0], [8.0, -2.0, -1.5], [10.0, 0.0, -1.0]])
    return plan_through(pts, Limits(speed_m_s=6.0, accel_m_s2=8.0, jerk_m_s3=30.0))


def test_a_second_sample_at_an_instant_is_the_first_and_holds_its_values(plan):
    for t_s in np.linspace(-0.5, plan.duration_s + 0.5, 101).tolist():
        point = plan.sample(t_s)
        assert plan.sample(t_s) is point
        d = plan.derivatives(t_s)
        for got, want in zip((point.pos_ned_m, point.vel_ned_m_s, point.acc_ned_m_s2,
                              point.jerk_ned_m_s3, point.snap_ned_m_s4), d, strict=True):
            assert got.tobytes() == want.tobytes()
    assert plan.sample(1.0) is not plan.sample(1.01)


def test_shared_samples_are_read_only(plan):
    point = plan.sample(0.7)
    with pytest.raises(ValueError):
        point.pos_ned_m[0] = 1.0
    ref = shared_snap_reference(load_preset("ae353"), point)
    with pytest.raises(ValueError):
        ref.u[0] = 0.0


def test_the_kept_samples_are_bounded_and_stay_right(plan, monkeypatch):
    monkeypatch.setattr(planner, "MAX_KEPT_SAMPLES", 5)
    times = np.linspace(0.0, plan.duration_s, 23).tolist()
    for t_s in times + times:
        assert plan.sample(t_s).vel_ned_m_s.tobytes() == plan.derivatives(t_s)[1].tobytes()
    assert len(plan._samples) <= 5


def test_a_shared_reference_is_the_snap_reference_of_its_point_and_preset(plan, monkeypatch):
    monkeypatch.setattr(feedforward, "MAX_SHARED_REFERENCES", 7)
    ae353, kth = load_preset("ae353"), load_preset("kth")
    for t_s in np.linspace(0.0, plan.duration_s, 40).tolist():
        point = plan.sample(t_s)
        for params in (ae353, kth):
            ref = shared_snap_reference(params, point)
            want = snap_reference(params, point)
            assert ref.x.tobytes() == want.x.tobytes() and ref.u.tobytes() == want.u.tobytes()
            assert shared_snap_reference(params, point) is ref
    assert len(feedforward._SHARED) <= 7
