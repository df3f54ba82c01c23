"""The autopilot's parameters: a typed, ordered table (what the MAVLink parameter protocol
serves) and the list this vehicle has.

Each parameter has a MAVLink type (INT32 or REAL32), a default, bounds and a unit.  Its index is
its place in :data:`PIXHAWK_PARAMS`, fixed for the run, so a ground station that fetches the list
and then asks for a missing index gets the same parameter.  Values go on the wire as floats
with C-cast semantics (an INT32 of 3 is sent as 3.0; the vehicle says so in AUTOPILOT_VERSION's
capabilities), as ArduPilot does and MAVProxy expects.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

from protocol.errors import ConfigError

from .cascade import DEFAULT_GAINS, SPEED_MODES, CascadeGains, VelocityGains


class ParamType(enum.IntEnum):
    """The MAV_PARAM_TYPE values used here."""

    INT32 = 6
    REAL32 = 9


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (at most 16 characters), type, default, bounds, unit, meaning."""

    name: str
    kind: ParamType
    default: float
    lo: float
    hi: float
    unit: str = ""
    doc: str = ""

    def coerce(self, value: float) -> float | int | None:
        """The value as stored, or None when it is not a finite number within the bounds."""
        value = float(value)
        if not math.isfinite(value):
            return None
        if self.kind is ParamType.INT32:
            value = round(value)
        if not self.lo <= value <= self.hi:
            return None
        return int(value) if self.kind is ParamType.INT32 else value


def _f(name, default, lo, hi, unit="", doc=""):
    return ParamSpec(name, ParamType.REAL32, float(default), lo, hi, unit, doc)


def _i(name, default, lo, hi, unit="", doc=""):
    return ParamSpec(name, ParamType.INT32, int(default), lo, hi, unit, doc)


_G = DEFAULT_GAINS
#: What FS_GCS_ACTION means.
GCS_FAILSAFE_ACTIONS = {0: "none", 1: "land", 2: "hold"}
PIXHAWK_PARAMS: tuple[ParamSpec, ...] = (
    _f("FS_GCS_TIMEOUT", 5.0, 0.5, 120.0, "s", "no GCS HEARTBEAT for this long: failsafe"),
    _i("FS_GCS_ACTION", 1, 0, 2, "", "GCS-loss action: 0 none, 1 LAND, 2 HOLD (LOITER)"),
    _i("PSC_FAST_MODE", 0, 0, 1, "", "velocity gains: 0 slow, 1 fast mode (Table 4.2)"),
    _f("PSC_SLOW_P", SPEED_MODES["slow"].p, 0.0, 5.0, "rad/(m/s)", "slow mode velocity P"),
    _f("PSC_SLOW_I", SPEED_MODES["slow"].i, 0.0, 5.0, "rad/m", "slow mode velocity I"),
    _f("PSC_SLOW_D", SPEED_MODES["slow"].d, 0.0, 5.0, "rad/(m/s2)", "slow mode velocity D"),
    _f("PSC_SLOW_YAW", SPEED_MODES["slow"].yaw, 0.0, 10.0, "1/s", "slow mode heading P"),
    _f("PSC_FAST_P", SPEED_MODES["fast"].p, 0.0, 5.0, "rad/(m/s)", "fast mode velocity P"),
    _f("PSC_FAST_I", SPEED_MODES["fast"].i, 0.0, 5.0, "rad/m", "fast mode velocity I"),
    _f("PSC_FAST_D", SPEED_MODES["fast"].d, 0.0, 5.0, "rad/(m/s2)", "fast mode velocity D"),
    _f("PSC_FAST_YAW", SPEED_MODES["fast"].yaw, 0.0, 10.0, "1/s", "fast mode heading P"),
    _f("PSC_POS_P", _G.pos_p, 0.0, 5.0, "1/s", "position P"),
    _f("PSC_VEL_MAX", _G.vel_max_m_s, 0.5, 30.0, "m/s", "horizontal speed limit"),
    _f("ANGLE_MAX", math.degrees(_G.angle_max_rad), 5.0, 60.0, "deg", "tilt limit"),
    _f("ATT_P", _G.att_p, 0.0, 20.0, "1/s", "roll/pitch angle P"),
    _f("RATE_P", _G.rate_p, 0.0, 50.0, "1/s", "roll/pitch rate P"),
    _f("RATE_I", _G.rate_i, 0.0, 50.0, "1/s2", "roll/pitch rate I"),
    _f("RATE_D", _G.rate_d, 0.0, 10.0, "", "roll/pitch rate D"),
    _f("YAW_RATE_P", _G.yaw_rate_p, 0.0, 50.0, "1/s", "yaw rate P"),
    _f("YAW_RATE_I", _G.yaw_rate_i, 0.0, 50.0, "1/s2", "yaw rate I"),
    _f("ALT_P", _G.alt_p, 0.0, 10.0, "1/s", "altitude P"),
    _f("ALT_VEL_MAX", _G.alt_vel_max_m_s, 0.1, 10.0, "m/s", "climb/descent rate limit"),
    _f("ALT_VEL_P", _G.alt_vel_p, 0.0, 20.0, "1/s", "climb rate P"),
    _f("ALT_VEL_D", _G.alt_vel_d, 0.0, 5.0, "", "climb rate D"),
    _f("ALT_ACC_MAX", _G.alt_acc_max_m_s2, 0.1, 10.0, "m/s2", "vertical acceleration limit"),
    _f("ALT_ACC_P", _G.acc_p, 0.0, 5.0, "", "accelerometer loop P"),
    _f("ALT_ACC_I", _G.acc_i, 0.0, 20.0, "1/s", "accelerometer loop I"),
    _f("TKOFF_ALT", 2.5, 0.5, 100.0, "m", "take-off altitude when NAV_TAKEOFF gives none"),
    _f("LAND_SPEED", 0.7, 0.1, 2.5, "m/s", "descent rate in LAND"),
    _f("MNT_PITCH_MIN", -150.0, -150.0, 0.0, "deg", "gimbal pitch lower limit"),
    _f("MNT_PITCH_MAX", 150.0, 0.0, 150.0, "deg", "gimbal pitch upper limit"),
    _f("MNT_YAW_MIN", -120.0, -120.0, 0.0, "deg", "gimbal yaw lower limit (vehicle frame)"),
    _f("MNT_YAW_MAX", 120.0, 0.0, 120.0, "deg", "gimbal yaw upper limit (vehicle frame)"),
    _f("MNT_ROLL_MAX", 45.0, 0.0, 45.0, "deg", "gimbal roll stabilisation range"),
    _f("MNT_PITCH_RATE", 25.0, 1.0, 25.0, "deg/s", "gimbal pitch rate limit"),
    _f("MNT_YAW_RATE", 75.0, 1.0, 75.0, "deg/s", "gimbal yaw (heading) rate limit"),
    _f("SR_SYS_STATUS", 1.0, 0.0, 50.0, "Hz", "SYS_STATUS rate"),
    _f("SR_ATTITUDE", 50.0, 0.0, 200.0, "Hz", "ATTITUDE rate"),
    _f("SR_LOCAL_POS", 50.0, 0.0, 200.0, "Hz", "LOCAL_POSITION_NED rate"),
    _f("SR_GLOBAL_POS", 10.0, 0.0, 200.0, "Hz", "GLOBAL_POSITION_INT rate"),
    _f("SR_SERVO_OUT", 10.0, 0.0, 200.0, "Hz", "SERVO_OUTPUT_RAW rate"),
    _f("SR_GIMBAL_ATT", 10.0, 0.0, 200.0, "Hz", "GIMBAL_DEVICE_ATTITUDE_STATUS rate"),
    _f("SR_GIMBAL_MGR", 1.0, 0.0, 50.0, "Hz", "GIMBAL_MANAGER_STATUS rate"),
)


class ParameterTable:
    """Values of an ordered list of :class:`ParamSpec` (the defaults at first).

    Listeners (``subscribe``) hear ``(name, value)`` after every change.
    """

    def __init__(self, specs: Iterable[ParamSpec] = PIXHAWK_PARAMS):
        self.specs = tuple(specs)
        self._index = {s.name: i for i, s in enumerate(self.specs)}
        if len(self._index) != len(self.specs) or any(len(n) > 16 for n in self._index):
            raise ConfigError("parameter names must be unique and at most 16 characters",
                              source="pixhawk parameters")
        self._values = {s.name: s.coerce(s.default) for s in self.specs}
        self._listeners: list[Callable[[str, float], object]] = []

    def __len__(self) -> int:
        return len(self.specs)

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def index(self, name: str) -> int:
        return self._index[name]

    def __getitem__(self, name: str):
        return self._values[name]

    def spec(self, name: str) -> ParamSpec:
        return self.specs[self._index[name]]

    def set(self, name: str, value: float) -> bool:
        """Store ``value`` (rounded for an INT32); False, and nothing changes, when it is out
        of bounds or not finite.  Raises KeyError for an unknown name."""
        stored = self.specs[self._index[name]].coerce(value)
        if stored is None:
            return False
        if stored != self._values[name]:
            self._values[name] = stored
            for listener in self._listeners:
                listener(name, stored)
        return True

    def subscribe(self, listener: Callable[[str, float], object]) -> None:
        self._listeners.append(listener)


def gains_from_params(params: ParameterTable, base: CascadeGains = DEFAULT_GAINS) -> CascadeGains:
    """The cascade's gains as the parameters say (the speed mode picks a Table 4.2 row)."""
    mode = "FAST" if params["PSC_FAST_MODE"] else "SLOW"
    row = VelocityGains(p=params[f"PSC_{mode}_P"], i=params[f"PSC_{mode}_I"],
                        d=params[f"PSC_{mode}_D"], yaw=params[f"PSC_{mode}_YAW"])
    return replace(
        base, velocity=row, pos_p=params["PSC_POS_P"], vel_max_m_s=params["PSC_VEL_MAX"],
        angle_max_rad=math.radians(params["ANGLE_MAX"]), att_p=params["ATT_P"],
        rate_p=params["RATE_P"], rate_i=params["RATE_I"], rate_d=params["RATE_D"],
        yaw_rate_p=params["YAW_RATE_P"], yaw_rate_i=params["YAW_RATE_I"],
        alt_p=params["ALT_P"], alt_vel_max_m_s=params["ALT_VEL_MAX"],
        alt_vel_p=params["ALT_VEL_P"], alt_vel_d=params["ALT_VEL_D"],
        alt_acc_max_m_s2=params["ALT_ACC_MAX"], acc_p=params["ALT_ACC_P"],
        acc_i=params["ALT_ACC_I"])
