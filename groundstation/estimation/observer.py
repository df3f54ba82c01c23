"""A fixed-gain discrete observer (steady-state Kalman filter) on the 12-state hover model.

Design offline (:func:`design_steady_state_kf`, python-control ``dlqe``), run in plain numpy:

    predict:  x- = x_eq + Ad (x - x_eq) + Bd (u - u_eq)          (u = the input applied since
    correct:  x  = x- + M (y - h(x-))                             the previous update)

This is the "current estimator" form: the returned estimate already uses the newest measurement
(LQG with ``u = u_eq - K (x - x_ref)`` then acts on it).  ``dlqe`` returns the predictor gain
``L = Ad M``; we keep ``M = P C^T (C P C^T + R)^-1`` from its Riccati solution.  ``h`` may be
nonlinear (motion-capture markers); the gain is designed on its Jacobian at hover.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import control
import numpy as np

from protocol.frames import wrap_pi

from ..control.discretise import zoh


@dataclass(frozen=True)
class SteadyStateKf:
    """A designed observer: discrete model, gain and what it was designed from.

    Attributes
    ----------
    ad, bd : ndarray
        ZOH discretisation of the hover model at ``dt_s``.
    gain : ndarray (12, m)
        Filtered-form gain M.
    predictor_gain : ndarray (12, m)
        ``dlqe``'s L (= ad @ gain), for comparison with textbook/Matlab results.
    p_prior : ndarray (12, 12)
        Steady-state prior covariance (the Riccati solution).
    poles : ndarray
        Eigenvalues of ``ad - L C`` (all inside the unit circle).
    dt_s : float
    """

    ad: np.ndarray
    bd: np.ndarray
    gain: np.ndarray
    predictor_gain: np.ndarray
    p_prior: np.ndarray
    poles: np.ndarray
    dt_s: float


def design_steady_state_kf(model, dt_s: float, c: np.ndarray, rn: np.ndarray,
                           g: np.ndarray, qn: np.ndarray) -> SteadyStateKf:
    """Steady-state Kalman gain for ``x+ = Ad x + Bd u + G w``, ``y = C x + v``.

    Parameters
    ----------
    model : LinearModel
        Continuous hover model (``A``, ``B``).
    dt_s : float
        Observer period, s.
    c : ndarray (m, 12)
        Measurement Jacobian at hover.
    rn : ndarray (m, m)
        Measurement noise covariance.
    g : ndarray (12, k)
        Discrete process-noise input matrix (e.g. ``Bd`` for noise on the inputs).
    qn : ndarray (k, k)
        Process noise covariance.
    """
    ad, bd = zoh(model.A, model.B, dt_s)
    lp, p, poles = control.dlqe(ad, g, c, qn, rn)
    gain = p @ c.T @ np.linalg.inv(c @ p @ c.T + rn)
    return SteadyStateKf(ad, bd, gain, np.asarray(lp), p, np.asarray(poles), dt_s)


class FixedGainObserver:
    """Runs a :class:`SteadyStateKf` on measurements as they come.

    Parameters
    ----------
    design : SteadyStateKf
    x_eq, u_eq : ndarray
        Linearisation point (12,) and hover input (4,).
    measure : callable
        ``h(x) -> y`` predicted measurement of a state (nonlinear allowed).
    angle_rows : sequence of int
        Measurement rows that are angles: their innovations are wrapped to [-pi, pi).
    x0 : ndarray, optional
        Initial estimate (default ``x_eq``).
    """

    def __init__(self, design: SteadyStateKf, x_eq, u_eq, measure: Callable[[np.ndarray],
                 np.ndarray], angle_rows: Sequence[int] = (), x0=None):
        self.design = design
        self.x_eq = np.asarray(x_eq, dtype=float)
        self.u_eq = np.asarray(u_eq, dtype=float)
        self._measure = measure
        self._angle_rows = tuple(angle_rows)
        self._x = (self.x_eq if x0 is None else np.asarray(x0, dtype=float)).copy()
        self._period_us = round(design.dt_s * 1e6)
        self._last_us: int | None = None
        self.steps_missed = 0

    @property
    def x_hat(self) -> np.ndarray:
        return self._x.copy()

    def update(self, measurement, u_applied, now_us: int) -> np.ndarray:
        """Predict over the time since the previous call with ``u_applied`` (the input that was
        applied over it, here [fz_n, tau_x, tau_y, tau_z]), then correct with ``measurement``.

        The first call only corrects (there is no previous interval).  A gap of several periods
        is bridged by as many predictions with the same input (counted in ``steps_missed``).
        """
        if self._last_us is not None:
            steps = max(1, round((now_us - self._last_us) / self._period_us))
            self.steps_missed += steps - 1
            du = np.asarray(u_applied, dtype=float) - self.u_eq
            for _ in range(steps):
                self._x = self.x_eq + self.design.ad @ (self._x - self.x_eq) + self.design.bd @ du
        self._last_us = int(now_us)
        innov = np.asarray(measurement, dtype=float) - self._measure(self._x)
        for row in self._angle_rows:
            innov[row] = wrap_pi(float(innov[row]))
        self._x = self._x + self.design.gain @ innov
        return self.x_hat
