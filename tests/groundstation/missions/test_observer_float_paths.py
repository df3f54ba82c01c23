"""The observer's per-cycle code gives the bits of its earlier form.

The forms below are the rigid-body observer's, the marker model's and the marker vector's
before they were rewritten for speed (``@`` rather than ``ndarray.dot``, nested arrays, every
term computed where it is used); the rewritten code must give their very estimates, update
after update, through gaps of several periods and wrapped angle innovations.
"""

import math

import numpy as np
import pytest

from groundstation.missions.controllers import MarkerModel, make_observer
from groundstation.missions.measurements import MarkerMeasurement
from groundstation.sim.measurement_feed import MarkerSensor, OutputSensor
from protocol.frames import rot_body_to_ned, wrap_pi
from protocol.preset import load_preset


def _old_marker_model(markers_frd_m, x):
    roll, pitch, yaw = x[0:3].tolist()
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rot_t = np.array([[cp * cy, cp * sy, -sp],
                      [sr * sp * cy - cr * sy, sr * sp * sy + cr * cy, sr * cp],
                      [cr * sp * cy + sr * sy, cr * sp * sy - sr * cy, cr * cp]])
    return (x[9:12] + markers_frd_m @ rot_t).ravel()


def _old_derivative(obs, x, u):
    roll, pitch, yaw, p, q, r, vn, ve, vd = x[:9]
    fz, tx, ty, tz = u
    ixx, iyy, izz = obs._inertia
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    tp = sp / cp
    a = fz / obs._m
    m = obs._m
    kdx, kdy, kdz = obs._kd
    return [p + (q * sr + r * cr) * tp, q * cr - r * sr, (q * sr + r * cr) / cp,
            (tx + (iyy - izz) * q * r) / ixx, (ty + (izz - ixx) * p * r) / iyy,
            (tz + (ixx - iyy) * p * q) / izz,
            -a * (cr * sp * cy + sr * sy) - kdx * vn / m,
            -a * (cr * sp * sy - sr * cy) - kdy * ve / m,
            obs._g - a * cr * cp - kdz * vd / m, vn, ve, vd]


class OldObserver:
    """The rigid-body observer's update and state12 as they were."""

    def __init__(self, obs, measure):
        self.obs = obs
        self.measure = measure
        self.x = obs._x.copy()
        self.last_us = None

    def update(self, measurement, u_applied, now_us):
        o = self.obs
        if self.last_us is not None:
            steps = max(1, round((now_us - self.last_us) / o._period_us))
            u = [float(v) for v in u_applied]
            x = self.x.tolist()
            dt = o.design.dt_s
            for _ in range(steps):
                mid = _old_derivative(o, x, u)
                half = [x[i] + 0.5 * dt * mid[i] for i in range(12)]
                d = _old_derivative(o, half, u)
                x = [x[i] + dt * d[i] for i in range(12)]
            self.x = np.array(x)
        self.last_us = int(now_us)
        innov = np.asarray(measurement, dtype=float) - self.measure(self.x)
        for row in o._angle_rows:
            innov[row] = wrap_pi(float(innov[row]))
        self.x = self.x + o._gain @ innov

    def state12(self):
        x = self.x.copy()
        x[6:9] = rot_body_to_ned(*x[0:3].tolist()).T @ x[6:9]
        return x


@pytest.mark.parametrize("name, sensors", [("ae353", "markers"), ("leuven", "outputs")])
def test_observer_updates_give_the_bits_of_their_earlier_form(name, sensors):
    params = load_preset(name)
    obs = make_observer(params, sensors, np.zeros(12))
    if sensors == "markers":
        markers = np.array(params.mocap.markers_frd_m, float)
        old = OldObserver(obs, lambda x: _old_marker_model(markers, x))
        sensor = MarkerSensor(params, np.random.default_rng(1))
    else:
        old = OldObserver(obs, obs._measure)
        sensor = OutputSensor(params, np.random.default_rng(1))
    rng = np.random.default_rng(2)
    period_us = obs._period_us
    truth = np.zeros(16)
    t_us = 0
    u = [params.weight_n, 0.0, 0.0, 0.0]
    for i in range(400):
        t_us += period_us * (3 if i % 29 == 0 else 1)      # gaps: several predictions
        truth[:12] += rng.normal(size=12) * 0.02
        truth[2] = math.pi - 1e-3 if i % 50 == 0 else truth[2]   # innovations that wrap
        y = sensor.sample(t_us, truth).vector()
        u = [u[0] + rng.normal() * 0.05] + [v + rng.normal() * 1e-3 for v in u[1:]]
        obs.update(y, u, t_us)
        old.update(y, np.array(u), t_us)
        assert obs.x_hat.tobytes() == old.x.tobytes(), i
        assert obs.state12().tobytes() == old.state12().tobytes(), i


def test_marker_model_gives_the_bits_of_its_nested_array_form():
    markers = load_preset("ae353").mocap.markers_frd_m
    model = MarkerModel(markers)
    rng = np.random.default_rng(4)
    for _ in range(2000):
        x = rng.normal(size=12) * [1, 1, 3, 1, 1, 1, 1, 1, 1, 10, 10, 10]
        assert model(x).tobytes() == _old_marker_model(np.array(markers, float), x).tobytes()


def test_marker_vector_is_the_nested_markers_flattened():
    rng = np.random.default_rng(6)
    markers = tuple(tuple(rng.normal(size=3).tolist()) for _ in range(4))
    m = MarkerMeasurement(0, markers)
    assert m.vector().tobytes() == np.array(markers, dtype=float).ravel().tobytes()
    assert MarkerMeasurement(0, ((1, 2, 3),)).vector().dtype == np.float64
