"""The same rigid body written the obvious way: vectors and matrices in numpy, one step per call.

Two jobs: an independent cross-check of the compiled kernel (written from the vector equations,
not from :mod:`.dynamics`), and the naive baseline ``make bench`` measures the compiled plant
against.  No ground contact: it is only ever flown in the air.
"""

from __future__ import annotations

import numpy as np

from protocol.frames import rot_body_to_ned
from protocol.mixer import allocation_matrix
from protocol.preset import VehicleParams


class NumpyPlant:
    """Per-step numpy RK4 of the 16-state model (12 rigid-body states + 4 actuator states)."""

    def __init__(self, params: VehicleParams, state12, *, hover_command=None, step_s=None):
        self.m = params.mass_kg
        self.inertia = np.diag(params.inertia_kg_m2)
        self.inertia_inv = np.linalg.inv(self.inertia)
        self.g = params.gravity_m_s2
        self.kd_lin = np.asarray(params.drag_linear_n_s_m, float)
        self.kd_quad = params.drag_quadratic_n_s2_m2
        self.wrench_mode = params.actuation == "wrench"
        if self.wrench_mode:
            self.alloc = np.eye(4)
            self.tau = params.wrench.time_constant_s
            self.jr_spin = np.zeros(4)
        else:
            self.alloc = allocation_matrix(params)
            self.tau = params.motors.time_constant_s
            self.jr_spin = params.rotors.rotor_inertia_kg_m2 * params.rotors.spin_signs()
        self.dt_s = step_s or 1.0 / params.rates.plant_hz
        self.x = np.zeros(16)
        self.x[:12] = state12
        self.cmd = np.zeros(4) if hover_command is None else np.asarray(hover_command, float)
        self.x[12:] = self.cmd
        self.force_ned = np.zeros(3)
        self.moment_frd = np.zeros(3)

    def wrench(self, act):
        return act.copy() if self.wrench_mode else self.alloc @ (act * act)

    def deriv(self, x: np.ndarray) -> np.ndarray:
        euler, omega, vel, act = x[0:3], x[3:6], x[6:9], x[12:16]
        roll, pitch, _ = euler
        rot = rot_body_to_ned(*euler)
        fz, *tau = self.wrench(act)
        act_dot = (self.cmd - act) / self.tau if self.tau > 0 else np.zeros(4)
        h = np.array([0.0, 0.0, self.jr_spin @ act])       # rotor angular momentum, body z
        h_dot = np.array([0.0, 0.0, self.jr_spin @ act_dot])
        speed = np.linalg.norm(vel)
        force = (np.array([0.0, 0.0, -fz]) - self.kd_lin * vel - self.kd_quad * speed * vel
                 + rot.T @ self.force_ned)
        gravity_b = rot.T @ np.array([0.0, 0.0, self.g])
        vel_dot = force / self.m + gravity_b - np.cross(omega, vel)
        moment = np.asarray(tau) + self.moment_frd - h_dot
        omega_dot = self.inertia_inv @ (moment - np.cross(omega, self.inertia @ omega + h))
        p, q, r = omega
        t_mat = np.array([[1, np.sin(roll) * np.tan(pitch), np.cos(roll) * np.tan(pitch)],
                          [0, np.cos(roll), -np.sin(roll)],
                          [0, np.sin(roll) / np.cos(pitch), np.cos(roll) / np.cos(pitch)]])
        return np.concatenate([t_mat @ omega, omega_dot, vel_dot, rot @ vel, act_dot])

    def step(self) -> None:
        if self.tau <= 0:
            self.x[12:] = self.cmd
        dt, x = self.dt_s, self.x
        k1 = self.deriv(x)
        k2 = self.deriv(x + 0.5 * dt * k1)
        k3 = self.deriv(x + 0.5 * dt * k2)
        k4 = self.deriv(x + dt * k3)
        self.x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
