"""What the mission controllers are given besides the link's state: typed sensor measurements.

A measurement is a frozen value with its sample time first (PX4's rule), produced by whatever
senses the vehicle from outside or on board (a motion-capture system, an output sensor) and
consumed by the ground station's observers and by user controllers.  Nothing here knows whether
the vehicle is simulated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MarkerMeasurement:
    """Motion-capture marker positions at ``t_us`` (AE353): one NED position per marker, m,
    in the vehicle's marker order."""

    t_us: int
    markers_ned_m: tuple[tuple[float, float, float], ...]

    def vector(self) -> np.ndarray:
        """``[m1x, m1y, m1z, m2x, ...]`` (3 n,), m."""
        # flattened as floats first: numpy parses a flat list faster than nested tuples
        return np.array([c for marker in self.markers_ned_m for c in marker], dtype=float)


@dataclass(frozen=True)
class OutputMeasurement:
    """The Leuven case's measured outputs at ``t_us``: ``[x, y, z]`` NED (m) and
    ``[roll, pitch, yaw]`` (rad), with the sensor's noise."""

    t_us: int
    y6: tuple[float, float, float, float, float, float]

    def vector(self) -> np.ndarray:
        return np.array(self.y6, dtype=float)
