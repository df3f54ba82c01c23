"""A truth-record factory for the sensor tests (rigid body kinematics, no plant)."""

import numpy as np
import pytest

from firmware_sim.plant.truth import RigidBodyTruth
from protocol.frames import rot_body_to_ned

G = 9.80665


def truth_at(t_us=0, euler=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), pos=(0.0, 0.0, 0.0),
             vel=(0.0, 0.0, 0.0), accel=(0.0, 0.0, 0.0)) -> RigidBodyTruth:
    """Truth for a body with the given NED kinematics; the specific force follows from them."""
    rot = rot_body_to_ned(*euler)
    accel = np.asarray(accel, float)
    return RigidBodyTruth(
        t_us=t_us, euler_rad=np.asarray(euler, float), rates_frd_rad_s=np.asarray(rates, float),
        vel_frd_m_s=rot.T @ np.asarray(vel, float), pos_ned_m=np.asarray(pos, float),
        vel_ned_m_s=np.asarray(vel, float), accel_ned_m_s2=accel,
        specific_force_frd_m_s2=rot.T @ (accel - np.array([0.0, 0.0, G])),
        rotor_rad_s=np.zeros(4), on_ground=False, mass_kg=1.0)


@pytest.fixture
def make_truth():
    return truth_at
