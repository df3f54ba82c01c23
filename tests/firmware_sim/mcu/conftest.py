"""An assembled vehicle on a fresh scheduler, and the hover pulses of its preset."""

from __future__ import annotations

import pytest

from firmware_sim.scheduler import Scheduler
from firmware_sim.vehicle import ArduinoVehicle
from protocol.preset import load_preset

KTH = load_preset("kth")
AIRBORNE_STATE = [0.0] * 11 + [-5.0]


def hover_pwm(vehicle) -> tuple[int, ...]:
    plant = vehicle.plant
    return plant.actuation.pwm_from_command(plant.hover_command())


def build(**kwargs) -> tuple[Scheduler, ArduinoVehicle]:
    # these tests are about the firmware and the link: the state source is the plant itself
    kwargs.setdefault("estimator", "truth")
    if kwargs.get("airborne"):
        kwargs.setdefault("state12", AIRBORNE_STATE)
    sched = Scheduler()
    return sched, ArduinoVehicle(sched, KTH, **kwargs)


@pytest.fixture
def make_vehicle():
    return build
