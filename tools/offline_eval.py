"""Offline evaluation: sensors + position filter over an analytic truth, per-state RMSE.

This is the MCU loop's estimation path without the plant or the radio: raw readings into a
:class:`~.navigator.Navigator` in the order the MCU will deliver them (IMU at 100 Hz; baro at
25 Hz; GNSS fixes ``latency`` after they were taken).  Before arming (while the truth sits on the
ground) fixes and pressures build the origin; at arming it is frozen and the filter starts.

The sensor streams are generated once per seed (:func:`simulate_sensors`) and every filter design
runs on the same streams (:func:`run_filter`), so designs are compared on identical data.

Two trajectories (:mod:`tools.trajectories`): a seeded hover, and the KTH ellipse as the ground
station's pilot flies it.

``python -m tools.offline_eval --seeds 1 2 3`` (from the repository root) prints the comparison
table.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field

import numpy as np

from firmware_sim.estimation import KfDesign, NavConfig, Navigator, thesis_design, zoh_design
from firmware_sim.sensors import Bmp280, Bmp280Config, Bno055, Bno055Config, Gnss, GnssConfig
from tools.trajectories import HoverTrajectory, TrackTrajectory, Trajectory

IMU_PERIOD_US = 10_000


@dataclass
class SensorLog:
    """Everything the filter sees, and the truth it is judged against.

    Attributes
    ----------
    arm_us : int
        Arming time; the evaluation window starts here.
    declination_deg : float
        The site's declination (what the navigator must be told).
    ticks : list of (t_us, Bno055Reading, Bmp280Reading or None, [GnssReading due now])
        Every IMU tick from t = 0, in the order the MCU would handle them.
    truth_pos, truth_vel : list of ndarray (3,)
        Truth at each tick from ``arm_us`` on, NED from the origin (= the arming point).
    gnss_truth : dict
        Truth position at each fix's ``t_fix_us`` (for the raw-GNSS error).
    """

    arm_us: int
    declination_deg: float
    ticks: list = field(default_factory=list)
    truth_pos: list = field(default_factory=list)
    truth_vel: list = field(default_factory=list)
    gnss_truth: dict = field(default_factory=dict)


def simulate_sensors(trajectory: Trajectory, duration_s: float, seed: int, *,
                     bno: Bno055Config | None = None, gnss: GnssConfig | None = None,
                     baro: Bmp280Config | None = None, arm_s: float | None = None) -> SensorLog:
    """Sample the three drone sensors along ``trajectory`` until ``duration_s`` after arming.

    Arming happens at ``arm_s`` (default: the trajectory's take-off time).  Generators are
    spawned from ``seed`` in the order BNO055, GNSS, BMP280.
    """
    rng_bno, rng_gnss, rng_baro = (np.random.default_rng(s)
                                   for s in np.random.SeedSequence(seed).spawn(3))
    bno_cfg = bno or Bno055Config()
    imu, rx, bmp = (Bno055(bno_cfg, rng_bno), Gnss(gnss or GnssConfig(), rng_gnss),
                    Bmp280(baro or Bmp280Config(), rng_baro))
    arm_us = round((trajectory.takeoff_s if arm_s is None else arm_s) * 1e6)
    log = SensorLog(arm_us, bno_cfg.declination_deg)
    pending = []
    for t_us in range(0, arm_us + round(duration_s * 1e6) + 1, IMU_PERIOD_US):
        truth = trajectory.truth(t_us)
        baro_reading = bmp.sample(truth) if t_us % bmp.period_us == 0 else None
        if t_us % rx.period_us == 0:
            pending.append(rx.sample(truth))
            log.gnss_truth[t_us] = truth.pos_ned_m
        log.ticks.append((t_us, imu.sample(truth), baro_reading,
                          [r for r in pending if r.t_us <= t_us]))
        pending = [r for r in pending if r.t_us > t_us]
        if t_us >= arm_us:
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


def replay_tick(nav: Navigator, imu, baro, fixes, on_fix=None) -> None:
    """Feed one logged tick to ``nav`` in the MCU's order: IMU, then baro, then GNSS fixes
    (``on_fix(reading)`` after each)."""
    nav.on_imu(imu)
    if baro is not None:
        nav.on_baro(baro)
    for r in fixes:
        nav.on_gnss(r)
        if on_fix is not None:
            on_fix(r)


def run_filter(log: SensorLog, design: KfDesign) -> EvalResult:
    """Run ``design`` in a :class:`~firmware_sim.estimation.Navigator` over ``log``, as the MCU
    loop will, arming at ``log.arm_us``; compare with the truth."""
    nav = Navigator(NavConfig(declination_deg=log.declination_deg, design=design))
    est_pos, est_vel, raw_err = [], [], []
    def raw_gnss_error(r):
        if nav.armed and r.fix:
            raw_err.append(nav.origin.gnss_ned(r)[:2] - log.gnss_truth[r.t_fix_us][:2])

    for t_us, imu, baro, fixes in log.ticks:
        replay_tick(nav, imu, baro, fixes, raw_gnss_error)
        if t_us == log.arm_us:
            nav.arm()
        if nav.armed:
            est = nav.estimate()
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
        dict(nav.kf.rejected), nav.kf.stale_fixes)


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
    """``"hover"`` (seeded small motion) or ``"ellipse"`` (the one the pilot flies)."""
    if name == "hover":
        child = np.random.SeedSequence(seed).spawn(4)[3]
        return HoverTrajectory(np.random.default_rng(child))
    if name == "ellipse":
        return TrackTrajectory()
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
