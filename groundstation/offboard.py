"""The ground station's side of a vehicle that flies itself (a Pixhawk): set-points, not pulses.

The same pilot (keys, a trajectory, the follow reference) decides where to be; where the KTH
drone needs the laptop's LQR to turn that into motor pulses (:class:`~.autopilot.Autopilot`),
an autopilot on board only needs the set-point.  :class:`OffboardAutopilot` answers every
reported state with a :class:`SetpointCommand`: the pilot's position, velocity and heading
target, its command (arm, disarm, kill) and the camera's aim, which the vehicle's link encodes
in its own protocol (MAVLink's SET_POSITION_TARGET_LOCAL_NED, COMMAND_LONG and the gimbal
manager's commands).  (:class:`SetpointCommand` lives in :mod:`groundstation.commands`, below
the links that carry it.)
"""

from __future__ import annotations

import numpy as np

from protocol.mixer import actuation_for
from protocol.preset import VehicleParams
from protocol.state_packets import StateSample

from .autopilot import Pilot
from .commands import SetpointCommand
from .control.loop import state_from_sample


class OffboardAutopilot:
    """Turns the pilot's setpoint into a :class:`SetpointCommand` on every reported state.

    Parameters
    ----------
    params : VehicleParams
        For the ESC range shown with the vehicle's reported servo outputs.
    pilot : Pilot
    gimbal : GimbalAim, optional
        The camera's aim; its target is sent whenever it changed.

    Attributes
    ----------
    last_sample, last_state
        As :class:`~groundstation.autopilot.Autopilot`'s.
    pwm_range_us : tuple of (int, int)
    motors_off_pwm_us : tuple of int
        Until the vehicle reports its servo outputs.
    """

    def __init__(self, params: VehicleParams, pilot: Pilot, *, gimbal=None):
        self.params = params
        self.pilot = pilot
        self.gimbal = gimbal
        act = actuation_for(params)
        self.pwm_range_us = (int(act.pwm_min_us), int(act.pwm_max_us))
        self.motors_off_pwm_us = tuple(int(p) for p in act.motors_off_pwm())
        self.last_sample: StateSample | None = None
        self.last_state: np.ndarray | None = None
        self._gimbal_sent = -1

    def answer(self, sample: StateSample, now_us: int) -> SetpointCommand:
        self.last_sample = sample
        x = state_from_sample(sample)
        self.last_state = x
        command = self.pilot.command(now_us, sample)
        point = self.pilot.setpoint(now_us, x, sample)
        gimbal = None
        if self.gimbal is not None and self.gimbal.changes != self._gimbal_sent:
            self._gimbal_sent = self.gimbal.changes
            gimbal = (self.gimbal.pitch_deg, self.gimbal.yaw_deg)
        if point is None:
            return SetpointCommand(None, None, None, command, gimbal)
        return SetpointCommand(tuple(float(v) for v in point.pos_ned_m),
                               tuple(float(v) for v in point.vel_ned_m_s),
                               float(point.yaw_rad), command, gimbal)
