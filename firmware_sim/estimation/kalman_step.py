"""The linear Kalman filter's two steps as pure functions: filterpy's arithmetic, nothing else.

filterpy's :class:`~filterpy.kalman.KalmanFilter` is the reference (the tests hold these equal
to it, bit for bit), but at 100 Hz on the drone its bookkeeping costs more than its algebra:
every ``predict`` copies the prior, every ``update`` deep-copies ``z`` and copies the
posterior, and a filter that replays delayed fixes must copy the state before every step.  These
functions do the same matrix products, in the same order and association, on arrays they never
modify in place: a state kept from before a step stays valid without a copy.

Shapes: ``x`` (n, 1), ``p`` (n, n), ``u`` (m, 1), ``z`` (k, 1), as filterpy keeps them.
"""

from __future__ import annotations

import numpy as np

_dot = np.dot
_inv = np.linalg.inv


def kf_predict(x: np.ndarray, p: np.ndarray, f: np.ndarray, b: np.ndarray, u: np.ndarray,
               q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x' = F x + B u``, ``P' = F P F' + Q`` (filterpy's ``predict(u, B, F, Q)``; its fading
    factor is 1, and multiplying by 1.0 is exact)."""
    return _dot(f, x) + _dot(b, u), _dot(_dot(f, p), f.T) + q


def kf_update(x: np.ndarray, p: np.ndarray, z: np.ndarray, r: np.ndarray, h: np.ndarray,
              eye: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The measurement update with the Joseph-form covariance (filterpy's
    ``update(z, R, H)``); ``eye`` is the n x n identity."""
    y = z - _dot(h, x)
    pht = _dot(p, h.T)
    s = _dot(h, pht) + r
    k = _dot(pht, _inv(s))
    i_kh = eye - _dot(k, h)
    return x + _dot(k, y), _dot(_dot(i_kh, p), i_kh.T) + _dot(_dot(k, r), k.T)
