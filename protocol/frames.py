"""Frames and rotations: world NED, body FRD, Euler ZYX (yaw-pitch-roll), quaternions ``q_wxyz``.

Pure numpy, shared by the vehicle and the ground station so both sides rotate the same way.
Conversions to other conventions happen only at edges: :func:`zup_to_ned` for course files,
:data:`BNO055_TO_FRD` for the IMU, pymap3d for lat/lon/alt (in the GNSS model).
"""

from __future__ import annotations

import math

import numpy as np

#: The BNO055 sensor frame maps to FRD by diag(1, -1, -1) (KTH thesis, Section 10.3).
BNO055_TO_FRD = np.diag([1.0, -1.0, -1.0])


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def rot_body_to_ned(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll) taking FRD body vectors to NED.

    This is KTH thesis eq. 32 (the 3-2-1 sequence); ``v_ned = R @ v_frd``.
    """
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([
        [cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
        [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
        [-sp, sr * cp, cr * cp],
    ])


def euler_from_rot(rot: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in radians from a body-to-NED rotation matrix."""
    pitch = -math.asin(max(-1.0, min(1.0, float(rot[2, 0]))))
    roll = math.atan2(float(rot[2, 1]), float(rot[2, 2]))
    yaw = math.atan2(float(rot[1, 0]), float(rot[0, 0]))
    return roll, pitch, yaw


def euler_rates(roll_rad: float, pitch_rad: float, p: float, q: float, r: float):
    """Euler angle rates (rad/s) from body rates p, q, r (KTH thesis eq. 38)."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, tp = math.cos(pitch_rad), math.tan(pitch_rad)
    return (p + (q * sr + r * cr) * tp, q * cr - r * sr, (q * sr + r * cr) / cp)


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` (MAVLink/PX4 order) of a ZYX Euler attitude."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def euler_from_quat(q_wxyz) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in radians from a quaternion ``[w, x, y, z]``."""
    w, x, y, z = (float(c) for c in q_wxyz)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def zup_to_ned(xyz) -> np.ndarray:
    """Map a "z-up" course point (x, y, z) to NED: (x, -y, -z) (DESIGN.md section 3)."""
    x, y, z = xyz
    return np.array([float(x), -float(y), -float(z)])


def ned_to_zup(ned) -> np.ndarray:
    """Inverse of :func:`zup_to_ned` (the map is its own inverse)."""
    return zup_to_ned(ned)
