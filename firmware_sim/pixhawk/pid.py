"""A PID controller as a pure class: error in, command out, the step given by the caller."""

from __future__ import annotations

import math


class Pid:
    """Parallel PID with a clamped integrator, an output limit and a filtered derivative.

    ``u = kp e + ki ∫e dt + kd de/dt``.  The derivative is taken of the error (so a set-point
    step kicks it; the cascade's set-points are outputs of slower, limited loops) and passed
    through a first-order low-pass of ``d_cutoff_hz``.  The integrator stops growing while the
    output is saturated in the direction it would push (conditional integration), so a long
    saturation does not wind it up.

    Parameters
    ----------
    kp, ki, kd : float
        Gains (output unit per error unit; per error unit-second; per error unit per second).
    i_limit : float
        Bound on the integrator's contribution ``ki ∫e``, output units.
    out_limit : float
        Bound on the output, output units.
    d_cutoff_hz : float
        Cut-off of the derivative's low-pass.
    """

    __slots__ = ("kp", "ki", "kd", "i_limit", "out_limit", "d_cutoff_hz", "integral",
                 "_last_error", "_d_state")

    def __init__(self, kp: float, ki: float = 0.0, kd: float = 0.0, *,
                 i_limit: float = math.inf, out_limit: float = math.inf,
                 d_cutoff_hz: float = 20.0):
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.i_limit = float(i_limit)
        self.out_limit = float(out_limit)
        self.d_cutoff_hz = float(d_cutoff_hz)
        self.reset()

    def reset(self) -> None:
        """Forget the integral and the derivative's history."""
        self.integral = 0.0          # the integrator's contribution, output units
        self._last_error: float | None = None
        self._d_state = 0.0

    def set_gains(self, kp: float, ki: float, kd: float) -> None:
        """New gains; the integrator's contribution is kept (bumpless for ki changes)."""
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)

    def update(self, error: float, dt_s: float, d_error: float | None = None) -> float:
        """One step of ``dt_s`` seconds with ``error``; returns the limited output.

        ``d_error``, when given, is the error's rate measured directly (e.g. minus a measured
        acceleration: derivative on the measurement, no kick at set-point steps); otherwise
        the error is differenced.
        """
        if d_error is not None:
            raw = d_error
        elif self._last_error is not None and dt_s > 0.0:
            raw = (error - self._last_error) / dt_s
        else:
            raw = None
        if self.kd and raw is not None and dt_s > 0.0:
            alpha = dt_s / (dt_s + 1.0 / (2.0 * math.pi * self.d_cutoff_hz))
            self._d_state += alpha * (raw - self._d_state)
        self._last_error = error
        unclamped = self.kp * error + self.integral + self.kd * self._d_state
        lim = self.out_limit
        out = min(max(unclamped, -lim), lim)
        pushing_out = (unclamped > lim and error > 0.0) or (unclamped < -lim and error < 0.0)
        if self.ki and dt_s > 0.0 and not pushing_out:
            il = self.i_limit
            self.integral = min(max(self.integral + self.ki * error * dt_s, -il), il)
        return out
