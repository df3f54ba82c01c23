"""The Navigator: the MCU's estimation path from raw readings to the 12-state vector."""

import math

import numpy as np
import pytest

from firmware_sim.estimation.navigator import NavConfig, Navigator
from firmware_sim.sensors.bmp280 import Bmp280Reading
from firmware_sim.sensors.bno055 import Bno055Reading
from firmware_sim.sensors.gnss import GnssReading


def imu(t_us, heading=23.0, gyro=(5.0, 0.0, 0.0)):
    return Bno055Reading(t_us, heading, 1.0, -2.0, gyro, (0.0, 0.0, 0.0))


def test_arming_needs_imu_gnss_and_baro():
    nav = Navigator()
    with pytest.raises(RuntimeError):
        nav.arm()
    nav.on_imu(imu(0))
    nav.on_gnss(GnssReading(0, 0, False, *[math.nan] * 5))
    nav.on_baro(Bmp280Reading(0, 101000.0))
    assert not nav.gnss_fix and not nav.ready_to_arm
    nav.on_gnss(GnssReading(0, 0, True, 59.35, 18.07, 30.0, 0.0, 0.0))
    assert nav.ready_to_arm
    origin = nav.arm()
    assert (origin.lat_deg, origin.ref_pressure_pa) == (59.35, 101000.0)
    nav.disarm()
    assert not nav.armed and not nav.ready_to_arm


def test_state12_while_disarmed_has_attitude_and_filtered_rates_only():
    nav = Navigator(NavConfig(declination_deg=7.0))
    for k in range(5):
        nav.on_imu(imu(k * 10_000))
    x = nav.state12()
    assert x[0:3] == pytest.approx([math.radians(1.0), math.radians(-2.0), math.radians(30.0)])
    # Constant 5 deg/s about sensor x = FRD p; the filter starts settled on it.
    assert x[3:6] == pytest.approx([math.radians(5.0), 0.0, 0.0])
    assert np.all(x[6:] == 0.0)

