"""One flight's record: the MAVLink ``.tlog`` and the serial traffic log beside it.

:class:`FlightRecorder` sees a flight from two sides:

* the bytes: :meth:`FlightRecorder.tap` wraps the link's transport and keeps a copy of every
  byte read and written; they are deframed (with a framer of its own) into traffic-log lines;
* the flight: :meth:`FlightRecorder.capture` wraps the link's state handler and notes each
  cycle's state, PWM answer and setpoint, cheaply, while the answer is on its way.

Nothing is written while a cycle is being answered: :meth:`FlightRecorder.record`, called after
each poll, writes what was noted (tlog: ATTITUDE, LOCAL_POSITION_NED, SERVO_OUTPUT_RAW,
POSITION_TARGET_LOCAL_NED per state, a 1 Hz HEARTBEAT, STATUSTEXT for mode changes, refusals and
link events).  Both files are flushed record by record, so a crash loses at most the records of
the poll under way.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from protocol.serial_frame import DROP_CAUSES, MAX_ENCODED_LEN, SerialFramer

from ..teleop.modes import Mode
from .tlog import TelemetryLogger, TlogWriter
from .traffic_log import TrafficLog

MODE_INDEX = {mode: index for index, mode in enumerate(Mode)}


def traffic_path_for(tlog_path: str | os.PathLike) -> Path:
    """Where the traffic log of ``flight.tlog`` goes: ``flight.serial.log`` beside it."""
    path = Path(tlog_path)
    return path.with_name(path.stem + ".serial.log")


def default_log_path(folder: str | os.PathLike = "runs") -> Path:
    """``runs/<local time>.tlog``, e.g. ``runs/20250101-120000.tlog`` (unique in the folder)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = Path(folder) / f"{stamp}.tlog"
    n = 1
    while path.exists():
        n += 1
        path = Path(folder) / f"{stamp}-{n}.tlog"
    return path


class _TappedTransport:
    """A transport whose traffic the recorder also sees (same bytes, same results)."""

    def __init__(self, inner, recorder: FlightRecorder):
        self.inner = inner
        self._recorder = recorder

    def write(self, data: bytes) -> int:
        n = self.inner.write(data)
        if n:
            self._recorder._tx += data[:n]
        return n

    def read_available(self) -> bytes:
        data = self.inner.read_available()
        if data:
            self._recorder._rx += data
        return data

    def close(self) -> None:
        close = getattr(self.inner, "close", None)
        if close is not None:
            close()


class FlightRecorder:
    """Writes a flight's tlog and traffic log (see the module docstring).

    Parameters
    ----------
    tlog_path : path
        The ``.tlog`` file (appended to; its folder is created).
    traffic_path : path, optional
        The traffic log; :func:`traffic_path_for` by default.
    epoch_us : int, optional
        Unix time (µs) of the flight clock's 0: records then carry real timestamps.  Default:
        now minus nothing, i.e. the flight clock is taken to start at the recorder's creation.

    Raises
    ------
    ConfigError
        A log file cannot be opened.
    """

    def __init__(self, tlog_path: str | os.PathLike, traffic_path=None, *,
                 epoch_us: int | None = None):
        self.tlog_path = Path(tlog_path)
        self.traffic_path = Path(traffic_path) if traffic_path else traffic_path_for(tlog_path)
        if epoch_us is None:
            epoch_us = time.time_ns() // 1000
        self.telemetry = TelemetryLogger(TlogWriter(self.tlog_path), epoch_us=epoch_us)
        try:
            self.traffic = TrafficLog(self.traffic_path)
        except BaseException:
            self.telemetry.close()  # do not leave the tlog open behind a failed start
            raise
        self._rx = bytearray()
        self._tx = bytearray()
        self._rx_framer = SerialFramer()
        self._tx_framer = SerialFramer()
        self._rx_synced = False
        self._rx_head = bytearray()
        self._drops_seen = dict.fromkeys(DROP_CAUSES, 0)
        self._cycles: list[tuple[int, object, tuple, object]] = []
        self._timeline_seen = self._keys_seen = 0
        self._lost = False
        self._failsafe_events = 0
        self.closed = False

    # ------------------------------------------------------------------ wiring

    def set_epoch(self, epoch_us: int) -> None:
        """Unix time (µs) of the flight clock's 0, once the clock has started."""
        self.telemetry.epoch_us = int(epoch_us)

    def tap(self, transport):
        """``transport`` with its bytes copied to the traffic log."""
        return _TappedTransport(transport, self)

    def capture(self, handler, autopilot, pilot):
        """``handler`` (the link's state handler) noting each answered cycle."""
        cycles = self._cycles

        def noted(l_pkt: bytes, q_pkt: bytes, now_us: int):
            answer = handler(l_pkt, q_pkt, now_us)
            if answer is not None and autopilot.last_sample is not None:
                cycles.append((now_us, autopilot.last_sample, autopilot.loop.last_pwm_us,
                               pilot.reference))
            return answer

        return noted

    # ------------------------------------------------------------------ writing

    def record(self, session, now_us: int) -> None:
        """Write what happened since the last call (call after each ``session.poll``)."""
        if self.closed:
            return
        self._traffic(now_us)
        tel, pilot = self.telemetry, session.pilot
        for t_us, sample, pwm_us, ref in self._cycles:
            tel.state(t_us, sample, mode_index=MODE_INDEX[pilot.mode], armed=bool(sample.armed))
            tel.pwm(t_us, pwm_us)
            if ref is not None:
                tel.setpoint(t_us, ref.pos_ned_m, ref.yaw_rad)
        self._cycles.clear()
        for t_us, mode, cause in pilot.timeline[self._timeline_seen:]:
            tel.text(t_us, f"mode {mode.value} ({cause})")
        self._timeline_seen = len(pilot.timeline)
        for t_us, result in session.keys[self._keys_seen:]:
            if result.status == "refused":
                tel.text(t_us, f"refused {result.key}: {result.message}", severity=4)
        self._keys_seen = len(session.keys)
        self._link_events(session, now_us)

    def note(self, now_us: int, text: str) -> None:
        """A free-form event (a debug link cut, the end of the session)."""
        if not self.closed:
            self.telemetry.text(now_us, text)

    def close(self, session=None, now_us: int | None = None) -> None:
        """Write what is left (and an end-of-flight STATUSTEXT), then close both files."""
        if self.closed:
            return
        if session is not None:
            t_us = now_us if now_us is not None else (session.now_us or 0)
            self.record(session, t_us)
            self.note(t_us, f"end: {session.end_reason or 'stopped'}, "
                            f"{session.pilot.mode.value}")
        self.closed = True
        self.telemetry.close()
        self.traffic.close()

    # ------------------------------------------------------------------ internals

    def _traffic(self, now_us: int) -> None:
        if self._rx:
            data = bytes(self._rx)
            self._rx.clear()
            if not self._rx_synced:
                data = self._sync(data, now_us)
            self._rx_framer.feed(data)
            self._frames(self._rx_framer, "rx", now_us)
            self._drops(now_us)
        if self._tx:
            self._tx_framer.feed(bytes(self._tx))
            self._tx.clear()
            self._frames(self._tx_framer, "tx", now_us)

    def _sync(self, data: bytes, now_us: int) -> bytes:
        """Up to the first delimiter: a whole frame, or the tail of one already under way when
        we started listening; the tail is skipped (as the link skips it), not a CRC error."""
        idx = data.find(b"\x00")
        if idx < 0:
            self._rx_head += data
            del self._rx_head[:-MAX_ENCODED_LEN]
            return b""
        head = bytes(self._rx_head) + data[:idx + 1]
        self._rx_head.clear()
        self._rx_synced = True
        probe = SerialFramer()
        probe.feed(head)
        self._frames(probe, "rx", now_us)
        return data[idx + 1:]

    def _frames(self, framer: SerialFramer, direction: str, now_us: int) -> None:
        while (frame := framer.next_frame()) is not None:
            self.traffic.frame(now_us, direction, frame.type, frame.payload)

    def _drops(self, now_us: int) -> None:
        stats = self._rx_framer.stats
        for cause in DROP_CAUSES:
            for _ in range(stats[cause] - self._drops_seen[cause]):
                self.traffic.drop(now_us, cause)
            self._drops_seen[cause] = stats[cause]

    def _link_events(self, session, now_us: int) -> None:
        link = session.link
        if link.lost != self._lost:
            self._lost = link.lost
            self.telemetry.text(now_us, "LINK LOST: no state from the drone" if link.lost
                                else "link back: states again", severity=2 if link.lost else 5)
        events = link.health_estimator.failsafe_events
        if events != self._failsafe_events:
            self._failsafe_events = events
            self.telemetry.text(now_us, "drone reports failsafe: motors off", severity=2)
