"""The Leuven LQG observer (CACSD case study §5): position and attitude measured, noise on inputs.

The case study measures ``y = [x, y, z, phi, theta, psi]`` with
``R_v = diag(2.5e-5 (x3), 7.57e-5 (x3))`` and puts the process noise on its four inputs, the
squared rotor voltages, ``R_w = 0.1 I4`` (V^2)^2; Matlab's ``lqe`` gives the gain.  Our inputs
are the body wrench, so the same noise enters through the wrench-per-v^2 Jacobian
``cm * allocation_matrix(params)`` (omega^2 = cm v^2, cm = 1e4): ``G = Bd @ that``.

Differences from the case study, on purpose: the model is discretised by ZOH (the case study used
the bilinear transform, whence its non-zero D_d), and the estimate returned is the filtered one
(``x[k|k]``); the case study's recursion carries the predicted one, ``x[k+1|k] = Ad x[k|k] + ...``.
"""

from __future__ import annotations

import numpy as np

from protocol.mixer import allocation_matrix
from protocol.state_vector import PITCH, ROLL, STATE_NAMES, YAW

from ..control.discretise import zoh
from .observer import FixedGainObserver, design_steady_state_kf

#: Case-study constants: omega^2 = cm v^2, and its noise covariances.
LEUVEN_CM = 1e4
LEUVEN_R_V = np.diag([2.5e-5] * 3 + [7.57e-5] * 3)
LEUVEN_R_W = 0.1 * np.eye(4)
MEASURED = ("x", "y", "z", "roll", "pitch", "yaw")


def output_matrix() -> np.ndarray:
    """C picking [x, y, z, roll, pitch, yaw] out of the 12-state vector."""
    c = np.zeros((len(MEASURED), len(STATE_NAMES)))
    for row, name in enumerate(MEASURED):
        c[row, STATE_NAMES.index(name)] = 1.0
    return c


def wrench_per_v2(params, cm: float = LEUVEN_CM) -> np.ndarray:
    """(4, 4) d(wrench)/d(v^2) for a rotor preset: ``cm * allocation_matrix(params)``."""
    return cm * allocation_matrix(params)


def design_leuven_observer(model, params, dt_s: float = 0.05, *, r_v=LEUVEN_R_V,
                           r_w=LEUVEN_R_W, x0=None) -> FixedGainObserver:
    """Observer for the Leuven case: ``update(y6, wrench, now_us)`` with
    ``y6 = [x, y, z, roll, pitch, yaw]`` (NED m, rad)."""
    c = output_matrix()
    _, bd = zoh(model.A, model.B, dt_s)
    g = bd @ wrench_per_v2(params)
    design = design_steady_state_kf(model, dt_s, c, np.asarray(r_v), g, np.asarray(r_w))
    angle_rows = [MEASURED.index(STATE_NAMES[i]) for i in (ROLL, PITCH, YAW)]
    return FixedGainObserver(design, model.x_eq, model.u_eq, lambda x: c @ x,
                             angle_rows=angle_rows, x0=x0)
