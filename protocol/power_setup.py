"""Power-train setups of a preset: the ``[setups.NAME]`` tables and the ``[battery_cell]`` curve.

A setup is a motor, an ESC rating, a propeller and a LiPo pack (the KTH thesis's Table 3 has three;
its preset adds the drone that was flown).  Choosing one (``load_preset("kth", setup="1")``)
turns the preset into that vehicle: its propeller's coefficients and inertia, its mass, the pack's
nominal voltage, and the two motor figures the ground station's model needs, derived here rather
than written down: the top speed (steady state at full duty on the nominal voltage) and the
motor lag (the small-signal time constant at hover).  Everything else of the preset stays.
"""

from __future__ import annotations

import dataclasses
import math

from .errors import PresetError
from .power_train import (
    BldcMotor,
    EnduranceFigures,
    EscRating,
    LipoPack,
    MotorModel,
    PowerTrain,
)

#: Most points an open-circuit-voltage table may have (the plant kernel's fixed buffer).
MAX_OCV_POINTS = 32


def setup_names(doc: dict) -> tuple[str, ...]:
    """The setups a parsed preset document offers, in file order."""
    setups = doc.get("setups")
    return tuple(setups) if isinstance(setups, dict) else ()


def apply_setup(params, doc: dict, name: str, reader):
    """``params`` flying setup ``name`` of ``doc`` (see the module docstring).

    Raises
    ------
    PresetError
        No such setup (the message lists the ones there are), or a bad value in it.
    """
    names = setup_names(doc)
    if name not in names:
        offered = f"setups: {', '.join(names)}" if names else "it has no power-train setups"
        raise PresetError(f"no setup {name!r} ({offered})", source=reader.source,
                          key="setups")
    if params.rotors is None:
        raise PresetError("a power-train setup needs a rotor preset", source=reader.source,
                          key=f"setups.{name}")
    base = f"setups.{name}"
    power = PowerTrain(name=name, description=reader.str(f"{base}.description"),
                       motor=_motor(reader, base), esc=_esc(reader, base),
                       battery=_battery(reader, base), reported=_reported(reader, base))
    rotors = dataclasses.replace(
        params.rotors, thrust_coeff=reader.pos(f"{base}.propeller.thrust_coeff"),
        torque_coeff=reader.pos(f"{base}.propeller.torque_coeff"),
        rotor_inertia_kg_m2=reader.pos(f"{base}.propeller.inertia_kg_m2"))
    mass_kg = reader.pos(f"{base}.mass_kg")
    model = MotorModel(power.motor, rotors.torque_coeff)
    top = model.omega_rad_s(1.0, power.battery.nominal_v)
    hover = math.sqrt(mass_kg * params.gravity_m_s2 / (4.0 * rotors.thrust_coeff))
    if top <= hover:
        raise PresetError(f"cannot lift itself: full duty on {power.battery.nominal_v:.1f} V "
                          f"turns {top:.0f} rad/s, hover needs {hover:.0f}",
                          source=reader.source, key=f"{base}.motor")
    motors = dataclasses.replace(
        params.motors, omega_max_rad_s=top, gain=1.0,
        time_constant_s=model.time_constant_s(hover, rotors.rotor_inertia_kg_m2))
    return dataclasses.replace(params, mass_kg=mass_kg, rotors=rotors, motors=motors,
                               battery_v=power.battery.nominal_v, power=power)


def _motor(r, base: str) -> BldcMotor:
    key = f"{base}.motor"
    return BldcMotor(kv_rpm_per_v=r.pos(f"{key}.kv_rpm_per_v"),
                     kt_nm_per_a=r.pos(f"{key}.kt_nm_per_a"),
                     resistance_ohm=r.pos(f"{key}.resistance_ohm"),
                     no_load_current_a=r.nonneg(f"{key}.no_load_current_a"))


def _reported(r, base: str) -> EnduranceFigures | None:
    key = f"{base}.reported"
    if r.get(key, None) is None:
        return None
    return EnduranceFigures(flight_time_min=r.pos(f"{key}.flight_time_min"),
                            max_current_a=r.pos(f"{key}.max_current_a"),
                            max_voltage_v=r.pos(f"{key}.max_voltage_v"),
                            rated_power_w=r.pos(f"{key}.rated_power_w"))


def _esc(r, base: str) -> EscRating:
    key = f"{base}.esc"
    cont = r.pos(f"{key}.continuous_a")
    burst = r.pos(f"{key}.burst_a")
    if burst < cont:
        raise PresetError("must not be below esc.continuous_a", source=r.source,
                          key=f"{key}.burst_a")
    return EscRating(continuous_a=cont, burst_a=burst)


def _battery(r, base: str) -> LipoPack:
    key = f"{base}.battery"
    capacity = r.pos(f"{key}.capacity_mah")
    usable = r.pos(f"{key}.usable_mah")
    if usable > capacity:
        raise PresetError("must not exceed capacity_mah", source=r.source,
                          key=f"{key}.usable_mah")
    soc, volts = _ocv_curve(r)
    return LipoPack(cells=r.int_pos(f"{key}.cells"), capacity_mah=capacity, usable_mah=usable,
                    cell_resistance_ohm=r.pos(f"{key}.cell_resistance_ohm"), ocv_soc=soc,
                    ocv_cell_v=volts, nominal_cell_v=r.pos("battery_cell.nominal_v"))


def _ocv_curve(r) -> tuple[tuple[float, ...], tuple[float, ...]]:
    raw = r.get("battery_cell.soc")
    n = len(raw) if isinstance(raw, list) else 0
    if not 2 <= n <= MAX_OCV_POINTS:
        raise PresetError(f"must be a list of 2 to {MAX_OCV_POINTS} points",
                          source=r.source, key="battery_cell.soc")
    soc = r.vec("battery_cell.soc", n)
    volts = r.vec_pos("battery_cell.ocv_v", n)
    if soc[0] != 0.0 or soc[-1] != 1.0 or any(b <= a for a, b in zip(soc, soc[1:], strict=False)):
        raise PresetError("must rise strictly from 0 to 1", source=r.source,
                          key="battery_cell.soc")
    if any(b < a for a, b in zip(volts, volts[1:], strict=False)):
        raise PresetError("must not fall as the charge rises", source=r.source,
                          key="battery_cell.ocv_v")
    return soc, volts
