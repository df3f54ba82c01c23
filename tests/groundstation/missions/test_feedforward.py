"""Body-rate and torque feed-forward: the same attitude and thrust as flat_reference, and the
rates and torques its attitude actually turns with."""

import math

import numpy as np
import pytest

from groundstation.control.reference import flat_reference
from groundstation.missions.feedforward import snap_reference
from groundstation.missions.planner import Limits, plan_through
from protocol.frames import euler_rates
from protocol.preset import load_preset

PTS = np.array([[0.0, 0.0, 0.0], [10.0, 3.0, -2.0], [14.0, 12.0, -3.0], [4.0, 14.0, -1.0]])


@pytest.mark.parametrize("preset", ["ae353", "leuven"])
def test_attitude_and_thrust_are_flat_references(preset):
    params = load_preset(preset)
    traj = plan_through(PTS, Limits(8.0, 8.0, 30.0))
    for t in np.linspace(0.0, traj.duration_s, 40):
        point = traj.sample(t)
        a, b = flat_reference(params, point), snap_reference(params, point)
        np.testing.assert_allclose(b.x[[0, 1, 2, 6, 7, 8, 9, 10, 11]],
                                   a.x[[0, 1, 2, 6, 7, 8, 9, 10, 11]], atol=1e-9)
        assert b.u[0] == pytest.approx(a.u[0], abs=1e-9)


def test_rates_turn_the_attitude_as_the_reference_does_and_hold_the_heading():
    params = load_preset("ae353")
    traj = plan_through(PTS, Limits(10.0, 12.0, 50.0))
    h = 1e-4
    for t in np.linspace(0.5, traj.duration_s - 0.5, 25):
        r0 = snap_reference(params, traj.sample(t))
        r1 = snap_reference(params, traj.sample(t + h))
        roll, pitch = r0.x[0], r0.x[1]
        de = euler_rates(roll, pitch, *r0.x[3:6])
        np.testing.assert_allclose(de[:2], (r1.x[:2] - r0.x[:2]) / h, atol=2e-3)
        assert abs(de[2]) < 1e-9                      # yaw held
        # torque feed-forward: Euler's equations, I w' + w x I w
        ixx, iyy, izz = params.inertia_kg_m2
        p, q, r = r0.x[3:6]
        dp, dq = (r1.x[3] - r0.x[3]) / h, (r1.x[4] - r0.x[4]) / h
        # (the feed-forward differences the rates over 1 ms: a few µN m of difference)
        assert r0.u[1] == pytest.approx(ixx * dp + (izz - iyy) * q * r, abs=1e-5, rel=0.05)
        assert r0.u[2] == pytest.approx(iyy * dq + (ixx - izz) * p * r, abs=1e-5, rel=0.05)
        assert math.isfinite(r0.u[3])
