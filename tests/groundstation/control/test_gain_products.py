"""The per-cycle matrix products are ``ndarray.dot``: it must give the very bits of ``@``.

Both reach the same BLAS matrix-vector product; ``dot`` skips the generalised ufunc's call
overhead.  The seeded-flight guard would catch a difference on its flights; this holds it on
the real matrices of every preset (gain, mixer inverse, the predictor's transition) over many
operands, small and large.
"""

import numpy as np
import pytest

from groundstation.control.lqr import design_lqr
from groundstation.control.predictor import StatePredictor, ack_payload_delay_s
from protocol.mixer import Mixer
from protocol.preset import SHIPPED, load_preset


def _matrices(name):
    params = load_preset(name)
    design = design_lqr(params)
    k = design.K_state if design.K_act is None else np.hstack([design.K_state, design.K_act])
    predictor = StatePredictor(design.model, ack_payload_delay_s(params))
    out = {"gain": k, "transition": predictor._a, "input": predictor._b}
    if params.actuation == "rotors":
        out["mixer inverse"] = Mixer(params).inverse
    return out


@pytest.mark.parametrize("name", SHIPPED)
def test_dot_gives_the_bits_of_matmul_on_the_real_matrices(name):
    rng = np.random.default_rng(7)
    for what, m in _matrices(name).items():
        for scale in (1e-6, 1e-2, 1.0, 1e2, 1e6):
            for _ in range(200):
                v = rng.standard_normal(m.shape[1]) * scale
                assert np.array_equal(m.dot(v), m @ v), (what, scale)
