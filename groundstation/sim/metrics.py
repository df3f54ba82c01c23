"""Figures of a headless flight: settling, tracking error, tilt, pulse range, overshoot."""

from __future__ import annotations

import math

import numpy as np

SETTLE_BAND_M = 0.05


class FlightRecorder:
    """Collects true position, reference, tilt and pulses once per control cycle."""

    def __init__(self):
        self._t_us: list[int] = []
        self._pos: list[list[float]] = []
        self._ref: list[list[float]] = []
        self._tilt: list[float] = []
        self._pwm: list[tuple[int, ...]] = []
        self._cmd: list[list[float]] = []

    def record(self, t_us: int, true_state12: np.ndarray, ref_pos_ned_m, pwm_us,
               actuator_cmd) -> None:
        # plain lists of floats: this runs every control cycle
        self._t_us.append(t_us)
        self._pos.append(true_state12[9:12].tolist())
        self._ref.append(ref_pos_ned_m.tolist())
        self._tilt.append(math.acos(max(-1.0, min(1.0, math.cos(true_state12[0])
                                                   * math.cos(true_state12[1])))))
        self._pwm.append(pwm_us)
        self._cmd.append(actuator_cmd.tolist())

    def arrays(self) -> dict[str, np.ndarray]:
        return {"t_s": np.array(self._t_us) / 1e6, "pos": np.array(self._pos),
                "ref": np.array(self._ref), "tilt_rad": np.array(self._tilt),
                "pwm": np.array(self._pwm), "cmd": np.array(self._cmd)}

    def summary(self, *, target_ned_m, settle_from_s: float | None,
                step_axis: int | None = None, step_m: float = 0.0) -> dict:
        """The JSON figures of ``quadgs sim`` (see DESIGN.md §7 and issue [1/7])."""
        a = self.arrays()
        t, pos, ref = a["t_s"], a["pos"], a["ref"]
        err = np.linalg.norm(pos - ref, axis=1)
        out = {
            "settle_time_s": None,
            "final_pos_err_m": float(np.linalg.norm(pos[-1] - np.asarray(target_ned_m))),
            "rmse_m": float(np.sqrt(np.mean(err**2))),
            "max_err_m": float(err.max()),
            "max_tilt_deg": float(np.degrees(a["tilt_rad"].max())),
            "pwm_us_min": int(a["pwm"].min()),
            "pwm_us_max": int(a["pwm"].max()),
            "actuator_cmd_min": float(a["cmd"].min()),
            "actuator_cmd_max": float(a["cmd"].max()),
        }
        if settle_from_s is not None:
            out["settle_time_s"] = settle_time_s(t, err, settle_from_s)
        if step_axis is not None:
            out.update(overshoot(t, pos[:, step_axis], float(ref[-1, step_axis]), step_m))
        return out


def settle_time_s(t_s: np.ndarray, err_m: np.ndarray, from_s: float,
                  band_m: float = SETTLE_BAND_M) -> float | None:
    """Time after ``from_s`` from which the error stays within ``band_m`` (None: never)."""
    after = t_s >= from_s
    outside = np.nonzero(after & (err_m > band_m))[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    if last + 1 >= len(t_s):
        return None
    return float(t_s[last + 1] - from_s)


def overshoot(t_s, axis_pos_m, target_m: float, step_m: float) -> dict:
    """How far past the target the stepped axis went, in m and % of the step."""
    direction = math.copysign(1.0, step_m) if step_m else 1.0
    past = float(np.max(direction * (np.asarray(axis_pos_m) - target_m)))
    past = max(past, 0.0)
    return {"overshoot_m": past, "overshoot_pct": 100.0 * past / abs(step_m) if step_m else 0.0}
