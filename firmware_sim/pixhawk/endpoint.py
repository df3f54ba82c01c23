"""The Pixhawk's MAVLink side (PROTOCOL.md §5): system 1, autopilot component 1, gimbal device
component 154, one datagram port.

It reads what arrives on its port through a :class:`~protocol.mavlink.MavlinkCodec` (signed
when a key is set), dispatches each message by type, answers every COMMAND_LONG/COMMAND_INT with
a COMMAND_ACK (:mod:`.commands`), serves the parameter protocol, turns set-points and gimbal
messages into calls on the vehicle's services, and streams telemetry (:mod:`.telemetry`) at the
rates of the SR_* parameters (SET_MESSAGE_INTERVAL sets those).  Whoever sends to the vehicle is
answered: the port is one end of a datagram link whose other end (an in-process ground station,
or the UDP bridge of ``quadsim``) reaches the peers.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable

from firmware_sim.scheduler import Scheduler, Task
from protocol.frames import euler_from_quat
from protocol.mavlink import MavlinkCodec, SigningKey, mavlink_messages

from .commander import MavResult
from .commands import COMMAND_TABLES, CommandArgs, apply_pitch_yaw, set_custom_mode
from .datagram import DatagramEndpoint
from .gimbal import MavlinkComponent
from .messages import NAN
from .setpoints import setpoint_from_local_ned
from .telemetry import (
    AUTOPILOT_COMPONENT,
    BUILDERS,
    GIMBAL_COMPONENT,
    STREAMS,
    Services,
    gimbal_heartbeat,
    heartbeat,
)

M = mavlink_messages()
SYSTEM_ID = 1
#: Streams run after the control loop of the same microsecond.
STREAM_PRIORITY = 20
HEARTBEAT_PERIOD_US = 1_000_000
_ANSWERING = {0: AUTOPILOT_COMPONENT, AUTOPILOT_COMPONENT: AUTOPILOT_COMPONENT,
              GIMBAL_COMPONENT: GIMBAL_COMPONENT}


class MavlinkEndpoint:
    """The vehicle's MAVLink endpoint (module docstring).

    Parameters
    ----------
    scheduler : Scheduler
    port : DatagramEndpoint
        The vehicle's end of its datagram link.
    services : Services
    signing : SigningKey, optional
    epoch_unix_us : int
        Unix time of simulated time 0 (the signing clock).
    """

    def __init__(self, scheduler: Scheduler, port: DatagramEndpoint, services: Services, *,
                 signing: SigningKey | None = None, epoch_unix_us: int):
        self._sched = scheduler
        self.port = port
        self.services = services
        self.epoch_unix_us = int(epoch_unix_us)
        self.codec = MavlinkCodec(SYSTEM_ID, AUTOPILOT_COMPONENT, signing=signing)
        self.sent = Counter()
        self.ignored = Counter()
        self.command_results: Counter[tuple[str, str]] = Counter()
        self.setpoints = Counter()
        self.gcs_heartbeats = 0
        self._streams: dict[int, Task] = {}
        self._handlers: dict[str, Callable] = {
            "HEARTBEAT": self._on_heartbeat, "COMMAND_LONG": self._on_command_long,
            "COMMAND_INT": self._on_command_int, "PARAM_REQUEST_LIST": self._on_param_list,
            "PARAM_REQUEST_READ": self._on_param_read, "PARAM_SET": self._on_param_set,
            "SET_POSITION_TARGET_LOCAL_NED": self._on_position_target,
            "SET_MODE": self._on_set_mode,
            "GIMBAL_MANAGER_SET_PITCHYAW": self._on_gimbal_pitchyaw,
            "GIMBAL_MANAGER_SET_ATTITUDE": self._on_gimbal_attitude,
            "GIMBAL_DEVICE_SET_ATTITUDE": self._on_gimbal_attitude,
        }
        port.add_listener(self._on_arrival)
        scheduler.every(HEARTBEAT_PERIOD_US, self._heartbeats, priority=STREAM_PRIORITY,
                        name="mavlink-heartbeat")
        for msg_id in STREAMS:
            self._start_stream(msg_id)
        services.params.subscribe(self._on_param_changed)

    # -- sending ----------------------------------------------------------------------------
    def now_unix_us(self) -> int:
        return self.epoch_unix_us + self._sched.now_us()

    def send(self, message, component: int = AUTOPILOT_COMPONENT) -> None:
        """Encode ``message`` as ``component`` and send it as one datagram."""
        self.port.send(self.codec.encode(message, component_id=component,
                                         now_unix_us=self.now_unix_us()))
        self.sent[message.get_type()] += 1

    def send_now(self, msg_id: int) -> None:
        """Send one message of the :data:`~.telemetry.BUILDERS` table now."""
        builder, component = BUILDERS[msg_id]
        self.send(builder(self.services, self._sched.now_us()), component)

    def flush_texts(self) -> None:
        """Send the commander's pending STATUSTEXT lines."""
        texts = self.services.commander.texts
        while texts:
            severity, text = texts.popleft()
            self.send(M.MAVLink_statustext_message(severity, text.encode("ascii", "replace")[:50]))

    def _heartbeats(self, now_us: int) -> None:
        self.send(heartbeat(self.services, now_us), AUTOPILOT_COMPONENT)
        self.send(gimbal_heartbeat(self.services, now_us), GIMBAL_COMPONENT)

    def _start_stream(self, msg_id: int) -> None:
        old = self._streams.pop(msg_id, None)
        if old is not None:
            old.cancel()
        rate_hz = float(self.services.params[STREAMS[msg_id]])
        if rate_hz > 0:
            period_us = max(1_000, round(1e6 / rate_hz))
            self._streams[msg_id] = self._sched.every(
                period_us, lambda _now, m=msg_id: self.send_now(m), phase_us=period_us,
                priority=STREAM_PRIORITY, name=f"mavlink-stream-{msg_id}")

    def _on_param_changed(self, name: str, _value) -> None:
        for msg_id, param in STREAMS.items():
            if param == name:
                self._start_stream(msg_id)

    # -- receiving --------------------------------------------------------------------------
    def _on_arrival(self) -> None:
        codec = self.codec
        for datagram in self.port.receive():
            codec.feed_datagram(datagram, now_unix_us=self.now_unix_us())
            while (msg := codec.next_message()) is not None:
                handler = self._handlers.get(msg.get_type())
                if handler is None:
                    self.ignored[msg.get_type()] += 1
                else:
                    handler(msg)
        self.flush_texts()

    @staticmethod
    def _sender(msg) -> MavlinkComponent:
        return MavlinkComponent(msg.get_srcSystem(), msg.get_srcComponent())

    def _addressed(self, msg) -> int | None:
        """The component that answers a targeted message, or None if it is not for us."""
        if msg.target_system not in (0, SYSTEM_ID):
            self.ignored[f"{msg.get_type()} for system {msg.target_system}"] += 1
            return None
        component = _ANSWERING.get(msg.target_component)
        if component is None:
            self.ignored[f"{msg.get_type()} for component {msg.target_component}"] += 1
        return component

    def _on_heartbeat(self, msg) -> None:
        if msg.type == M.MAV_TYPE_GCS:
            self.gcs_heartbeats += 1
            self.services.failsafe.heartbeat(self._sched.now_us())

    def _on_command_long(self, msg) -> None:
        self._command(msg, CommandArgs(
            msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5,
                          msg.param6, msg.param7), self._sender(msg), msg.target_component))

    def _on_command_int(self, msg) -> None:
        self._command(msg, CommandArgs(
            msg.command, (msg.param1, msg.param2, msg.param3, msg.param4, msg.x / 1e7,
                          msg.y / 1e7, msg.z), self._sender(msg), msg.target_component,
            frame=msg.frame))

    def _command(self, msg, cmd: CommandArgs) -> None:
        component = self._addressed(msg)
        if component is None:
            return
        handler = COMMAND_TABLES[component].get(cmd.command)
        result = MavResult.UNSUPPORTED if handler is None else handler(self, cmd)
        self.command_results[(_command_name(cmd.command), result.name)] += 1
        self.send(M.MAVLink_command_ack_message(cmd.command, int(result), 0, 0,
                                                cmd.sender.system_id, cmd.sender.component_id),
                  component)

    def _on_set_mode(self, msg) -> None:
        if msg.target_system not in (0, SYSTEM_ID):
            return
        result = set_custom_mode(self, msg.base_mode, msg.custom_mode)
        self.command_results[("SET_MODE", result.name)] += 1
        sender = self._sender(msg)
        self.send(M.MAVLink_command_ack_message(M.MAVLINK_MSG_ID_SET_MODE, int(result), 0, 0,
                                                sender.system_id, sender.component_id))

    # -- parameters -------------------------------------------------------------------------
    def _param_value(self, index: int) -> None:
        params = self.services.params
        spec = params.specs[index]
        self.send(M.MAVLink_param_value_message(
            spec.name.encode("ascii"), float(params[spec.name]), int(spec.kind), len(params),
            index))

    def _params_for_us(self, msg) -> bool:
        return self._addressed(msg) == AUTOPILOT_COMPONENT

    def _on_param_list(self, msg) -> None:
        if self._params_for_us(msg):
            for index in range(len(self.services.params)):
                self._param_value(index)

    def _on_param_read(self, msg) -> None:
        if not self._params_for_us(msg):
            return
        params = self.services.params
        name = _param_name(msg.param_id)
        if msg.param_index >= 0:
            index = msg.param_index if msg.param_index < len(params) else None
        else:
            index = params.index(name) if name in params else None
        if index is None:
            self.ignored["PARAM_REQUEST_READ unknown"] += 1
            return
        self._param_value(index)

    def _on_param_set(self, msg) -> None:
        if not self._params_for_us(msg):
            return
        params = self.services.params
        name = _param_name(msg.param_id)
        if name not in params:
            self.ignored["PARAM_SET unknown"] += 1
            return
        if not params.set(name, msg.param_value):
            self.ignored["PARAM_SET refused"] += 1
            self.services.commander.texts.append((4, f"{name}: value refused"))
        self._param_value(params.index(name))    # the value now in force, changed or not

    # -- set-points and the gimbal ------------------------------------------------------------
    def _on_position_target(self, msg) -> None:
        if self._addressed(msg) != AUTOPILOT_COMPONENT:
            return
        est = self.services.estimate.latest
        sp = setpoint_from_local_ned(msg, est, self._sched.now_us())
        if sp is None:
            self.setpoints["unsupported"] += 1
        elif self.services.commander.guided(sp, est):
            self.setpoints["accepted"] += 1
        else:
            self.setpoints["ignored"] += 1

    def _on_gimbal_pitchyaw(self, msg) -> None:
        if self._addressed(msg) != AUTOPILOT_COMPONENT or not self._may_gimbal(msg):
            return
        apply_pitch_yaw(self, msg.pitch, msg.yaw, msg.pitch_rate, msg.yaw_rate, msg.flags)

    def _on_gimbal_attitude(self, msg) -> None:
        """GIMBAL_MANAGER_SET_ATTITUDE (to the manager) or GIMBAL_DEVICE_SET_ATTITUDE (to the
        device): a quaternion, NaN in its first element meaning "no attitude"."""
        if self._addressed(msg) is None or not self._may_gimbal(msg):
            return
        q = list(msg.q)
        if math.isnan(q[0]):
            apply_pitch_yaw(self, NAN, NAN, msg.angular_velocity_y, msg.angular_velocity_z,
                            msg.flags)
            return
        _roll, pitch, yaw = euler_from_quat(q)
        apply_pitch_yaw(self, pitch, yaw, NAN, NAN, msg.flags)

    def _may_gimbal(self, msg) -> bool:
        device = getattr(msg, "gimbal_device_id", 0)
        if device not in (0, 1, GIMBAL_COMPONENT) or \
                not self.services.gimbal.may_command(self._sender(msg)):
            self.ignored[f"{msg.get_type()} refused"] += 1
            return False
        return True

    # -- reporting --------------------------------------------------------------------------
    def stats(self) -> dict:
        return {
            "link": self.codec.stats.as_dict(),
            "sent": dict(sorted(self.sent.items())),
            "commands": {f"{name}:{result}": n
                         for (name, result), n in sorted(self.command_results.items())},
            "setpoints": dict(self.setpoints),
            "ignored": dict(sorted(self.ignored.items())),
            "gcs_heartbeats": self.gcs_heartbeats,
            "datagrams_in": self.port.received, "datagrams_out": self.port.sent,
        }


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\x00", 1)[0]


def _command_name(command: int) -> str:
    entry = M.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else str(command)

