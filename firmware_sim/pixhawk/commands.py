"""COMMAND_LONG / COMMAND_INT: one handler per command, in a table per component.

A handler takes the endpoint (for the vehicle's services and to send what a command asks for)
and a :class:`CommandArgs`, and returns the MAV_RESULT of the COMMAND_ACK.  A command that no
table has gets UNSUPPORTED; one in the wrong state gets DENIED or TEMPORARILY_REJECTED.
NaN parameters mean "unset" wherever the command defines them (gimbal angles and rates).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from protocol.mavlink import mavlink_messages

from .commander import FORCE_MAGIC, MavResult
from .gimbal import MavlinkComponent
from .messages import FlightMode
from .telemetry import AUTOPILOT_COMPONENT, BUILDERS, GIMBAL_COMPONENT, STREAMS

if TYPE_CHECKING:
    from .endpoint import MavlinkEndpoint

M = mavlink_messages()
#: gimbal_device_id values that address our one gimbal (0: all, 1: the first, 154: by id).
_OUR_GIMBAL = (0, 1, GIMBAL_COMPONENT)


@dataclass(frozen=True)
class CommandArgs:
    """A command, whichever message carried it.

    ``params`` are param1..param7; from a COMMAND_INT, x and y arrive as degrees (the
    integers divided by 1e7) in params 5 and 6, and z as param 7, with its ``frame``.
    """

    command: int
    params: tuple[float, float, float, float, float, float, float]
    sender: MavlinkComponent
    component: int
    frame: int | None = None


Handler = Callable[["MavlinkEndpoint", CommandArgs], MavResult]


def _arm_disarm(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    s = ep.services
    force = cmd.params[1] == FORCE_MAGIC
    est = s.estimate.latest
    if cmd.params[0] == 1:
        return s.commander.arm(est, force=force)
    if cmd.params[0] == 0:
        return s.commander.disarm(est, force=force)
    return MavResult.DENIED


def _takeoff(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    return ep.services.commander.takeoff(cmd.params[6], ep.services.estimate.latest)


def _land(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    return ep.services.commander.land(ep.services.estimate.latest)


def set_custom_mode(ep: MavlinkEndpoint, base_mode: float, custom_mode: float) -> MavResult:
    """DO_SET_MODE (and the SET_MODE message): custom modes only (see FlightMode)."""
    if not int(base_mode) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return MavResult.DENIED
    try:
        mode = FlightMode(int(custom_mode))
    except ValueError:
        return MavResult.DENIED
    return ep.services.commander.set_mode(mode, ep.services.estimate.latest)


def _do_set_mode(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    return set_custom_mode(ep, cmd.params[0], cmd.params[1])


def _set_message_interval(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    msg_id, interval_us = int(cmd.params[0]), cmd.params[1]
    if msg_id not in STREAMS:
        return MavResult.DENIED
    param = STREAMS[msg_id]
    if interval_us == 0:
        rate_hz = ep.services.params.spec(param).default
    elif interval_us < 0:
        rate_hz = 0.0
    else:
        rate_hz = 1e6 / interval_us
    return MavResult.ACCEPTED if ep.services.params.set(param, rate_hz) else MavResult.DENIED


def _get_message_interval(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    msg_id = int(cmd.params[0])
    if msg_id in STREAMS:
        rate = ep.services.params[STREAMS[msg_id]]
        interval = int(round(1e6 / rate)) if rate > 0 else -1
    elif msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
        interval = 1_000_000
    else:
        interval = 0                          # "not available"
    ep.send(M.MAVLink_message_interval_message(msg_id, interval), AUTOPILOT_COMPONENT)
    return MavResult.ACCEPTED


def _request_message(component: int) -> Handler:
    def handler(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
        msg_id = int(cmd.params[0])
        entry = BUILDERS.get(msg_id)
        if entry is None or entry[1] != component:
            return MavResult.DENIED
        ep.send_now(msg_id)
        return MavResult.ACCEPTED
    return handler


def _get_home_position(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    ep.send_now(M.MAVLINK_MSG_ID_HOME_POSITION)
    return MavResult.ACCEPTED


def _autopilot_capabilities(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    ep.send_now(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    return MavResult.ACCEPTED


def _gimbal_allowed(ep: MavlinkEndpoint, cmd: CommandArgs, device_id: float) -> MavResult | None:
    """None when the sender may command our gimbal; else the refusal."""
    if not math.isnan(device_id) and int(device_id) not in _OUR_GIMBAL:
        return MavResult.DENIED
    if not ep.services.gimbal.may_command(cmd.sender):
        return MavResult.DENIED
    return None


def _mount_control(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    pitch_deg, _roll_deg, yaw_deg = cmd.params[:3]
    mode = cmd.params[6]
    refused = _gimbal_allowed(ep, cmd, math.nan)
    if refused is not None:
        return refused
    gimbal = ep.services.gimbal
    if mode in (M.MAV_MOUNT_MODE_RETRACT, M.MAV_MOUNT_MODE_NEUTRAL):
        gimbal.set_angles(0.0, 0.0)
    else:
        gimbal.set_angles(math.radians(pitch_deg), math.radians(yaw_deg))
    return MavResult.ACCEPTED


def _gimbal_pitchyaw(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    refused = _gimbal_allowed(ep, cmd, cmd.params[6])
    if refused is not None:
        return refused
    p = cmd.params
    flags = 0 if math.isnan(p[4]) else int(p[4])
    apply_pitch_yaw(ep, *(math.radians(v) for v in p[:4]), flags)
    return MavResult.ACCEPTED


def apply_pitch_yaw(ep: MavlinkEndpoint, pitch_rad: float, yaw_rad: float, pitch_rate: float,
                    yaw_rate: float, flags: int) -> None:
    """Angles and/or rates (NaN: unset) for DO_GIMBAL_MANAGER_PITCHYAW and
    GIMBAL_MANAGER_SET_PITCHYAW; yaw in the earth frame with YAW_LOCK or YAW_IN_EARTH_FRAME."""
    gimbal = ep.services.gimbal
    earth = bool(flags & (M.GIMBAL_MANAGER_FLAGS_YAW_LOCK
                          | M.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME))
    if flags & (M.GIMBAL_MANAGER_FLAGS_RETRACT | M.GIMBAL_MANAGER_FLAGS_NEUTRAL):
        gimbal.set_angles(0.0, 0.0)
        return
    if not (math.isnan(pitch_rad) and math.isnan(yaw_rad)):
        gimbal.set_angles(pitch_rad, yaw_rad, yaw_earth=earth)
    if not (math.isnan(pitch_rate) and math.isnan(yaw_rate)):
        gimbal.set_rates(pitch_rate if math.isnan(pitch_rad) else math.nan,
                         yaw_rate if math.isnan(yaw_rad) else math.nan)


def _gimbal_configure(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    if not math.isnan(cmd.params[6]) and int(cmd.params[6]) not in _OUR_GIMBAL:
        return MavResult.DENIED
    ok = ep.services.gimbal.configure(cmd.sender, *cmd.params[:4])
    ep.send_now(M.MAVLINK_MSG_ID_GIMBAL_MANAGER_STATUS)
    return MavResult.ACCEPTED if ok else MavResult.DENIED


def _set_roi_location(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    refused = _gimbal_allowed(ep, cmd, cmd.params[0])
    if refused is not None:
        return refused
    lat, lon, alt = cmd.params[4:7]
    if any(math.isnan(v) for v in (lat, lon)) or not (-90 <= lat <= 90 and -180 <= lon <= 180):
        return MavResult.DENIED
    alt = 0.0 if math.isnan(alt) else alt
    if cmd.frame in (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
        alt += ep.services.home[2]
    ep.services.gimbal.set_roi(lat, lon, alt)
    return MavResult.ACCEPTED


def _set_roi_none(ep: MavlinkEndpoint, cmd: CommandArgs) -> MavResult:
    refused = _gimbal_allowed(ep, cmd, cmd.params[0])
    if refused is not None:
        return refused
    ep.services.gimbal.clear_roi()
    return MavResult.ACCEPTED


#: The autopilot's commands (component 1, or broadcast).
AUTOPILOT_COMMANDS: dict[int, Handler] = {
    M.MAV_CMD_COMPONENT_ARM_DISARM: _arm_disarm,
    M.MAV_CMD_NAV_TAKEOFF: _takeoff,
    M.MAV_CMD_NAV_LAND: _land,
    M.MAV_CMD_DO_SET_MODE: _do_set_mode,
    M.MAV_CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
    M.MAV_CMD_GET_MESSAGE_INTERVAL: _get_message_interval,
    M.MAV_CMD_REQUEST_MESSAGE: _request_message(AUTOPILOT_COMPONENT),
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _autopilot_capabilities,
    M.MAV_CMD_GET_HOME_POSITION: _get_home_position,
    M.MAV_CMD_DO_MOUNT_CONTROL: _mount_control,
    M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: _gimbal_pitchyaw,
    M.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: _gimbal_configure,
    M.MAV_CMD_DO_SET_ROI_LOCATION: _set_roi_location,
    M.MAV_CMD_DO_SET_ROI_NONE: _set_roi_none,
}
#: The gimbal device's commands (component 154): it only tells about itself.
GIMBAL_COMMANDS: dict[int, Handler] = {
    M.MAV_CMD_REQUEST_MESSAGE: _request_message(GIMBAL_COMPONENT),
}
#: Command tables by the component that answers.
COMMAND_TABLES = {AUTOPILOT_COMPONENT: AUTOPILOT_COMMANDS, GIMBAL_COMPONENT: GIMBAL_COMMANDS}
