"""The discrete designs every flight needs, made without importing python-control or
scipy.signal, are theirs bit for bit: the gain, the Riccati solution and the poles of
``control.dlqr``, and ``scipy.signal.cont2discrete``'s zero-order hold, on every preset's
models (with and without actuator lag and integral action) and on random systems."""

import control
import numpy as np
import pytest
from scipy.signal import cont2discrete

from groundstation.control.discretise import zoh
from groundstation.control.linearise import actuated_model, hover_model
from groundstation.control.lqr import _augment, dlqr
from protocol.preset import load_preset

PRESETS = ("kth", "ae353", "leuven", "wpi", "borgwarner")


def _identical(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _reference_zoh(a, b, dt_s):
    n, m = b.shape
    ad, bd, *_ = cont2discrete((a, b, np.eye(n), np.zeros((n, m))), dt_s, method="zoh")
    return ad, bd


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("actuators", [True, False], ids=["motor-lag", "12-state"])
def test_the_presets_designs_equal_python_controls(preset, actuators):
    params = load_preset(preset)
    model = actuated_model(params) if actuators else hover_model(params)
    dt_s = 1.0 / params.rates.control_hz
    a, b = zoh(model.A, model.B, dt_s)
    ref_a, ref_b = _reference_zoh(model.A, model.B, dt_s)
    assert _identical(a, ref_a) and _identical(b, ref_b)
    q = np.pad(np.diag(np.asarray(params.control.q_diag, float)),
               (0, model.n_actuator_states))
    r = np.diag(np.asarray(params.control.r_diag, float))
    cases = [(a, b, q)]
    cases.append(_augment(a, b, q, np.diag(np.asarray(params.control.q_int_diag, float)), dt_s))
    for a_, b_, q_ in cases:
        ours, theirs = dlqr(a_, b_, q_, r), control.dlqr(a_, b_, q_, r)
        for mine, ref in zip(ours, theirs, strict=True):
            assert _identical(mine, ref)


def test_random_systems_equal_python_controls():
    rng = np.random.default_rng(5)
    for n, m in ((2, 1), (4, 2), (6, 3)):
        a = rng.normal(size=(n, n))
        b = rng.normal(size=(n, m))
        dt_s = float(rng.uniform(0.005, 0.05))
        ad, bd = zoh(a, b, dt_s)
        ref_a, ref_b = _reference_zoh(a, b, dt_s)
        assert _identical(ad, ref_a) and _identical(bd, ref_b)
        q, r = np.diag(rng.uniform(0.1, 10.0, n)), np.diag(rng.uniform(0.1, 10.0, m))
        for mine, ref in zip(dlqr(ad, bd, q, r), control.dlqr(ad, bd, q, r), strict=True):
            assert _identical(mine, ref)


def test_the_gain_stabilises_the_discrete_loop():
    """Not a copy of nonsense: the closed loop of the kth design is stable."""
    params = load_preset("kth")
    model = actuated_model(params)
    a, b = zoh(model.A, model.B, 1.0 / params.rates.control_hz)
    q = np.pad(np.diag(np.asarray(params.control.q_diag, float)), (0, 4))
    k, _s, poles = dlqr(a, b, q, np.diag(np.asarray(params.control.r_diag, float)))
    assert np.max(np.abs(poles)) < 1.0
    assert np.allclose(np.sort(np.abs(np.linalg.eigvals(a - b @ k))), np.sort(np.abs(poles)))
