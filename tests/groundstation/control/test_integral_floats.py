"""The controller's integral action in plain floats gives the bits of its numpy form.

The form below is the controller's before it was rewritten in floats (numpy's abs/max gate,
clip with scalar bounds, the rotated operand built as an array); the controller must give its
very wrench and integral, cycle after cycle, through the gate's boundary, the integrator's
limits, a saturated actuator and a NaN state.
"""

import math

import numpy as np
import pytest

from groundstation.control.controller import LqrController
from groundstation.control.floats import as_floats
from groundstation.control.lqr import design_lqr
from groundstation.control.reference import Reference
from protocol.preset import load_preset
from protocol.state_vector import YAW

DT_S = 0.25          # long steps: the integral reaches its limits within a few cycles
LIMIT_M_S = 0.05
POS_LIMIT_M = 0.6


class NumpyIntegralWrench:
    """The wrench with integral action as numpy computed it."""

    def __init__(self, ctrl: LqrController):
        self.ctrl = ctrl
        self.integral = np.zeros(3)

    def wrench(self, x, ref: Reference, dt_s: float, integrate: bool, saturated: bool,
               w_applied) -> np.ndarray:
        c = self.ctrl
        e = c._errors(as_floats(x), ref.x.tolist())
        if c._has_act:
            e.extend([a - b for a, b in zip(w_applied, ref.u.tolist(), strict=True)])
        u = ref.u - c._k @ np.array(e)
        world_err = np.asarray(x[9:12], float) - ref.x[9:12]
        if integrate and not saturated and np.abs(world_err).max() < POS_LIMIT_M:
            self.integral = np.clip(self.integral + dt_s * world_err, -LIMIT_M_S, LIMIT_M_S)
        cy, sy = math.cos(x[YAW]), math.sin(x[YAW])
        ix, iy, iz = self.integral
        return u - c._k_int @ np.array([cy * ix + sy * iy, -sy * ix + cy * iy, iz])


def _states(rng, ref_x):
    """Random states about the reference, some on the gate's boundary, beyond it, or NaN."""
    for i in range(1500):
        x = ref_x + rng.normal(size=12) * [0.2, 0.2, 3.0, 1, 1, 1, 1, 1, 1, 0.1, 0.1, 0.1]
        if i % 17 == 0:
            x[9] = ref_x[9] + POS_LIMIT_M              # exactly on the gate: not integrated
        if i % 23 == 0:
            x[10] = ref_x[10] - 2.0 * POS_LIMIT_M
        if i % 97 == 0:
            x[11] = math.nan
        if i % 31 == 0:
            x[9:12] = ref_x[9:12]                       # zero error: signed zeros
            x[9] = -0.0 if ref_x[9] == 0.0 else x[9]
        yield x


@pytest.mark.parametrize("name", ["ae353", "kth"])
def test_integral_action_gives_the_bits_of_its_numpy_form(name):
    params = load_preset(name)
    design = design_lqr(params, integral=True)
    ctrl = LqrController(design, params, integrator_limit_m_s=LIMIT_M_S,
                         position_error_limit_m=POS_LIMIT_M)
    numpy_form = NumpyIntegralWrench(ctrl)
    rng = np.random.default_rng(5)
    ref = Reference(x=np.array([0.01, -0.02, 0.3] + [0.0] * 6 + [0.0, 1.0, -1.5]),
                    u=np.array([params.weight_n, 0.001, -0.002, 0.0]))
    hit_limit = 0
    for i, x in enumerate(_states(rng, ref.x)):
        integrate = i % 13 != 0
        ctrl.saturated = i % 11 == 0
        w_applied = (ref.u + rng.normal(size=4) * 0.01).tolist()
        with np.errstate(invalid="ignore"):
            want = numpy_form.wrench(x, ref, DT_S, integrate, ctrl.saturated, w_applied)
            got = ctrl.wrench(x, ref, DT_S, integrate=integrate, w_applied=w_applied)
        assert got.tobytes() == want.tobytes(), i
        assert np.array(ctrl._int).tobytes() == numpy_form.integral.tobytes(), i
        hit_limit += abs(numpy_form.integral).max() == LIMIT_M_S
    assert hit_limit > 100   # the clip was exercised


def test_reset_clears_the_integral():
    params = load_preset("ae353")
    ctrl = LqrController(design_lqr(params, integral=True), params)
    ref = Reference(x=np.zeros(12), u=np.array([params.weight_n, 0.0, 0.0, 0.0]))
    x = np.zeros(12)
    x[9] = 0.1
    first = ctrl.wrench(x, ref, 0.01)
    ctrl.wrench(x, ref, 0.01)
    ctrl.reset()
    assert ctrl.wrench(x, ref, 0.01).tobytes() == first.tobytes()
