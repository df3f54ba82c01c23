"""The chi-square innovation gate of the position filter, decided on floats.

Only the gate's verdict reaches the filter, never the normalised innovation squared (NIS) itself,
so the NIS may be computed any way that gives the same verdict.  For the one- and two-row
measurements of :class:`~.position_kf.PositionKf` (each row of ``H`` picks one state) it is a few
float operations, against numpy's ``solve`` and four matrix products; within a hair of the gate
(where rounding could tip the verdict) the numpy form decides, so the verdict is always the one
the numpy form gives.
"""

from __future__ import annotations

import numpy as np

#: Relative distance from the gate below which the numpy form decides.  The float form differs
#: from it by rounding only (~1e-15 relative on these well-conditioned 1x1 and 2x2 systems).
_MARGIN = 1e-9


def exceeds_gate(z: np.ndarray, x: np.ndarray, p: np.ndarray, r: np.ndarray, h: np.ndarray,
                 picks: tuple[int, ...], gate: float) -> bool:
    """Whether the NIS ``y' S^-1 y`` (``y = z - H x``, ``S = H P H' + R``) exceeds ``gate``.

    Parameters
    ----------
    z : ndarray (k, 1)
        The measurement, k = 1 or 2.
    x, p : ndarray (n, 1), (n, n)
        State and covariance.
    r, h : ndarray (k, k), (k, n)
        Measurement noise and model; row ``i`` of ``h`` is one at ``picks[i]``, zero elsewhere.
    picks : tuple of int
        The state each measurement row picks.
    gate : float
        The NIS threshold (dimensionless).
    """
    nis = _nis_floats(z, x, p, r, picks)
    if abs(nis - gate) > _MARGIN * gate:      # False for NaN as well: numpy decides then
        return nis > gate
    innov = z - h @ x
    s = h @ p @ h.T + r
    return (innov.T @ np.linalg.solve(s, innov)).item() > gate


def _nis_floats(z: np.ndarray, x: np.ndarray, p: np.ndarray, r: np.ndarray,
                picks: tuple[int, ...]) -> float:
    if len(picks) == 1:
        (i,) = picks
        y = z.item(0) - x.item(i)
        return y * y / (p.item(i, i) + r.item(0, 0))
    i, j = picks
    y0, y1 = z.item(0) - x.item(i), z.item(1) - x.item(j)
    a, b = p.item(i, i) + r.item(0, 0), p.item(i, j) + r.item(0, 1)
    c, d = p.item(j, i) + r.item(1, 0), p.item(j, j) + r.item(1, 1)
    det = a * d - b * c
    if det == 0.0:
        return float("nan")
    return (d * y0 * y0 - (b + c) * y0 * y1 + a * y1 * y1) / det
