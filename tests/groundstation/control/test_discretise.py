"""The ground station's ZOH discretisation: exact for a held input, as its designs assume."""

import numpy as np
from scipy.linalg import expm

from groundstation.control.discretise import zoh
from groundstation.control.linearise import hover_model
from protocol.preset import load_preset


def test_a_double_integrator_moves_as_a_held_acceleration_moves_it():
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    ad, bd = zoh(a, b, 0.1)
    np.testing.assert_allclose(ad, [[1.0, 0.1], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(bd, [[0.005], [0.1]], atol=1e-15)  # T^2/2, not T^2


def test_it_is_the_block_exponential_of_the_continuous_model():
    model = hover_model(load_preset("kth"))
    n, m = model.B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = model.A, model.B
    e = expm(block * 0.01)
    ad, bd = zoh(model.A, model.B, 0.01)
    np.testing.assert_allclose(ad, e[:n, :n], atol=1e-12)
    np.testing.assert_allclose(bd, e[:n, n:], atol=1e-12)

