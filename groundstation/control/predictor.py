"""Latency compensation: predict the state over the known delay of the ACK-payload link.

A state sampled by the drone at t is answered by a PWM that the drone applies only on the ACK of
its next packet 'L', one MCU period (plus one write) later; until then it flies on the previous
command.  Feeding the LQR the state *predicted at the moment its answer takes effect* removes most
of the phase lag this delay costs.  The prediction uses the hover model (ZOH-discretised over the
delay) in the heading frame, the same frame the controller works in, with the wrench the drone is
actually flying (the previous command).
"""

from __future__ import annotations

import math

import control
import numpy as np

from protocol.state_vector import N_STATES, YAW, X, Y

from .linearise import LinearModel


class StatePredictor:
    """x(t + delay) from x(t) and the wrench applied during the delay.

    Parameters
    ----------
    model : LinearModel
        The continuous hover model.
    delay_s : float
        How long after sampling the new command takes effect, s.
    """

    def __init__(self, model: LinearModel, delay_s: float):
        self.delay_s = float(delay_s)
        self.u_eq = model.u_eq
        if self.delay_s <= 0.0:
            self._a = np.eye(N_STATES)
            self._b = np.zeros((N_STATES, 4))
        else:
            sysd = control.c2d(control.ss(model.A, model.B, np.eye(N_STATES),
                                          np.zeros((N_STATES, 4))), self.delay_s, method="zoh")
            self._a, self._b = np.asarray(sysd.A), np.asarray(sysd.B)

    def predict(self, x: np.ndarray, wrench_applied: np.ndarray) -> np.ndarray:
        """The state ``delay_s`` after ``x`` under ``wrench_applied``."""
        if self.delay_s <= 0.0:
            return np.asarray(x, float)
        x = np.asarray(x, float)
        yaw = float(x[YAW])
        c, s = math.cos(yaw), math.sin(yaw)
        local = x.copy()
        # heading frame: x, y along the current heading, yaw measured from it
        local[X], local[Y] = c * x[X] + s * x[Y], -s * x[X] + c * x[Y]
        local[YAW] = 0.0
        ahead = self._a @ local + self._b @ (np.asarray(wrench_applied, float) - self.u_eq)
        out = ahead.copy()
        out[X], out[Y] = c * ahead[X] - s * ahead[Y], s * ahead[X] + c * ahead[Y]
        out[YAW] = yaw + ahead[YAW]
        return out
