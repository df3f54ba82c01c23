"""What the assembled Arduino vehicle (:mod:`firmware_sim.vehicle`) can be asked for, importable
without the radio, MCU and estimator modules it is built from: a flight over the ideal link
needs these and nothing else of it."""

from __future__ import annotations

import numpy as np

from firmware_sim.plant.spikes import MotorSpikes, SpikeSpec
from protocol.preset import VehicleParams

#: ``SeedSequence(seed).spawn(N_STREAMS)`` children, by role (append new roles at the end so
#: existing streams keep their numbers)
STREAM_AIR, STREAM_SERIAL, STREAM_SENSORS, STREAM_SPIKES = 0, 1, 2, 3
N_STREAMS = 4

#: What the drone reports: the plant's truth (tests), our Kalman filter, or the thesis's.
ESTIMATORS = ("truth", "kf", "kth-kf")


def spike_train(spec: SpikeSpec | None, params: VehicleParams,
                seed: np.random.SeedSequence) -> MotorSpikes | None:
    """The spike train of ``spec`` on the plant's step grid, from its own stream."""
    if spec is None:
        return None
    return MotorSpikes(spec, np.random.default_rng(seed), params.rates.plant_step_us)
