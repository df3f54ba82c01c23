"""Latency compensation: predict the state over the known delay of the ACK-payload link.

A state sampled by the drone at t is answered by a PWM that the drone applies only on the ACK of
its next packet 'L', one MCU period (plus one write) later; until then it flies on the previous
command.  Feeding the LQR the state *predicted at the moment its answer takes effect* removes most
of the phase lag this delay costs.  The prediction uses the design's linear model (hover, and the
actuator lag when the design has it), ZOH-discretised over the delay, in the heading frame the
controller works in, driven by the command the drone is actually flying.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.errors import ConfigError
from protocol.nrf24 import DATA_RATES_BPS, airtime_us
from protocol.preset import VehicleParams
from protocol.state_vector import N_STATES, YAW, X, Y
from protocol.wire_format import WireFormat

from .discretise import zoh
from .floats import as_floats
from .linearise import LinearModel

#: nRF24L01+ standby-to-TX settling and TX/RX turnaround (datasheet), µs.
TURNAROUND_US = 130.0
#: RF24's SPI upload of the payload, IRQ and STATUS handling around one write, µs (order of
#: magnitude at 8 MHz SPI; the emulator's figure for a 17-byte payload is ~60 µs).
RF24_OVERHEAD_US = 60.0


def ack_payload_delay_s(params: VehicleParams, fmt: WireFormat | str = WireFormat.BINARY,
                        data_rate: str = "1M", mcu_hz: float | None = None) -> float:
    """How long after the drone samples its state the answer takes effect, s.

    The answer to cycle n rides on the ACK of cycle n+1's packet L: one MCU period plus one
    write of L with the PWM in its ACK (PROTOCOL.md §1: settling, L on air, turnaround, the ACK
    with its payload on air).  This is what the laptop knows of the link, from the
    configuration both ends share; it is the delay latency compensation predicts over.
    """
    fmt = WireFormat.parse(fmt, error=ConfigError, what="link format")
    rate = DATA_RATES_BPS[data_rate]
    write_us = (2 * TURNAROUND_US + RF24_OVERHEAD_US
                + airtime_us(fmt.state_packet_lengths[0], data_rate_bps=rate)
                + airtime_us(fmt.pwm_format.payload_length, data_rate_bps=rate))
    return 1.0 / (mcu_hz or params.rates.mcu_hz) + write_us / 1e6


class StatePredictor:
    """x(t + delay) from x(t), the applied wrench and the command in effect meanwhile.

    Parameters
    ----------
    model : LinearModel
        The continuous model the LQR was designed on (12 states, or 16 with actuator states).
    delay_s : float
        How long after sampling the new command takes effect, s.
    """

    def __init__(self, model: LinearModel, delay_s: float):
        self.delay_s = float(delay_s)
        self.u_eq = model.u_eq
        self.n_act = model.n_actuator_states
        n = model.n_states
        if self.delay_s <= 0.0:
            self._a, self._b = np.eye(n), np.zeros((n, 4))
        else:
            self._a, self._b = zoh(model.A, model.B, self.delay_s)
        # the products' operands, filled in place every cycle (no array built per cycle)
        self._local = np.zeros(n)
        self._input = np.zeros(4)
        self._u_eq = np.asarray(self.u_eq, float).tolist()

    def predict(self, x, command_in_effect, applied=None) -> tuple[list[float], list[float]]:
        """(state, applied wrench) ``delay_s`` after now, as lists of floats (what the
        controller takes).

        ``command_in_effect`` (4 floats or an array) drives the prediction; ``applied`` (the
        actuator states now) is needed only when the model has actuator states.
        """
        if self.delay_s <= 0.0:
            return (list(as_floats(x)),
                    list(as_floats(command_in_effect if applied is None else applied)))
        # scalar arithmetic on Python floats around the two matrix products: this runs every
        # cycle, and the rotations cost less as floats than as numpy calls (the same IEEE
        # operations, so the same bits)
        xs = as_floats(x)
        u_eq = self._u_eq
        yaw = xs[YAW]
        c, s = math.cos(yaw), math.sin(yaw)
        local = list(xs)
        # heading frame: x, y along the current heading, yaw measured from it
        local[X], local[Y] = c * xs[X] + s * xs[Y], -s * xs[X] + c * xs[Y]
        local[YAW] = 0.0
        if self.n_act:
            local += [a - u for a, u in zip(as_floats(applied), u_eq, strict=True)]
        self._local[:] = local
        cmd = as_floats(command_in_effect)
        self._input[:] = [a - u for a, u in zip(cmd, u_eq, strict=True)]
        # ndarray.dot: the very BLAS products of ``@`` at half their call overhead
        ahead = (self._a.dot(self._local) + self._b.dot(self._input)).tolist()
        out = ahead[:N_STATES]
        out[X], out[Y] = c * ahead[X] - s * ahead[Y], s * ahead[X] + c * ahead[Y]
        out[YAW] = yaw + ahead[YAW]
        w_ahead = ([a + u for a, u in zip(ahead[N_STATES:], u_eq, strict=True)] if self.n_act
                   else cmd)
        return out, list(w_ahead)

