"""A steady-state Kalman gain with the nonlinear rigid body as its predictor (a constant-gain
extended Kalman filter), for flights far from hover.

:class:`~groundstation.estimation.observer.FixedGainObserver` predicts with the hover model:
tilt acts on the velocity as ``g * angle`` and thrust only along the vertical.  In a race at
30 degrees and 10 m/s that model is off by metres per second squared (``g tan`` against
``g * angle``, the thrust's horizontal part), and an LQG loop on it goes unstable above about
8 m/s.  This observer keeps the designed gain ``M`` (the hover model's ``dlqe``), but predicts
each step with the nonlinear equations of motion: Euler kinematics, Euler's equations with the
gyroscopic terms, thrust along the tilted body axis, gravity and linear drag, integrated with
the midpoint rule.  Its velocity states are NED (what the hover model's velocity states are,
since they integrate straight into the position); :meth:`state12` gives the controller's state
with body velocities.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from protocol.frames import rot_body_to_ned, wrap_pi
from protocol.preset import VehicleParams
from protocol.state_vector import ATTITUDE, VEL_BODY

from ..control.floats import as_floats


class NonlinearPredictionObserver:
    """Predict with the rigid body, correct with a fixed gain (see the module docstring).

    Parameters
    ----------
    design : SteadyStateKf
        Its ``gain`` (12, m) and ``dt_s`` are used.
    params : VehicleParams
        Mass, inertia, gravity, linear drag.
    measure : callable
        ``h(x) -> y`` for the 12-state ``x`` (NED velocities; ``h`` reads only attitude and
        position).
    angle_rows : sequence of int
        Measurement rows that are angles (innovations wrapped).
    x0 : array_like (12,)
        Initial estimate (body or NED velocity alike: it starts at rest).
    """

    def __init__(self, design, params: VehicleParams, measure: Callable[[np.ndarray],
                 np.ndarray], *, angle_rows: Sequence[int] = (), x0=None):
        self.design = design
        self._gain = np.asarray(design.gain, float)
        self._measure = measure
        self._angle_rows = tuple(angle_rows)
        self._x = np.zeros(12) if x0 is None else np.asarray(x0, float).copy()
        self._period_us = round(design.dt_s * 1e6)
        self._last_us: int | None = None
        self.steps_missed = 0
        self._m = params.mass_kg
        self._g = params.gravity_m_s2
        self._inertia = tuple(params.inertia_kg_m2)
        ixx, iyy, izz = self._inertia
        self._inertia_differences = (iyy - izz, izz - ixx, ixx - iyy)
        self._kd = tuple(params.drag_linear_n_s_m)

    @property
    def x_hat(self) -> np.ndarray:
        """The estimate with NED velocities."""
        return self._x.copy()

    def state12(self) -> np.ndarray:
        """The estimate as the controller's state (body FRD velocities)."""
        x = self._x.copy()
        x[VEL_BODY] = rot_body_to_ned(*x[ATTITUDE].tolist()).T.dot(x[VEL_BODY])
        return x

    def velocity_ned(self) -> np.ndarray:
        return self._x[VEL_BODY].copy()

    def update(self, measurement, u_applied, now_us: int) -> np.ndarray:
        """Predict over the time since the last call with the wrench ``u_applied``
        ([fz_n, tau_x, tau_y, tau_z], applied over that interval), then correct."""
        if self._last_us is not None:
            steps = max(1, round((now_us - self._last_us) / self._period_us))
            self.steps_missed += steps - 1
            u = as_floats(u_applied)
            x = self._x.tolist()
            dt = self.design.dt_s
            half_dt = 0.5 * dt
            derivative = self._derivative
            for _ in range(steps):
                mid = derivative(x, u)
                d = derivative([a + half_dt * b for a, b in zip(x, mid, strict=True)], u)
                x = [a + dt * b for a, b in zip(x, d, strict=True)]
            self._x = np.array(x)
        self._last_us = int(now_us)
        innov = np.asarray(measurement, dtype=float) - self._measure(self._x)
        for row in self._angle_rows:
            innov[row] = wrap_pi(float(innov[row]))
        # ndarray.dot: the very BLAS product of ``@`` at a fraction of its call overhead
        self._x = self._x + self._gain.dot(innov)
        return self.x_hat

    def _derivative(self, x: list[float], u: list[float]) -> list[float]:
        roll, pitch, yaw, p, q, r, vn, ve, vd, _, _, _ = x
        fz, tx, ty, tz = u
        ixx, iyy, izz = self._inertia
        d_yz, d_zx, d_xy = self._inertia_differences
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        tp = sp / cp
        yaw_part = q * sr + r * cr
        # thrust acts along body -z: R e3 = (cr sp cy + sr sy, cr sp sy - sr cy, cr cp)
        m = self._m
        a = fz / m
        kdx, kdy, kdz = self._kd
        return [
            p + yaw_part * tp,
            q * cr - r * sr,
            yaw_part / cp,
            (tx + d_yz * q * r) / ixx,
            (ty + d_zx * p * r) / iyy,
            (tz + d_xy * p * q) / izz,
            -a * (cr * sp * cy + sr * sy) - kdx * vn / m,
            -a * (cr * sp * sy - sr * cy) - kdy * ve / m,
            self._g - a * cr * cp - kdz * vd / m,
            vn, ve, vd,
        ]
