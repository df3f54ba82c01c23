"""The navigation origin fixed at arming: GNSS lat/lon/alt -> NED, pressure -> z.

While disarmed the MCU feeds every GNSS fix and barometer sample to an :class:`OriginCollector`;
at arming it calls :meth:`OriginCollector.freeze` and from then on converts with the returned
:class:`NavOrigin`.  Averaging the last fixes before arming takes the white part of the GNSS error
out of the origin (the slow part cannot be averaged away; it is common to origin and later fixes
for a while, which is what makes "NED from the arming point" better than absolute GNSS).

Conversion is pymap3d's ellipsoidal ``geodetic2ned``.  :func:`kth_eq12_ned` keeps the thesis's
spherical formulas (eq. 12) for comparison: about 3.6 m/km east and 1.9 m/km north off at 59 deg N,
a few decimetres over a 100 m field, i.e. not what broke the thesis's velocity estimate.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
import pymap3d

from firmware_sim.sensors.bmp280 import Bmp280Reading, altitude_m
from firmware_sim.sensors.gnss import GnssReading

#: The sphere radius eq. 12 implies (mean Earth radius), m.
KTH_EARTH_RADIUS_M = 6371000.0


@dataclass(frozen=True)
class NavOrigin:
    """Geodetic origin of the NED frame and the barometer's reference pressure.

    Attributes
    ----------
    lat_deg, lon_deg, alt_m : float
    ref_pressure_pa : float
        Pressure at the arming point; altitude is measured from it.
    """

    lat_deg: float
    lon_deg: float
    alt_m: float
    ref_pressure_pa: float

    def geodetic_to_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> np.ndarray:
        """NED position (m) of a geodetic point relative to the origin."""
        n, e, d = pymap3d.geodetic2ned(lat_deg, lon_deg, alt_m, self.lat_deg, self.lon_deg,
                                       self.alt_m)
        return np.array([float(n), float(e), float(d)])

    def gnss_ned(self, reading: GnssReading) -> np.ndarray:
        """NED position of a fix; raises ValueError for a reading without a fix."""
        if not reading.fix:
            raise ValueError("GNSS reading has no fix")
        return self.geodetic_to_ned(reading.lat_deg, reading.lon_deg, reading.alt_m)

    def baro_z_m(self, reading: Bmp280Reading) -> float:
        """NED z of the barometer's altitude above the arming point, m."""
        return -altitude_m(reading.pressure_pa, self.ref_pressure_pa)


class OriginCollector:
    """Keeps the last ``n_gnss`` fixes and ``n_baro`` pressures seen while disarmed.

    Parameters
    ----------
    n_gnss : int
        Fixes averaged into the origin (20 = the last 2 s at 10 Hz).
    n_baro : int
        Pressure samples averaged into the reference (50 = 2 s at 25 Hz).
    """

    def __init__(self, n_gnss: int = 20, n_baro: int = 50):
        self._fixes: deque[tuple[float, float, float]] = deque(maxlen=n_gnss)
        self._pressures: deque[float] = deque(maxlen=n_baro)

    def add_gnss(self, reading: GnssReading) -> None:
        if reading.fix:
            self._fixes.append((reading.lat_deg, reading.lon_deg, reading.alt_m))

    def add_baro(self, reading: Bmp280Reading) -> None:
        self._pressures.append(reading.pressure_pa)

    @property
    def ready(self) -> bool:
        """At least one fix and one pressure: arming may proceed."""
        return bool(self._fixes) and bool(self._pressures)

    def freeze(self) -> NavOrigin:
        """The averaged origin; raises RuntimeError if not :attr:`ready`."""
        if not self.ready:
            raise RuntimeError("no GNSS fix or no barometer sample before arming")
        lat, lon, alt = (float(v) for v in np.mean(np.array(self._fixes), axis=0))
        return NavOrigin(lat, lon, alt, float(np.mean(self._pressures)))


def kth_eq12_ned(lat_deg: float, lon_deg: float, alt_m: float, lat0_deg: float,
                 lon0_deg: float, alt0_m: float, radius_m: float = KTH_EARTH_RADIUS_M
                 ) -> np.ndarray:
    """KTH eq. 12 (north, west, up on a sphere), returned as NED for comparison:
    ``X = r sin(lat - lat0)``, ``Y = -r cos(lat) (lon - lon0)``, ``Z = alt - alt0``."""
    x_north = radius_m * math.sin(math.radians(lat_deg - lat0_deg))
    y_west = -radius_m * math.cos(math.radians(lat_deg)) * math.radians(lon_deg - lon0_deg)
    z_up = alt_m - alt0_m
    return np.array([x_north, -y_west, -z_up])
