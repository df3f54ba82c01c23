"""The laptop's side of a control cycle, on bytes: L/Q packets in, an ACK-payload PWM out.

Transport-agnostic: the ideal link calls :meth:`Autopilot.on_state_packets` directly; the serial
link calls it for every 'S' frame it deframes.  *What* to fly comes from a :class:`Pilot`: a
scripted trajectory for headless scenarios, the keyboard's mode machine in the TUI.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from protocol.errors import DecodeError
from protocol.pwm import encode_pwm
from protocol.state_packets import StateSample, decode_state

from .control.loop import ControlLoop, state_from_sample
from .control.reference import FlatPoint


class Pilot(Protocol):
    """Decides what the vehicle should do; the autopilot decides how."""

    def setpoint(self, now_us: int, x: np.ndarray, sample: StateSample) -> FlatPoint | None:
        """Where to be now, or None for motors off."""
        ...

    def command(self, now_us: int, sample: StateSample) -> str:
        """The command byte to send with this cycle's PWM: none, arm, disarm or kill."""
        ...


class TrajectoryPilot:
    """Flies a trajectory from ``t0_us`` on; asks the drone to arm until it reports armed."""

    def __init__(self, trajectory, *, t0_us: int = 0):
        self.trajectory = trajectory
        self.t0_us = int(t0_us)

    def setpoint(self, now_us: int, x: np.ndarray, sample: StateSample) -> FlatPoint | None:
        return self.trajectory.sample((now_us - self.t0_us) / 1e6)

    def command(self, now_us: int, sample: StateSample) -> str:
        return "arm" if sample.armed is False else "none"


class Autopilot:
    """Decodes state, runs the control loop for the pilot's setpoint, encodes the answer.

    Parameters
    ----------
    loop : ControlLoop
    pilot : Pilot
    fmt : str
        Wire format of both directions, ``"binary"`` or ``"ascii"``.
    """

    def __init__(self, loop: ControlLoop, pilot: Pilot, *, fmt: str = "binary"):
        self.loop = loop
        self.pilot = pilot
        self.fmt = fmt
        self.last_sample: StateSample | None = None
        self.last_state: np.ndarray | None = None
        self.decode_errors = 0
        self._last_xy = (0.0, 0.0)

    def on_state_packets(self, l_pkt: bytes, q_pkt: bytes, now_us: int) -> bytes | None:
        """Answer one cycle's state; None (and a counted error) if it does not decode."""
        try:
            sample = decode_state(l_pkt, q_pkt, self.fmt)
        except DecodeError:
            self.decode_errors += 1
            return None
        return self.on_sample(sample, now_us)

    def on_sample(self, sample: StateSample, now_us: int) -> bytes:
        self.last_sample = sample
        x = state_from_sample(sample, last_xy=self._last_xy)
        self._last_xy = (x[9], x[10])
        self.last_state = x
        command = self.pilot.command(now_us, sample) if self.fmt != "ascii" else "none"
        cmd = self.loop.step(x, self.pilot.setpoint(now_us, x, sample), seq=sample.seq,
                             command=command)
        return encode_pwm(cmd, self.fmt)
