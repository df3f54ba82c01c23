"""Synthetic drives (tools.car_drive), their measurements, and CAN logs of them written by
tools/make_car_log.py, shared by the CAN tests (each made once per session)."""

import pytest

from tools.car_drive import generate_drive
from tools.car_sensors import car_measurements
from tools.make_car_log import make_car_log

SEED = 1
#: The full drive of the brief; most tests use a shorter one of the same seed.
LONG_S = 120.0
SHORT_S = 30.0


@pytest.fixture(scope="session")
def measurements_of():
    """``measurements_of(duration_s)``: what the car reports over the drive, time-ordered."""
    made = {}

    def make(duration_s=SHORT_S):
        if duration_s not in made:
            made[duration_s] = car_measurements(generate_drive(SEED, duration_s), SEED)
        return made[duration_s]

    return make


@pytest.fixture(scope="session")
def car_logs(tmp_path_factory):
    """``car_logs(suffix=".blf", duration_s=SHORT_S, **make_car_log_options) -> (path,
    LogSummary)``, each distinct log written once."""
    folder = tmp_path_factory.mktemp("car_logs")
    made = {}

    def make(suffix=".blf", duration_s=SHORT_S, **kwargs):
        key = (suffix, duration_s, tuple(sorted(kwargs.items())))
        if key not in made:
            path = folder / f"drive{len(made)}{suffix}"
            made[key] = (path, make_car_log(SEED, path, duration_s=duration_s, **kwargs))
        return made[key]

    return make
