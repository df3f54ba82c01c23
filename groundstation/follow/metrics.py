"""The figures of a follow flight (DESIGN.md §7): how well the car was known, followed, filmed.

Recorded every 100 Hz step while the car estimate exists; judged against the car's true track
when one is given:

car_rmse_raw_m
    Each usable GNSS fix against the truth at the instant it describes (its time less the
    VBOX's latency).
car_rmse_fused_m
    The filter's estimate against the truth at the same step; ``fused_step_jitter_p99_m`` is
    the 99th percentile of the difference between the estimate's 100 Hz steps and the truth's
    (how smooth the position the gimbal aims at is).
follow_dist_err_m
    While following: horizontal distance from the drone (as it reports itself) to the true car,
    less the stand-off distance.
gimbal_err_deg
    While following and the gimbal is within its rate limits (no rate-limited command in the
    last second, the time the device takes to catch up): the angle between where the vehicle
    reports its camera looks and the true car (``gimbal_err_all_deg``: every sample while
    following, the slews to acquire the car included).
"""

from __future__ import annotations

import math

import numpy as np

from .measurements import CarEstimate, GnssFix
from .pointing import GimbalAngles, pointing_error_rad

#: The VBOX fix's age when it is sent (tools/car_sensors.py's SensorModel), s.
GNSS_LATENCY_S = 0.02
#: After a rate-limited command, steps (10 ms) the gimbal device is given to catch up.
SETTLE_STEPS = 100


def _summary(values: np.ndarray) -> dict | None:
    if values.size == 0:
        return None
    return {"mean": float(np.mean(values)), "p50": float(np.percentile(values, 50)),
            "p95": float(np.percentile(values, 95)), "max": float(np.max(values)),
            "rms": float(np.sqrt(np.mean(values ** 2)))}


class FollowMetrics:
    """Collects a follow flight's samples and works out its figures (module docstring)."""

    def __init__(self, standoff_m: float, speed: float = 1.0):
        self.standoff_m = standoff_m
        self.speed = speed
        self._fixes: list[tuple[float, float, float]] = []
        self._rows: list[tuple] = []

    def fix(self, fix: GnssFix) -> None:
        self._fixes.append((fix.t_us / 1e6, fix.lat_deg, fix.lon_deg))

    def step(self, now_us: int, car: CarEstimate, drone_ned_m, drone_yaw_rad: float,
             gimbal_deg: tuple[float | None, float | None], tracking: bool,
             rate_limited: bool = False) -> dict:
        """One step (``gimbal_deg``: the camera's reported pitch and yaw from the nose); the
        track row's own figures (absolute gimbal angles, distance to the estimated car)."""
        pitch, yaw = gimbal_deg
        self._rows.append((now_us / 1e6, car.north_m, car.east_m, *drone_ned_m, drone_yaw_rad,
                           math.nan if pitch is None else pitch, math.nan if yaw is None else yaw,
                           float(rate_limited), tracking))
        dist = math.hypot(car.north_m - drone_ned_m[0], car.east_m - drone_ned_m[1])
        return {"gimbal_pitch_deg": pitch,
                "gimbal_yaw_deg": None if yaw is None
                else round(yaw + math.degrees(drone_yaw_rad), 2) % 360.0,
                "follow_dist_m": dist}

    def arrays(self) -> dict[str, np.ndarray]:
        """The samples for plots: ``t_s``, car estimate ``car_n``/``car_e``, ``drone_n``/
        ``drone_e``/``drone_d``, ``tracking``, and the raw fixes ``fix_t_s``, ``fix_lat``,
        ``fix_lon``."""
        rows = np.array([r[:-1] for r in self._rows], float).reshape(-1, 10)
        fixes = np.array(self._fixes, float).reshape(-1, 3)
        return {"t_s": rows[:, 0], "car_n": rows[:, 1], "car_e": rows[:, 2],
                "drone_n": rows[:, 3], "drone_e": rows[:, 4], "drone_d": rows[:, 5],
                "tracking": np.array([r[-1] for r in self._rows], bool),
                "fix_t_s": fixes[:, 0], "fix_lat": fixes[:, 1], "fix_lon": fixes[:, 2]}

    def figures(self, truth, origin) -> dict:
        """The figures; the truth-based ones are None without a truth or an origin."""
        rows = np.array([r[:-1] for r in self._rows], float).reshape(-1, 10)
        tracking = np.array([r[-1] for r in self._rows], bool)
        out = {"samples": int(rows.shape[0]),
               "follow_time_s": float(tracking.sum()) * 0.01,
               "car_rmse_raw_m": None, "car_rmse_fused_m": None,
               "fused_step_jitter_p99_m": None, "follow_dist_err_m": None,
               "gimbal_err_deg": None, "gimbal_err_all_deg": None,
               "gimbal_rate_limited_pct": None}
        if truth is None or origin is None or rows.shape[0] < 2:
            return out
        true_n, true_e = truth.in_frame(origin)
        drive_t = rows[:, 0] * self.speed
        tn, te = np.interp(drive_t, truth.t_s, true_n), np.interp(drive_t, truth.t_s, true_e)
        fused_err = np.hypot(rows[:, 1] - tn, rows[:, 2] - te)
        out["car_rmse_fused_m"] = float(np.sqrt(np.mean(fused_err ** 2)))
        step_diff = np.hypot(np.diff(rows[:, 1]) - np.diff(tn), np.diff(rows[:, 2]) - np.diff(te))
        out["fused_step_jitter_p99_m"] = float(np.percentile(step_diff, 99))
        if self._fixes:
            fixes = np.array(self._fixes)
            fix_t = fixes[:, 0] * self.speed - GNSS_LATENCY_S
            fn, fe, _ = _to_ned(origin, fixes[:, 1], fixes[:, 2])
            raw = np.hypot(fn - np.interp(fix_t, truth.t_s, true_n),
                           fe - np.interp(fix_t, truth.t_s, true_e))
            out["car_rmse_raw_m"] = float(np.sqrt(np.mean(raw ** 2)))
        follow = tracking
        dist = np.hypot(tn - rows[:, 3], te - rows[:, 4])
        out["follow_dist_err_m"] = _summary(np.abs(dist[follow] - self.standoff_m))
        # a slew, and the second after it while the gimbal device catches up with its command
        slewing = np.convolve(rows[:, 9] > 0.5, np.ones(SETTLE_STEPS), "full")[:len(rows)] > 0
        errors, limited = [], []
        for r, n, e, f, slew in zip(rows, tn, te, follow, slewing, strict=True):
            if f and math.isfinite(r[7]) and math.isfinite(r[8]):
                errors.append(math.degrees(pointing_error_rad(
                    GimbalAngles(math.radians(r[7]), math.radians(r[8])), r[6], r[3:6],
                    (n, e, 0.0))))
                limited.append(slew)
        errors, limited = np.array(errors), np.array(limited, bool)
        out["gimbal_err_all_deg"] = _summary(errors)
        out["gimbal_err_deg"] = _summary(errors[~limited]) if errors.size else None
        out["gimbal_rate_limited_pct"] = (100.0 * float(limited.mean()) if limited.size
                                          else None)
        return out


def _to_ned(origin, lat_deg, lon_deg):
    import pymap3d

    return pymap3d.geodetic2ned(lat_deg, lon_deg, origin.alt_m, origin.lat_deg,
                                origin.lon_deg, origin.alt_m)
