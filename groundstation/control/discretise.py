"""Continuous -> discrete state-space models for the ground station's designs.

One method, zero-order hold (the input held constant over each step, as the laptop's commands
are between cycles), shared by the LQR, the latency predictor, the observers and the loop-margin
analysis.  (The vehicle discretises its own filters in :mod:`firmware_sim`; the import rules
keep the two sides apart.)

The arithmetic is ``scipy.signal.cont2discrete``'s for ``method="zoh"`` (the same block matrix
and ``expm``, so the same bits), on scipy.linalg alone: scipy.signal costs a second to import.
The exponential comes from the design cache when these inputs were discretised before
(:mod:`protocol.design_cache`), so a warm start does not import scipy.linalg either.
"""

from __future__ import annotations

import numpy as np

from protocol.design_cache import cached_arrays


def zoh(a: np.ndarray, b: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH discretisation ``(Ad, Bd)`` of ``x' = A x + B u`` over steps of ``dt_s``.

    Parameters
    ----------
    a : ndarray (n, n)
        Continuous state matrix, 1/s.
    b : ndarray (n, m)
        Continuous input matrix (state units per input unit and second).
    dt_s : float
        Step, s (> 0).

    Returns
    -------
    ad : ndarray (n, n)
        ``expm(A dt)``.
    bd : ndarray (n, m)
        ``integral_0^dt expm(A s) ds B``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    n, m = b.shape
    block = np.vstack((np.hstack((a, b)), np.hstack((np.zeros((m, n)), np.zeros((m, m))))))
    scaled = dt_s * block
    (exponential,) = cached_arrays("expm", [scaled], lambda: [_expm(scaled)])
    em = exponential[:n, :]
    return em[:, :n], em[:, n:]


def _expm(a: np.ndarray) -> np.ndarray:
    from scipy.linalg import expm

    return expm(a)
