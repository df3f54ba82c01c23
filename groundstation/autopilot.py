"""The laptop's side of a control cycle: a reported state in, the PWM command that answers it out.

Link-agnostic: whichever link decoded the state, :meth:`Autopilot.answer` gives the
:class:`~protocol.pwm.PwmCommand` the link then encodes in its own format.  *What* to fly comes
from a :class:`Pilot`: a scripted trajectory for headless scenarios, the keyboard's mode machine
in the TUI.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from protocol.pwm import PwmCommand
from protocol.state_packets import StateSample

from .control.loop import ControlLoop, state_from_sample
from .control.reference import FlatPoint
from .teleop.modes import Mode


class Pilot(Protocol):
    """Decides what the vehicle should do; the autopilot decides how.

    Attributes
    ----------
    mode : Mode
        What the pilot is doing now.
    reference : FlatPoint or None
        The last setpoint given (None: motors off).
    finished, settled : bool
        The pilot is done (quit and motors off), and the motors are off for good; a session
        may end when both hold.
    """

    mode: Mode
    reference: FlatPoint | None
    finished: bool
    settled: bool

    def setpoint(self, now_us: int, x: np.ndarray, sample: StateSample) -> FlatPoint | None:
        """Where to be now, or None for motors off."""
        ...

    def command(self, now_us: int, sample: StateSample) -> str:
        """The command to send with this cycle's PWM: none, arm, disarm or kill."""
        ...


class TrajectoryPilot:
    """Flies a trajectory from ``t0_us`` on; asks the drone to arm until it reports armed."""

    mode = Mode.TRACK
    finished = settled = False

    def __init__(self, trajectory, *, t0_us: int = 0):
        self.trajectory = trajectory
        self.t0_us = int(t0_us)
        self.reference: FlatPoint | None = None

    def setpoint(self, now_us: int, x: np.ndarray, sample: StateSample) -> FlatPoint | None:
        self.reference = self.trajectory.sample((now_us - self.t0_us) / 1e6)
        return self.reference

    def command(self, now_us: int, sample: StateSample) -> str:
        return "arm" if sample.armed is False else "none"


class Autopilot:
    """Runs the control loop for the pilot's setpoint on every reported state.

    Parameters
    ----------
    loop : ControlLoop
    pilot : Pilot

    Attributes
    ----------
    last_sample : StateSample or None
        The newest state answered.
    last_state : ndarray (12,) or None
        It as the controller's state vector.
    pwm_range_us : tuple of (int, int)
        The ESC range (motors off, full).
    motors_off_pwm_us : tuple of int
        The pulses that stop the motors.
    """

    def __init__(self, loop: ControlLoop, pilot: Pilot):
        self.loop = loop
        self.pilot = pilot
        act = loop.controller.actuation
        self.pwm_range_us = (int(act.pwm_min_us), int(act.pwm_max_us))
        self.motors_off_pwm_us = loop.off_pwm
        self.last_sample: StateSample | None = None
        self.last_state: np.ndarray | None = None
        self._last_xy = (0.0, 0.0)

    def answer(self, sample: StateSample, now_us: int) -> PwmCommand:
        """The command answering ``sample``, received at ``now_us``."""
        self.last_sample = sample
        x = state_from_sample(sample, last_xy=self._last_xy)
        self._last_xy = (x[9], x[10])
        self.last_state = x
        command = self.pilot.command(now_us, sample)
        return self.loop.step(x, self.pilot.setpoint(now_us, x, sample), seq=sample.seq,
                              command=command)
