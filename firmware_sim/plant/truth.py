"""What the plant really is doing at one instant: the input of every sensor model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RigidBodyTruth:
    """The true rigid-body state at ``t_us``, in the frames the sensors need.

    Attributes
    ----------
    t_us : int
        Simulated time, µs.
    euler_rad : ndarray (3,)
        Roll, pitch, yaw (ZYX), rad.
    rates_frd_rad_s : ndarray (3,)
        Body rates p, q, r, rad/s.
    vel_frd_m_s : ndarray (3,)
        Body velocity u, v, w, m/s.
    pos_ned_m : ndarray (3,)
        Position from the origin, NED, m.
    vel_ned_m_s : ndarray (3,)
        Velocity, NED, m/s.
    accel_ned_m_s2 : ndarray (3,)
        Inertial acceleration of the centre of mass, NED, m/s^2.
    specific_force_frd_m_s2 : ndarray (3,)
        What an ideal accelerometer at the centre of mass reads (non-gravitational force per
        unit mass), FRD, m/s^2.  At rest on the ground or in hover it is (0, 0, -g).
    rotor_rad_s : ndarray (4,)
        Rotor speeds, rad/s (for a wrench-input preset: the applied wrench).
    on_ground : bool
        True while the vehicle rests on the ground plane.
    mass_kg : float
        Current mass including any payload, kg.
    """

    t_us: int
    euler_rad: np.ndarray
    rates_frd_rad_s: np.ndarray
    vel_frd_m_s: np.ndarray
    pos_ned_m: np.ndarray
    vel_ned_m_s: np.ndarray
    accel_ned_m_s2: np.ndarray
    specific_force_frd_m_s2: np.ndarray
    rotor_rad_s: np.ndarray
    on_ground: bool
    mass_kg: float

    def state12(self) -> np.ndarray:
        """The 12-state vector of :mod:`protocol.state_vector`."""
        return np.concatenate([self.euler_rad, self.rates_frd_rad_s, self.vel_frd_m_s,
                               self.pos_ned_m])
