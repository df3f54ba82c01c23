"""Continuous -> discrete state-space models for the Kalman filters.

Two methods, kept side by side on purpose:

- :func:`backward_euler`: the KTH thesis eq. 18-19, ``F = (I - T A)^-1``, ``B_d = F T B``.  For a
  double integrator it puts ``T^2`` (not ``T^2 / 2``) on the acceleration's effect on position.
- :func:`zoh`: the exact zero-order-hold solution, ``expm`` of the block matrix, with the process
  noise integrated exactly by Van Loan's method (:func:`van_loan_q`).

Both exponentials come from the design cache (:mod:`protocol.design_cache`) when the same block
was exponentiated before, so a warm start of the drone imports no scipy.linalg.
"""

from __future__ import annotations

import numpy as np

from protocol.design_cache import cached_arrays


def _expm(block: np.ndarray) -> np.ndarray:
    """``expm(block)``, scipy's bits, from the cache when it has them."""
    def compute():
        from scipy.linalg import expm

        return [expm(block)]

    (exponential,) = cached_arrays("expm", [block], compute)
    return exponential


def backward_euler(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(F, B_d)`` of the backward-Euler (implicit) discretisation, KTH eq. 19."""
    n = a.shape[0]
    f = np.linalg.inv(np.eye(n) - dt_s * a)
    return f, f @ (dt_s * b)


def zoh(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(F, B_d)`` for an input held constant over the step: ``expm([[A, B], [0, 0]] dt)``."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a
    block[:n, n:] = b
    e = _expm(block * dt_s)
    return e[:n, :n], e[:n, n:]


def van_loan_q(a: np.ndarray, g: np.ndarray, qc: np.ndarray, dt_s: float) -> np.ndarray:
    """Discrete process-noise covariance of ``x' = A x + G w``, ``E[w w^T] = Qc delta(t)``.

    Van Loan (1978): ``expm([[-A, G Qc G^T], [0, A^T]] dt) = [[., F^-1 Q], [0, F^T]]``, so
    ``Q = F (F^-1 Q)``; exact, and symmetric up to rounding (symmetrised here).
    """
    n = a.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -a
    block[:n, n:] = g @ qc @ g.T
    block[n:, n:] = a.T
    e = _expm(block * dt_s)
    f = e[n:, n:].T
    q = f @ e[:n, n:]
    return 0.5 * (q + q.T)
