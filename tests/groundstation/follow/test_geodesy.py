"""The local frame's conversions against pymap3d's exact ones."""

import numpy as np
import pymap3d
import pytest

from groundstation.follow.geodesy import GeodeticOrigin, NedToGeodetic


def test_fast_conversion_matches_the_exact_one_over_kilometres():
    origin = GeodeticOrigin(55.8712, 12.864, 38.0)
    fast = NedToGeodetic(origin)
    rng = np.random.default_rng(0)
    for north, east in rng.uniform(-2000.0, 2000.0, (300, 2)):
        lat, lon, _ = pymap3d.ned2geodetic(north, east, 0.0, 55.8712, 12.864, 38.0)
        got = fast(north, east)
        assert got == pytest.approx((lat, lon), abs=2e-9)      # 0.2 mm
    # the answer does not depend on what was asked before
    assert NedToGeodetic(origin)(812.3, -77.7) == fast(812.3, -77.7)


def test_to_ned_inverts_to_geodetic():
    origin = GeodeticOrigin(-33.9, 151.2, 10.0)
    lat, lon, alt = origin.to_geodetic(123.4, -56.7, -8.0)
    assert origin.to_ned(lat, lon, alt) == pytest.approx((123.4, -56.7, -8.0), abs=1e-6)
