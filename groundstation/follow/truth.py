"""The car's true track, when it is known (a generated drive's truth CSV), for the figures.

The file has a header row and one row per sample with at least ``t_s``, ``lat_deg`` and
``lon_deg`` (``tools/make_car_log.py --truth`` writes it).
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass

import numpy as np
import pymap3d

from protocol.errors import ConfigError


@dataclass(frozen=True)
class CarTruth:
    """Times (s from the drive's start) and WGS-84 positions of the car."""

    t_s: np.ndarray
    lat_deg: np.ndarray
    lon_deg: np.ndarray

    @classmethod
    def read(cls, path: str | os.PathLike) -> CarTruth:
        """Read a truth CSV.

        Raises
        ------
        ConfigError
            Unreadable, empty, a missing column or a value that is not a number.
        """
        try:
            with open(path, newline="", encoding="utf-8") as src:
                rows = list(csv.DictReader(src))
            t = np.array([float(r["t_s"]) for r in rows])
            lat = np.array([float(r["lat_deg"]) for r in rows])
            lon = np.array([float(r["lon_deg"]) for r in rows])
        except OSError as exc:
            raise ConfigError(f"cannot read the truth file ({exc.strerror})",
                              source=str(path)) from None
        except (KeyError, ValueError, TypeError) as exc:
            raise ConfigError(f"not a car truth file (needs t_s, lat_deg, lon_deg: {exc})",
                              source=str(path)) from None
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise ConfigError("not a car truth file (fewer than two rows, or times that do "
                              "not increase)", source=str(path))
        return cls(t, lat, lon)

    def in_frame(self, origin) -> tuple[np.ndarray, np.ndarray]:
        """(north_m, east_m) arrays in the local frame of ``origin`` (a GeodeticOrigin)."""
        n, e, _ = pymap3d.geodetic2ned(self.lat_deg, self.lon_deg, origin.alt_m,
                                       origin.lat_deg, origin.lon_deg, origin.alt_m)
        return np.asarray(n, float), np.asarray(e, float)
