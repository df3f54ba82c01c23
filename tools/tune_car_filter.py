"""Tune and judge the car-state filters, the follow reference and the gimbal pointing.

Every figure comes from seeded drives of :mod:`tools.car_drive` (120 s up to 30 m/s by default)
and their simulated CAN measurements; every filter design runs on the same measurements.

Filter figures (after a warm-up, default 10 s, as the car pulls away):

- ``raw``: each GNSS fix against the truth at the instant it describes (the receiver's own
  error, the hardest figure to beat); ``held``: the newest fix received, held at 100 Hz, against
  the truth now (what a follower without a filter would use);
- ``fused``: the filter's 100 Hz estimate against the truth at the same instant;
- ``jitter p99``: the 99th percentile of ``|(p[k] - p[k-1]) - (truth[k] - truth[k-1])|`` over the
  10 ms steps, i.e. how much each step differs from the car's true motion (the jumps a gimbal
  would see).

Follow figures: a drone flies the follow set-point (:mod:`groundstation.follow.shortest_path`),
either ideally (it is where the set-point is, facing where it says) or through first-order
lags (position with velocity feed-forward, yaw with a rate limit); the gimbal command
(:class:`~groundstation.follow.pointing.GimbalPointer`) aims from the drone at the estimated car.
``dist err`` is the horizontal drone-to-true-car distance minus the stand-off; ``point err`` the
angle between the camera's boresight and the true car.

``python -m tools.tune_car_filter --seeds 1 2 3 4 5`` prints the sweep, the chosen row, the EKF
beside it and the follow figures; ``--slow-gnss`` repeats it with most GNSS error slow.
"""

from __future__ import annotations

import itertools
import math
import sys
from dataclasses import dataclass, replace

import numpy as np

from groundstation.follow.complementary import CarComplementaryFilter, CfGains
from groundstation.follow.ekf import CarEkf, EkfTuning
from groundstation.follow.fusion import DelayedFixFilter, wrap_pi
from groundstation.follow.geodesy import GeodeticOrigin
from groundstation.follow.measurements import CarEstimate, CarMeasurement, GnssFix
from groundstation.follow.pointing import GimbalPointer, point_ned, pointing_error_rad
from groundstation.follow.shortest_path import FollowConfig, FollowReference
from protocol.cli import OneLineParser, nonneg_float, nonneg_int, positive_float, run_cli
from tools.car_drive import DriveTruth, generate_drive
from tools.car_sensors import SensorModel, car_measurements

#: Most of the VBOX's 0.85 m per axis slow instead of white (see SensorModel).
SLOW_GNSS = SensorModel(gnss_white_m=0.3, gnss_drift_m=0.79)


@dataclass(frozen=True)
class DriveCase:
    """One seeded drive and what its sensors said."""

    seed: int
    truth: DriveTruth
    measurements: list[CarMeasurement]
    sensors: SensorModel

    @property
    def origin(self) -> GeodeticOrigin:
        t = self.truth
        return GeodeticOrigin(t.origin_lat_deg, t.origin_lon_deg, t.origin_alt_m)


def make_case(seed: int, sensors: SensorModel | None = None, duration_s: float = 120.0,
              max_speed_m_s: float = 30.0) -> DriveCase:
    sensors = sensors or SensorModel()
    truth = generate_drive(seed, duration_s, max_speed_m_s)
    return DriveCase(seed, truth, car_measurements(truth, seed, sensors), sensors)


@dataclass(frozen=True)
class FilterFigures:
    """A filter's figures on one drive (m unless named otherwise)."""

    fused_rmse_m: float
    raw_rmse_m: float
    held_rmse_m: float
    jitter_p99_m: float
    heading_rmse_deg: float
    bias_error_deg_s: float      # at the end of the drive


def run_filter(filt: DelayedFixFilter, case: DriveCase) -> list[CarEstimate | None]:
    """Feed the drive's measurements in order and ask for an estimate at every truth sample."""
    out: list[CarEstimate | None] = []
    ms, j = case.measurements, 0
    for t in case.truth.t_us.tolist():
        while j < len(ms) and ms[j].t_us <= t:
            filt.update(ms[j])
            j += 1
        out.append(filt.estimate(t))
    return out


def _fix_errors(case: DriveCase, warmup_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Errors of the raw fixes at their own instants, and of the held fixes at 100 Hz."""
    truth, origin = case.truth, case.origin
    latency_us = round(case.sensors.gnss_latency_s * 1e6)
    t_us = truth.t_us
    at_instant, held = [], np.full(t_us.size, np.nan)
    fixes = [m for m in case.measurements if isinstance(m, GnssFix) and m.usable]
    for fix in fixes:
        north, east, _ = origin.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_m)
        k = int(np.searchsorted(t_us, fix.t_us - latency_us))
        if truth.t_s[k] >= warmup_s:
            at_instant.append(math.hypot(north - truth.north_m[k], east - truth.east_m[k]))
        since = int(np.searchsorted(t_us, fix.t_us))
        held[since:] = np.hypot(north - truth.north_m[since:], east - truth.east_m[since:])
    return np.array(at_instant), held[truth.t_s >= warmup_s]


def rms(values) -> float:
    values = np.asarray(values, float)
    return float(np.sqrt(np.mean(values ** 2)))


def figures(case: DriveCase, estimates: list[CarEstimate | None],
            warmup_s: float = 10.0) -> FilterFigures:
    """The figures of the module docstring for one run."""
    truth = case.truth
    est = np.array([(e.north_m, e.east_m, e.heading_rad) if e is not None
                    else (np.nan, np.nan, np.nan) for e in estimates])
    window = truth.t_s >= warmup_s
    true_ne = np.column_stack([truth.north_m, truth.east_m])
    err = np.hypot(*(est[window, :2] - true_ne[window]).T)
    steps = np.diff(est[window, :2], axis=0) - np.diff(true_ne[window], axis=0)
    heading_err = np.angle(np.exp(1j * (est[window, 2] - truth.heading_rad[window])))
    raw, held = _fix_errors(case, warmup_s)
    last = estimates[-1]
    bias = math.nan if last is None else math.degrees(
        last.yaw_rate_bias_rad_s - case.sensors.yaw_rate_bias_rad_s)
    return FilterFigures(rms(err), rms(raw), rms(held),
                         float(np.percentile(np.hypot(*steps.T), 99)),
                         math.degrees(rms(heading_err)), bias)


def cf_figures(case: DriveCase, gains: CfGains) -> FilterFigures:
    filt = CarComplementaryFilter(gains, gnss_latency_s=case.sensors.gnss_latency_s,
                                  origin=case.origin)
    return figures(case, run_filter(filt, case))


# ---------------------------------------------------------------------------------------------
# Follow and pointing


class IdealDrone:
    """A drone that is where its set-point is, facing where it says."""

    def __init__(self, pos_ned_m: np.ndarray, yaw_rad: float):
        self.pos_ned_m, self.yaw_rad = np.array(pos_ned_m, float), yaw_rad

    def step(self, target, dt_s: float) -> None:
        self.pos_ned_m, self.yaw_rad = np.array(target.pos_ned_m, float), target.yaw_rad


class LaggedDrone(IdealDrone):
    """Position through a first-order lag with velocity feed-forward (a position loop of gain
    ``1 / tau_s``, PX4's MPC_XY_P about 1); yaw through a first-order lag of ``yaw_tau_s`` at most
    ``yaw_rate_deg_s`` (PX4's MPC_YAWRAUTO_MAX default 45 deg/s)."""

    def __init__(self, pos_ned_m, yaw_rad: float, tau_s: float = 1.0, yaw_tau_s: float = 0.5,
                 yaw_rate_deg_s: float = 45.0):
        super().__init__(pos_ned_m, yaw_rad)
        self.tau_s, self.yaw_tau_s = tau_s, yaw_tau_s
        self.yaw_rate_rad_s = math.radians(yaw_rate_deg_s)

    def step(self, target, dt_s: float) -> None:
        vel = target.vel_ned_m_s + (target.pos_ned_m - self.pos_ned_m) / self.tau_s
        self.pos_ned_m = self.pos_ned_m + vel * dt_s
        rate = wrap_pi(target.yaw_rad - self.yaw_rad) / self.yaw_tau_s
        rate = min(max(rate, -self.yaw_rate_rad_s), self.yaw_rate_rad_s)
        self.yaw_rad = wrap_pi(self.yaw_rad + rate * dt_s)


@dataclass(frozen=True)
class FollowFigures:
    dist_err_rms_m: float
    dist_err_max_m: float
    point_err_rms_deg: float
    point_err_p99_deg: float
    gimbal_rate_limited: float           # fraction of steps
    setpoint_limited: float              # fraction of steps
    pitch_rate_max_deg_s: float          # the wanted angles' rates, before the gimbal's limits
    yaw_rate_max_deg_s: float


def follow_figures(case: DriveCase, estimates: list[CarEstimate | None], drone_kind=IdealDrone,
                   config: FollowConfig | None = None, warmup_s: float = 10.0,
                   **drone_kwargs) -> FollowFigures:
    """Fly a drone of ``drone_kind`` along the follow set-points of ``estimates``."""
    config = config or FollowConfig()
    truth = case.truth
    follower, pointer = FollowReference(config), GimbalPointer()
    drone = None
    dist, point, rate_lim, sp_lim, wanted = [], [], [], [], []
    dt_s = 1.0 / 100.0
    for k, car in enumerate(estimates):
        if car is None:
            continue
        car_ned = (car.north_m, car.east_m, config.ground_down_m)
        if drone is None:
            behind = car.heading_rad + math.pi
            start = np.array([car.north_m + config.standoff_m * math.cos(behind),
                              car.east_m + config.standoff_m * math.sin(behind),
                              config.ground_down_m - config.altitude_m])
            drone = drone_kind(start, car.heading_rad, **drone_kwargs)
        setpoint = follower.update(car, drone.pos_ned_m)
        drone.step(setpoint.target, dt_s)
        aim = point_ned(drone.pos_ned_m, car_ned, drone.yaw_rad)
        cmd = pointer.step(aim, dt_s)
        if truth.t_s[k] < warmup_s:
            continue
        true_car = (truth.north_m[k], truth.east_m[k], config.ground_down_m)
        dist.append(math.hypot(drone.pos_ned_m[0] - true_car[0], drone.pos_ned_m[1] - true_car[1])
                    - config.standoff_m)
        point.append(math.degrees(pointing_error_rad(cmd, drone.yaw_rad, drone.pos_ned_m,
                                                     true_car)))
        rate_lim.append(pointer.rate_limited)
        sp_lim.append(setpoint.limited)
        wanted.append((aim.pitch_rad, aim.yaw_rad))
    dist_a = np.abs(np.array(dist))
    rates = np.degrees(np.abs(np.diff(np.array(wanted), axis=0))) / dt_s
    return FollowFigures(rms(dist_a), float(dist_a.max()), rms(point),
                         float(np.percentile(point, 99)), float(np.mean(rate_lim)),
                         float(np.mean(sp_lim)), float(rates[:, 0].max()),
                         float(rates[:, 1].max()))


# ---------------------------------------------------------------------------------------------
# The sweep and the report

DEFAULT_GRID = {"alpha_heading": (0.8, 0.9, 0.95, 0.98),
                "alpha_position": (0.95, 0.98, 0.99, 0.995, 0.998),
                "bias_gain_1_s": (0.005, 0.02, 0.05)}


def sweep(cases: list[DriveCase], grid: dict[str, tuple[float, ...]],
          base: CfGains | None = None) -> list[tuple[CfGains, list[FilterFigures]]]:
    """Every combination of ``grid``'s values (``CfGains`` fields) on every drive."""
    base = base or CfGains()
    names = list(grid)
    rows = []
    for values in itertools.product(*(grid[n] for n in names)):
        gains = replace(base, **dict(zip(names, values, strict=True)))
        rows.append((gains, [cf_figures(case, gains) for case in cases]))
    return rows


def choose(rows, jitter_limit_m: float = 0.04,
           tie: float = 0.01) -> tuple[CfGains, list[FilterFigures]]:
    """Among the rows whose every drive has a jitter p99 within the limit, those within ``tie``
    (relative) of the lowest mean fused RMSE; of these, the lowest mean heading RMSE."""
    ok = [r for r in rows if max(f.jitter_p99_m for f in r[1]) <= jitter_limit_m] or rows

    def mean(row, name):
        return float(np.mean([getattr(f, name) for f in row[1]]))

    best = min(mean(r, "fused_rmse_m") for r in ok)
    near = [r for r in ok if mean(r, "fused_rmse_m") <= (1.0 + tie) * best]
    return min(near, key=lambda r: mean(r, "heading_rmse_deg"))


def _figure_line(label: str, figs: list[FilterFigures]) -> str:
    fused = np.array([f.fused_rmse_m for f in figs])
    raw = np.array([f.raw_rmse_m for f in figs])
    held = np.array([f.held_rmse_m for f in figs])
    jitter = np.array([f.jitter_p99_m for f in figs])
    bias = np.array([abs(f.bias_error_deg_s) for f in figs])
    heading = np.array([f.heading_rmse_deg for f in figs])
    return (f"{label:<34} {fused.mean():6.3f} {raw.mean():6.3f} {held.mean():6.3f} "
            f"{(fused / raw).mean():6.3f} {(fused / raw).max():6.3f} "
            f"{100 * jitter.mean():6.2f} {100 * jitter.max():6.2f} {heading.mean():6.3f} "
            f"{bias.max():7.3f}")


HEADER = (f"{'design':<34} {'fused':>6} {'raw':>6} {'held':>6} {'ratio':>6} {'worst':>6} "
          f"{'jit99':>6} {'worst':>6} {'hdg':>6} {'|bias|':>7}\n{'':<34} {'m':>6} {'m':>6} "
          f"{'m':>6} {'':>6} {'':>6} {'cm':>6} {'cm':>6} {'deg':>6} {'deg/s':>7}")


def _label(g: CfGains) -> str:
    return f"CF ah={g.alpha_heading:.3g} ap={g.alpha_position:.3g} kb={g.bias_gain_1_s:.3g}"


def _follow_line(label: str, per: list[FollowFigures]) -> str:
    mean = {k: np.mean([getattr(f, k) for f in per]) for k in FollowFigures.__annotations__}
    return (f"{label:<66} {mean['dist_err_rms_m']:7.2f}m "
            f"{max(f.dist_err_max_m for f in per):5.2f}m "
            f"{mean['point_err_rms_deg']:7.2f}° "
            f"{max(f.point_err_p99_deg for f in per):5.2f}° "
            f"{max(f.pitch_rate_max_deg_s for f in per):12.1f} /"
            f"{max(f.yaw_rate_max_deg_s for f in per):5.1f} deg/s "
            f"{100 * mean['gimbal_rate_limited']:14.1f}% "
            f"{100 * mean['setpoint_limited']:5.1f}%")


def _follow_lines(cases, gains: CfGains) -> list[str]:
    lines = [f"{'follow':<66} {'dist rms':>8} {'max':>6} "
             f"{'point rms':>9} {'p99':>6} {'wanted pitch/yaw rate max':>25} "
             f"{'gimbal rate-lim':>15} {'sp-lim':>6}"]
    filters = (("CF " + _label(gains)[3:], lambda case: CarComplementaryFilter(
                   gains, gnss_latency_s=case.sensors.gnss_latency_s, origin=case.origin)),
               ("EKF", lambda case: CarEkf(gnss_latency_s=case.sensors.gnss_latency_s,
                                           origin=case.origin)))
    for name, make in filters:
        runs = [run_filter(make(case), case) for case in cases]
        for kind, label in ((IdealDrone, "ideal drone"),
                            (LaggedDrone, "lagged (1 s, yaw 0.5 s <= 45 deg/s)")):
            per = [follow_figures(case, est, kind) for case, est in zip(cases, runs,
                                                                        strict=True)]
            lines.append(_follow_line(f"{name}, {label}", per))
    return lines


def report(cases: list[DriveCase], grid=DEFAULT_GRID, *, follow: bool = True) -> str:
    rows = sweep(cases, grid)
    lines = [HEADER]
    lines += [_figure_line(_label(g), figs) for g, figs in rows]
    chosen, chosen_figs = choose(rows)
    ekf = {psd: [figures(case, run_filter(CarEkf(
        EkfTuning(position_psd_m2_s=psd), gnss_latency_s=case.sensors.gnss_latency_s,
        origin=case.origin), case)) for case in cases] for psd in (1e-4, 1e-3, 1e-2)}
    no_latency = [figures(case, run_filter(CarComplementaryFilter(
        chosen, gnss_latency_s=0.0, origin=case.origin), case)) for case in cases]
    lines += ["", "chosen (every drive's jitter p99 <= 4 cm; within 1 % of the lowest mean fused "
              "RMSE; of those the lowest heading RMSE):",
              HEADER, _figure_line(_label(chosen), chosen_figs),
              *(_figure_line(f"  seed {case.seed}", [f]) for case, f in zip(cases, chosen_figs,
                                                                         strict=True)),
              _figure_line("  same, latency not compensated", no_latency),
              *(_figure_line(f"EKF (filterpy) position psd {psd:g}", figs)
                for psd, figs in ekf.items())]
    if follow:
        lines += [""] + _follow_lines(cases, chosen)
    return "\n".join(lines)


def _main(argv: list[str] | None) -> int:
    parser = OneLineParser(prog="tune_car_filter", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=nonneg_int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--duration", type=positive_float, default=120.0, help="s")
    parser.add_argument("--max-speed", type=positive_float, default=30.0, help="m/s")
    parser.add_argument("--latency", type=nonneg_float, default=None,
                        help="GNSS latency, s (default: the sensor model's 0.02)")
    parser.add_argument("--slow-gnss", action="store_true",
                        help="most of the GNSS error slow (0.3 m white, 0.79 m Gauss-Markov)")
    parser.add_argument("--no-follow", action="store_true", help="filter figures only")
    args = parser.parse_args(argv)
    sensors = SLOW_GNSS if args.slow_gnss else SensorModel()
    if args.latency is not None:
        sensors = replace(sensors, gnss_latency_s=args.latency)
    cases = [make_case(s, sensors, args.duration, args.max_speed) for s in args.seeds]
    print(report(cases, follow=not args.no_follow))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli("tune_car_filter", lambda: _main(None)))
