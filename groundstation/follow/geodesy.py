"""The local NED frame the follow mode works in, and fast conversions back to geodetic.

Conversion is pymap3d's (ellipsoidal WGS-84, agreeing with pyproj to 1e-9 m, FIELD-NOTES), not
the thesis's spherical haversine (eq. 2.32-2.33, ~3 m/km off east-west at these latitudes).
``geodetic2ned`` costs about 8 µs; ``ned2geodetic`` about 90 µs (it iterates), too slow for
every 100 Hz estimate, so :class:`NedToGeodetic` linearises it about the nearest node of a
25 m grid of anchors (second-order error ``d**2 / R``: 0.05 mm at the 18 m farthest from one).
"""

from __future__ import annotations

from dataclasses import dataclass

import pymap3d


@dataclass(frozen=True)
class GeodeticOrigin:
    """The origin of a local NED frame (WGS-84; height above the ellipsoid, m)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def to_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        """(north, east, down) of a geodetic point, m."""
        n, e, d = pymap3d.geodetic2ned(lat_deg, lon_deg, alt_m, self.lat_deg, self.lon_deg,
                                       self.alt_m)
        return float(n), float(e), float(d)

    def to_geodetic(self, north_m: float, east_m: float,
                    down_m: float = 0.0) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_m) of a local point (exact, slow: see the module docstring)."""
        lat, lon, alt = pymap3d.ned2geodetic(north_m, east_m, down_m, self.lat_deg,
                                             self.lon_deg, self.alt_m)
        return float(lat), float(lon), float(alt)


class NedToGeodetic:
    """Local (north, east) -> (lat, lon) at a fixed ``down``, linearised about grid anchors.

    Parameters
    ----------
    origin : GeodeticOrigin
    down_m : float
        The height of the converted points in the local frame (the car's ground).
    cell_m : float
        Anchors are the nodes of a grid this fine; a point is at most 0.71 cells from one.
    """

    def __init__(self, origin: GeodeticOrigin, down_m: float = 0.0, cell_m: float = 25.0):
        self.origin = origin
        self.down_m = down_m
        self.cell_m = cell_m
        self._anchor: tuple[float, float, float, float, float, float, float, float] | None = None

    def _reanchor(self, north_m: float, east_m: float) -> None:
        lat0, lon0, _ = self.origin.to_geodetic(north_m, east_m, self.down_m)
        lat_n, lon_n, _ = self.origin.to_geodetic(north_m + 1.0, east_m, self.down_m)
        lat_e, lon_e, _ = self.origin.to_geodetic(north_m, east_m + 1.0, self.down_m)
        self._anchor = (north_m, east_m, lat0, lon0, lat_n - lat0, lon_n - lon0,
                        lat_e - lat0, lon_e - lon0)

    def __call__(self, north_m: float, east_m: float) -> tuple[float, float]:
        """(lat_deg, lon_deg) of the local point."""
        # anchors sit on a grid, so the answer depends on the point alone, not on the order
        # points were asked in
        cell = self.cell_m
        n0, e0 = cell * round(north_m / cell), cell * round(east_m / cell)
        a = self._anchor
        if a is None or a[0] != n0 or a[1] != e0:
            self._reanchor(n0, e0)
            a = self._anchor
        dn, de = north_m - a[0], east_m - a[1]
        return a[2] + a[4] * dn + a[6] * de, a[3] + a[5] * dn + a[7] * de
