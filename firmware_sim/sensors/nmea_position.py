"""A GNSS position as the NMEA sentences carry it: NED from a fixed origin to WGS84 latitude,
longitude and height, rounded to the sentences' last digit.

pymap3d's ``ned2geodetic`` is the reference, and at ~0.2 ms a call it was most of a GNSS
sample's cost.  The conversion here (the origin's ECEF position and NED axes computed once, the
latitude iterated to convergence) agrees with pymap3d to ~1e-8 of the rounding step (measured
over +-3 km and 500 m of height: 3e-14 deg, 5e-9 m), so after the rounding the two give the same
bits.  Where a value lies within :data:`TIE_MARGIN` steps of a half step, or rounds to zero (whose
sign would follow the last bit), pymap3d converts instead: the rounded result is always pymap3d's.
"""

from __future__ import annotations

import math

import pymap3d

from .noise import quantise_float

#: Distance from a rounding tie (in rounding steps) inside which pymap3d converts, 1e4 times the
#: largest disagreement measured.
TIE_MARGIN = 1e-4

_WGS84 = pymap3d.Ellipsoid.from_name("wgs84")
_A_M = _WGS84.semimajor_axis
_E2 = 1.0 - (_WGS84.semiminor_axis / _A_M) ** 2
_ITERATIONS = 6          # the latitude converges in 3-4 near the surface


class NmeaPosition:
    """NED offsets from one origin, rounded as GGA rounds them.

    Parameters
    ----------
    lat0_deg, lon0_deg, alt0_m : float
        The origin (geodetic, ellipsoidal height in m).
    latlon_lsb_deg, alt_lsb_m : float
        The rounding steps of latitude/longitude (deg) and height (m).
    """

    def __init__(self, lat0_deg: float, lon0_deg: float, alt0_m: float, latlon_lsb_deg: float,
                 alt_lsb_m: float):
        self._origin = (lat0_deg, lon0_deg, alt0_m)
        self._lsb = (latlon_lsb_deg, latlon_lsb_deg, alt_lsb_m)
        lat, lon = math.radians(lat0_deg), math.radians(lon0_deg)
        sla, cla, slo, clo = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
        n0 = _A_M / math.sqrt(1.0 - _E2 * sla * sla)
        self._ecef0 = ((n0 + alt0_m) * cla * clo, (n0 + alt0_m) * cla * slo,
                       (n0 * (1.0 - _E2) + alt0_m) * sla)
        # ECEF components of the origin's north, east and down axes
        self._axes = ((-sla * clo, -sla * slo, cla), (-slo, clo, 0.0),
                      (-cla * clo, -cla * slo, -sla))

    def rounded(self, n_m: float, e_m: float, d_m: float) -> tuple[float, float, float]:
        """Latitude (deg), longitude (deg) and height (m) of a NED point, each rounded to its
        step: ``quantise(pymap3d.ned2geodetic(...))`` bit for bit."""
        geo = self._geodetic(n_m, e_m, d_m)
        if not all(_clear_of_ties(v, lsb) for v, lsb in zip(geo, self._lsb, strict=True)):
            geo = tuple(float(v) for v in pymap3d.ned2geodetic(n_m, e_m, d_m, *self._origin))
        return tuple(quantise_float(v, lsb) for v, lsb in zip(geo, self._lsb, strict=True))

    def _geodetic(self, n_m: float, e_m: float, d_m: float) -> tuple[float, float, float]:
        (xn, yn, zn), (xe, ye, ze), (xd, yd, zd) = self._axes
        x0, y0, z0 = self._ecef0
        x = x0 + xn * n_m + xe * e_m + xd * d_m
        y = y0 + yn * n_m + ye * e_m + yd * d_m
        z = z0 + zn * n_m + ze * e_m + zd * d_m
        p = math.hypot(x, y)
        lat = math.atan2(z, p * (1.0 - _E2))
        for _ in range(_ITERATIONS):
            s = math.sin(lat)
            n = _A_M / math.sqrt(1.0 - _E2 * s * s)
            lat = math.atan2(z, p - _E2 * n * math.cos(lat))     # p (1 - e2 N / (N + h))
        s = math.sin(lat)
        height = p / math.cos(lat) - _A_M / math.sqrt(1.0 - _E2 * s * s)
        return math.degrees(lat), math.degrees(math.atan2(y, x)), height


def _clear_of_ties(value: float, lsb: float) -> bool:
    """Far enough from a half step (and from rounding to zero) that any value within the two
    conversions' disagreement rounds the same way."""
    steps = value / lsb
    if not math.isfinite(steps) or abs(steps) < 0.5 + TIE_MARGIN:
        return False
    return abs(steps - math.floor(steps) - 0.5) > TIE_MARGIN
