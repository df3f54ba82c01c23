"""Play a CAN log onto a bus at its own timing times a speed factor (a paced sender).

python-can's ``MessageSync`` replays at the recorded timing but has no speed factor; this does
the same with one, and ``speed=math.inf`` sends as fast as the bus takes frames.  It is the far
end of a live-bus test or demonstration (a thread playing a log onto a ``virtual`` bus that a
:class:`~groundstation.can.source.BusCarSource` reads); the ground station itself never sleeps
on a log: it polls a :class:`~groundstation.can.source.LogCarSource` on its own clock.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import can

from protocol.errors import ConfigError

from .log_reader import CanLogReader

#: Sleeps shorter than this are not worth a system call.
MIN_SLEEP_S = 1e-4


@dataclass(frozen=True)
class ReplayReport:
    """What a replay sent.

    Attributes
    ----------
    frames_sent, send_errors : int
    error : str or None
        The log's own trouble (it ended early, ...), one line.
    stopped : bool
        Stopped from outside before the end of the log.
    """

    frames_sent: int
    send_errors: int
    error: str | None
    stopped: bool


def replay_to_bus(log: str | os.PathLike, bus: can.BusABC, *, speed: float = 1.0,
                  stop: threading.Event | None = None,
                  clock_s: Callable[[], float] = time.monotonic,
                  sleep: Callable[[float], object] = time.sleep) -> ReplayReport:
    """Send every frame of ``log`` onto ``bus``, ``(t - t_first) / speed`` after the start.

    Parameters
    ----------
    log : path
        Any format :class:`~groundstation.can.log_reader.CanLogReader` reads.
    bus : can.BusABC
        Not shut down here.
    speed : float
        > 0; ``math.inf`` for no pacing.
    stop : threading.Event, optional
        Set to end the replay early.
    clock_s, sleep : callable
        A monotonic clock in seconds and its sleep (tests pass fakes).

    Raises
    ------
    ConfigError
        The log cannot be opened, or the speed is not positive.
    """
    if not (speed > 0):
        raise ConfigError(f"replay speed must be positive, not {speed!r}")
    sent = errors = 0
    stopped = False
    with CanLogReader.open(log) as reader:
        start = clock_s()
        first: float | None = None
        for msg in reader:
            if stop is not None and stop.is_set():
                stopped = True
                break
            first = msg.timestamp if first is None else first
            if math.isfinite(speed):
                wait = start + (msg.timestamp - first) / speed - clock_s()
                if wait > MIN_SLEEP_S:
                    sleep(wait)
            try:
                bus.send(msg)
                sent += 1
            except (can.CanError, OSError):
                errors += 1  # a full transmit queue: this frame is lost, the next may go
        error = reader.error
    return ReplayReport(sent, errors, error, stopped)
