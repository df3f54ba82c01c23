"""The rigid-body predictor: its derivative is the plant's (wrench mode, NED velocity), and
with the mocap gain it tracks a fast turn the hover model cannot."""

import numpy as np
import pytest

from firmware_sim.plant import dynamics
from firmware_sim.plant.plant import Plant
from groundstation.missions.controllers import make_observer
from groundstation.missions.feedforward import snap_reference
from groundstation.missions.observer_nl import NonlinearPredictionObserver
from groundstation.missions.planner import FlatSnapPoint
from groundstation.sim.measurement_feed import MarkerSensor
from protocol.frames import rot_body_to_ned
from protocol.preset import load_preset


def test_derivative_is_the_plants_in_ned_velocity():
    params = load_preset("leuven")
    plant = Plant(params, state12=np.zeros(12), hovering=True, on_ground=False)
    rng = np.random.default_rng(3)
    obs = make_observer(params, "outputs", None)
    assert isinstance(obs, NonlinearPredictionObserver)
    for _ in range(20):
        x = np.zeros(16)
        x[:12] = rng.normal(size=12) * [0.3, 0.3, 1, 1, 1, 1, 3, 3, 3, 5, 5, 5]
        wrench = np.array([6.0, 0.05, -0.03, 0.01])
        # the plant in wrench mode takes the wrench as its actuator state
        prm = plant.prm.copy()
        prm[dynamics.P_WRENCH_MODE] = 1.0
        prm[dynamics.P_TAU] = 0.0
        x[12:] = wrench
        dx = np.empty(16)
        dynamics.derivative(x, wrench, prm, np.eye(4), np.zeros(4), np.zeros(9), dx)
        rot = rot_body_to_ned(*x[0:3])
        x_ned = x[:12].copy()
        x_ned[6:9] = rot @ x[6:9]
        mine = np.array(obs._derivative(x_ned.tolist(), wrench.tolist()))
        np.testing.assert_allclose(mine[0:6], dx[0:6], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(mine[9:12], dx[9:12], rtol=1e-9, atol=1e-9)
        # d(R v_b)/dt = R (v_b' + w x v_b)
        w = x[3:6]
        a_ned = rot @ (dx[6:9] + np.cross(w, x[6:9]))
        np.testing.assert_allclose(mine[6:9], a_ned, rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("predictor", ["rigid-body", "hover"])
def test_tracks_a_fast_circle_at_constant_heading(predictor):
    # a level circle at 8 m/s (about 30 degrees of tilt), heading held, measured by the
    # AE353 markers; the truth from differential flatness (snap_reference)
    params = load_preset("ae353")
    sensor = MarkerSensor(params, np.random.default_rng(0))
    radius, v = 10.0, 8.0
    omega = v / radius
    x0 = np.zeros(12)
    x0[9:12] = [0.0, 0.0, -2.0]
    obs = make_observer(params, "markers", x0, predictor)
    errs = []
    for k in range(600):
        t = k * 0.01
        th = omega * t
        c, s = np.cos(th), np.sin(th)
        point = FlatSnapPoint(np.array([radius * s, radius * (1 - c), -2.0]),
                              v * np.array([c, s, 0.0]), v * omega * np.array([-s, c, 0.0]), 0.0,
                              v * omega ** 2 * np.array([-c, -s, 0.0]),
                              v * omega ** 3 * np.array([s, -c, 0.0]))
        ref = snap_reference(params, point)
        obs.update(sensor.sample(k * 10_000, ref.x).vector(), ref.u, k * 10_000)
        if k > 300:
            errs.append(obs.state12()[6:9] - ref.x[6:9])
    bias = np.abs(np.mean(errs, axis=0)).max()     # the noise averages out, a bias does not
    if predictor == "rigid-body":
        assert bias < 0.02
    else:  # the hover model's prediction is off in the turn: what the rigid body is for
        assert bias > 0.05
