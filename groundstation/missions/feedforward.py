"""Body-rate and torque feed-forward for fast trajectories: the flat outputs' jerk and snap.

:func:`~groundstation.control.reference.flat_reference` gives the attitude and thrust that
realise a trajectory's acceleration and leaves the body rates at zero, which costs millimetres
on the slow tracks of ``quadgs sim`` but tens of centimetres in a race: the attitude reference
turns at up to a radian per second, and an LQR told the rates should be zero brakes that turn.
Differential flatness gives the rest (Mellinger and Kumar): the thrust axis is
``z_b = -f / |f|`` with ``f = a - g e_down`` (plus drag), so ``dz_b/dt = -(I - z z^T) f' / |f|``
with ``f'`` the jerk (plus drag's rate); in the body frame ``R^T dz_b/dt = (q, -p, 0)``; the
angular acceleration follows from the snap the same way (a 1 ms difference of the rates), and
the torque feed-forward is ``I w' + w x I w``.  The yaw rate is the one that holds the heading
(``r = -q tan(roll)``): without it, roll and pitch together turn the heading through the Euler
kinematics, and a weak yaw loop lets it drift until the tilt points the wrong way.

:class:`FeedforwardLoop` is the flight's control loop with this reference for a
:class:`~groundstation.missions.planner.FlatSnapPoint` (any other setpoint: as before).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from protocol.preset import VehicleParams
from protocol.state_vector import PITCH, ROLL, YAW, P, Q, R, U, W, X, Z

from ..control.loop import ControlLoop
from ..control.lqr import design_lqr
from ..control.reference import FlatPoint, Reference
from .planner import FlatSnapPoint

#: The step of the rates' difference that gives the angular acceleration, s.
DIFF_STEP_S = 1e-3


def _attitude(f: list[float], yaw: float) -> tuple[float, float]:
    """Roll and pitch whose thrust axis points along ``-f`` at heading ``yaw`` (as
    :func:`flat_reference`)."""
    norm = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    zx, zy, zz = -f[0] / norm, -f[1] / norm, -f[2] / norm
    cy, sy = math.cos(yaw), math.sin(yaw)
    hx, hy = cy * zx + sy * zy, -sy * zx + cy * zy
    return math.atan2(-hy, math.sqrt(hx * hx + zz * zz)), math.atan2(hx, zz)


def _rates(f: list[float], fdot: list[float], roll: float, pitch: float, yaw: float
           ) -> tuple[float, float, float]:
    """Body rates p, q that turn the thrust axis as ``fdot`` asks, and the r that holds the
    heading (see the module docstring)."""
    norm = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    fh = [v / norm for v in f]
    along = fh[0] * fdot[0] + fh[1] * fdot[1] + fh[2] * fdot[2]
    zd = [-(fdot[i] - fh[i] * along) / norm for i in range(3)]
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    # first two body components of R^T zd, R = Rz(yaw) Ry(pitch) Rx(roll)
    bx = cp * cy * zd[0] + cp * sy * zd[1] - sp * zd[2]
    by = ((sr * sp * cy - cr * sy) * zd[0] + (sr * sp * sy + cr * cy) * zd[1]
          + sr * cp * zd[2])
    q = bx
    return -by, q, -q * math.tan(roll)


def snap_reference(params: VehicleParams, point: FlatSnapPoint) -> Reference:
    """:func:`flat_reference` plus the body rates and torques the jerk and snap ask for.

    Computed here in plain floats (it runs every cycle): the attitude and thrust are
    :func:`flat_reference`'s, as a test checks.
    """
    yaw = point.yaw_rad
    m = params.mass_kg
    kd = params.drag_linear_n_s_m
    g = params.gravity_m_s2
    kq = params.drag_quadratic_n_s2_m2
    vel = point.vel_ned_m_s.tolist()
    acc = point.acc_ned_m_s2.tolist()
    jerk = point.jerk_ned_m_s3.tolist()
    snap = point.snap_ned_m_s4.tolist()
    speed = math.sqrt(vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2])
    # the specific force needed (flat_reference's: drag along world axes) and its rate
    f0 = [acc[i] + (kd[i] + kq * speed) * vel[i] / m for i in range(3)]
    f0[2] -= g
    fd0 = [jerk[i] + kd[i] * acc[i] / m for i in range(3)]
    roll0, pitch0 = _attitude(f0, yaw)
    p0, q0, r0 = _rates(f0, fd0, roll0, pitch0, yaw)
    h = DIFF_STEP_S
    f1 = [f0[i] + h * fd0[i] for i in range(3)]
    fd1 = [fd0[i] + h * (snap[i] + kd[i] * jerk[i] / m) for i in range(3)]
    roll1, pitch1 = _attitude(f1, yaw)
    p1, q1, r1 = _rates(f1, fd1, roll1, pitch1, yaw)
    ixx, iyy, izz = params.inertia_kg_m2
    x = np.zeros(12)
    x[ROLL], x[PITCH], x[YAW] = roll0, pitch0, yaw
    x[P], x[Q], x[R] = p0, q0, r0
    x[U:W + 1] = _to_body(roll0, pitch0, yaw, vel)
    x[X:Z + 1] = point.pos_ned_m
    thrust = m * math.sqrt(f0[0] * f0[0] + f0[1] * f0[1] + f0[2] * f0[2])
    u = np.array([thrust,
                  ixx * (p1 - p0) / h + (izz - iyy) * q0 * r0,
                  iyy * (q1 - q0) / h + (ixx - izz) * p0 * r0,
                  izz * (r1 - r0) / h + (iyy - ixx) * p0 * q0])
    return Reference(x=x, u=u)


def _to_body(roll: float, pitch: float, yaw: float, v: list[float]) -> list[float]:
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [cp * cy * v[0] + cp * sy * v[1] - sp * v[2],
            (sr * sp * cy - cr * sy) * v[0] + (sr * sp * sy + cr * cy) * v[1] + sr * cp * v[2],
            (cr * sp * cy + sr * sy) * v[0] + (cr * sp * sy - sr * cy) * v[1] + cr * cp * v[2]]


class FeedforwardLoop(ControlLoop):
    """:class:`ControlLoop` whose reference of a :class:`FlatSnapPoint` carries the body-rate
    and torque feed-forward (see the module docstring)."""

    def reference_for(self, setpoint: FlatPoint) -> Reference:
        if not isinstance(setpoint, FlatSnapPoint):
            return super().reference_for(setpoint)
        if setpoint is not self._last_setpoint or self.last_reference is None:
            self.last_reference = snap_reference(self.params, setpoint)
            self._last_setpoint = setpoint
        return self.last_reference


def feedforward_loop(flight, weights: dict | None = None) -> FeedforwardLoop:
    """A :class:`FeedforwardLoop` with the flight loop's design (or the same kind of design
    with other ``weights``: ``q_diag``, ``r_diag``, ``q_int_diag``), predictor and link
    delay."""
    old = flight.session.autopilot.loop
    design = old.controller.design
    if weights:
        design = _redesign(old.params, design.integral, design.discrete,
                           design.model.n_actuator_states > 0,
                           tuple(sorted((k, tuple(v)) for k, v in weights.items())))
    return FeedforwardLoop(old.params, design, predictor=old.predictor,
                           command_delay_cycles=flight.opened.command_delay_cycles)


@lru_cache(maxsize=16)
def _redesign(params, integral: bool, discrete: bool, model_actuators: bool, weights: tuple):
    return design_lqr(params, integral=integral, discrete=discrete,
                      model_actuators=model_actuators, **dict(weights))
