"""The drone filter's steps are filterpy's KalmanFilter, bit for bit, on the filter's own
matrices (9 states: position, velocity, accelerometer bias) and on random ones."""

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from firmware_sim.estimation import thesis_design, zoh_design
from firmware_sim.estimation.kalman_step import kf_predict, kf_update


def _random_spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


@pytest.mark.parametrize("design", [zoh_design(), thesis_design()], ids=lambda d: d.name)
def test_a_flight_of_steps_equals_filterpy_exactly(design):
    rng = np.random.default_rng(7)
    n = design.n_states
    ref = KalmanFilter(dim_x=n, dim_z=1, dim_u=3)
    ref.x = rng.normal(size=(n, 1))
    ref.P = np.diag(design.p0_diag).astype(float)
    x, p = ref.x.copy(), ref.P.copy()
    eye = np.eye(n)
    h_pos = np.zeros((2, n))
    h_pos[0, 0] = h_pos[1, 1] = 1.0
    h_z = np.zeros((1, n))
    h_z[0, 2] = 1.0
    r_pos, r_z = np.eye(2) * 2.3, np.array([[0.26]])
    for k in range(400):
        f, b, q = design.discrete(rng.choice([0.009, 0.01, 0.011]))
        u = rng.normal(0.0, 0.3, (3, 1))
        ref.predict(u=u, B=b, F=f, Q=q)
        x, p = kf_predict(x, p, f, b, u, q)
        if k % 4 == 0:
            z = rng.normal(size=(1, 1))
            ref.update(z, R=r_z, H=h_z)
            x, p = kf_update(x, p, z, r_z, h_z, eye)
        if k % 10 == 3:
            z = rng.normal(size=(2, 1))
            ref.update(z, R=r_pos, H=h_pos)
            x, p = kf_update(x, p, z, r_pos, h_pos, eye)
        assert np.array_equal(x, ref.x) and np.array_equal(p, ref.P), k


def test_random_dense_matrices_equal_filterpy_exactly():
    rng = np.random.default_rng(11)
    for n, m, k in ((4, 2, 1), (6, 3, 2), (9, 3, 3)):
        ref = KalmanFilter(dim_x=n, dim_z=k, dim_u=m)
        ref.x = rng.normal(size=(n, 1))
        ref.P = _random_spd(rng, n)
        x, p = ref.x.copy(), ref.P.copy()
        for _ in range(50):
            f, b = rng.normal(size=(n, n)) * 0.3 + np.eye(n), rng.normal(size=(n, m))
            q, u = _random_spd(rng, n) * 1e-3, rng.normal(size=(m, 1))
            h, r, z = rng.normal(size=(k, n)), _random_spd(rng, k), rng.normal(size=(k, 1))
            ref.predict(u=u, B=b, F=f, Q=q)
            ref.update(z, R=r, H=h)
            x, p = kf_predict(x, p, f, b, u, q)
            x, p = kf_update(x, p, z, r, h, np.eye(n))
            assert np.array_equal(x, ref.x) and np.array_equal(p, ref.P)


def test_the_steps_leave_their_inputs_untouched():
    """What lets the filter keep earlier states by reference for replaying a delayed fix."""
    rng = np.random.default_rng(3)
    design = zoh_design()
    f, b, q = design.discrete(0.01)
    x, p = rng.normal(size=(9, 1)), np.diag(design.p0_diag).astype(float)
    x0, p0 = x.copy(), p.copy()
    x1, p1 = kf_predict(x, p, f, b, rng.normal(size=(3, 1)), q)
    h = np.zeros((2, 9))
    h[0, 0] = h[1, 1] = 1.0
    kf_update(x1, p1, rng.normal(size=(2, 1)), np.eye(2), h, np.eye(9))
    assert np.array_equal(x, x0) and np.array_equal(p, p0)
    assert x1 is not x and p1 is not p
