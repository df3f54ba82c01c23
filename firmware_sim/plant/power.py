"""The plant's power train at run time: the kernel's parameter and state arrays, and readouts."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocol.power_train import NO_LOAD_RAMP_RAD_S, PowerTrain

from . import layout as lay


@dataclass(frozen=True)
class PowerReading:
    """What the power train is doing at one instant (the plant's last step).

    Attributes
    ----------
    t_us : int
    bus_v, bus_a, power_w : float
        Pack terminal voltage (V), current (A) and power delivered (W).
    motor_a, motor_v : tuple of 4 float
        Winding current (A) and the mean voltage the ESC applies (duty times bus), V.
    charge_mah, energy_j : float
        Drawn since the start.
    soc : float
        State of charge (1 full).
    """

    t_us: int
    bus_v: float
    bus_a: float
    power_w: float
    motor_a: tuple[float, ...]
    motor_v: tuple[float, ...]
    charge_mah: float
    energy_j: float
    soc: float


class PowerState:
    """A setup's parameters packed for :mod:`.power_kernels`, and the pack's state.

    Parameters
    ----------
    power : PowerTrain
    torque_coeff : float
        The propeller's d, N*m/(rad/s)^2.
    top_rad_s : float
        The rotor speed the ESC's full pulse stands for (the command is duty times this).
    """

    def __init__(self, power: PowerTrain, torque_coeff: float, top_rad_s: float):
        self.power = power
        m, b = power.motor, power.battery
        pwr = np.zeros(lay.N_PWR)
        pwr[lay.W_POWERED] = 1.0
        pwr[lay.W_KE] = m.ke_v_s_per_rad
        pwr[lay.W_KT] = m.kt_nm_per_a
        pwr[lay.W_RM] = m.resistance_ohm
        pwr[lay.W_I0] = m.no_load_current_a
        pwr[lay.W_I0_RAMP] = NO_LOAD_RAMP_RAD_S
        pwr[lay.W_TOP] = top_rad_s
        pwr[lay.W_RPACK] = b.resistance_ohm
        pwr[lay.W_CAP_C] = b.capacity_c
        pwr[lay.W_DRAG] = torque_coeff
        self.pwr = pwr
        self.soc_pts = np.array(b.ocv_soc, dtype=float)
        self.ocv_v = np.array(b.ocv_cell_v, dtype=float) * b.cells
        self.pst = np.zeros(lay.N_PST)
        self.pst[lay.S_BUS_V] = self.pst[lay.S_MIN_BUS_V] = self.ocv_v[-1]

    @staticmethod
    def unpowered() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Arrays for the stepper when only the rig is fitted (rotors on the plain lag)."""
        return np.zeros(lay.N_PWR), np.array([0.0, 1.0]), np.array([1.0, 1.0]), np.zeros(lay.N_PST)

    @property
    def soc(self) -> float:
        return 1.0 - self.pst[lay.S_CHARGE_C] / self.pwr[lay.W_CAP_C]

    @property
    def bus_v(self) -> float:
        return float(self.pst[lay.S_BUS_V])

    def reading(self, t_us: int) -> PowerReading:
        p = self.pst
        return PowerReading(
            t_us=int(t_us), bus_v=float(p[lay.S_BUS_V]), bus_a=float(p[lay.S_BUS_A]),
            power_w=float(p[lay.S_POWER_W]),
            motor_a=tuple(float(v) for v in p[lay.S_MOTOR_A:lay.S_MOTOR_A + 4]),
            motor_v=tuple(float(v) for v in p[lay.S_MOTOR_V:lay.S_MOTOR_V + 4]),
            charge_mah=float(p[lay.S_CHARGE_C]) / 3.6, energy_j=float(p[lay.S_ENERGY_J]),
            soc=self.soc)

    def extremes(self) -> dict:
        """Peaks over the run so far: pack current and power, motor current and voltage, and
        the lowest pack voltage."""
        p = self.pst
        return {"max_bus_a": float(p[lay.S_MAX_BUS_A]), "max_motor_a": float(p[lay.S_MAX_MOTOR_A]),
                "max_motor_v": float(p[lay.S_MAX_MOTOR_V]),
                "peak_power_w": float(p[lay.S_PEAK_POWER_W]),
                "min_bus_v": float(p[lay.S_MIN_BUS_V])}
