"""The ground station's end of a MAVLink 2 link to a vehicle that flies itself (PROTOCOL.md §5).

A :class:`VehicleLink` over any datagram transport (UDP in real time, the embedded vehicle's
in-memory endpoint in lockstep).  Each poll takes what arrived through the sans-IO codec
(:class:`~protocol.mavlink.MavlinkCodec`: signing checked signature first, counters), keeps the
vehicle's newest ATTITUDE, HEARTBEAT, SYS_STATUS, SERVO_OUTPUT_RAW and gimbal attitude, and turns
every LOCAL_POSITION_NED into a :class:`~protocol.state_packets.StateSample` for the listener.
Its answer, a :class:`~groundstation.offboard.SetpointCommand`, goes out as MAVLink: the
position/velocity/heading target as SET_POSITION_TARGET_LOCAL_NED, the pilot's arm, disarm and
kill as COMPONENT_ARM_DISARM (GUIDED mode first; NAV_TAKEOFF with the first set-point after
arming, as an autopilot on the ground waits for it), the camera's aim as the gimbal manager's
GIMBAL_MANAGER_SET_PITCHYAW set-point (at most 20 Hz, repeated every second); commands are
repeated until the vehicle answers (COMMAND_ACK) or does what was asked.  The ground station's
own HEARTBEAT goes out at 1 Hz (the vehicle's GCS-loss failsafe listens for it), and the
streams it needs are requested once the vehicle is seen (a real autopilot streams little by
default).  The vehicle's home (its local frame's origin, from GLOBAL_POSITION_INT and
LOCAL_POSITION_NED) is announced once as a :class:`~groundstation.events.VehicleOrigin`.

LINK LOST: no state for ``lost_after_s``.  ``failsafe`` in the samples: the vehicle reports
MAV_STATE_CRITICAL or EMERGENCY (its failsafe is acting).
"""

from __future__ import annotations

import math
from collections import deque

import pymap3d

from protocol.frames import rot_body_to_ned
from protocol.mavlink import MavlinkCodec, SigningKey, mavlink_messages
from protocol.state_packets import sample_from_values

from ..commands import SetpointCommand
from ..events import (
    FailsafeReported,
    LinkBack,
    LinkLost,
    Notice,
    PeerSeen,
    ServoOutputs,
    VehicleOrigin,
)
from .base import LinkListener, LinkStatus, NullListener
from .mavlink_commands import CommandLedger, PendingCommand
from .mavlink_health import MavlinkLinkHealth

_m = mavlink_messages()

GCS_SYSTEM, GCS_COMPONENT = 255, 190
VEHICLE_SYSTEM, AUTOPILOT, GIMBAL_DEVICE = 1, 1, 154
LOST_AFTER_US = 500_000
HEARTBEAT_PERIOD_US = 1_000_000
#: The state rate in the health is the states of the last this many µs.
RATE_WINDOW_US = 1_000_000
#: ArduCopter's custom-mode numbers (the vehicle's HEARTBEAT.custom_mode).
MODE_NAMES = {0: "STABILIZE", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
              9: "LAND", 16: "POSHOLD"}
GUIDED = 4
#: The camera's aim: a new one at most this often, the same one again this often, µs.
AIM_PERIOD_US = 50_000
AIM_REPEAT_US = 1_000_000
#: The state stream's period (LOCAL_POSITION_NED at 50 Hz), µs.
STATE_PERIOD_US = 20_000
#: Streams requested from the vehicle, message id -> Hz.
STREAMS_HZ = {_m.MAVLINK_MSG_ID_ATTITUDE: 50, _m.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50,
              _m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10, _m.MAVLINK_MSG_ID_SYS_STATUS: 1,
              _m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 10}
#: Position, velocity and yaw set; acceleration and yaw rate ignored.
_TYPE_MASK = (_m.POSITION_TARGET_TYPEMASK_AX_IGNORE | _m.POSITION_TARGET_TYPEMASK_AY_IGNORE
              | _m.POSITION_TARGET_TYPEMASK_AZ_IGNORE
              | _m.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
#: COMPONENT_ARM_DISARM's param2 that forces a disarm in flight (a kill).
FORCE_DISARM = 21196
_STATUS_NAMES = {v: k.removeprefix("MAV_STATE_") for k, v in vars(_m).items()
                 if k.startswith("MAV_STATE_") and isinstance(v, int)}
_FAILSAFE_STATES = frozenset({_m.MAV_STATE_CRITICAL, _m.MAV_STATE_EMERGENCY})


class MavlinkLink:
    """See the module docstring.

    Parameters
    ----------
    transport
        A datagram transport (``send``, ``receive``).
    signing : SigningKey, optional
        Sign what we send; accept only correctly signed, fresh packets.
    epoch_us : int
        Unix time (µs) of the session clock's 0: signing timestamps follow it.
    traffic : TlogWriter, optional
        Every packet both ways, as a tlog (8-byte big-endian µs time + packet).
    lost_after_s, heartbeat_period_s : float
    """

    def __init__(self, transport, *, signing: SigningKey | None = None, epoch_us: int = 0,
                 traffic=None, lost_after_s: float = LOST_AFTER_US / 1e6,
                 heartbeat_period_s: float = HEARTBEAT_PERIOD_US / 1e6):
        self.transport = transport
        self.codec = MavlinkCodec(GCS_SYSTEM, GCS_COMPONENT, signing=signing)
        self.signed = signing is not None
        self.epoch_us = int(epoch_us)
        self.traffic = traffic
        self.listener: LinkListener = NullListener()
        self._lost_after_us = round(lost_after_s * 1e6)
        self._heartbeat_period_us = round(heartbeat_period_s * 1e6)
        self._next_heartbeat_us = 0
        self.lost = False
        self._peer_seen = False
        self._attitude = None
        self._heartbeat = None
        self._heartbeat_us: int | None = None
        self._sys_status = None
        self._gimbal = None
        self._last_state_us: int | None = None
        self._lost_since_us = 0
        self._states = 0
        self._arrivals: deque[int] = deque()
        self._failsafe = False
        self._failsafe_events = 0
        self.commands = CommandLedger()
        self._lost_events = self._recoveries = 0
        self.setpoints_sent = self.aims_sent = 0
        self._last_text: str | None = None
        self._took_off = False
        self._aim_deg: tuple[float, float] | None = None
        self._aim_sent_us: int | None = None
        self._next_aim_us = 0
        self._global = None
        self._origin: VehicleOrigin | None = None
        self._closed = False

    # ------------------------------------------------------------------ VehicleLink

    @property
    def peer_seen(self) -> bool:
        return self._peer_seen

    def poll(self, now_us: int) -> None:
        unix_us = self.epoch_us + now_us
        for datagram in self.transport.receive():
            if self.traffic is not None:
                self.traffic.write(unix_us, datagram)
            self.codec.feed_datagram(datagram, now_unix_us=unix_us)
            while (msg := self.codec.next_message()) is not None:
                self._dispatch(msg, now_us)
        self._watch_state_timeout(now_us)
        self._heartbeat_out(now_us)
        for pending in self.commands.due(now_us):
            self._send_command(pending, now_us)
        self._aim_out(now_us)

    def send(self, command: SetpointCommand, now_us: int) -> bool:
        """Send the answer to the newest state (see the module docstring)."""
        self._pilot_command(command.command, now_us)
        if command.gimbal_deg is not None:
            self._aim_deg = command.gimbal_deg
            self._aim_sent_us = None            # a new aim goes out as soon as allowed
        if command.pos_ned_m is None or not self._armed:
            self._took_off = False
            return True
        x, y, z = command.pos_ned_m
        if not self._took_off:
            # an autopilot on the ground idles in GUIDED until told to take off (to its own
            # take-off altitude); the pilot's set-points take over from there
            self._took_off = True
            self._command(_m.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, math.nan, math.nan, math.nan,
                                                   math.nan), now_us)
        vx, vy, vz = command.vel_ned_m_s or (0.0, 0.0, 0.0)
        self._put(self.codec.mav.set_position_target_local_ned_encode(
            (now_us // 1000) & 0xFFFFFFFF, VEHICLE_SYSTEM, AUTOPILOT,
            _m.MAV_FRAME_LOCAL_NED, _TYPE_MASK, x, y, z, vx, vy, vz, 0, 0, 0,
            command.yaw_rad if command.yaw_rad is not None else 0.0, 0), now_us)
        self.setpoints_sent += 1
        return True

    def _trim_arrivals(self, now_us: int) -> None:
        arrivals = self._arrivals
        while arrivals and arrivals[0] <= now_us - RATE_WINDOW_US:
            arrivals.popleft()

    def health(self, now_us: int) -> MavlinkLinkHealth:
        self._trim_arrivals(now_us)
        arrivals = self._arrivals
        stats = self.codec.stats
        vehicle = stats.senders.get((VEHICLE_SYSTEM, AUTOPILOT))
        hb, gimbal, status = self._heartbeat, self._gimbal, self._sys_status
        gimbal_pitch = gimbal_yaw = None
        if gimbal is not None:
            gimbal_pitch, gimbal_yaw = _pitch_yaw_deg(gimbal.q)
        return MavlinkLinkHealth(
            t_us=now_us,
            status=(LinkStatus.WAITING if self._last_state_us is None
                    else LinkStatus.LOST if self.lost else LinkStatus.UP),
            peer_seen=self._peer_seen, peer_format="mavlink2",
            states_received=self._states, states_missed=0 if vehicle is None else vehicle.lost,
            duplicates=0 if vehicle is None else vehicle.duplicates,
            state_rate_hz=float(len(arrivals)),
            loss_pct=None if vehicle is None else vehicle.loss_pct, rtt_ms=None,
            sent=self.commands.sent, acked=self.commands.acked, lost=self.commands.lost,
            crc_errors=stats.bad_crc, resyncs=stats.truncated,
            drops={"garbage_bytes": stats.garbage_bytes, "unknown": stats.unknown},
            failsafe=self._failsafe if hb is not None else None,
            failsafe_events=self._failsafe_events, failsafe_countdown_s=None,
            armed=None if hb is None else self._armed, lost_events=self._lost_events,
            recoveries=self._recoveries, last_error=None,
            heartbeat_age_s=None if self._heartbeat_us is None
            else (now_us - self._heartbeat_us) / 1e6,
            mode=None if hb is None else MODE_NAMES.get(hb.custom_mode, str(hb.custom_mode)),
            system_status=None if hb is None else _STATUS_NAMES.get(hb.system_status),
            denied=self.commands.denied, setpoints_sent=self.setpoints_sent,
            aims_sent=self.aims_sent,
            packets_received=stats.packets, bad_crc=stats.bad_crc,
            unsigned_rejected=stats.unsigned, bad_signature=stats.bad_signature,
            replayed=stats.replayed, signed=self.signed, gimbal_pitch_deg=gimbal_pitch,
            gimbal_yaw_deg=gimbal_yaw,
            vbat_v=None if status is None else status.voltage_battery / 1000.0,
            last_status_text=self._last_text)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.transport.close()
            if self.traffic is not None:
                self.traffic.close()

    # ------------------------------------------------------------------ incoming

    @property
    def _armed(self) -> bool:
        hb = self._heartbeat
        return hb is not None and bool(hb.base_mode & _m.MAV_MODE_FLAG_SAFETY_ARMED)

    def _dispatch(self, msg, now_us: int) -> None:
        header = msg.get_header()
        if header.srcSystem != VEHICLE_SYSTEM:
            return
        kind = msg.get_type()
        if header.srcComponent == GIMBAL_DEVICE:
            if kind == "GIMBAL_DEVICE_ATTITUDE_STATUS":
                self._gimbal = msg
            return
        if kind == "HEARTBEAT":
            self._on_heartbeat(msg, now_us)
        elif kind == "ATTITUDE":
            self._attitude = msg
        elif kind == "LOCAL_POSITION_NED":
            self._on_position(msg, now_us)
        elif kind == "SYS_STATUS":
            self._sys_status = msg
        elif kind == "GLOBAL_POSITION_INT":
            self._global = msg
        elif kind == "SERVO_OUTPUT_RAW":
            self.listener.on_link_event(ServoOutputs(now_us, (
                msg.servo1_raw, msg.servo2_raw, msg.servo3_raw, msg.servo4_raw)))
        elif kind == "COMMAND_ACK":
            self.commands.on_ack(msg)
        elif kind == "STATUSTEXT":
            self._last_text = msg.text
            self.listener.on_link_event(Notice(now_us, f"vehicle: {msg.text}",
                                               min(msg.severity, 6)))

    def _on_heartbeat(self, msg, now_us: int) -> None:
        if msg.type == _m.MAV_TYPE_GCS:
            return
        first = self._heartbeat is None
        self._heartbeat, self._heartbeat_us = msg, now_us
        failsafe = msg.system_status in _FAILSAFE_STATES
        if failsafe and not self._failsafe:
            self._failsafe_events += 1
            self.listener.on_link_event(FailsafeReported(now_us))
        self._failsafe = failsafe
        if first:
            self._peer_seen = True
            self.listener.on_link_event(PeerSeen(now_us, (
                f"the vehicle answers (MAVLink 2{', signed' if self.signed else ''}, "
                f"mode {MODE_NAMES.get(msg.custom_mode, msg.custom_mode)})")))
            for msg_id, hz in STREAMS_HZ.items():
                self._command(_m.MAV_CMD_SET_MESSAGE_INTERVAL,
                              (msg_id, 1e6 / hz, 0, 0, 0, 0, 0), now_us, key=msg_id)

    def _on_position(self, pos, now_us: int) -> None:
        att = self._attitude
        if att is None or self._heartbeat is None:
            return
        rot = rot_body_to_ned(att.roll, att.pitch, att.yaw)
        u, v, w = (rot.T @ (pos.vx, pos.vy, pos.vz)).tolist()
        status = self._sys_status
        sample = sample_from_values((
            self._states & 0xFF, pos.time_boot_ms & 0xFFFF, att.roll, att.pitch, att.yaw,
            att.rollspeed, att.pitchspeed, att.yawspeed, u, v, w, pos.x, pos.y, pos.z,
            None if status is None else status.voltage_battery / 1000.0, self._armed,
            self._failsafe, True, True))
        self._states += 1
        # trimmed here too: a headless flight may never ask for its health, and the stamps
        # of every state of a long flight would pile up (≈ 40 bytes each at 50 Hz)
        self._trim_arrivals(now_us)
        self._arrivals.append(now_us)
        if self._origin is None and self._global is not None:
            self._announce_origin(pos, now_us)
        self._last_state_us = now_us
        if self.lost:
            self.lost = False
            self._recoveries += 1
            self.listener.on_link_event(LinkBack(now_us, (now_us - self._lost_since_us) / 1e6))
        self.listener.on_state(sample, now_us)

    def _announce_origin(self, pos, now_us: int) -> None:
        """The geodetic point of the local frame's origin: the global position less the local
        one (both of the same instant, near enough at 50 and 10 Hz)."""
        g = self._global
        lat, lon, alt = pymap3d.ned2geodetic(-pos.x, -pos.y, -pos.z, g.lat / 1e7, g.lon / 1e7,
                                             g.alt / 1000.0)
        self._origin = VehicleOrigin(now_us, float(lat), float(lon), float(alt))
        self.listener.on_link_event(self._origin)

    # ------------------------------------------------------------------ outgoing

    def _pilot_command(self, command: str, now_us: int) -> None:
        armed = self._armed
        if command == "arm" and not armed:
            hb = self._heartbeat
            if hb is not None and hb.custom_mode != GUIDED:
                self._command(_m.MAV_CMD_DO_SET_MODE,
                              (_m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED, 0, 0, 0, 0, 0),
                              now_us)
            self._command(_m.MAV_CMD_COMPONENT_ARM_DISARM, (1, 0, 0, 0, 0, 0, 0), now_us)
        elif command in ("disarm", "kill") and armed:
            force = FORCE_DISARM if command == "kill" else 0
            self._command(_m.MAV_CMD_COMPONENT_ARM_DISARM, (0, force, 0, 0, 0, 0, 0), now_us)

    def _command(self, command: int, params: tuple, now_us: int, *, key: int | None = None,
                 target: int = AUTOPILOT) -> None:
        pending = self.commands.want(command, params, target, now_us, key=key)
        if pending is not None:
            self._send_command(pending, now_us)

    def _send_command(self, pending: PendingCommand, now_us: int) -> None:
        tries = self.commands.sending(pending, now_us)
        self._put(self.codec.mav.command_long_encode(
            VEHICLE_SYSTEM, pending.target, pending.command, tries & 0xFF, *pending.params),
            now_us)

    def _aim_out(self, now_us: int) -> None:
        """The camera's aim as GIMBAL_MANAGER_SET_PITCHYAW (a set-point: no answer): a new aim
        at most every :data:`AIM_PERIOD_US`, the same one again every :data:`AIM_REPEAT_US`
        (a lost datagram must not leave the camera where it was)."""
        if self._aim_deg is None or now_us < self._next_aim_us:
            return
        if self._aim_sent_us is not None and now_us - self._aim_sent_us < AIM_REPEAT_US:
            return
        pitch_deg, yaw_deg = self._aim_deg
        self._put(self.codec.mav.gimbal_manager_set_pitchyaw_encode(
            VEHICLE_SYSTEM, AUTOPILOT, 0, 0, math.radians(pitch_deg), math.radians(yaw_deg),
            math.nan, math.nan), now_us)
        self._aim_sent_us = now_us
        self._next_aim_us = now_us + AIM_PERIOD_US
        self.aims_sent += 1

    def _heartbeat_out(self, now_us: int) -> None:
        if now_us < self._next_heartbeat_us:
            return
        self._next_heartbeat_us = now_us + self._heartbeat_period_us
        self._put(self.codec.mav.heartbeat_encode(
            _m.MAV_TYPE_GCS, _m.MAV_AUTOPILOT_INVALID, 0, 0, _m.MAV_STATE_ACTIVE), now_us)

    def _put(self, message, now_us: int) -> None:
        unix_us = self.epoch_us + now_us
        data = self.codec.encode(message, now_unix_us=unix_us)
        if self.transport.send(data) and self.traffic is not None:
            self.traffic.write(unix_us, data)

    def _watch_state_timeout(self, now_us: int) -> None:
        if self._last_state_us is None or self.lost:
            return
        if now_us - self._last_state_us >= self._lost_after_us:
            self.lost = True
            self._lost_since_us = now_us
            self._lost_events += 1
            self.listener.on_link_event(LinkLost(now_us))


def _pitch_yaw_deg(q) -> tuple[float, float]:
    """Pitch (up positive) and yaw of a gimbal's attitude quaternion (w, x, y, z), deg."""
    w, x, y, z = q
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return math.degrees(pitch), math.degrees(yaw)
