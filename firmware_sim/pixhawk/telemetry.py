"""What the Pixhawk says about itself: one builder per MAVLink message it can send.

Each builder takes the vehicle's :class:`Services` and the simulated time and returns a pymavlink
message (built with the dialect's classes through :func:`protocol.mavlink.mavlink_messages`).
:data:`BUILDERS` maps message ids to ``(builder, component)``: the streams and REQUEST_MESSAGE
both look a message up there, so anything that can be streamed can be requested.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import pymap3d

from protocol.frames import quat_from_euler
from protocol.mavlink import mavlink_messages

from .commander import Commander
from .failsafe import GcsLossFailsafe
from .gimbal import GimbalManager
from .messages import ActuatorOutputs, FlightMode, GimbalAttitude, Topic, VehicleEstimate
from .params import ParameterTable

M = mavlink_messages()
AUTOPILOT_COMPONENT = 1
GIMBAL_COMPONENT = 154
#: The thesis's test site (BorgWarner, Landskrona; the track of Figure 4.9), the home point.
HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M = 55.8712, 12.8640, 10.0
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
                | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT)
_SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION
            | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
            | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
_GIMBAL_CAPS = (M.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_AXIS
                | M.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_LOCK
                | M.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_AXIS
                | M.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_FOLLOW
                | M.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_LOCK | M.GIMBAL_MANAGER_CAP_FLAGS_HAS_ROLL_LOCK
                | M.GIMBAL_MANAGER_CAP_FLAGS_HAS_NEUTRAL
                | M.GIMBAL_MANAGER_CAP_FLAGS_SUPPORTS_YAW_IN_EARTH_FRAME
                | M.GIMBAL_MANAGER_CAP_FLAGS_CAN_POINT_LOCATION_GLOBAL)


@dataclass
class Services:
    """What the MAVLink side may read and command (topics, the commander, parameters)."""

    estimate: Topic[VehicleEstimate]
    actuators: Topic[ActuatorOutputs]
    gimbal_attitude: Topic[GimbalAttitude]
    commander: Commander
    failsafe: GcsLossFailsafe
    params: ParameterTable
    gimbal: GimbalManager
    battery_v: float
    home: tuple[float, float, float] = (HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M)


def _boot_ms(now_us: int) -> int:
    return (now_us // 1000) & 0xFFFFFFFF


def heartbeat(s: Services, now_us: int):
    c = s.commander
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
    if c.mode is FlightMode.GUIDED:
        base |= M.MAV_MODE_FLAG_GUIDED_ENABLED
    if c.armed:
        base |= M.MAV_MODE_FLAG_SAFETY_ARMED
    state = (M.MAV_STATE_CRITICAL if c.failsafe and c.armed else
             M.MAV_STATE_ACTIVE if c.armed else M.MAV_STATE_STANDBY)
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_GENERIC, base,
                                       int(c.mode), state, 3)


def gimbal_heartbeat(s: Services, now_us: int):
    return M.MAVLink_heartbeat_message(M.MAV_TYPE_GIMBAL, M.MAV_AUTOPILOT_INVALID, 0, 0,
                                       M.MAV_STATE_ACTIVE, 3)


def sys_status(s: Services, now_us: int):
    return M.MAVLink_sys_status_message(
        _SENSORS, _SENSORS, _SENSORS, 150, int(round(s.battery_v * 1000)), -1, -1, 0, 0, 0, 0,
        0, 0)


def attitude(s: Services, now_us: int):
    e = s.estimate.latest
    return M.MAVLink_attitude_message(_boot_ms(now_us), *e.euler_rad, *e.rates_frd_rad_s)


def local_position_ned(s: Services, now_us: int):
    e = s.estimate.latest
    return M.MAVLink_local_position_ned_message(_boot_ms(now_us), *e.pos_ned_m, *e.vel_ned_m_s)


def global_position_int(s: Services, now_us: int):
    e = s.estimate.latest
    lat, lon, alt = pymap3d.ned2geodetic(*e.pos_ned_m, *s.home)
    hdg = int(round(math.degrees(e.euler_rad[2]) * 100)) % 36000
    vx, vy, vz = (int(round(v * 100)) for v in e.vel_ned_m_s)
    return M.MAVLink_global_position_int_message(
        _boot_ms(now_us), int(round(lat * 1e7)), int(round(lon * 1e7)),
        int(round(alt * 1000)), int(round(-e.pos_ned_m[2] * 1000)), vx, vy, vz, hdg)


def servo_output_raw(s: Services, now_us: int):
    motors = s.actuators.latest.pwm_us
    gimbal = s.gimbal_attitude.latest.pwm_us
    return M.MAVLink_servo_output_raw_message(now_us & 0xFFFFFFFF, 0, *motors, *gimbal, 0)


def gimbal_device_attitude_status(s: Services, now_us: int):
    g = s.gimbal_attitude.latest
    flags = (M.GIMBAL_DEVICE_FLAGS_ROLL_LOCK | M.GIMBAL_DEVICE_FLAGS_PITCH_LOCK
             | M.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME)
    q = [float(v) for v in quat_from_euler(g.roll_rad, g.pitch_rad, g.yaw_rad)]
    return M.MAVLink_gimbal_device_attitude_status_message(
        0, 0, _boot_ms(now_us), flags, q, 0.0, g.pitch_rate_rad_s, g.yaw_rate_rad_s, 0,
        math.nan, math.nan, 0)


def gimbal_manager_status(s: Services, now_us: int):
    gm = s.gimbal
    return M.MAVLink_gimbal_manager_status_message(
        _boot_ms(now_us), M.GIMBAL_MANAGER_FLAGS_ROLL_LOCK | M.GIMBAL_MANAGER_FLAGS_PITCH_LOCK,
        GIMBAL_COMPONENT, gm.primary.system_id, gm.primary.component_id,
        gm.secondary.system_id, gm.secondary.component_id)


def gimbal_manager_information(s: Services, now_us: int):
    lim = s.gimbal.device.limits
    return M.MAVLink_gimbal_manager_information_message(
        _boot_ms(now_us), _GIMBAL_CAPS, GIMBAL_COMPONENT, -lim.roll_max_rad, lim.roll_max_rad,
        lim.pitch_min_rad, lim.pitch_max_rad, lim.yaw_min_rad, lim.yaw_max_rad)


def gimbal_device_information(s: Services, now_us: int):
    lim = s.gimbal.device.limits
    caps = (M.GIMBAL_DEVICE_CAP_FLAGS_HAS_PITCH_AXIS | M.GIMBAL_DEVICE_CAP_FLAGS_HAS_PITCH_LOCK
            | M.GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_AXIS | M.GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_FOLLOW
            | M.GIMBAL_DEVICE_CAP_FLAGS_HAS_ROLL_LOCK | M.GIMBAL_DEVICE_CAP_FLAGS_HAS_NEUTRAL)
    return M.MAVLink_gimbal_device_information_message(
        _boot_ms(now_us), b"FeiYu Tech", b"Mini 3D", b"quadstack sim", 0, 0, 154, caps, 0,
        -lim.roll_max_rad, lim.roll_max_rad, lim.pitch_min_rad, lim.pitch_max_rad,
        lim.yaw_min_rad, lim.yaw_max_rad, 0)


def autopilot_version(s: Services, now_us: int):
    return M.MAVLink_autopilot_version_message(
        CAPABILITIES, 0x01000000, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 1)


def home_position(s: Services, now_us: int):
    lat, lon, alt = s.home
    return M.MAVLink_home_position_message(
        int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)), 0.0, 0.0, 0.0,
        [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, now_us)


Builder = Callable[[Services, int], object]
#: Every message the vehicle can send, by id: (builder, sending component).
BUILDERS: dict[int, tuple[Builder, int]] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: (heartbeat, AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_SYS_STATUS: (sys_status, AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_ATTITUDE: (attitude, AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: (local_position_ned, AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: (global_position_int, AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: (servo_output_raw, AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_GIMBAL_MANAGER_STATUS: (gimbal_manager_status, AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION: (gimbal_manager_information,
                                                  AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: (autopilot_version, AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_HOME_POSITION: (home_position, AUTOPILOT_COMPONENT),
    M.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: (gimbal_device_attitude_status,
                                                     GIMBAL_COMPONENT),
    M.MAVLINK_MSG_ID_GIMBAL_DEVICE_INFORMATION: (gimbal_device_information, GIMBAL_COMPONENT),
}
#: Streamed messages: id -> the stream-rate parameter (HEARTBEATs are fixed at 1 Hz).
STREAMS = {
    getattr(M, f"MAVLINK_MSG_ID_{name}"): param
    for name, param in {
        "SYS_STATUS": "SR_SYS_STATUS", "ATTITUDE": "SR_ATTITUDE",
        "LOCAL_POSITION_NED": "SR_LOCAL_POS", "GLOBAL_POSITION_INT": "SR_GLOBAL_POS",
        "SERVO_OUTPUT_RAW": "SR_SERVO_OUT",
        "GIMBAL_DEVICE_ATTITUDE_STATUS": "SR_GIMBAL_ATT",
        "GIMBAL_MANAGER_STATUS": "SR_GIMBAL_MGR",
    }.items()
}
