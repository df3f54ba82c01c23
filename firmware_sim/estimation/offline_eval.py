"""Offline evaluation: sensors + position filter over an analytic truth, per-state RMSE.

This is the MCU loop's estimation path without the plant or the radio, in the order the MCU
will run it (see :mod:`.position_kf`): IMU at 100 Hz -> predict; baro at 25 Hz -> update; GNSS
fixes delivered ``latency`` after they were taken -> update.  Before arming (while the truth sits
on the ground) fixes and pressures go to the :class:`~.nav_origin.OriginCollector`; at arming the
origin is frozen and the filter starts.

The sensor streams are generated once per seed (:func:`simulate_sensors`) and every filter design
runs on the same streams (:func:`run_filter`), so designs are compared on identical data.

``python -m firmware_sim.estimation.offline_eval --seeds 1 2 3`` prints the comparison table.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field

import numpy as np

from firmware_sim.sensors import (
    Bmp280,
    Bmp280Config,
    Bno055,
    Bno055Config,
    Gnss,
    GnssConfig,
    to_frd,
)

from .kf_designs import KfDesign, thesis_design, zoh_design
from .nav_origin import OriginCollector
from .position_kf import PositionKf
from .trajectories import EllipseTrajectory, HoverTrajectory, Trajectory

IMU_PERIOD_US = 10_000


@dataclass
class SensorLog:
    """Everything the filter sees, and the truth it is judged against.

    Attributes
    ----------
    arm_us : int
        Arming time; the evaluation window starts here.
    ticks : list of (t_us, accel_ned, baro_reading | None, [gnss readings due])
    truth_pos, truth_vel : ndarray (n, 3)
        Truth at each tick, NED from the origin (= the arming point).
    gnss_truth : dict
        Truth position at each fix's ``t_fix_us`` (for the raw-GNSS error).
    """

    arm_us: int
    collector: OriginCollector
    ticks: list = field(default_factory=list)
    truth_pos: list = field(default_factory=list)
    truth_vel: list = field(default_factory=list)
    gnss_truth: dict = field(default_factory=dict)


def simulate_sensors(trajectory: Trajectory, duration_s: float, seed: int, *,
                     bno: Bno055Config | None = None, gnss: GnssConfig | None = None,
                     baro: Bmp280Config | None = None, arm_s: float | None = None) -> SensorLog:
    """Sample the three drone sensors along ``trajectory`` for ``duration_s`` after arming.

    Arming happens at ``arm_s`` (default: the trajectory's take-off time).
    """
    rng_bno, rng_gnss, rng_baro = (np.random.default_rng(s)
                                   for s in np.random.SeedSequence(seed).spawn(3))
    bno_cfg = bno or Bno055Config()
    imu, rx, bmp = (Bno055(bno_cfg, rng_bno), Gnss(gnss or GnssConfig(), rng_gnss),
                    Bmp280(baro or Bmp280Config(), rng_baro))
    arm_us = round((trajectory.takeoff_s if arm_s is None else arm_s) * 1e6)
    log = SensorLog(arm_us, OriginCollector())
    pending = []
    end_us = arm_us + round(duration_s * 1e6)
    for t_us in range(0, end_us + 1, IMU_PERIOD_US):
        truth = trajectory.truth(t_us)
        accel = to_frd(imu.sample(truth), bno_cfg.declination_deg).accel_ned_m_s2()
        baro = bmp.sample(truth) if t_us % bmp.period_us == 0 else None
        if t_us % rx.period_us == 0:
            pending.append(rx.sample(truth))
            log.gnss_truth[t_us] = truth.pos_ned_m
        due = [r for r in pending if r.t_us <= t_us]
        pending = [r for r in pending if r.t_us > t_us]
        if t_us <= arm_us:
            for r in due:
                log.collector.add_gnss(r)
            if baro is not None:
                log.collector.add_baro(baro)
        if t_us >= arm_us:
            log.ticks.append((t_us, accel, baro if t_us > arm_us else None,
                              due if t_us > arm_us else []))
            log.truth_pos.append(truth.pos_ned_m)
            log.truth_vel.append(truth.vel_ned_m_s)
    return log


@dataclass(frozen=True)
class EvalResult:
    """Errors of one filter on one sensor log (RMSE over the window after arming).

    ``*_first20`` / ``*_last20`` are RMSEs over the first and last 20 s (drift check).
    """

    design: str
    pos_rmse_m: tuple[float, float, float]
    vel_rmse_m_s: tuple[float, float, float]
    vel_rmse_first20: tuple[float, float, float]
    vel_rmse_last20: tuple[float, float, float]
    horiz_rmse_m: float
    raw_gnss_horiz_rmse_m: float
    rejected: dict
    stale_fixes: int


def _rmse(err: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) for v in np.sqrt(np.mean(err ** 2, axis=0)))


def run_filter(log: SensorLog, design: KfDesign) -> EvalResult:
    """Run ``design`` over ``log`` exactly as the MCU loop would; compare with the truth."""
    origin = log.collector.freeze()
    kf = PositionKf(design)
    est_pos, est_vel, raw_err = [], [], []
    for t_us, accel, baro, fixes in log.ticks:
        if not kf.started:
            kf.start(t_us)
        else:
            kf.predict(accel, t_us)
        if baro is not None:
            kf.update_baro(origin.baro_z_m(baro))
        for r in fixes:
            if not r.fix:
                continue
            ned = origin.gnss_ned(r)
            kf.update_gnss(ned[:2], r.vel_ne_m_s(), r.t_fix_us)
            raw_err.append(ned[:2] - log.gnss_truth[r.t_fix_us][:2])
        est = kf.estimate()
        est_pos.append(est.pos_ned_m)
        est_vel.append(est.vel_ned_m_s)
    pos_err = np.array(est_pos) - np.array(log.truth_pos)
    vel_err = np.array(est_vel) - np.array(log.truth_vel)
    n20 = round(20e6 / IMU_PERIOD_US)
    raw = np.array(raw_err)
    return EvalResult(
        design.name, _rmse(pos_err), _rmse(vel_err), _rmse(vel_err[:n20]),
        _rmse(vel_err[-n20:]), float(np.sqrt(np.mean(np.sum(pos_err[:, :2] ** 2, axis=1)))),
        float(np.sqrt(np.mean(np.sum(raw ** 2, axis=1)))) if len(raw) else math.nan,
        dict(kf.rejected), kf.stale_fixes)


def default_designs() -> dict[str, KfDesign]:
    """The designs compared in the report: the thesis's, ours without and with GNSS velocity."""
    pos_only = zoh_design(gnss_vel_sigma_m_s=None)
    return {"thesis": thesis_design(),
            "zoh_pos_only": _renamed(pos_only, "zoh_pos_only"),
            "zoh": zoh_design()}


def _renamed(design: KfDesign, name: str) -> KfDesign:
    from dataclasses import replace

    return replace(design, name=name)


def trajectory_for(name: str, seed: int) -> Trajectory:
    """``"hover"`` (seeded small motion) or ``"ellipse"``."""
    if name == "hover":
        child = np.random.SeedSequence(seed).spawn(4)[3]
        return HoverTrajectory(np.random.default_rng(child))
    if name == "ellipse":
        return EllipseTrajectory()
    raise ValueError(f"unknown trajectory {name!r}")


def _fmt(v) -> str:
    return " ".join(f"{x:6.3f}" for x in v)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--duration", type=float, default=120.0)
    args = parser.parse_args(argv)
    print("traj    seed design        vel RMSE xyz (m/s)    first20 -> last20 (max axis)"
          "   z RMSE  horiz RMSE  raw GNSS")
    for traj in ("hover", "ellipse"):
        for seed in args.seeds:
            log = simulate_sensors(trajectory_for(traj, seed), args.duration, seed)
            for design in default_designs().values():
                r = run_filter(log, design)
                print(f"{traj:7s} {seed:4d} {r.design:13s} {_fmt(r.vel_rmse_m_s)}   "
                      f"{max(r.vel_rmse_first20):6.3f} -> {max(r.vel_rmse_last20):6.3f}"
                      f"        {r.pos_rmse_m[2]:6.3f}  {r.horiz_rmse_m:9.3f}  "
                      f"{r.raw_gnss_horiz_rmse_m:8.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
