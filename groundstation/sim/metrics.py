"""Figures of a headless flight: settling, tracking error, tilt, pulse range, overshoot, and the
estimator's errors.

Two views of the same flight, because with an estimator they differ by the estimation error
(GNSS-based positions are metres off):

- *true* figures (the top-level keys, the same with or without an estimator): the plant's true
  position against the reference.  They answer "where did the vehicle really go".
- *control* figures (the ``control`` block, same keys): the state the controller received (the
  drone's report, decoded) against the reference it was compared with.  They answer "did the
  loop do what it was told with what it knew" -- the only settle/overshoot criterion an
  estimated-state flight can meet.  With the truth source the two agree to within one cycle.

``est_rmse`` compares what the drone reported (its state source, sampled at the recorder's
instant) with the truth at that instant, per state, plus the raw GNSS fixes' horizontal error.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.frames import wrap_pi
from protocol.state_vector import STATE_NAMES, YAW

SETTLE_BAND_M = 0.05
#: Windows of the drift check (first and last seconds of a flight).
DRIFT_WINDOW_S = 20.0

_ANGLE_STATES = frozenset({"roll", "pitch", "yaw"})
_RATE_STATES = frozenset({"p", "q", "r"})


def _json_key(name: str) -> str:
    """State name with the unit the JSON reports it in (angles in degrees)."""
    if name in _ANGLE_STATES:
        return f"{name}_deg"
    if name in _RATE_STATES:
        return f"{name}_deg_s"
    return f"{name}_m_s" if name in ("u", "v", "w") else f"{name}_m"


class FlightMetrics:
    """Collects true state, reference, the controller's view, the drone's report, tilt and
    pulses once per control cycle, and the raw GNSS fixes as they reach the filter."""

    def __init__(self):
        # flat lists of Python numbers, one row after another (``arrays`` reshapes them): an
        # append or extend a cycle, and one cheap conversion of a flat list at the end
        self._t_us: list[int] = []
        self._pos: list[float] = []
        self._ref: list[float] = []
        self._view: list[float] = []
        self._true12: list[float] = []
        self._est12: list[float] = []
        self._tilt: list[float] = []
        self._pwm: list[int] = []
        self._cmd: list[float] = []
        self._cmd_width = 0
        self._fix_err_ne: list[float] = []

    def record(self, t_us: int, true_state12: np.ndarray, ref_pos_ned_m, pwm_us,
               actuator_cmd, *, view_state12=None, est_report=None) -> None:
        """One control cycle.  ``view_state12``: the state the controller last received (None
        before the first: the truth stands in); ``est_report``: the drone's StateReport now."""
        # plain lists of floats: this runs every control cycle
        true12 = true_state12.tolist()
        self._t_us.append(t_us)
        self._pos += true12[9:12]
        self._ref += ref_pos_ned_m if type(ref_pos_ned_m) is list else ref_pos_ned_m.tolist()
        self._view += true12[9:12] if view_state12 is None else view_state12.tolist()[9:12]
        if est_report is not None:
            r = est_report
            self._true12 += true12
            self._est12 += (r.roll_rad, r.pitch_rad, r.yaw_rad, r.p_rad_s, r.q_rad_s,
                            r.r_rad_s, r.u_m_s, r.v_m_s, r.w_m_s, r.x_m, r.y_m, r.z_m)
        # max(-1, min(1, c)) by the builtins' comparisons, without their call overhead
        c = math.cos(true12[0]) * math.cos(true12[1])
        c = c if c < 1.0 else 1.0
        self._tilt.append(math.acos(c if c > -1.0 else -1.0))
        self._pwm += pwm_us
        cmd = actuator_cmd.tolist()
        self._cmd_width = len(cmd)
        self._cmd += cmd

    def record_fix(self, t_fix_us: int, fix_ned_m, true_pos_ned_m) -> None:
        """A GNSS fix as the armed filter got it (NED from the arming origin) and the truth at
        the instant it describes."""
        self._fix_err_ne += (float(fix_ned_m[0] - true_pos_ned_m[0]),
                             float(fix_ned_m[1] - true_pos_ned_m[1]))

    def arrays(self) -> dict[str, np.ndarray]:
        n = len(self._t_us)
        return {"t_s": np.array(self._t_us) / 1e6, "pos": _rows(self._pos, 3),
                "ref": _rows(self._ref, 3), "view_pos": _rows(self._view, 3),
                "true12": _rows(self._true12, 12), "est12": _rows(self._est12, 12),
                "fix_err_ne": _rows(self._fix_err_ne, 2),
                "tilt_rad": np.array(self._tilt),
                "pwm": _rows(self._pwm, len(self._pwm) // n if n else 0),
                "cmd": _rows(self._cmd, self._cmd_width)}

    def summary(self, *, target_ned_m, settle_from_s: float | None,
                step_axis: int | None = None, step_m: float = 0.0) -> dict:
        """The JSON figures of ``quadgs sim`` (DESIGN.md §7): the true and the control view's
        tracking figures, the largest tilt, the pulse and command ranges, and the estimator's
        errors."""
        a = self.arrays()
        out = tracking_figures(a["t_s"], a["pos"], a["ref"], target_ned_m=target_ned_m,
                               settle_from_s=settle_from_s, step_axis=step_axis,
                               step_m=step_m)
        out.update({
            "max_tilt_deg": float(np.degrees(a["tilt_rad"].max())),
            "pwm_us_min": int(a["pwm"].min()),
            "pwm_us_max": int(a["pwm"].max()),
            "actuator_cmd_min": float(a["cmd"].min()),
            "actuator_cmd_max": float(a["cmd"].max()),
        })
        out["control"] = tracking_figures(a["t_s"], a["view_pos"], a["ref"],
                                          target_ned_m=target_ned_m,
                                          settle_from_s=settle_from_s, step_axis=step_axis,
                                          step_m=step_m)
        if len(a["est12"]):
            out["est_rmse"] = estimation_figures(a["t_s"], a["est12"], a["true12"],
                                                 a["fix_err_ne"])
        return out


def _rows(flat: list, width: int) -> np.ndarray:
    """A flat list of rows of ``width`` as an (n, width) array; no rows: an empty 1-D array
    (what ``np.array([])`` gave when the rows were lists)."""
    if not flat:
        return np.array([])
    return np.array(flat).reshape(-1, width)


def tracking_figures(t_s, pos, ref, *, target_ned_m, settle_from_s: float | None,
                     step_axis: int | None = None, step_m: float = 0.0) -> dict:
    """Settling, final error, RMSE, max error and overshoot of ``pos`` against ``ref``."""
    err = np.linalg.norm(pos - ref, axis=1)
    out = {
        "settle_time_s": None,
        "final_pos_err_m": float(np.linalg.norm(pos[-1] - np.asarray(target_ned_m))),
        "rmse_m": float(np.sqrt(np.mean(err**2))),
        "max_err_m": float(err.max()),
    }
    if settle_from_s is not None:
        out["settle_time_s"] = settle_time_s(t_s, err, settle_from_s)
    if step_axis is not None:
        out.update(overshoot(t_s, pos[:, step_axis], float(ref[-1, step_axis]), step_m))
    return out


def estimation_figures(t_s, est12: np.ndarray, true12: np.ndarray, fix_err_ne: np.ndarray
                       ) -> dict:
    """Per-state RMSE of the drone's report against the truth (angles and rates in degrees),
    horizontal position RMSE beside the raw GNSS fixes', and the velocity drift check: RMSE of
    u, v, w over the first and the last ``DRIFT_WINDOW_S``."""
    err = est12 - true12
    err[:, YAW] = np.vectorize(wrap_pi)(err[:, YAW]) if len(err) else err[:, YAW]
    rmse = np.sqrt(np.mean(err ** 2, axis=0))
    out = {}
    for i, name in enumerate(STATE_NAMES):
        scale = math.degrees(1.0) if name in _ANGLE_STATES | _RATE_STATES else 1.0
        out[_json_key(name)] = float(rmse[i] * scale)
    out["horiz_pos_m"] = float(np.sqrt(np.mean(np.sum(err[:, 9:11] ** 2, axis=1))))
    out["raw_gnss_horiz_m"] = (float(np.sqrt(np.mean(np.sum(fix_err_ne ** 2, axis=1))))
                               if len(fix_err_ne) else None)
    out["raw_gnss_fixes"] = int(len(fix_err_ne))
    first = t_s <= t_s[0] + DRIFT_WINDOW_S
    last = t_s >= t_s[-1] - DRIFT_WINDOW_S
    for label, mask in (("first_20s", first), ("last_20s", last)):
        win = np.sqrt(np.mean(err[mask][:, 6:9] ** 2, axis=0))
        out[label] = {"u_m_s": float(win[0]), "v_m_s": float(win[1]), "w_m_s": float(win[2])}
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
