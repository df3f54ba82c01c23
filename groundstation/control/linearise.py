"""Analytic linearisation of the quadrotor about hover, and the rank checks that go with it.

The ground station's own model of the vehicle: the 12 states of :mod:`protocol.state_vector`,
input = the body wrench ``[fz_n, tau_x_nm, tau_y_nm, tau_z_nm]``.  About level hover at yaw 0 the
rigid body decouples into the familiar chains (KTH thesis eq. 7-8, here in FRD/NED and with the
linear drag terms the thesis leaves out):

    roll'' = tau_x / Ixx,  v' = g roll - kd_y/m v,   y' = v
    pitch'' = tau_y / Iyy, u' = -g pitch - kd_x/m u, x' = u
    yaw'' = tau_z / Izz
    w' = -dfz/m - kd_z/m w,  z' = w

Motor lag is left out of the design model on purpose (it is tens of ms against a 100 Hz loop);
the plant has it, and the closed-loop tests show the design copes.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from protocol.preset import VehicleParams
from protocol.state_vector import N_STATES, PITCH, ROLL, YAW, P, Q, R, U, V, W, X, Y, Z


@dataclass(frozen=True)
class LinearModel:
    """x' = A (x - x_eq) + B (u - u_eq), continuous time.

    Attributes
    ----------
    A : ndarray (12, 12)
    B : ndarray (12, 4)
    x_eq : ndarray (12,)
        The hover state (zero; position is arbitrary).
    u_eq : ndarray (4,)
        The hover wrench [m g, 0, 0, 0].
    """

    A: np.ndarray
    B: np.ndarray
    x_eq: np.ndarray
    u_eq: np.ndarray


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


def controllability_rank(model: LinearModel) -> int:
    return int(np.linalg.matrix_rank(control.ctrb(model.A, model.B)))


def observability_rank(model: LinearModel, c: np.ndarray) -> int:
    return int(np.linalg.matrix_rank(control.obsv(model.A, c)))


def output_matrix(names: tuple[str, ...]) -> np.ndarray:
    """C that picks the named states, e.g. ``("x", "y", "z", "yaw")``."""
    from protocol.state_vector import STATE_NAMES

    c = np.zeros((len(names), N_STATES))
    for row, name in enumerate(names):
        c[row, STATE_NAMES.index(name)] = 1.0
    return c
