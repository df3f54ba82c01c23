"""Vehicle presets: the airframe both ends agree on, read from TOML files.

A preset is data, not code (RotorPy's "airframes as data"): mass, inertia, rotor geometry and
coefficients, motor lag, ESC range, body drag, rates, and the controller weights the ground station
starts from.  The shipped presets live in ``protocol/presets/*.toml`` with the source of every
value in a comment.  :func:`load_preset` takes a shipped name or a path; anything wrong raises
:class:`~protocol.errors.PresetError` naming the file and the dotted key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import PresetError
from .power_setup import apply_setup, setup_names
from .power_train import PowerTrain
from .preset_reader import PresetReader

STANDARD_GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class RotorLayout:
    """Rotor geometry and aerodynamics.

    Attributes
    ----------
    arm_length_m : float
        Distance from the centre of mass to each rotor axis, m.
    angles_deg : tuple of float
        Azimuth of each rotor in the body x-y plane, from forward (+x) towards right (+y), deg.
    spins : tuple of str
        ``"cw"`` or ``"ccw"`` seen from above, per rotor.
    thrust_coeff : float
        b in thrust = b * Omega^2, N/(rad/s)^2.
    torque_coeff : float
        d in drag torque = d * Omega^2, N*m/(rad/s)^2.
    rotor_inertia_kg_m2 : float
        Rotor plus motor bell inertia about the spin axis (gyroscopic terms), kg*m^2.
    """

    arm_length_m: float
    angles_deg: tuple[float, ...]
    spins: tuple[str, ...]
    thrust_coeff: float
    torque_coeff: float
    rotor_inertia_kg_m2: float

    def positions_frd_m(self) -> np.ndarray:
        """(4, 2) rotor positions x, y in the body frame, m."""
        a = np.radians(self.angles_deg)
        return self.arm_length_m * np.column_stack([np.cos(a), np.sin(a)])

    def spin_signs(self) -> np.ndarray:
        """+1 where the rotor's angular velocity points along body +z (down): cw seen from above."""
        return np.array([1.0 if s == "cw" else -1.0 for s in self.spins])


@dataclass(frozen=True)
class Motors:
    """Motor and ESC model.

    Attributes
    ----------
    omega_max_rad_s : float
        Rotor speed at full throttle (before ``gain``), rad/s.
    time_constant_s : float
        First-order lag from commanded to actual rotor speed, s (0: instantaneous).
    gain : float
        Steady-state speed per unit command (Linköping's 0.9), dimensionless.
    pwm_min_us, pwm_max_us : int
        ESC pulse range; ``pwm_min_us`` is motors stopped, µs.
    """

    omega_max_rad_s: float
    time_constant_s: float
    gain: float
    pwm_min_us: int
    pwm_max_us: int


@dataclass(frozen=True)
class WrenchLimits:
    """For presets whose inputs are the wrench itself (AE353): thrust and torque limits."""

    fz_max_n: float
    tau_max_nm: float
    time_constant_s: float = 0.0


@dataclass(frozen=True)
class Rates:
    """Loop rates: plant integration step, drone MCU loop, ground-station control loop."""

    plant_hz: int
    mcu_hz: int
    control_hz: int

    @property
    def plant_step_us(self) -> int:
        return 1_000_000 // self.plant_hz

    @property
    def mcu_period_us(self) -> int:
        return 1_000_000 // self.mcu_hz

    @property
    def control_period_us(self) -> int:
        return 1_000_000 // self.control_hz


@dataclass(frozen=True)
class ControlWeights:
    """Default LQR weights (diagonals) the ground station designs with."""

    q_diag: tuple[float, ...]
    r_diag: tuple[float, ...]
    q_int_diag: tuple[float, ...]


@dataclass(frozen=True)
class MocapMarkers:
    """Motion-capture markers on the airframe (AE353): body positions and noise."""

    markers_frd_m: tuple[tuple[float, float, float], ...]
    sigma_m: float


@dataclass(frozen=True)
class VehicleParams:
    """Everything the plant and the controller need to know about one airframe.

    ``power`` is the power-train setup flown (None: rotor speeds follow their command with the
    first-order lag of ``motors`` from a fixed ``battery_v``).
    """

    name: str
    source: str
    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]
    gravity_m_s2: float
    drag_linear_n_s_m: tuple[float, float, float]
    drag_quadratic_n_s2_m2: float
    battery_v: float
    rates: Rates
    control: ControlWeights
    rotors: RotorLayout | None = None
    motors: Motors | None = None
    wrench: WrenchLimits | None = None
    payload_kg: float = 0.0
    mocap: MocapMarkers | None = None
    power: PowerTrain | None = None

    @property
    def actuation(self) -> str:
        """``"rotors"`` (inputs are rotor speeds via ESC pulses) or ``"wrench"``."""
        return "wrench" if self.wrench is not None else "rotors"

    @property
    def weight_n(self) -> float:
        return self.mass_kg * self.gravity_m_s2

    def thrust_to_weight(self) -> float:
        if self.wrench is not None:
            return self.wrench.fz_max_n / self.weight_n
        omega = self.motors.omega_max_rad_s * self.motors.gain
        return 4 * self.rotors.thrust_coeff * omega**2 / self.weight_n


SHIPPED = ("kth", "ae353", "leuven", "wpi", "borgwarner")


def shipped_presets() -> tuple[str, ...]:
    return SHIPPED


def load_preset(name_or_path: str | Path, setup: str | None = None) -> VehicleParams:
    """Load a shipped preset by name (``"kth"``) or any preset file by path, optionally flying
    one of its power-train setups (:mod:`protocol.power_setup`).

    Raises
    ------
    PresetError
        The file is missing or unreadable, not TOML, lacks a key, or describes an impossible
        vehicle; the message names the file and the dotted key.
    """
    text, source = _read_preset(name_or_path)
    return parse_preset(text, source=source, setup=setup)


def preset_setups(name_or_path: str | Path) -> tuple[str, ...]:
    """The power-train setups a preset offers (``[setups.NAME]``), in file order.

    Raises
    ------
    PresetError
        As :func:`load_preset`.
    """
    text, source = _read_preset(name_or_path)
    try:
        return setup_names(tomllib.loads(text))
    except tomllib.TOMLDecodeError as exc:
        raise PresetError(f"not valid TOML: {exc}", source=source) from exc


def _read_preset(name_or_path: str | Path) -> tuple[str, str]:
    text_name = str(name_or_path)
    if text_name in SHIPPED:
        ref = resources.files("protocol") / "presets" / f"{text_name}.toml"
        return ref.read_text(encoding="utf-8"), f"{text_name}.toml"
    path = Path(text_name)
    source = str(path)
    if not path.suffix and not path.exists():
        raise PresetError(f"no such preset (shipped: {', '.join(SHIPPED)})", source=source)
    try:
        return path.read_text(encoding="utf-8"), source
    except (OSError, UnicodeDecodeError) as exc:
        raise PresetError(f"cannot read preset file ({exc.__class__.__name__})",
                          source=source) from exc


def parse_preset(text: str, *, source: str = "<preset>",
                 setup: str | None = None) -> VehicleParams:
    """Parse and validate preset TOML text (see :func:`load_preset`)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PresetError(f"not valid TOML: {exc}", source=source) from exc
    r = PresetReader(doc, source)
    rates = Rates(plant_hz=r.int_pos("rates.plant_hz"), mcu_hz=r.int_pos("rates.mcu_hz"),
                  control_hz=r.int_pos("rates.control_hz"))
    for key, hz in (("rates.plant_hz", rates.plant_hz), ("rates.mcu_hz", rates.mcu_hz),
                    ("rates.control_hz", rates.control_hz)):
        if 1_000_000 % hz:
            raise PresetError("rate must divide 1 s into whole microseconds", source=source,
                              key=key)
    for key, hz in (("rates.mcu_hz", rates.mcu_hz), ("rates.control_hz", rates.control_hz)):
        if (1_000_000 // hz) % rates.plant_step_us:
            raise PresetError("period must be a whole number of plant steps", source=source,
                              key=key)
    params = VehicleParams(
        name=r.str("name"),
        source=source,
        mass_kg=r.pos("body.mass_kg"),
        inertia_kg_m2=r.vec_pos("body.inertia_kg_m2", 3),
        gravity_m_s2=r.pos("body.gravity_m_s2", default=STANDARD_GRAVITY_M_S2),
        drag_linear_n_s_m=r.vec_nonneg("body.drag_linear_n_s_m", 3),
        drag_quadratic_n_s2_m2=r.nonneg("body.drag_quadratic_n_s2_m2"),
        battery_v=r.pos("body.battery_v"),
        payload_kg=r.nonneg("body.payload_kg", default=0.0),
        rates=rates,
        control=ControlWeights(q_diag=r.vec_nonneg("control.q_diag", 12),
                               r_diag=r.vec_pos("control.r_diag", 4),
                               q_int_diag=r.vec_nonneg("control.q_int_diag", 3)),
        rotors=_read_rotors(r) if "rotors" in doc else None,
        motors=_read_motors(r) if "motors" in doc else None,
        wrench=_read_wrench(r) if "wrench" in doc else None,
        mocap=_read_mocap(r) if "mocap" in doc else None,
    )
    if (params.wrench is None) == (params.rotors is None):
        raise PresetError("a preset needs exactly one of [rotors] or [wrench]", source=source,
                          key="rotors")
    if params.rotors is not None:
        if params.motors is None:
            raise PresetError("missing table", source=source, key="motors")
        _check_allocation(params, source)
    if setup is not None:
        params = apply_setup(params, doc, str(setup), r)
    if params.thrust_to_weight() <= 1.0:
        raise PresetError(f"cannot lift itself (thrust-to-weight {params.thrust_to_weight():.2f})",
                          source=source, key="motors.omega_max_rad_s"
                          if params.rotors is not None else "wrench.fz_max_n")
    return params


def _read_rotors(r: PresetReader) -> RotorLayout:
    angles = r.vec("rotors.angles_deg", 4)
    spins = r.list("rotors.spins", 4)
    for i, s in enumerate(spins):
        if s not in ("cw", "ccw"):
            raise PresetError(f"spin must be 'cw' or 'ccw', got {s!r}", source=r.source,
                              key=f"rotors.spins[{i}]")
    return RotorLayout(arm_length_m=r.pos("rotors.arm_length_m"), angles_deg=angles,
                       spins=tuple(spins), thrust_coeff=r.pos("rotors.thrust_coeff"),
                       torque_coeff=r.pos("rotors.torque_coeff"),
                       rotor_inertia_kg_m2=r.nonneg("rotors.rotor_inertia_kg_m2"))


def _read_motors(r: PresetReader) -> Motors:
    pwm_min, pwm_max = r.int_pos("motors.pwm_min_us"), r.int_pos("motors.pwm_max_us")
    if pwm_max <= pwm_min:
        raise PresetError("must be above motors.pwm_min_us", source=r.source,
                          key="motors.pwm_max_us")
    return Motors(omega_max_rad_s=r.pos("motors.omega_max_rad_s"),
                  time_constant_s=r.nonneg("motors.time_constant_s"),
                  gain=r.pos("motors.gain", default=1.0), pwm_min_us=pwm_min, pwm_max_us=pwm_max)


def _read_wrench(r: PresetReader) -> WrenchLimits:
    return WrenchLimits(fz_max_n=r.pos("wrench.fz_max_n"), tau_max_nm=r.pos("wrench.tau_max_nm"),
                        time_constant_s=r.nonneg("wrench.time_constant_s", default=0.0))


def _read_mocap(r: PresetReader) -> MocapMarkers:
    rows = r.get("mocap.markers_frd_m")
    if not isinstance(rows, list) or not rows:
        raise PresetError("must be a list of [x, y, z] marker positions", source=r.source,
                          key="mocap.markers_frd_m")
    markers = tuple(_marker(r, rows, i) for i in range(len(rows)))
    return MocapMarkers(markers_frd_m=markers, sigma_m=r.pos("mocap.sigma_m"))


def _marker(r: PresetReader, rows: list, i: int) -> tuple[float, float, float]:
    row = rows[i]
    key = f"mocap.markers_frd_m[{i}]"
    if not isinstance(row, list) or len(row) != 3 or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in row):
        raise PresetError("must be three finite numbers [x, y, z]", source=r.source, key=key)
    return (float(row[0]), float(row[1]), float(row[2]))


def _check_allocation(params: VehicleParams, source: str) -> None:
    from .mixer import allocation_matrix  # local: mixer imports this module's types

    alloc = allocation_matrix(params)
    if np.linalg.matrix_rank(alloc) < 4 or abs(np.linalg.cond(alloc)) > 1e12:
        raise PresetError("rotor layout gives a singular mixer (cannot command thrust, roll, "
                          "pitch and yaw independently)", source=source, key="rotors")
