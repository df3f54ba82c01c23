"""Decoded CAN frames to the car's measurements: GNSS epochs assembled, released in time order.

A pure class on its caller's clock: :meth:`MeasurementAssembler.push` takes one typed frame and
its time, :meth:`~MeasurementAssembler.pop_ready` returns the measurements complete by ``now_us``
(:mod:`groundstation.follow.measurements`), sorted by time.

A VBOX epoch is its 0x301 (satellites, latitude), then 0x302 (longitude, speed, heading) and
0x303 (altitude), sent back to back; its :class:`GnssFix` carries the 0x301's time.  The epoch
closes when all three are in, at the next 0x301, when ``epoch_window_us`` has passed since its
0x301, or at the end of the input.  An epoch without its 0x302 has no longitude and gives no fix
(counted in ``gnss_incomplete``); one without 0x303 gives a fix with ``alt_m=None``.  With fewer
than 3 satellites the VBOX sends only 0x301, zeroed: its fix (``usable`` False) is complete at
once.  A 0x302/0x303 outside an open epoch is counted (``vbox_orphans``) and dropped.

Chassis and wheel measurements are complete when their frame arrives; one that arrives while an
epoch is still open is held until the epoch closes, so that every list, and the sequence of
lists, is in time order (a few ms of delay, at most ``epoch_window_us``).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

from protocol.can_dbc import (
    ChassisYawAccelFrame,
    VboxAltitudeFrame,
    VboxLatitudeFrame,
    VboxLongitudeFrame,
    WheelSpeedFrame,
)

from ..follow.measurements import CarMeasurement, ChassisMotion, GnssFix, WheelSpeeds

#: A VBOX sends an epoch's frames within about a millisecond at 500 kbit/s; a fifth of the
#: 100 ms epoch is a generous wait for the rest of one.
EPOCH_WINDOW_US = 20_000
COUNTER_MODULO = 16


@dataclass
class AssemblyStats:
    """What the assembler made of the frames it was given."""

    gnss_epochs: int = 0        # fixes released, usable or not
    gnss_no_fix: int = 0        # of those, with fewer than 3 satellites
    gnss_incomplete: int = 0    # epochs dropped: no 0x302 (longitude) before they closed
    gnss_no_altitude: int = 0   # fixes released without their 0x303
    vbox_orphans: int = 0       # 0x302/0x303 with no open epoch (or repeated in one)
    chassis_frames: int = 0
    wheel_frames: int = 0
    counter_gaps: int = 0       # jumps of the 0x180 alive counter
    chassis_frames_missed: int = 0  # frames those jumps skipped (modulo 16)
    counter_repeats: int = 0    # the same counter twice: a repeated (or stuck) frame
    other_frames: int = 0       # DBC frames no measurement uses (VBOX 0x304-0x309, ...)


@dataclass
class _Epoch:
    t_us: int
    satellites: int
    lat_deg: float
    longitude: VboxLongitudeFrame | None = None
    altitude: VboxAltitudeFrame | None = None


@dataclass
class MeasurementAssembler:
    """Typed frames in, car measurements out in time order (see the module docstring)."""

    epoch_window_us: int = EPOCH_WINDOW_US
    stats: AssemblyStats = field(default_factory=AssemblyStats)

    def __post_init__(self) -> None:
        self._epoch: _Epoch | None = None
        self._held: list[tuple[int, int, CarMeasurement]] = []  # heap of (t_us, seq, m)
        self._seq = 0
        self._last_counter: int | None = None

    @property
    def pending(self) -> int:
        """Measurements held, plus an open epoch."""
        return len(self._held) + (self._epoch is not None)

    def push(self, frame, t_us: int) -> None:
        """One decoded frame (anything :meth:`CanDbcCodec.decode` returns) received at
        ``t_us``; times must not decrease."""
        self.close_due(t_us)
        match frame:
            case VboxLatitudeFrame():
                self._close_epoch()
                if frame.has_fix:
                    self._epoch = _Epoch(t_us, frame.satellites, frame.lat_deg)
                else:
                    self.stats.gnss_no_fix += 1
                    self.stats.gnss_epochs += 1
                    self._release(GnssFix(t_us, 0.0, 0.0, None, None, None, frame.satellites))
            case VboxLongitudeFrame():
                if self._epoch is None or self._epoch.longitude is not None:
                    self.stats.vbox_orphans += 1
                else:
                    self._epoch.longitude = frame
            case VboxAltitudeFrame():
                if self._epoch is None or self._epoch.altitude is not None:
                    self.stats.vbox_orphans += 1
                else:
                    self._epoch.altitude = frame
            case ChassisYawAccelFrame():
                self._count_chassis(frame.counter)
                self._release(ChassisMotion(t_us, frame.yaw_rate_rad_s, frame.accel_lon_m_s2,
                                            frame.accel_lat_m_s2, frame.counter))
            case WheelSpeedFrame():
                self.stats.wheel_frames += 1
                self._release(WheelSpeeds(t_us, frame.front_left_m_s, frame.front_right_m_s,
                                          frame.rear_left_m_s, frame.rear_right_m_s))
            case _:
                self.stats.other_frames += 1
        epoch = self._epoch
        if epoch is not None and epoch.longitude is not None and epoch.altitude is not None:
            self._close_epoch()

    def close_due(self, now_us: int) -> None:
        """Close an epoch whose window has passed by ``now_us``."""
        if self._epoch is not None and now_us - self._epoch.t_us >= self.epoch_window_us:
            self._close_epoch()

    def pop_ready(self, now_us: int) -> list[CarMeasurement]:
        """The measurements complete by ``now_us``, in time order (each returned once)."""
        self.close_due(now_us)
        barrier = self._epoch.t_us if self._epoch is not None else None
        out: list[CarMeasurement] = []
        held = self._held
        while held and (barrier is None or held[0][0] < barrier) and held[0][0] <= now_us:
            out.append(heapq.heappop(held)[2])
        return out

    def flush(self) -> list[CarMeasurement]:
        """The end of the input: close the open epoch and return everything held."""
        self._close_epoch()
        out = [m for _, _, m in sorted(self._held)]
        self._held.clear()
        return out

    def _release(self, measurement: CarMeasurement) -> None:
        heapq.heappush(self._held, (measurement.t_us, self._seq, measurement))
        self._seq += 1

    def _close_epoch(self) -> None:
        epoch, self._epoch = self._epoch, None
        if epoch is None:
            return
        lon = epoch.longitude
        if lon is None:
            self.stats.gnss_incomplete += 1
            return
        alt = epoch.altitude
        if alt is None:
            self.stats.gnss_no_altitude += 1
        self.stats.gnss_epochs += 1
        self._release(GnssFix(epoch.t_us, epoch.lat_deg, lon.lon_deg,
                              None if alt is None else alt.alt_m, lon.speed_m_s,
                              lon.heading_rad, epoch.satellites))

    def _count_chassis(self, counter: int) -> None:
        self.stats.chassis_frames += 1
        last, self._last_counter = self._last_counter, counter
        if last is None:
            return
        if counter == last:
            self.stats.counter_repeats += 1
            return
        skipped = (counter - last - 1) % COUNTER_MODULO
        if skipped:
            self.stats.counter_gaps += 1
            self.stats.chassis_frames_missed += skipped
