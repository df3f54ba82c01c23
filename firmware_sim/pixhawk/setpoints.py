"""SET_POSITION_TARGET_LOCAL_NED → :class:`~.messages.TrajectorySetpoint`, type_mask honoured.

A set bit in ``type_mask`` means "ignore this field" (POSITION_TARGET_TYPEMASK); an ignored field
becomes NaN, which the cascade reads as "not controlled".  Frames (ArduPilot's meanings):

* ``LOCAL_NED``: position and velocity in the NED frame from home;
* ``LOCAL_OFFSET_NED``: position relative to where the vehicle is, NED;
* ``BODY_NED``: position from home, velocity in the heading frame (forward, right, down);
* ``BODY_OFFSET_NED``: position relative to the vehicle and velocity, both in the heading frame.

Acceleration and force set-points are not flown (the fields are ignored).  Any other frame, or
a non-finite value in a field that is not ignored, makes the message unusable: None.
"""

from __future__ import annotations

import math

from protocol.mavlink import mavlink_messages

from .messages import NAN, TrajectorySetpoint, VehicleEstimate

M = mavlink_messages()
_BITS = (M.POSITION_TARGET_TYPEMASK_X_IGNORE, M.POSITION_TARGET_TYPEMASK_Y_IGNORE,
         M.POSITION_TARGET_TYPEMASK_Z_IGNORE, M.POSITION_TARGET_TYPEMASK_VX_IGNORE,
         M.POSITION_TARGET_TYPEMASK_VY_IGNORE, M.POSITION_TARGET_TYPEMASK_VZ_IGNORE)
_FRAMES = {M.MAV_FRAME_LOCAL_NED: (False, False), M.MAV_FRAME_LOCAL_OFFSET_NED: (True, False),
           M.MAV_FRAME_BODY_NED: (False, True), M.MAV_FRAME_BODY_OFFSET_NED: (True, True)}


def setpoint_from_local_ned(msg, est: VehicleEstimate, now_us: int) -> TrajectorySetpoint | None:
    """The set-point a SET_POSITION_TARGET_LOCAL_NED asks for (module docstring)."""
    frame = _FRAMES.get(msg.coordinate_frame)
    if frame is None:
        return None
    offset, body = frame
    mask = msg.type_mask
    raw = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)
    vals = [NAN if mask & bit else float(v) for bit, v in zip(_BITS, raw, strict=True)]
    if any(math.isinf(v) or (math.isnan(v) and not mask & bit)
           for bit, v in zip(_BITS, vals, strict=True)):
        return None
    yaw = est.euler_rad[2]
    cy, sy = math.cos(yaw), math.sin(yaw)
    pos, vel = vals[:3], vals[3:]
    if body:
        vel = _rotate(vel, cy, sy)
        if offset:
            pos = _rotate(pos, cy, sy)
    if offset:
        pos = [p + here for p, here in zip(pos, est.pos_ned_m, strict=True)]
    yaw_sp = NAN if mask & M.POSITION_TARGET_TYPEMASK_YAW_IGNORE else float(msg.yaw)
    yaw_rate = NAN if mask & M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE else float(msg.yaw_rate)
    return TrajectorySetpoint(now_us, pos_ned_m=tuple(pos), vel_ned_m_s=tuple(vel),
                              yaw_rad=yaw_sp, yaw_rate_rad_s=yaw_rate)


def _rotate(v: list[float], cy: float, sy: float) -> list[float]:
    """Heading frame to NED; a free (NaN) component beside a given one counts as 0."""
    a, b = v[0], v[1]
    if math.isnan(a) and math.isnan(b):
        return v
    a, b = (0.0 if math.isnan(a) else a), (0.0 if math.isnan(b) else b)
    return [cy * a - sy * b, sy * a + cy * b, v[2]]
