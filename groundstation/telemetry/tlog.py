"""Telemetry as a MAVLink ``.tlog``: 8-byte big-endian µs timestamp, then the raw packet.

That is the format pymavlink's ``mavlogdump.py``, MAVExplorer and QGroundControl read.  Every
record is flushed as it is written, so a log stays readable up to its last whole record after a
crash.  The vehicle's state is logged as the messages a Pixhawk would send (HEARTBEAT, ATTITUDE,
LOCAL_POSITION_NED, SERVO_OUTPUT_RAW, POSITION_TARGET_LOCAL_NED, STATUSTEXT), under the vehicle's
ids (system 1, component 1), so standard tools plot a home-built Arduino drone like any other.
"""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

from protocol.errors import ConfigError
from protocol.frames import rot_body_to_ned
from protocol.mavlink import MavlinkCodec, mavlink_messages
from protocol.state_packets import StateSample

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Appends timestamped packets to a ``.tlog`` file (created with its parent folder)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "ab", buffering=0)  # unbuffered: each record lands whole
        except OSError as exc:
            raise ConfigError(f"cannot open telemetry log ({exc.strerror})",
                              source=str(path)) from exc
        self.records = 0

    def write(self, unix_us: int, packet: bytes) -> None:
        self._fh.write(_STAMP.pack(int(unix_us)) + packet)
        self.records += 1

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()


def read_tlog(path: str | os.PathLike) -> list[tuple[int, object]]:
    """(unix_us, message) pairs of a tlog, with our parser; a torn last record is ignored."""
    data = Path(path).read_bytes()
    codec = MavlinkCodec(255, 190)
    out = []
    pos = 0
    while pos + _STAMP.size < len(data):
        (stamp,) = _STAMP.unpack_from(data, pos)
        pos += _STAMP.size
        length = _packet_length(data, pos)
        if length is None or pos + length > len(data):
            break
        for msg in codec.parse(data[pos:pos + length]):
            out.append((stamp, msg))
        pos += length
    return out


def _packet_length(data: bytes, pos: int) -> int | None:
    if pos >= len(data):
        return None
    if data[pos] == 0xFD and pos + 10 <= len(data):  # MAVLink 2
        signed = data[pos + 2] & 0x01
        return 12 + data[pos + 1] + (13 if signed else 0)
    if data[pos] == 0xFE and pos + 6 <= len(data):   # MAVLink 1
        return 8 + data[pos + 1]
    return None


class TelemetryLogger:
    """Turns what the ground station sees each cycle into MAVLink records in a tlog.

    Parameters
    ----------
    writer : TlogWriter
    epoch_us : int
        Unix time (µs) of ground-station time 0, so records carry real timestamps.
    """

    def __init__(self, writer: TlogWriter, *, epoch_us: int):
        self.writer = writer
        self.epoch_us = int(epoch_us)
        self.vehicle = MavlinkCodec(1, 1)
        self.gcs = MavlinkCodec(255, 190)
        self._mav = mavlink_messages()
        self._last_heartbeat_us: int | None = None

    def _put(self, now_us: int, codec: MavlinkCodec, message) -> None:
        self.writer.write(self.epoch_us + now_us, codec.pack(message))

    def state(self, now_us: int, sample: StateSample, *, mode_index: int = 0,
              armed: bool = False) -> None:
        """The drone's reported state (and a 1 Hz HEARTBEAT)."""
        m, v = self._mav, self.vehicle.mav
        boot_ms = (now_us // 1000) & 0xFFFFFFFF
        if self._last_heartbeat_us is None or now_us - self._last_heartbeat_us >= 1_000_000:
            self._last_heartbeat_us = now_us
            base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (m.MAV_MODE_FLAG_SAFETY_ARMED
                                                          if armed else 0)
            self._put(now_us, self.vehicle, v.heartbeat_encode(
                m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_GENERIC, base, mode_index,
                m.MAV_STATE_ACTIVE if armed else m.MAV_STATE_STANDBY))
        self._put(now_us, self.vehicle, v.attitude_encode(
            boot_ms, sample.roll_rad, sample.pitch_rad, sample.yaw_rad, sample.p_rad_s,
            sample.q_rad_s, sample.r_rad_s))
        rot = rot_body_to_ned(sample.roll_rad, sample.pitch_rad, sample.yaw_rad)
        vel = rot @ (sample.u_m_s, sample.v_m_s, sample.w_m_s)
        self._put(now_us, self.vehicle, v.local_position_ned_encode(
            boot_ms, _f(sample.x_m), _f(sample.y_m), sample.z_m, *map(float, vel)))

    def pwm(self, now_us: int, pwm_us) -> None:
        """The pulses the ground station sent (as the vehicle's servo outputs)."""
        pulses = [int(p) for p in pwm_us] + [0] * 4
        self._put(now_us, self.vehicle, self.vehicle.mav.servo_output_raw_encode(
            now_us & 0xFFFFFFFF, 0, *pulses[:8]))

    def setpoint(self, now_us: int, pos_ned_m, yaw_rad: float) -> None:
        m = self._mav
        self._put(now_us, self.gcs, self.gcs.mav.position_target_local_ned_encode(
            (now_us // 1000) & 0xFFFFFFFF, m.MAV_FRAME_LOCAL_NED, 0b100111111000,
            *map(float, pos_ned_m), 0, 0, 0, 0, 0, 0, float(yaw_rad), 0))

    def value(self, now_us: int, name: str, value: float) -> None:
        """A NAMED_VALUE_FLOAT (``name`` at most 10 characters): figures of the ground station
        itself, which MAVExplorer plots beside the vehicle's."""
        self._put(now_us, self.gcs, self.gcs.mav.named_value_float_encode(
            (now_us // 1000) & 0xFFFFFFFF, name.encode("ascii")[:10], float(value)))

    def text(self, now_us: int, text: str, *, severity: int | None = None) -> None:
        """A STATUSTEXT (mode changes, LINK LOST, failsafe)."""
        m = self._mav
        sev = m.MAV_SEVERITY_INFO if severity is None else severity
        self._put(now_us, self.gcs, self.gcs.mav.statustext_encode(
            sev, text.encode("ascii", "replace")[:50]))

    def close(self) -> None:
        self.writer.close()


def _f(value: float | None) -> float:
    return math.nan if value is None else float(value)
