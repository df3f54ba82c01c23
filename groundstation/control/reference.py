"""References for the LQR: desired state and feed-forward wrench from a flat output.

A quadrotor is differentially flat in position and yaw: from the desired position, velocity and
acceleration (NED) and yaw we get the attitude whose thrust produces that acceleration and the
thrust itself.  Feeding both to the LQR (``u = u_ref - K (x - x_ref)``) lets it track curves
without the lag a pure position reference gives.  Body rates are left at zero (no jerk term):
the tracks here turn slowly enough that this costs millimetres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.frames import rot_body_to_ned
from protocol.preset import VehicleParams
from protocol.state_vector import N_STATES, POS_NED, VEL_BODY, YAW


@dataclass(frozen=True)
class Reference:
    """What the controller should be doing now.

    Attributes
    ----------
    x : ndarray (12,)
        Desired state (order of :mod:`protocol.state_vector`).
    u : ndarray (4,)
        Feed-forward wrench [fz_n, tau_x_nm, tau_y_nm, tau_z_nm].
    """

    x: np.ndarray
    u: np.ndarray

    @property
    def pos_ned_m(self) -> np.ndarray:
        return self.x[POS_NED]


@dataclass(frozen=True)
class FlatPoint:
    """A point of a flat-output trajectory: NED position, velocity, acceleration and yaw."""

    pos_ned_m: np.ndarray
    vel_ned_m_s: np.ndarray
    acc_ned_m_s2: np.ndarray
    yaw_rad: float


def hover_reference(params: VehicleParams, pos_ned_m, yaw_rad: float = 0.0,
                    mass_kg: float | None = None) -> Reference:
    """Hold a position and heading."""
    zero = np.zeros(3)
    return flat_reference(params, FlatPoint(np.asarray(pos_ned_m, float), zero, zero, yaw_rad),
                          mass_kg=mass_kg)


def flat_reference(params: VehicleParams, point: FlatPoint,
                   mass_kg: float | None = None) -> Reference:
    """Desired state and wrench that realise ``point`` (see module docstring)."""
    m = params.mass_kg if mass_kg is None else mass_kg
    g = params.gravity_m_s2
    vel = point.vel_ned_m_s
    vn, ve, vd = float(vel[0]), float(vel[1]), float(vel[2])
    kdx, kdy, kdz = params.drag_linear_n_s_m
    kq = params.drag_quadratic_n_s2_m2 * math.sqrt(vn * vn + ve * ve + vd * vd)
    # specific force needed (per unit mass, NED): a - g e_down plus what drag takes away, with
    # drag taken along world axes (small tilt)
    acc = point.acc_ned_m_s2
    nx = float(acc[0]) + (kdx + kq) * vn / m
    ny = float(acc[1]) + (kdy + kq) * ve / m
    nz = float(acc[2]) + (kdz + kq) * vd / m - g
    thrust_per_m = math.sqrt(nx * nx + ny * ny + nz * nz)
    # body +z points along -need; in the heading frame R e3 = (cos r sin p, -sin r, cos r cos p)
    yaw = point.yaw_rad
    cy, sy = math.cos(yaw), math.sin(yaw)
    zx, zy, zz = -nx / thrust_per_m, -ny / thrust_per_m, -nz / thrust_per_m
    hx, hy = cy * zx + sy * zy, -sy * zx + cy * zy
    roll = math.atan2(-hy, math.sqrt(hx * hx + zz * zz))
    pitch = math.atan2(hx, zz)
    x = np.zeros(N_STATES)
    x[0], x[1], x[YAW] = roll, pitch, yaw
    x[VEL_BODY] = rot_body_to_ned(roll, pitch, yaw).T @ vel
    x[POS_NED] = point.pos_ned_m
    return Reference(x=x, u=np.array([m * thrust_per_m, 0.0, 0.0, 0.0]))
