"""The power train of a rotor vehicle: LiPo pack, ESCs and BLDC motors driving the propellers.

Pure data and closed-form physics, shared by the plant (which integrates it) and the ground
station (which inverts its steady state to turn a wanted rotor speed into an ESC pulse).

Model (one motor; SI units)::

    ESC:      duty  d = (pulse - pulse_min) / (pulse_max - pulse_min),  motor voltage v = d V
              d = 0 stops driving (the phases float: the rotor coasts, no current)
    winding:  i = (v - ke Omega) / R          ke = 60 / (2 pi Kv), V*s/rad (back-EMF)
    rotor:    J Omega' = Kt (i - I0) - d_prop Omega^2
    pack:     V = E(SoC) - R_pack I,  I = sum(d_k i_k)    (the ESC passes power through)

The winding's inductance (tens of µH, an electrical time constant below 0.2 ms) is left out:
the current follows the voltage at once.  While driving, the ESC rectifies synchronously
(BLHeli's "damped light", the default of the ESCs in the KTH thesis's Table 3), so a rotor asked
to slow down brakes with a negative current that flows back into the pack.  The no-load current
I0 (bearing and iron losses) fades in over the first :data:`NO_LOAD_RAMP_RAD_S` so that it never
drives a stopped rotor backwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: The no-load loss torque Kt * I0 grows linearly from 0 to its full value over this speed, rad/s.
NO_LOAD_RAMP_RAD_S = 50.0


@dataclass(frozen=True)
class BldcMotor:
    """A brushless motor.

    Attributes
    ----------
    kv_rpm_per_v : float
        Speed constant Kv, rpm per volt (no load); sets the back-EMF.
    kt_nm_per_a : float
        Torque constant Kt, N*m/A.  Measured torque constants differ from the ideal
        ``60 / (2 pi Kv)`` by 10-20 %; the model keeps both as given.
    resistance_ohm : float
        Winding resistance, phase to phase, ohm.
    no_load_current_a : float
        No-load current I0, A: the losses of a spinning motor, as a torque ``Kt * I0``.
    """

    kv_rpm_per_v: float
    kt_nm_per_a: float
    resistance_ohm: float
    no_load_current_a: float

    @property
    def ke_v_s_per_rad(self) -> float:
        """Back-EMF constant, V per rad/s: ``60 / (2 pi Kv)``."""
        return 60.0 / (2.0 * math.pi * self.kv_rpm_per_v)


@dataclass(frozen=True)
class EscRating:
    """What an ESC is rated for (recorded against, not enforced).

    Attributes
    ----------
    continuous_a, burst_a : float
        Continuous and burst current ratings, A.
    """

    continuous_a: float
    burst_a: float


@dataclass(frozen=True)
class LipoPack:
    """A LiPo battery of ``cells`` in series.

    Attributes
    ----------
    cells : int
    capacity_mah : float
        Rated charge, mAh.
    usable_mah : float
        What may be drawn before the flight ends (about 80 % of the rating: a LiPo discharged
        further is damaged), mAh.
    cell_resistance_ohm : float
        Internal resistance per cell including its share of wiring and connectors, ohm.
    ocv_soc : tuple of float
        State-of-charge points, ascending from 0 to 1.
    ocv_cell_v : tuple of float
        Open-circuit cell voltage at each point, V.
    nominal_cell_v : float
        Nominal cell voltage (3.7 V for LiPo), V: the pack's rated voltage is ``cells`` times it.
    """

    cells: int
    capacity_mah: float
    usable_mah: float
    cell_resistance_ohm: float
    ocv_soc: tuple[float, ...]
    ocv_cell_v: tuple[float, ...]
    nominal_cell_v: float = 3.7

    @property
    def resistance_ohm(self) -> float:
        """The pack's internal resistance, ohm."""
        return self.cells * self.cell_resistance_ohm

    @property
    def nominal_v(self) -> float:
        return self.cells * self.nominal_cell_v

    @property
    def capacity_c(self) -> float:
        """Rated charge, coulombs."""
        return self.capacity_mah * 3.6

    @property
    def usable_c(self) -> float:
        return self.usable_mah * 3.6

    @property
    def usable_energy_j(self) -> float:
        """The usable charge at the nominal voltage, J (the KTH thesis's energy threshold)."""
        return self.usable_c * self.nominal_v

    def ocv_v(self, soc: float) -> float:
        """Open-circuit pack voltage at state of charge ``soc`` (clamped to [0, 1]), V."""
        return self.cells * float(np.interp(min(max(soc, 0.0), 1.0), self.ocv_soc,
                                            self.ocv_cell_v))


@dataclass(frozen=True)
class PowerTrain:
    """One setup: pack, four identical ESCs and motors (the propeller is in the rotor layout).

    Attributes
    ----------
    name : str
        The setup's name in its preset (``"1"``, ``"kth"``, ...).
    description : str
    motor : BldcMotor
    esc : EscRating
    battery : LipoPack
    reported : EnduranceFigures or None
        What the setup's source reported for it flying the ellipse (the KTH thesis's Table 5),
        to print beside the simulated figures.
    """

    name: str
    description: str
    motor: BldcMotor
    esc: EscRating
    battery: LipoPack
    reported: EnduranceFigures | None = None


@dataclass(frozen=True)
class EnduranceFigures:
    """A source's endurance figures for a setup (KTH thesis Table 5).

    Attributes
    ----------
    flight_time_min, max_current_a, max_voltage_v, rated_power_w : float
        Flight time (min), max motor current (A), max motor voltage (V), rated power (W).
    """

    flight_time_min: float
    max_current_a: float
    max_voltage_v: float
    rated_power_w: float


@dataclass(frozen=True)
class MotorModel:
    """The steady state of one motor on its propeller (drag ``d_prop * Omega^2``).

    Parameters
    ----------
    motor : BldcMotor
    torque_coeff : float
        The propeller's d, N*m/(rad/s)^2.
    """

    motor: BldcMotor
    torque_coeff: float

    def _no_load_a(self, omega_rad_s: float) -> float:
        return self.motor.no_load_current_a * min(max(omega_rad_s, 0.0) / NO_LOAD_RAMP_RAD_S, 1.0)

    def current_a(self, omega_rad_s: float) -> float:
        """Winding current that holds ``omega_rad_s`` steady, A."""
        return (self._no_load_a(omega_rad_s)
                + self.torque_coeff * omega_rad_s * omega_rad_s / self.motor.kt_nm_per_a)

    def motor_v(self, omega_rad_s: float) -> float:
        """Motor voltage that holds ``omega_rad_s`` steady, V (back-EMF plus the R drop)."""
        m = self.motor
        return m.ke_v_s_per_rad * omega_rad_s + m.resistance_ohm * self.current_a(omega_rad_s)

    def duty(self, omega_rad_s: float, supply_v: float) -> float:
        """ESC duty that holds ``omega_rad_s`` steady from ``supply_v`` (may exceed 1)."""
        return self.motor_v(omega_rad_s) / supply_v

    def omega_rad_s(self, duty: float, supply_v: float) -> float:
        """Steady rotor speed at ``duty`` from ``supply_v``, rad/s (the torque balance solved
        for Omega with the full no-load loss; 0 below the duty that overcomes it)."""
        m = self.motor
        kt, r = m.kt_nm_per_a, m.resistance_ohm
        b = kt * m.ke_v_s_per_rad / r
        c = kt * (duty * supply_v / r - m.no_load_current_a)
        if c <= 0.0:
            return 0.0
        d = self.torque_coeff
        return 2.0 * c / (b + math.sqrt(b * b + 4.0 * d * c))

    def time_constant_s(self, omega_rad_s: float, rotor_inertia_kg_m2: float) -> float:
        """Small-signal lag of the rotor speed behind the duty at ``omega_rad_s``, s:
        ``J / (Kt ke / R + 2 d Omega)`` (back-EMF damping plus the propeller's)."""
        m = self.motor
        damping = (m.kt_nm_per_a * m.ke_v_s_per_rad / m.resistance_ohm
                   + 2.0 * self.torque_coeff * omega_rad_s)
        return rotor_inertia_kg_m2 / damping


def pack_voltage_for(motor_v, motor_a, open_circuit_v: float, resistance_ohm: float) -> float:
    """Terminal voltage of a pack feeding motors that need ``motor_v`` at ``motor_a`` each.

    The ESCs pass power through (``V I = sum(v_k i_k)``) and ``V = E - R I``, so
    ``V^2 - E V + R sum(v_k i_k) = 0``; the upper root.  Raises ValueError when the pack cannot
    deliver that power at all.
    """
    power_w = float(np.dot(motor_v, motor_a))
    disc = open_circuit_v * open_circuit_v - 4.0 * resistance_ohm * power_w
    if disc < 0.0:
        raise ValueError(f"a {open_circuit_v:.1f} V pack of {resistance_ohm * 1e3:.0f} mOhm cannot "
                         f"deliver {power_w:.0f} W")
    return 0.5 * (open_circuit_v + math.sqrt(disc))
