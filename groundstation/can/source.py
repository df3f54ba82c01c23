"""The car's measurements from a CAN log or a live bus: a pull API on the caller's clock.

::

    source = open_car_source("drive.blf")            # or BusSpec.parse("socketcan:can0")
    while not source.done:
        for m in source.poll(now_us):                # GnssFix, ChassisMotion, WheelSpeeds
            ...
    source.stats, source.error, source.summary()
    source.close()

A log is replayed on the caller's clock: its first frame is at ``start_us``, later ones at
``start_us + (t_log - t_first) / speed``, and :meth:`LogCarSource.poll` hands out everything
due by ``now_us`` (times in the caller's clock).  Real time is a wall clock calling ``poll``;
``--speed max`` is a lockstep clock stepping as fast as it likes, with ``speed=1`` so that the
measurements keep the log's intervals.  A live bus stamps frames with the ``now_us`` of the
poll that received them.

Every frame read is counted once: decoded, rejected (wrong length, out of range, undecodable,
a remote frame, a record the log reader could not parse), an unknown identifier, or an error
frame.  :attr:`~LogCarSource.error` is one line when the log was damaged (it ended early, or
records were skipped); what was read before and around the damage is still used.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Protocol

import can

from protocol.can_dbc import CanDbcCodec, UnknownCanFrame
from protocol.errors import ConfigError, DecodeError, FieldRangeError, TruncatedError

from ..follow.measurements import CarMeasurement
from .assembler import EPOCH_WINDOW_US, MeasurementAssembler
from .bus import BusSpec, open_bus
from .log_reader import CanLogReader

#: A live bus's poll reads at most this many frames (a flooded bus cannot stall the caller).
MAX_FRAMES_PER_POLL = 10_000

#: Why a frame was rejected, by the codec's error type (most specific first).
_REJECT_CAUSES: tuple[tuple[type[DecodeError], str], ...] = (
    (TruncatedError, "wrong_length"),
    (FieldRangeError, "out_of_range"),
    (DecodeError, "undecodable"),
)


#: A log's clock may leap ahead by at most this much between two frames (a day), µs.
MAX_TIME_LEAP_US = 86_400_000_000


@dataclass(frozen=True)
class CarSourceStats:
    """A snapshot of a source's counters.

    ``frames_read == frames_decoded + frames_rejected + unknown_ids + error_frames``;
    ``rejected`` splits ``frames_rejected`` by cause, ``unknown_by_id`` counts the unknown
    identifiers.  ``time_regressions``: log timestamps that stepped back or leapt ahead by more
    than :data:`MAX_TIME_LEAP_US` (held at the previous one); ``lines_ignored``: lines of a
    text log that gave no frame (header, comments, unknown text).  The rest are the
    assembler's counters (:class:`~.assembler.AssemblyStats`).
    """

    frames_read: int
    frames_decoded: int
    frames_rejected: int
    unknown_ids: int
    error_frames: int
    time_regressions: int
    lines_ignored: int | None
    rejected: Mapping[str, int]
    unknown_by_id: Mapping[int, int]
    gnss_epochs: int
    gnss_no_fix: int
    gnss_incomplete: int
    gnss_no_altitude: int
    vbox_orphans: int
    chassis_frames: int
    wheel_frames: int
    counter_gaps: int
    chassis_frames_missed: int
    counter_repeats: int
    other_frames: int

    def as_dict(self) -> dict:
        """Plain JSON values (identifiers as hex strings)."""
        out = asdict(self)
        out["rejected"] = dict(self.rejected)
        out["unknown_by_id"] = {f"0x{k:03X}": v for k, v in sorted(self.unknown_by_id.items())}
        return out


class CarSource(Protocol):
    """What the follow mode calls (see the module docstring)."""

    @property
    def done(self) -> bool: ...

    @property
    def error(self) -> str | None: ...

    @property
    def stats(self) -> CarSourceStats: ...

    def poll(self, now_us: int) -> list[CarMeasurement]: ...

    def summary(self) -> str: ...

    def close(self) -> None: ...


@dataclass
class _FrameIntake:
    """Decodes each CAN message with the codec, counts it, and hands the result on."""

    codec: CanDbcCodec
    assembler: MeasurementAssembler
    frames_read: int = 0
    frames_decoded: int = 0
    error_frames: int = 0
    rejected: Counter = field(default_factory=Counter)
    unknown_by_id: Counter = field(default_factory=Counter)

    def take(self, msg: can.Message, t_us: int) -> None:
        self.frames_read += 1
        if msg.is_error_frame:
            self.error_frames += 1
            return
        if msg.is_remote_frame:
            self.rejected["remote_frame"] += 1
            return
        try:
            frame = self.codec.decode(msg.arbitration_id, msg.data,
                                      is_extended_id=msg.is_extended_id)
        except DecodeError as exc:
            self.rejected[next(c for t, c in _REJECT_CAUSES if isinstance(exc, t))] += 1
            return
        if isinstance(frame, UnknownCanFrame):
            self.unknown_by_id[frame.arbitration_id] += 1
            return
        self.frames_decoded += 1
        self.assembler.push(frame, t_us)

    def snapshot(self, *, bad_records: int = 0, time_regressions: int = 0,
                 lines_ignored: int | None = None) -> CarSourceStats:
        rejected = dict(self.rejected)
        if bad_records:
            rejected["unparsable_record"] = bad_records
        unknown = sum(self.unknown_by_id.values())
        return CarSourceStats(
            frames_read=self.frames_read + bad_records, frames_decoded=self.frames_decoded,
            frames_rejected=sum(rejected.values()), unknown_ids=unknown,
            error_frames=self.error_frames, time_regressions=time_regressions,
            lines_ignored=lines_ignored, rejected=rejected,
            # the assembler's counters are plain ints: vars() copies them as asdict() would,
            # without its deep copy (a tenth of a small log's replay)
            unknown_by_id=dict(self.unknown_by_id), **vars(self.assembler.stats))


def _summary(label: str, s: CarSourceStats) -> str:
    text = (f"{label}: {s.frames_read} frames read, {s.frames_decoded} decoded, "
            f"{s.frames_rejected} rejected, {s.unknown_ids} unknown ids; "
            f"{s.gnss_epochs} GNSS epochs, {s.chassis_frames} chassis and "
            f"{s.wheel_frames} wheel frames")
    if s.rejected:
        text += " (rejected: " + ", ".join(f"{k} {v}" for k, v in sorted(s.rejected.items())) + ")"
    return text


class LogCarSource:
    """A CAN log replayed on the caller's clock (see the module docstring).

    Parameters
    ----------
    reader : CanLogReader
        Owned: closed by :meth:`close`.
    codec : CanDbcCodec
    speed : float
        Log seconds per caller second (> 0, finite).
    start_us : int
        The caller's time of the log's first frame.
    epoch_window_us : int
        How long a VBOX epoch waits for its frames (:mod:`.assembler`).
    """

    def __init__(self, reader: CanLogReader, codec: CanDbcCodec, *, speed: float = 1.0,
                 start_us: int = 0, epoch_window_us: int = EPOCH_WINDOW_US):
        if not (isinstance(speed, int | float) and math.isfinite(speed) and speed > 0):
            raise ConfigError(f"replay speed must be a positive number, not {speed!r}")
        self._reader = reader
        self._frames = iter(reader)
        self._speed = float(speed)
        self._start_us = int(start_us)
        self._assembler = MeasurementAssembler(epoch_window_us)
        self._intake = _FrameIntake(codec, self._assembler)
        self._next: tuple[can.Message, int] | None = None
        self._first_s: float | None = None
        self._last_rel_us = 0
        self._regressions = 0
        self._eof = False
        self._done = False

    @property
    def done(self) -> bool:
        """The whole log has been read and every measurement handed out."""
        return self._done

    @property
    def first_frame_s(self) -> float | None:
        """The log's timestamp of its first frame (seconds, as the file has it)."""
        return self._first_s

    @property
    def error(self) -> str | None:
        r = self._reader
        parts = []
        if r.bad_records:
            parts.append(f"{r.bad_records} unparsable record(s) skipped "
                         f"(first at {r.first_bad_record})")
        if r.error:
            parts.append(f"{r.error}; the {r.frames} frames before it were used")
        return f"{r.path}: " + "; ".join(parts) if parts else None

    @property
    def stats(self) -> CarSourceStats:
        r = self._reader
        return self._intake.snapshot(bad_records=r.bad_records,
                                     time_regressions=self._regressions,
                                     lines_ignored=r.lines_ignored)

    def summary(self) -> str:
        return _summary(os.fspath(self._reader.path), self.stats)

    def poll(self, now_us: int) -> list[CarMeasurement]:
        """Everything due by ``now_us`` on the caller's clock, in time order."""
        while not self._eof:
            item = self._peek()
            if item is None:
                break
            msg, t_us = item
            if t_us > now_us:
                break
            self._next = None
            self._intake.take(msg, t_us)
        if self._eof and not self._done:
            self._done = True
            return self._assembler.pop_ready(now_us) + self._assembler.flush()
        return self._assembler.pop_ready(now_us)

    def close(self) -> None:
        self._reader.close()

    def _peek(self) -> tuple[can.Message, int] | None:
        if self._next is None:
            msg = next(self._frames, None)
            if msg is None:
                self._eof = True
                return None
            self._next = (msg, self._caller_time(msg.timestamp))
        return self._next

    def _caller_time(self, timestamp_s: float) -> int:
        if self._first_s is None and math.isfinite(timestamp_s):
            self._first_s = timestamp_s
        rel = (timestamp_s - self._first_s) * 1e6 if self._first_s is not None else math.nan
        rel_us = round(rel) if math.isfinite(rel) else -1
        # a log's clock stepping back, or leaping ahead further than any logger pauses, or no
        # number at all (a garbled timestamp, which would otherwise hold the rest of the log
        # back for ever): counted, and time kept monotonic
        if not self._last_rel_us <= rel_us <= self._last_rel_us + MAX_TIME_LEAP_US:
            self._regressions += 1
            rel_us = self._last_rel_us
        self._last_rel_us = rel_us
        return self._start_us + round(rel_us / self._speed)


class BusCarSource:
    """A live bus, read without blocking at each poll; frames are stamped with the poll's
    ``now_us``.

    Parameters
    ----------
    bus : can.BusABC
    codec : CanDbcCodec
    owns_bus : bool
        Shut the bus down on :meth:`close`.
    """

    def __init__(self, bus: can.BusABC, codec: CanDbcCodec, *, owns_bus: bool,
                 label: str | None = None, epoch_window_us: int = EPOCH_WINDOW_US):
        self._bus = bus
        self._owns_bus = owns_bus
        self._label = label or str(getattr(bus, "channel_info", "CAN bus"))
        self._assembler = MeasurementAssembler(epoch_window_us)
        self._intake = _FrameIntake(codec, self._assembler)
        self._error: str | None = None
        self._closed = False

    @property
    def done(self) -> bool:
        """Closed, or the bus failed (:attr:`error` says how)."""
        return self._closed or self._error is not None

    @property
    def error(self) -> str | None:
        return self._error

    @property
    def stats(self) -> CarSourceStats:
        return self._intake.snapshot()

    def summary(self) -> str:
        return _summary(self._label, self.stats)

    def poll(self, now_us: int) -> list[CarMeasurement]:
        """Read what the bus has (at most :data:`MAX_FRAMES_PER_POLL`), stamped ``now_us``."""
        if self.done:
            return []
        for _ in range(MAX_FRAMES_PER_POLL):
            try:
                msg = self._bus.recv(timeout=0)
            except (can.CanError, OSError) as exc:
                self._error = f"{self._label}: the bus failed: {exc}"
                break
            if msg is None:
                break
            self._intake.take(msg, now_us)
        return self._assembler.pop_ready(now_us)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            if self._owns_bus:
                self._bus.shutdown()


def open_car_source(source: str | os.PathLike | BusSpec | can.BusABC,
                    dbc_paths=None, speed: float = 1.0, *, start_us: int = 0,
                    codec: CanDbcCodec | None = None,
                    epoch_window_us: int = EPOCH_WINDOW_US) -> LogCarSource | BusCarSource:
    """A car source for a log file, a bus to open, or an open bus (not shut down on close).

    Parameters
    ----------
    source : path, BusSpec or can.BusABC
    dbc_paths : iterable of paths, optional
        Added to the shipped DBC files (a message replaces one with its identifier).
    speed : float
        Replay speed of a log; a live bus runs at 1.
    start_us : int
        The caller's time of a log's first frame.
    codec : CanDbcCodec, optional
        Instead of loading the DBC files (``dbc_paths`` must then be None).

    Raises
    ------
    ConfigError
        Unknown log suffix, unreadable file or DBC, a bus that cannot be opened, a bad speed.
    """
    if codec is None:
        codec = CanDbcCodec.load(dbc_paths or ())
    elif dbc_paths:
        raise ConfigError("pass DBC files or a codec, not both")
    if isinstance(source, can.BusABC | BusSpec):
        if speed != 1.0:
            raise ConfigError("a live CAN bus cannot be replayed faster or slower")
        if isinstance(source, BusSpec):
            return BusCarSource(open_bus(source), codec, owns_bus=True, label=str(source),
                                epoch_window_us=epoch_window_us)
        return BusCarSource(source, codec, owns_bus=False, epoch_window_us=epoch_window_us)
    reader = CanLogReader.open(source)
    try:
        return LogCarSource(reader, codec, speed=speed, start_us=start_us,
                            epoch_window_us=epoch_window_us)
    except ConfigError:
        reader.close()
        raise
