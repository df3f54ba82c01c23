"""What a trial records once per control period, and the figures every mission shares.

Three positions per sample: the truth, the controller's estimate (the link's report or the
observer's) and the desired one (the pilot's setpoint).  ``rmse_est_m`` is the AE353 report's
RMSE (estimated against true position), ``rmse_des_m`` its second figure (true against desired).
"""

from __future__ import annotations

import math

import numpy as np

_NAN3 = [math.nan] * 3


class TrialRecorder:
    """Per-sample lists of plain floats (cheap to append; arrays only at the end).  A sample
    without an estimate or a setpoint (before the first answer; a user controller that keeps
    no estimate) is NaN there and left out of that RMSE."""

    def __init__(self):
        self.t_s: list[float] = []
        self.true: list[list[float]] = []
        self.est: list[list[float]] = []
        self.est_t_s: list[float] = []
        self.des: list[list[float]] = []
        self.wrench: list[list[float]] = []
        self.input_frac: list[float] = []

    def record(self, t_s: float, x12: np.ndarray, est12: np.ndarray | None, des_ned_m,
               wrench, input_frac: float, est_t_s: float | None = None) -> None:
        """One sample at ``t_s``; the estimate may describe an earlier instant ``est_t_s``
        (on the radio link the newest answer is a few ms behind the referee's tick)."""
        self.t_s.append(t_s)
        self.true.append(x12[9:12].tolist())
        self.est.append(_NAN3 if est12 is None else est12[9:12].tolist())
        self.est_t_s.append(t_s if est_t_s is None else est_t_s)
        self.des.append(_NAN3 if des_ned_m is None else des_ned_m.tolist())
        self.wrench.append(wrench.tolist())
        self.input_frac.append(input_frac)

    def figures(self, until_s: float | None = None) -> dict:
        """``rmse_est_m``, ``rmse_des_m`` (up to ``until_s``), ``max_input`` (fraction of
        the actuators' range) and the largest thrust and torque applied."""
        if not self.t_s:
            return {"rmse_est_m": None, "rmse_des_m": None, "max_input": None}
        t = np.array(self.t_s)
        keep = t <= until_s + 1e-9 if until_s is not None else np.ones(len(t), bool)
        true_all = np.array(self.true)
        true = true_all[keep]
        est = np.array(self.est)[keep]
        des = np.array(self.des)[keep]
        # the truth at the instants the estimates describe (linear between the ticks)
        est_t = np.array(self.est_t_s)[keep]
        true_at_est = np.column_stack([np.interp(est_t, t, true_all[:, i]) for i in range(3)])
        w = np.array(self.wrench)
        return {"rmse_est_m": _rms_norm(est - true_at_est), "rmse_des_m": _rms_norm(des - true),
                "max_input": float(max(self.input_frac)),
                "max_thrust_n": float(w[:, 0].max()),
                "max_torque_nm": float(np.abs(w[:, 1:]).max())}

    def series(self) -> dict:
        """The time series for the plots (arrays)."""
        return {"t_s": np.array(self.t_s), "true_ned_m": np.array(self.true),
                "est_ned_m": np.array(self.est), "des_ned_m": np.array(self.des),
                "wrench": np.array(self.wrench), "input_frac": np.array(self.input_frac)}


def _rms_norm(err: np.ndarray) -> float | None:
    err = err[np.isfinite(err).all(axis=1)]
    if not len(err):
        return None
    value = float(np.sqrt(np.mean(np.sum(err * err, axis=1))))
    return value if math.isfinite(value) else None
