"""Arming origin: averaged fixes, pymap3d NED, barometer z, and the thesis's eq. 12 error."""

import math

import numpy as np
import pymap3d
import pytest

from firmware_sim.estimation.nav_origin import NavOrigin, OriginCollector, kth_eq12_ned
from firmware_sim.sensors.bmp280 import Bmp280Reading, isa_pressure_pa
from firmware_sim.sensors.gnss import GnssReading

LAT0, LON0, ALT0 = 59.3498, 18.0707, 30.0
WGS84_A, WGS84_E2 = 6378137.0, 6.69437999014e-3


def fix(lat, lon, alt, t_us=0, ok=True):
    return GnssReading(t_us, t_us, ok, lat, lon, alt, 0.0, 0.0)


def test_eq12_error_is_the_sphere_versus_ellipsoid_radius_ratio():
    s2 = math.sin(math.radians(LAT0)) ** 2
    n_radius = WGS84_A / math.sqrt(1 - WGS84_E2 * s2)            # prime vertical
    m_radius = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s2) ** 1.5   # meridian
    r = 6371000.0
    for ned, axis, radius in (((0.0, 1000.0, 0.0), 1, n_radius), ((1000.0, 0.0, 0.0), 0,
                                                                   m_radius)):
        lat, lon, alt = pymap3d.ned2geodetic(*ned, LAT0, LON0, ALT0)
        thesis = kth_eq12_ned(lat, lon, alt, LAT0, LON0, ALT0)
        assert ned[axis] - thesis[axis] == pytest.approx(1000.0 * (1 - r / radius), abs=0.05)
    # So: ~3.6 m per km east, ~1.9 m per km north here; over a 100 m field under 0.4 m.
    lat, lon, alt = pymap3d.ned2geodetic(60.0, 80.0, -5.0, LAT0, LON0, ALT0)
    err = np.linalg.norm(kth_eq12_ned(lat, lon, alt, LAT0, LON0, ALT0) - [60.0, 80.0, -5.0])
    assert 0.1 < err < 0.4


def test_origin_is_the_mean_of_the_last_fixes_and_pressures():
    col = OriginCollector(n_gnss=3, n_baro=2)
    assert not col.ready
    for k, lat in enumerate((59.0, 59.1, 59.2, 59.3)):
        col.add_gnss(fix(lat, 18.0, 30.0 + k))
    col.add_gnss(fix(math.nan, math.nan, math.nan, ok=False))      # ignored
    for p in (100000.0, 100010.0, 100020.0):
        col.add_baro(Bmp280Reading(0, p))
    origin = col.freeze()
    assert (origin.lat_deg, origin.lon_deg, origin.alt_m) == pytest.approx((59.2, 18.0, 32.0))
    assert origin.ref_pressure_pa == pytest.approx(100015.0)


def test_freeze_without_data_is_refused():
    with pytest.raises(RuntimeError):
        OriginCollector().freeze()


def test_gnss_and_baro_convert_to_ned_from_the_origin():
    origin = NavOrigin(LAT0, LON0, ALT0, isa_pressure_pa(ALT0))
    lat, lon, alt = pymap3d.ned2geodetic(12.0, -7.0, -3.0, LAT0, LON0, ALT0)
    assert origin.gnss_ned(fix(lat, lon, alt)) == pytest.approx([12.0, -7.0, -3.0], abs=1e-6)
    assert origin.baro_z_m(Bmp280Reading(0, isa_pressure_pa(ALT0 + 2.0))) == pytest.approx(-2.0)
    with pytest.raises(ValueError):
        origin.gnss_ned(fix(math.nan, math.nan, math.nan, ok=False))
