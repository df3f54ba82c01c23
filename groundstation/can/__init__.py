"""The test car's CAN bus: logs (python-can's readers by suffix), a live bus, a paced replay,
and :func:`open_car_source`, the pull API that turns frames into the car's measurements
(:mod:`groundstation.follow.measurements`).  The DBC codec is :mod:`protocol.can_dbc`."""

from .assembler import EPOCH_WINDOW_US, AssemblyStats, MeasurementAssembler
from .bus import BusSpec, open_bus
from .log_reader import LOG_FORMATS, CanLogReader, LogFormat, log_format_for
from .replay import ReplayReport, replay_to_bus
from .source import (
    BusCarSource,
    CarSource,
    CarSourceStats,
    LogCarSource,
    open_car_source,
)

__all__ = [
    "EPOCH_WINDOW_US", "AssemblyStats", "MeasurementAssembler",
    "BusSpec", "open_bus",
    "LOG_FORMATS", "CanLogReader", "LogFormat", "log_format_for",
    "ReplayReport", "replay_to_bus",
    "BusCarSource", "CarSource", "CarSourceStats", "LogCarSource", "open_car_source",
]
