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

from ..control.loop import ControlLoop
from ..control.lqr import design_lqr
from ..control.reference import FlatPoint, Reference
from .planner import FlatSnapPoint

#: The step of the rates' difference that gives the angular acceleration, s.
DIFF_STEP_S = 1e-3


def _attitude_and_rates(f: list[float], fdot: list[float], cy: float, sy: float
                        ) -> tuple[float, float, float, float, float, tuple]:
    """Roll and pitch whose thrust axis points along ``-f`` at the heading whose cosine and
    sine are ``cy``, ``sy`` (as :func:`flat_reference`), the body rates p, q that turn the
    thrust axis as ``fdot`` asks, the r that holds the heading (see the module docstring), and
    ``(cos roll, sin roll, cos pitch, sin pitch)``."""
    f0, f1, f2 = f
    norm = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    zx, zy, zz = -f0 / norm, -f1 / norm, -f2 / norm
    hx, hy = cy * zx + sy * zy, -sy * zx + cy * zy
    roll = math.atan2(-hy, math.sqrt(hx * hx + zz * zz))
    pitch = math.atan2(hx, zz)
    fh0, fh1, fh2 = f0 / norm, f1 / norm, f2 / norm
    d0, d1, d2 = fdot
    along = fh0 * d0 + fh1 * d1 + fh2 * d2
    z0, z1, z2 = (-(d0 - fh0 * along) / norm, -(d1 - fh1 * along) / norm,
                  -(d2 - fh2 * along) / norm)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    # first two body components of R^T dz_b/dt, R = Rz(yaw) Ry(pitch) Rx(roll)
    q = cp * cy * z0 + cp * sy * z1 - sp * z2
    by = (sr * sp * cy - cr * sy) * z0 + (sr * sp * sy + cr * cy) * z1 + sr * cp * z2
    return roll, pitch, -by, q, -q * math.tan(roll), (cr, sr, cp, sp)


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
    kdx, kdy, kdz = kd
    an, ae, ad = acc
    vn, ve, vd = vel
    jn, je, jd = jerk
    drag = kq * speed
    f0 = [an + (kdx + drag) * vn / m, ae + (kdy + drag) * ve / m,
          ad + (kdz + drag) * vd / m - g]
    fd0 = [jn + kdx * an / m, je + kdy * ae / m, jd + kdz * ad / m]
    cy, sy = math.cos(yaw), math.sin(yaw)
    roll0, pitch0, p0, q0, r0, trig0 = _attitude_and_rates(f0, fd0, cy, sy)
    h = DIFF_STEP_S
    f1 = [f0[0] + h * fd0[0], f0[1] + h * fd0[1], f0[2] + h * fd0[2]]
    fd1 = [fd0[0] + h * (snap[0] + kdx * jn / m), fd0[1] + h * (snap[1] + kdy * je / m),
           fd0[2] + h * (snap[2] + kdz * jd / m)]
    _, _, p1, q1, r1, _ = _attitude_and_rates(f1, fd1, cy, sy)
    ixx, iyy, izz = params.inertia_kg_m2
    thrust = m * math.sqrt(f0[0] * f0[0] + f0[1] * f0[1] + f0[2] * f0[2])
    # one array from one list each (this runs every cycle)
    x = np.array([roll0, pitch0, yaw, p0, q0, r0, *_to_body(trig0, cy, sy, vel),
                  *point.pos_ned_m.tolist()])
    u = np.array([thrust,
                  ixx * (p1 - p0) / h + (izz - iyy) * q0 * r0,
                  iyy * (q1 - q0) / h + (ixx - izz) * p0 * r0,
                  izz * (r1 - r0) / h + (iyy - ixx) * p0 * q0])
    return Reference(x=x, u=u)


def _to_body(trig: tuple, cy: float, sy: float, v: list[float]) -> list[float]:
    """``R^T v`` for the attitude whose ``(cos roll, sin roll, cos pitch, sin pitch)`` is
    ``trig`` at the heading of ``cy``, ``sy``."""
    cr, sr, cp, sp = trig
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
            self.last_reference = shared_snap_reference(self.params, setpoint)
            self._last_setpoint = setpoint
        return self.last_reference


#: id(point) -> (params, point, reference) of the points seen lately, the point kept so that
#: its id is not reused while it is a key.
_SHARED: dict[int, tuple[VehicleParams, FlatSnapPoint, Reference]] = {}
#: How many points :data:`_SHARED` keeps (a race's plan has ~1000 per trial).
MAX_SHARED_REFERENCES = 8192


def shared_snap_reference(params: VehicleParams, point: FlatSnapPoint) -> Reference:
    """:func:`snap_reference`, computed once per process for one point object and preset:
    every trial of a batch flies the same plan, whose samples are shared
    (:meth:`~.planner.PiecewisePolynomial.sample`), so the references can be too (read-only,
    like the points)."""
    entry = _SHARED.get(id(point))
    if entry is not None and entry[1] is point and entry[0] is params:
        return entry[2]
    ref = snap_reference(params, point)
    ref.x.flags.writeable = False
    ref.u.flags.writeable = False
    if len(_SHARED) >= MAX_SHARED_REFERENCES:
        _SHARED.clear()
    _SHARED[id(point)] = (params, point, ref)
    return ref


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
