"""The AE353 observer: 12 states from four motion-capture markers (LQG's estimator half).

Measurement: every marker's NED position, ``y = [p + R(euler) m_i for i]`` (12,), noise sigma
0.01 m per coordinate (AE353 DP4).  Linearised about hover its Jacobian has the identity on
position and ``-[m_i]x`` on the attitude: markers 0.25 m out make roll, pitch and yaw directly
observable, velocities and rates follow through the dynamics.  The gain is the steady-state
Kalman gain (python-control ``dlqe``) with process noise on the four wrench inputs; the
innovation uses the exact nonlinear marker positions, so large positions cost nothing.

The marker geometry is the vehicle's (DESIGN.md §6: "markers per preset"); until the preset
carries it, :data:`AE353_MARKERS_FRD_M` here is the course's, in FRD (see
:mod:`firmware_sim.sensors.mocap` for the frame change, which a test cross-checks).
"""

from __future__ import annotations

import numpy as np

from protocol.frames import rot_body_to_ned
from protocol.state_vector import ATTITUDE, N_STATES, POS_NED

from ..control.discretise import zoh
from .observer import FixedGainObserver, design_steady_state_kf

#: AE353 markers in FRD: course (x, y, z) z-up mapped by (x, -y, -z), m.
AE353_MARKERS_FRD_M = ((0.25, 0.0, -0.046875), (0.0, -0.25, -0.046875),
                       (-0.25, 0.0, -0.046875), (0.0, 0.25, -0.046875))


def marker_measurement(x: np.ndarray, markers_frd_m) -> np.ndarray:
    """Predicted marker positions (n*3,) in NED for the 12-state ``x``."""
    rot = rot_body_to_ned(*(float(a) for a in x[ATTITUDE]))
    return (np.asarray(x[POS_NED], dtype=float) + np.asarray(markers_frd_m) @ rot.T).ravel()


def marker_jacobian(x_lin: np.ndarray, markers_frd_m, step: float = 1e-6) -> np.ndarray:
    """d(markers)/d(state) at ``x_lin`` by central differences, (n*3, 12)."""
    n_out = 3 * len(markers_frd_m)
    jac = np.zeros((n_out, N_STATES))
    for k in range(N_STATES):
        dx = np.zeros(N_STATES)
        dx[k] = step
        jac[:, k] = (marker_measurement(x_lin + dx, markers_frd_m)
                     - marker_measurement(x_lin - dx, markers_frd_m)) / (2 * step)
    return jac


def design_mocap_observer(model, dt_s: float, *, markers_frd_m=AE353_MARKERS_FRD_M,
                          sigma_m: float = 0.01, input_sigma=(0.5, 3e-3, 3e-3, 3e-3),
                          x0=None) -> FixedGainObserver:
    """Observer for the AE353 mocap case.

    Parameters
    ----------
    model : LinearModel
        ``groundstation.control.linearise.hover_model(params)``.
    dt_s : float
        Control period (AE353: 0.01 s).
    sigma_m : float
        Marker noise per coordinate, m.
    input_sigma : 4 floats
        Process noise on [fz_n, tau_x, tau_y, tau_z] per step (N, N*m): unmodelled forces and
        the linear model's error in a race, about 10 % of hover thrust and of the torque limit.
    """
    c = marker_jacobian(model.x_eq, markers_frd_m)
    rn = np.eye(c.shape[0]) * sigma_m ** 2
    _, bd = zoh(model.A, model.B, dt_s)
    design = design_steady_state_kf(model, dt_s, c, rn, bd, np.diag(np.square(input_sigma)))
    return FixedGainObserver(design, model.x_eq, model.u_eq,
                             lambda x: marker_measurement(x, markers_frd_m), x0=x0)
