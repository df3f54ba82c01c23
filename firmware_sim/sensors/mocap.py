"""Motion capture: positions of body-fixed markers in the world, with Gaussian noise (AE353 DP4).

The AE353 course gives four markers at (+-0.25, 0, 0.046875) and (0, +-0.25, 0.046875) m in its
body frame, which (like its world) is z-up: x forward, y left, z up.  That frame maps to FRD by
(x, y, z) -> (x, -y, -z), the same diag(1, -1, -1) DESIGN.md uses for z-up course files, so the
markers sit 0.046875 m *above* the centre of mass (negative FRD z) and the course's "+y" marker
is on the left (negative FRD y).  The course's order is kept: +x, +y(left), -x, -y(right).  The
report's linearised C matrix (its §III.B) confirms this order and geometry: marker 1 moves in x
with pitch by +0.046875 and in z with pitch by -0.25, marker 2 in z with roll by +0.25.

Marker ``i`` is measured at ``p_ned + R(euler) m_i + n``, ``n ~ N(0, sigma^2 I)``.  With
``rotate_markers=False`` it is ``p_ned + m_i + n``: the course simulator's own behaviour (the
markers do not turn with the body), kept as a flag so results can be compared with the course.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from protocol.frames import BNO055_TO_FRD, rot_body_to_ned

if TYPE_CHECKING:  # the truth record is only a type here; no plant import at run time
    from firmware_sim.plant.truth import RigidBodyTruth

#: The AE353 markers in the course's z-up body frame (x fwd, y left, z up), m.
AE353_MARKERS_ZUP_M = ((0.25, 0.0, 0.046875), (0.0, 0.25, 0.046875),
                       (-0.25, 0.0, 0.046875), (0.0, -0.25, 0.046875))

#: The same markers in FRD: (x, -y, -z).  The map is diag(1, -1, -1), numerically the BNO055's.
AE353_MARKERS_FRD_M = tuple(tuple(float(c) for c in BNO055_TO_FRD @ np.array(m))
                            for m in AE353_MARKERS_ZUP_M)


def marker_positions_ned(pos_ned_m, euler_rad, markers_frd_m, *, rotate: bool = True
                         ) -> np.ndarray:
    """(n, 3) noiseless marker positions in NED for a body at ``pos_ned_m`` with ``euler_rad``."""
    body = np.asarray(markers_frd_m, dtype=float)
    if rotate:
        body = body @ rot_body_to_ned(*(float(a) for a in euler_rad)).T
    return np.asarray(pos_ned_m, dtype=float) + body


@dataclass(frozen=True)
class MocapConfig:
    """Motion-capture parameters (AE353 DP4 unless noted)."""

    rate_hz: float = 100.0                 # the course's 100 Hz loop
    sigma_m: float = 0.01                  # per coordinate, AE353 / DESIGN.md §6
    markers_frd_m: tuple[tuple[float, float, float], ...] = AE353_MARKERS_FRD_M
    rotate_markers: bool = True            # False reproduces the course simulator


@dataclass(frozen=True)
class MocapReading:
    """Measured marker positions.

    Attributes
    ----------
    t_us : int
    markers_ned_m : tuple of (x, y, z) tuples
        One NED position per marker, in the configured marker order, m.
    """

    t_us: int
    markers_ned_m: tuple[tuple[float, float, float], ...]

    def flat(self) -> np.ndarray:
        """The measurement vector ``[m1x, m1y, m1z, m2x, ...]`` (n*3,), m."""
        return np.asarray(self.markers_ned_m, dtype=float).ravel()


class Mocap:
    """Seeded motion-capture model; call :meth:`sample` every ``period_us``."""

    def __init__(self, config: MocapConfig, rng: np.random.Generator):
        self.config = config
        self.period_us = round(1e6 / config.rate_hz)
        self._rng = rng

    def sample(self, truth: RigidBodyTruth) -> MocapReading:
        cfg = self.config
        pts = marker_positions_ned(truth.pos_ned_m, truth.euler_rad, cfg.markers_frd_m,
                                   rotate=cfg.rotate_markers)
        pts = pts + self._rng.normal(0.0, cfg.sigma_m, pts.shape)
        return MocapReading(truth.t_us, tuple(tuple(float(c) for c in p) for p in pts))
