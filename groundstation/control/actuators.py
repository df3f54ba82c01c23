"""What the motors are producing right now, reconstructed from the commands the laptop sent.

The drone reports its attitude, rates, velocity and position, but not its rotor speeds; a design
that includes the motor lag needs them.  The laptop knows every command it sent and when each
takes effect (on the ACK-payload link: one cycle later), and the preset gives the lag, so it can
run the first-order actuator model itself.  Its error after a lost command decays with the lag
(tens of ms).

The model keeps its wrenches as lists of four Python floats: it runs every control cycle, and
four scalar updates cost a fraction of the numpy calls they replace (the arithmetic, one
multiply and one add per element, is the same, so the result is too).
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
        Where the model starts (a vehicle flying at hover), [fz_n, tau_x_nm, tau_y_nm,
        tau_z_nm].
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
        self._beta = 1.0 - self._alpha
        self._delay = int(delay_cycles)
        self.reset(hover_wrench)

    @property
    def applied(self) -> np.ndarray:
        """The wrench the motors produce now, (4,)."""
        return np.array(self.applied_list)

    def in_effect(self) -> list[float]:
        """The command the motors follow until the one computed now takes effect (4 floats)."""
        return self._pending[0] if self._delay else self.applied_list

    def advance(self, command_wrench) -> None:
        """One period passes; ``command_wrench`` (4 floats or an array) is the command just
        sent."""
        command = (command_wrench.tolist() if type(command_wrench) is np.ndarray
                   else [float(v) for v in command_wrench])
        self.last_command = command
        if self._delay:
            acting = self._pending.popleft()
            self._pending.append(command)
        else:
            acting = command
        a, b = self._alpha, self._beta
        self.applied_list = [a * w + b * c for w, c in zip(self.applied_list, acting, strict=True)]

    def hold(self, cycles: int) -> None:
        """``cycles`` periods passed with no new command (states lost on the way in): the
        drone keeps flying the last command it was sent."""
        for _ in range(max(0, int(cycles))):
            self.advance(self.last_command)

    def reset(self, wrench) -> None:
        """Motors known to be at ``wrench`` (e.g. stopped) with nothing in flight."""
        #: the wrench the motors produce now, as 4 floats (what :attr:`applied` returns)
        self.applied_list = [float(v) for v in wrench]
        self.last_command = list(self.applied_list)
        self._pending: deque[list[float]] = deque([list(self.applied_list)] * self._delay)
