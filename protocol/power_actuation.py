"""ESC pulses for a vehicle flown with a power-train setup: the motor model inverted.

A plain rotor preset takes the pulse as linear in the rotor speed.  A BLDC motor on its
propeller is not linear in the duty (the winding's resistive drop grows with the load), so the
ground station that knows the setup asks the steady-state model of :mod:`protocol.power_train`
for the duty that holds each wanted speed, at the pack's nominal voltage.  The pack's real
voltage (full: 4.2 V a cell, sagging under load, falling as it drains) differs from the nominal;
what is left, integral action takes up.

The command the vehicle's ESCs make of a pulse is unchanged: the duty times the full-duty speed
``motors.omega_max_rad_s``.
"""

from __future__ import annotations

import math

import numpy as np

from .mixer import RotorActuation
from .power_train import MotorModel
from .preset import VehicleParams


class PoweredRotorActuation(RotorActuation):
    """:class:`~protocol.mixer.RotorActuation` with the pulse from the inverted motor model.

    Parameters
    ----------
    params : VehicleParams
        A rotor preset flown with a setup (``params.power`` set).
    """

    def __init__(self, params: VehicleParams):
        super().__init__(params)
        self.model = MotorModel(params.power.motor, params.rotors.torque_coeff)
        self.supply_v = params.power.battery.nominal_v

    def _duty(self, omega_rad_s: float) -> float:
        if omega_rad_s <= 0.0:
            return 0.0
        return min(self.model.duty(omega_rad_s, self.supply_v), 1.0)

    def realise(self, wrench) -> tuple[tuple[int, ...], np.ndarray, bool]:
        omega_sq, saturated = self.mixer.allocate(wrench)
        lo, span = self.pwm_min_us, self._span_us
        pwm = tuple(round(lo + self._duty(math.sqrt(max(v, 0.0))) * span)
                    for v in omega_sq.tolist())
        produced = self.mixer.matrix @ omega_sq if saturated else np.asarray(wrench, float)
        return pwm, produced, saturated

    def command_from_wrench(self, wrench) -> np.ndarray:
        """The ESC command (duty times the full-duty speed) that holds ``wrench`` once the
        motors settle on the nominal voltage."""
        omega_sq, _ = self.mixer.allocate(np.asarray(wrench, dtype=float))
        return np.array([self._duty(math.sqrt(max(v, 0.0))) * self._top_rad_s
                         for v in omega_sq.tolist()])

    def wrench_from_command(self, command) -> np.ndarray:
        omega = np.array([self.model.omega_rad_s(c / self._top_rad_s, self.supply_v)
                          for c in np.asarray(command, dtype=float).tolist()])
        return self.mixer.wrench(omega * omega)

    def steady_speed_rad_s(self, command) -> np.ndarray:
        """The rotor speeds the command holds on the nominal voltage, rad/s."""
        return np.array([self.model.omega_rad_s(c / self._top_rad_s, self.supply_v)
                         for c in np.asarray(command, dtype=float).tolist()])
