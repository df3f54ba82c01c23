"""The GNSS model's NMEA position is pymap3d's ``ned2geodetic`` rounded, bit for bit, also where
a value sits on a rounding tie (there pymap3d itself converts)."""

import numpy as np
import pymap3d
import pytest

from firmware_sim.sensors.nmea_position import NmeaPosition
from firmware_sim.sensors.noise import quantise

LSB_DEG = 1e-4 / 60.0


def _reference(ned, origin, lsb):
    geo = pymap3d.ned2geodetic(*ned, *origin)
    return [repr(float(quantise(v, step))) for v, step in zip(geo, lsb, strict=True)]


@pytest.mark.parametrize("origin", [(59.3498, 18.0707, 30.0), (-33.9, 151.2, 5.0),
                                    (0.2, -0.1, 0.0), (78.2, 15.6, 400.0)])
def test_rounded_positions_are_pymap3ds_over_a_field(origin):
    rng = np.random.default_rng(1)
    nmea = NmeaPosition(*origin, LSB_DEG, 0.1)
    for _ in range(1500):
        ned = (*rng.uniform(-3000.0, 3000.0, 2).tolist(), float(rng.uniform(-500.0, 50.0)))
        assert [repr(v) for v in nmea.rounded(*ned)] == _reference(ned, origin, (LSB_DEG,
                                                                                  LSB_DEG, 0.1))


def test_a_value_on_a_rounding_tie_rounds_as_pymap3ds_does():
    origin, rng = (59.3498, 18.0707, 30.0), np.random.default_rng(2)
    for _ in range(300):
        ned = (*rng.uniform(-100.0, 100.0, 2).tolist(), float(rng.uniform(-50.0, 0.0)))
        lat, lon, alt = (float(v) for v in pymap3d.ned2geodetic(*ned, *origin))
        k = int(rng.integers(1, 10_000))
        # steps chosen so each value lies on a half step, to the last bits
        lsb = (lat / (k + 0.5), lon / (k + 0.5), abs(alt) / (k + 0.5))
        nmea = NmeaPosition(*origin, lsb[0], lsb[2])
        got = nmea.rounded(*ned)
        assert [repr(v) for v in got] == _reference(ned, origin, (lsb[0], lsb[0], lsb[2]))
