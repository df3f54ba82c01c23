"""What the motors are producing right now, reconstructed from the commands the laptop sent.

The drone reports its attitude, rates, velocity and position, but not its rotor speeds; a design
that includes the motor lag needs them.  The laptop knows every command it sent and when each
takes effect (on the ACK-payload link: one cycle later), and the preset gives the lag, so it can
run the first-order actuator model itself.  Its error after a lost command decays with the lag
(tens of ms).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np


class ActuatorModel:
    """Applied wrench at each sample time, from the commanded wrench sequence.

    Parameters
    ----------
    hover_wrench : array_like (4,)
        Where the model starts (a vehicle flying at hover).
    tau_s : float
        First-order lag from commanded to applied wrench, s (0: applied at once).
    dt_s : float
        Control period, s.
    delay_cycles : int
        Cycles between computing a command and its taking effect (1 on the ACK-payload link,
        0 on the ideal link).
    """

    def __init__(self, hover_wrench, *, tau_s: float, dt_s: float, delay_cycles: int):
        self._alpha = math.exp(-dt_s / tau_s) if tau_s > 0 else 0.0
        self._delay = int(delay_cycles)
        self.applied = np.array(hover_wrench, float)
        self.last_command = self.applied.copy()
        self._pending: deque[np.ndarray] = deque([self.applied.copy()] * self._delay)

    def in_effect(self) -> np.ndarray:
        """The command the motors follow until the one computed now takes effect."""
        return self._pending[0] if self._delay else self.applied

    def advance(self, command_wrench) -> None:
        """One period passes; ``command_wrench`` is the command just sent."""
        command = np.asarray(command_wrench, float)
        self.last_command = command
        if self._delay:
            acting = self._pending.popleft()
            self._pending.append(command)
        else:
            acting = command
        self.applied = self._alpha * self.applied + (1.0 - self._alpha) * acting

    def hold(self, cycles: int) -> None:
        """``cycles`` periods passed with no new command (states lost on the way in): the
        drone keeps flying the last command it was sent."""
        for _ in range(max(0, int(cycles))):
            self.advance(self.last_command)

    def reset(self, wrench) -> None:
        """Motors known to be at ``wrench`` (e.g. stopped) with nothing in flight."""
        self.applied = np.array(wrench, float)
        self.last_command = self.applied.copy()
        self._pending = deque([self.applied.copy()] * self._delay)
