"""The control law run every loop: LQR (optionally with integral action) about the reference.

Errors in x, y and their integrals are rotated into the heading frame before the gain is applied,
so one gain designed at yaw 0 holds at any heading (the body velocities u, v in the state are
already in that frame).  The integrator stops accumulating while the actuators saturate or the
vehicle is on the ground (conditional integration, a standard anti-windup).
"""

from __future__ import annotations

import math

import numpy as np

from protocol.frames import wrap_pi
from protocol.mixer import actuation_for
from protocol.preset import VehicleParams
from protocol.state_vector import YAW, X, Y, Z

from .floats import as_floats
from .lqr import LqrDesign
from .reference import Reference


class LqrController:
    """``u = u_ref - K (x - x_ref)`` with heading-frame errors and integral action.

    Parameters
    ----------
    design : LqrDesign
    params : VehicleParams
    integrator_limit_m_s : float
        Bound on each integrated position error, m*s (anti-windup).
    position_error_limit_m : float
        The position error the gain sees is clipped to this per axis: a linear gain asked to
        close a 2 m step at once would tilt the vehicle far outside the region it was designed
        for; clipped, it flies there at a bounded speed instead.
    """

    def __init__(self, design: LqrDesign, params: VehicleParams, *,
                 integrator_limit_m_s: float = 2.0, position_error_limit_m: float = 0.6):
        self.design = design
        self.params = params
        self.actuation = actuation_for(params)
        # one matrix-vector product a cycle: the gain on [state errors, applied-wrench errors]
        # (just the state errors for a design without actuator states)
        self._k = design.K_state if design.K_act is None else np.hstack([design.K_state,
                                                                         design.K_act])
        self._has_act = design.K_act is not None
        self._k_int = design.K_int
        # the integrated world-frame position error, m*s, as 3 floats
        self._int = [0.0, 0.0, 0.0]
        self._limit = integrator_limit_m_s
        self._pos_limit = position_error_limit_m
        self.saturated = False
        self.realised_wrench = self.actuation.hover_wrench
        # the gain's operand, filled in place every cycle (no array built per cycle)
        self._err = np.zeros(self._k.shape[1])
        self._ref: Reference | None = None
        self._ref_x: list[float] = []
        self._ref_u: list[float] = []

    def reset(self) -> None:
        self._int = [0.0, 0.0, 0.0]
        self.saturated = False

    def error(self, x: np.ndarray, ref: Reference) -> np.ndarray:
        """x - x_ref with yaw wrapped and x, y rotated into the current heading frame."""
        return np.array(self._errors(as_floats(x), self._reference_lists(ref)[0]))

    def _reference_lists(self, ref: Reference) -> tuple[list[float], list[float]]:
        # a held setpoint gives the same reference every cycle: convert it once
        if ref is not self._ref:
            self._ref, self._ref_x, self._ref_u = ref, ref.x.tolist(), ref.u.tolist()
        return self._ref_x, self._ref_u

    def _errors(self, x: list[float], ref_x: list[float]) -> list[float]:
        # scalar arithmetic on Python floats: this runs every cycle, and twelve subtractions
        # and a rotation cost less as floats than as numpy calls (the same IEEE operations)
        e = [a - b for a, b in zip(x, ref_x, strict=True)]
        ex, ey, ez = e[X], e[Y], e[Z]
        e[YAW] = wrap_pi(e[YAW])
        yaw = x[YAW]
        c, s = math.cos(yaw), math.sin(yaw)
        lo, hi = -self._pos_limit, self._pos_limit
        # min(max(v, lo), hi) by the builtins' very comparisons, without their calls
        v = c * ex + s * ey
        v = lo if lo > v else v
        e[X] = hi if hi < v else v
        v = -s * ex + c * ey
        v = lo if lo > v else v
        e[Y] = hi if hi < v else v
        v = lo if lo > ez else ez
        e[Z] = hi if hi < v else v
        return e

    def wrench(self, x: np.ndarray, ref: Reference, dt_s: float, *,
               integrate: bool = True, w_applied=None) -> np.ndarray:
        """The wrench to command now, [fz_n, tau_x_nm, tau_y_nm, tau_z_nm].

        ``w_applied`` (4 floats or an array) is the wrench the motors are producing (the
        design's actuator states, reconstructed by the caller from the commands it sent); a
        design without actuator states ignores it.
        """
        return np.array(self._wrench_values(x, ref, dt_s, integrate, w_applied))

    def _wrench_values(self, x, ref: Reference, dt_s: float, integrate: bool,
                       w_applied) -> list[float]:
        """:meth:`wrench` as 4 floats: the gains' products in BLAS, the rest elementwise."""
        ref_x, ref_u = self._reference_lists(ref)
        x = as_floats(x)
        e = self._errors(x, ref_x)
        if self._has_act:
            if w_applied is None:
                e.extend((0.0, 0.0, 0.0, 0.0))
            else:
                e.extend([a - b for a, b in zip(as_floats(w_applied), ref_u, strict=True)])
        err = self._err
        err[:] = e
        # ndarray.dot: the very BLAS product of ``@`` at half its call overhead
        u = [a - b for a, b in zip(ref_u, self._k.dot(err).tolist(), strict=True)]
        if self._k_int is not None:
            k_int = self._k_int.dot(self._integral_in_heading_frame(x, ref_x, dt_s, integrate))
            u = [a - b for a, b in zip(u, k_int.tolist(), strict=True)]
        return u

    def _integral_in_heading_frame(self, x: list[float], ref_x: list[float], dt_s: float,
                                   integrate: bool) -> np.ndarray:
        """Accumulate the world-frame position error (when allowed) and return the integral
        rotated into the heading frame, the gain's operand."""
        ex, ey, ez = x[X] - ref_x[X], x[Y] - ref_x[Y], x[Z] - ref_x[Z]
        lim = self._pos_limit
        # integrate only near the reference: far away the proportional path does the work,
        # and integrating there only winds up an overshoot (a NaN error never integrates)
        if (integrate and not self.saturated and abs(ex) < lim and abs(ey) < lim
                and abs(ez) < lim):
            hi = self._limit
            lo = -hi
            ix, iy, iz = self._int
            # np.clip with scalar bounds, inline: the builtins' comparisons keep a value
            # equal to a bound (and its zero's sign), as numpy's does
            ix, iy, iz = ix + dt_s * ex, iy + dt_s * ey, iz + dt_s * ez
            ix = lo if lo > ix else ix
            iy = lo if lo > iy else iy
            iz = lo if lo > iz else iz
            self._int = [hi if hi < ix else ix, hi if hi < iy else iy, hi if hi < iz else iz]
        c, s = math.cos(x[YAW]), math.sin(x[YAW])
        ix, iy, iz = self._int
        return np.array([c * ix + s * iy, -s * ix + c * iy, iz])

    def pwm(self, x: np.ndarray, ref: Reference, dt_s: float, *,
            integrate: bool = True, w_applied=None) -> tuple[int, ...]:
        """Four ESC pulses (µs) for the wrench above; records whether the mixer saturated and
        the wrench the pulses produce (:attr:`realised_wrench`)."""
        pwm, self.realised_wrench, self.saturated = self.actuation.realise(
            self._wrench_values(x, ref, dt_s, integrate, w_applied))
        return pwm

