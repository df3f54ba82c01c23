"""Analytic linearisation of the quadrotor about hover, and the rank checks that go with it.

The ground station's own model of the vehicle: the 12 states of :mod:`protocol.state_vector`,
input = the body wrench ``[fz_n, tau_x_nm, tau_y_nm, tau_z_nm]``.  About level hover at yaw 0 the
rigid body decouples into the familiar chains (KTH thesis eq. 7-8, here in FRD/NED and with the
linear drag terms the thesis leaves out):

    roll'' = tau_x / Ixx,  v' = g roll - kd_y/m v,   y' = v
    pitch'' = tau_y / Iyy, u' = -g pitch - kd_x/m u, x' = u
    yaw'' = tau_z / Izz
    w' = -dfz/m - kd_z/m w,  z' = w

:func:`actuated_model` adds the preset's motor lag as four more states (the applied wrench):
40 ms of lag against a 100 Hz loop is not negligible — a gain designed without it keeps only a
fraction of its phase margin on the flown vehicle (``python -m
groundstation.control.loop_margins``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocol.preset import VehicleParams
from protocol.state_vector import N_STATES, PITCH, ROLL, YAW, P, Q, R, U, V, W, X, Y, Z


@dataclass(frozen=True)
class LinearModel:
    """x' = A (x - x_eq) + B (u - u_eq), continuous time.

    Attributes
    ----------
    A : ndarray (n, n)
        n = 12, or 16 with the actuator lag (the applied wrench as four more states).
    B : ndarray (n, 4)
        Input: the commanded wrench.
    x_eq : ndarray (n,)
        The hover state (zero attitude and motion; position is arbitrary; the applied wrench
        equal to ``u_eq``).
    u_eq : ndarray (4,)
        The hover wrench [m g, 0, 0, 0].
    actuator_tau_s : float
        The actuator lag the last four states model (0: no actuator states).
    """

    A: np.ndarray
    B: np.ndarray
    x_eq: np.ndarray
    u_eq: np.ndarray
    actuator_tau_s: float = 0.0

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_actuator_states(self) -> int:
        return self.n_states - N_STATES


def hover_model(params: VehicleParams, *, mass_kg: float | None = None) -> LinearModel:
    """Continuous-time hover linearisation of ``params`` (optionally at another mass)."""
    m = params.mass_kg if mass_kg is None else mass_kg
    g = params.gravity_m_s2
    ixx, iyy, izz = params.inertia_kg_m2
    kdx, kdy, kdz = params.drag_linear_n_s_m
    a = np.zeros((N_STATES, N_STATES))
    a[ROLL, P] = a[PITCH, Q] = a[YAW, R] = 1.0
    a[U, PITCH] = -g
    a[V, ROLL] = g
    a[U, U], a[V, V], a[W, W] = -kdx / m, -kdy / m, -kdz / m
    a[X, U] = a[Y, V] = a[Z, W] = 1.0
    b = np.zeros((N_STATES, 4))
    b[W, 0] = -1.0 / m
    b[P, 1] = 1.0 / ixx
    b[Q, 2] = 1.0 / iyy
    b[R, 3] = 1.0 / izz
    return LinearModel(A=a, B=b, x_eq=np.zeros(N_STATES), u_eq=np.array([m * g, 0.0, 0.0, 0.0]))


def actuator_time_constant_s(params: VehicleParams) -> float:
    """The preset's first-order lag from commanded to applied wrench, s (0: none)."""
    if params.actuation == "rotors":
        return params.motors.time_constant_s
    return params.wrench.time_constant_s


def actuated_model(params: VehicleParams) -> LinearModel:
    """The hover model with the actuator lag as four more states, when the preset has one.

    Rotor speeds follow their command with a first-order lag tau; about hover the wrench
    (linear in Omega^2, so in delta-Omega) follows the commanded wrench with the same lag.
    Designing on this model keeps the LQR's margins where the motors actually are: a 12-state
    gain ignores 40 ms of motor lag and loses most of its phase margin to it.
    """
    base = hover_model(params)
    tau = actuator_time_constant_s(params)
    if tau <= 0.0:
        return base
    n = N_STATES + 4
    a = np.zeros((n, n))
    a[:N_STATES, :N_STATES] = base.A
    a[:N_STATES, N_STATES:] = base.B
    a[N_STATES:, N_STATES:] = -np.eye(4) / tau
    b = np.zeros((n, 4))
    b[N_STATES:, :] = np.eye(4) / tau
    return LinearModel(A=a, B=b, x_eq=np.concatenate([base.x_eq, base.u_eq]), u_eq=base.u_eq,
                       actuator_tau_s=tau)


def controllability_rank(model: LinearModel) -> int:
    """Dimension of the controllable subspace (PBH test, robust where ctrb's powers of A
    overflow the floating-point range: rotor lag and inertia differ by orders of magnitude)."""
    return _pbh_rank(model.A, model.B)


def observability_rank(model: LinearModel, c: np.ndarray) -> int:
    """Dimension of the observable subspace (PBH test on the dual system)."""
    return _pbh_rank(model.A.T, np.asarray(c, float).T)


def _pbh_rank(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> int:
    n = a.shape[0]
    deficiency = 0
    distinct: list[complex] = []
    for lam in np.linalg.eigvals(a):
        if any(abs(lam - d) <= 1e-7 * max(1.0, abs(d)) for d in distinct):
            continue
        distinct.append(lam)
        pencil = np.hstack([a - lam * np.eye(n), b])
        deficiency += n - int(np.linalg.matrix_rank(pencil, tol=tol * max(1.0, np.abs(a).max())))
    return n - deficiency


def output_matrix(names: tuple[str, ...]) -> np.ndarray:
    """C that picks the named states, e.g. ``("x", "y", "z", "yaw")``."""
    from protocol.state_vector import STATE_NAMES

    c = np.zeros((len(names), N_STATES))
    for row, name in enumerate(names):
        c[row, STATE_NAMES.index(name)] = 1.0
    return c
