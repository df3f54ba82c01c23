"""One flight's telemetry log, written from the session's events.

:class:`FlightRecorder` is a session listener: every event becomes MAVLink records in the
flight's ``.tlog`` (ATTITUDE, LOCAL_POSITION_NED, SERVO_OUTPUT_RAW and POSITION_TARGET_LOCAL_NED
per answered state, a 1 Hz HEARTBEAT, STATUSTEXT for mode changes, refusals, link events and the
end, NAMED_VALUE_FLOAT for the real-time loop's timing once a second).  The log is flushed record
by record, so a crash loses at most the record being written.  The link's own traffic log (the
serial link's ``*.serial.log``) is the link's business.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

from ..events import (
    CycleAnswered,
    FailsafeReported,
    FlightEnded,
    FlightEvent,
    KeyPressed,
    LinkBack,
    LinkLost,
    LoopReport,
    ModeChanged,
    Notice,
    PeerSeen,
)
from ..teleop.modes import Mode
from .tlog import TelemetryLogger, TlogWriter

MODE_INDEX = {mode: index for index, mode in enumerate(Mode)}


def default_log_path(folder: str | os.PathLike = "runs") -> Path:
    """``runs/<local time>.tlog``, e.g. ``runs/20250101-120000.tlog`` (unique in the folder)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = Path(folder) / f"{stamp}.tlog"
    n = 1
    while path.exists():
        n += 1
        path = Path(folder) / f"{stamp}-{n}.tlog"
    return path


class FlightRecorder:
    """Writes a flight's tlog from its events (see the module docstring).

    Parameters
    ----------
    tlog_path : path
        The ``.tlog`` file (appended to; its folder is created).
    epoch_us : int, optional
        Unix time (µs) of the session clock's 0, so records carry real timestamps; now by
        default (:meth:`set_epoch` once the clock has started).
    mode : Mode
        The pilot's mode before the first event.

    Raises
    ------
    ConfigError
        The log file cannot be opened.
    """

    def __init__(self, tlog_path: str | os.PathLike, *, epoch_us: int | None = None,
                 mode: Mode = Mode.DISARMED):
        self.tlog_path = Path(tlog_path)
        if epoch_us is None:
            epoch_us = time.time_ns() // 1000
        self.telemetry = TelemetryLogger(TlogWriter(self.tlog_path), epoch_us=epoch_us)
        self.mode = mode
        self.closed = False
        self._handlers: dict[type, Callable] = {
            CycleAnswered: self._cycle, ModeChanged: self._mode, KeyPressed: self._key,
            PeerSeen: self._text_of, Notice: self._notice, LinkLost: self._lost,
            LinkBack: self._back, FailsafeReported: self._failsafe, LoopReport: self._loop,
            FlightEnded: self._end,
        }

    def set_epoch(self, epoch_us: int) -> None:
        """Unix time (µs) of the session clock's 0, once the clock has started."""
        self.telemetry.epoch_us = int(epoch_us)

    def __call__(self, event: FlightEvent) -> None:
        """The session's listener."""
        handler = self._handlers.get(type(event))
        if handler is not None and not self.closed:
            handler(event)  # events it does not log (a vehicle's servo outputs) pass by

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self.telemetry.close()

    # ------------------------------------------------------------------ events

    def _cycle(self, e: CycleAnswered) -> None:
        tel, sample = self.telemetry, e.sample
        tel.state(e.t_us, sample, mode_index=MODE_INDEX[self.mode], armed=bool(sample.armed))
        tel.pwm(e.t_us, e.pwm_us)
        if e.setpoint_ned_m is not None:
            tel.setpoint(e.t_us, e.setpoint_ned_m, e.setpoint_yaw_rad)

    def _mode(self, e: ModeChanged) -> None:
        self.mode = e.mode
        self.telemetry.text(e.t_us, f"mode {e.mode.value} ({e.cause})")

    def _key(self, e: KeyPressed) -> None:
        r = e.result
        if r.status == "refused":
            self.telemetry.text(e.t_us, f"refused {r.key}: {r.message}", severity=4)

    def _text_of(self, e: PeerSeen) -> None:
        self.telemetry.text(e.t_us, f"link up: {e.text}", severity=5)

    def _notice(self, e: Notice) -> None:
        self.telemetry.text(e.t_us, e.text, severity=e.severity)

    def _lost(self, e: LinkLost) -> None:
        self.telemetry.text(e.t_us, "LINK LOST: no state from the drone", severity=2)

    def _back(self, e: LinkBack) -> None:
        self.telemetry.text(e.t_us, f"link back: states again after {e.lost_s:.1f} s",
                            severity=5)

    def _failsafe(self, e: FailsafeReported) -> None:
        self.telemetry.text(e.t_us, "drone reports failsafe: motors off", severity=2)

    def _loop(self, e: LoopReport) -> None:
        tel = self.telemetry
        for key, name in (("interval_ms", "loop"), ("latency_ms", "lat")):
            stats = e.summary.get(key)
            if stats:
                tel.value(e.t_us, f"{name}_p99", stats["p99"])
                tel.value(e.t_us, f"{name}_max", stats["max"])
        tel.value(e.t_us, "late_cyc", e.summary["late_cycles"])
        tel.value(e.t_us, "outages", e.summary["outages"])

    def _end(self, e: FlightEnded) -> None:
        self.telemetry.text(e.t_us, f"end: {e.reason}, {e.mode.value}")
