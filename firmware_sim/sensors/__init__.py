"""Seeded sensor models: each a pure class built from a frozen config and one Generator.

Every model has ``period_us`` and ``sample(truth) -> Reading`` (a frozen dataclass whose first
field is ``t_us``); the MCU task schedules the calls.
"""

from .bmp280 import Bmp280, Bmp280Config, Bmp280Reading, altitude_m
from .bno055 import Bno055, Bno055Config, Bno055Reading, ImuFrd, to_frd
from .gnss import Gnss, GnssConfig, GnssReading
from .magnetometer import Magnetometer, MagnetometerConfig, MagnetometerReading, true_yaw_rad
from .mocap import AE353_MARKERS_FRD_M, Mocap, MocapConfig, MocapReading

__all__ = [
    "AE353_MARKERS_FRD_M", "Bmp280", "Bmp280Config", "Bmp280Reading", "Bno055", "Bno055Config",
    "Bno055Reading", "Gnss", "GnssConfig", "GnssReading", "ImuFrd", "Magnetometer",
    "MagnetometerConfig", "MagnetometerReading", "Mocap", "MocapConfig", "MocapReading",
    "altitude_m", "to_frd", "true_yaw_rad",
]
