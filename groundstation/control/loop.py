"""One ground-station control cycle: state and setpoint in, PWM command out."""

from __future__ import annotations

import numpy as np

from protocol.preset import VehicleParams
from protocol.pwm import COMMANDS, PwmCommand, trusted_command
from protocol.state_packets import StateSample

from .actuators import ActuatorModel
from .controller import LqrController
from .lqr import LqrDesign
from .predictor import StatePredictor
from .reference import FlatPoint, Reference, flat_reference


def state_from_sample(sample: StateSample, *, last_xy=(0.0, 0.0)) -> np.ndarray:
    """The 12-state vector of a decoded sample.

    The ascii format carries no x, y; ``last_xy`` fills them (position hold in x, y needs the
    binary format, PROTOCOL.md §2.2).
    """
    x_m = sample.x_m if sample.x_m is not None else last_xy[0]
    y_m = sample.y_m if sample.y_m is not None else last_xy[1]
    return np.array([sample.roll_rad, sample.pitch_rad, sample.yaw_rad, sample.p_rad_s,
                     sample.q_rad_s, sample.r_rad_s, sample.u_m_s, sample.v_m_s, sample.w_m_s,
                     x_m, y_m, sample.z_m])


#: A seq gap this long (or a wrap-around) is an outage, not lost states: the motor model
#: has long since settled on the last command, or the drone cut its motors.
MAX_HELD_CYCLES = 50


class ControlLoop:
    """LQR about a flat-output setpoint; one :meth:`step` per received state.

    Parameters
    ----------
    params : VehicleParams
    design : LqrDesign
    predictor : StatePredictor, optional
        Latency compensation: the gain acts on the state predicted at the moment the answer
        takes effect, given the command the drone flies meanwhile (the previous one).
    command_delay_cycles : int
        Cycles between an answer and its taking effect: 1 on the ACK-payload link (the answer
        rides on the next packet's ACK), 0 on the ideal link.
    """

    def __init__(self, params: VehicleParams, design: LqrDesign, *,
                 predictor: StatePredictor | None = None, command_delay_cycles: int = 1):
        self.params = params
        self.controller = LqrController(design, params)
        self.predictor = predictor
        self.dt_s = 1.0 / params.rates.control_hz
        act = self.controller.actuation
        self.off_pwm = tuple(act.motors_off_pwm().tolist())
        self._off_wrench = act.wrench_from_command(act.command_from_pwm(self.off_pwm))
        self.actuators = ActuatorModel(act.hover_wrench, tau_s=design.model.actuator_tau_s,
                                       dt_s=self.dt_s, delay_cycles=command_delay_cycles)
        self._last_seq: int | None = None
        self.last_reference: Reference | None = None
        self.last_pwm_us: tuple[int, ...] = self.off_pwm
        self._last_setpoint: FlatPoint | None = None

    def reference_for(self, setpoint: FlatPoint) -> Reference:
        # a held setpoint is the same object every cycle: compute its reference once
        if setpoint is not self._last_setpoint or self.last_reference is None:
            self.last_reference = flat_reference(self.params, setpoint)
            self._last_setpoint = setpoint
        return self.last_reference

    def step(self, x: np.ndarray, setpoint: FlatPoint | None, *, seq: int | None = None,
             command: str = "none") -> PwmCommand:
        """The PWM answer to state ``x``; ``setpoint`` None means motors off (and a reset)."""
        if seq is not None:
            if self._last_seq is not None:
                # states lost on the way in are cycles the motors flew on the last command
                missed = ((seq - self._last_seq) & 0xFF) - 1
                if 0 < missed < MAX_HELD_CYCLES:
                    self.actuators.hold(missed)
            self._last_seq = seq
        if setpoint is None:
            self.controller.reset()
            self.actuators.reset(self._off_wrench)
            self.last_pwm_us = self.off_pwm
            return PwmCommand(seq=seq, pwm_us=self.off_pwm, command=command)
        actuators = self.actuators
        applied = actuators.applied_list
        if self.predictor is not None:
            x, applied = self.predictor.predict(x, actuators.in_effect(), applied)
        pwm = self.controller.pwm(x, self.reference_for(setpoint), self.dt_s,
                                  w_applied=applied)
        self.last_pwm_us = pwm
        actuators.advance(self.controller.realised_wrench)
        if command in COMMANDS:  # the pulses are the actuation's: a tuple of four ints
            return trusted_command(seq, pwm, command)
        return PwmCommand(seq=seq, pwm_us=pwm, command=command)  # raises the precise error
