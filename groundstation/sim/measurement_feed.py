"""Sensors outside the link, sampled in lockstep: what a mission's observer is given.

A motion-capture system (AE353) or the Leuven case's output sensor watches the simulated plant
and hands the ground station *typed measurements*
(:class:`~groundstation.missions.measurements.MarkerMeasurement`,
:class:`~groundstation.missions.measurements.OutputMeasurement`), never the truth: the feed
samples the plant on the vehicle's scheduler, adds the sensor's noise from its own seeded
generator and queues the measurement in :attr:`MeasurementFeed.inbox`, which the ground
station drains when it answers the vehicle's next state.  On the nRF24 link that is a few
milliseconds later, as a camera system on Ethernet beside a radio link would be.

Sensors are chosen by kind (:data:`SENSORS`): ``markers`` needs a preset with ``[mocap]``;
``outputs`` measures ``[x, y, z, roll, pitch, yaw]`` with the Leuven case's ``R_v``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from firmware_sim.sensors.mocap import MocapConfig
from protocol.errors import ConfigError
from protocol.preset import VehicleParams

from ..estimation.leuven_observer import LEUVEN_R_V
from ..missions.measurements import MarkerMeasurement, OutputMeasurement

#: Sensors sample before the vehicle's own cycle at the same microsecond (its state sources
#: sample at -10 too; insertion order puts the vehicle's first).
FEED_PRIORITY = -9


@dataclass(frozen=True)
class PoseNow:
    """The part of the truth a pose sensor reads (what :meth:`Mocap.sample` takes)."""

    t_us: int
    pos_ned_m: np.ndarray
    euler_rad: np.ndarray


#: The rotation of markers that do not turn with the body, row by row.
_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


class MarkerSensor:
    """The preset's motion-capture markers (:class:`firmware_sim.sensors.mocap.Mocap`);
    ``rotate_markers=False`` is the course simulator's quirk (markers that do not turn with
    the body).

    :meth:`sample` is :meth:`Mocap.sample` in plain floats, drawing the same noise in the same
    order (a test holds them equal): it runs every cycle of every trial.
    """

    def __init__(self, params: VehicleParams, rng: np.random.Generator, *,
                 rotate_markers: bool = True):
        if params.mocap is None:
            raise ConfigError(f"preset {params.name} has no [mocap] markers", key="--sensors")
        self.config = MocapConfig(rate_hz=params.rates.mcu_hz, sigma_m=params.mocap.sigma_m,
                                  markers_frd_m=params.mocap.markers_frd_m,
                                  rotate_markers=rotate_markers)
        self._rng = rng
        self._markers = [tuple(float(c) for c in m) for m in params.mocap.markers_frd_m]
        self._sigma_m = self.config.sigma_m
        self._noise_shape = (len(self._markers), 3)

    def sample(self, t_us: int, x: np.ndarray) -> MarkerMeasurement:
        roll, pitch, yaw, _, _, _, _, _, _, pn, pe, pd = x[:12].tolist()
        if self.config.rotate_markers:
            cr, sr = math.cos(roll), math.sin(roll)
            cp, sp = math.cos(pitch), math.sin(pitch)
            cy, sy = math.cos(yaw), math.sin(yaw)
            r00, r01, r02 = cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy
            r10, r11, r12 = cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy
            r20, r21, r22 = -sp, sr * cp, cr * cp
        else:
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = _IDENTITY
        noise = self._rng.normal(0.0, self._sigma_m, self._noise_shape).tolist()
        return MarkerMeasurement(t_us, tuple([
            (pn + r00 * mx + r01 * my + r02 * mz + nx,
             pe + r10 * mx + r11 * my + r12 * mz + ny,
             pd + r20 * mx + r21 * my + r22 * mz + nz)
            for (mx, my, mz), (nx, ny, nz) in zip(self._markers, noise, strict=True)]))


class OutputSensor:
    """Position and attitude with the Leuven case's white noise (its ``R_v``)."""

    def __init__(self, params: VehicleParams, rng: np.random.Generator):
        self._sigma = np.sqrt(np.diag(LEUVEN_R_V))
        self._rng = rng

    def sample(self, t_us: int, x: np.ndarray) -> OutputMeasurement:
        y = np.concatenate([x[9:12], x[0:3]]) + self._rng.normal(0.0, 1.0, 6) * self._sigma
        return OutputMeasurement(t_us, tuple(y.tolist()))


SENSORS: dict[str, Callable[..., object]] = {"markers": MarkerSensor, "outputs": OutputSensor}


def sensor_kind_for(params: VehicleParams) -> str:
    """The preset's own sensors: its mocap markers when it has them, else the outputs."""
    return "markers" if params.mocap is not None else "outputs"


class MeasurementFeed:
    """Samples ``sensor`` every ``period_us`` on ``scheduler`` from ``state()`` (the plant's
    16 states) and queues what it measures in :attr:`inbox` (bounded: the newest ``depth``)."""

    def __init__(self, scheduler, sensor, state: Callable[[], np.ndarray], period_us: int,
                 *, depth: int = 16):
        self.inbox: deque = deque(maxlen=depth)
        self.samples = 0
        self._sensor = sensor
        self._state = state
        scheduler.every(period_us, self._sample, priority=FEED_PRIORITY, name="sensor-feed")

    def _sample(self, now_us: int) -> None:
        self.samples += 1
        self.inbox.append(self._sensor.sample(now_us, self._state()))
