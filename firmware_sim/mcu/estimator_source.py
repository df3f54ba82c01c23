"""The drone's estimator as its state source: BNO055, BMP280 and GNSS on the scheduler, fed to
the :class:`~firmware_sim.estimation.navigator.Navigator`.

Each sensor is sampled from ``truth()`` at its own rate (BNO055 100 Hz, BMP280 25 Hz, GNSS
10 Hz) with its own generator; a GNSS reading is delivered at its ``t_us``, ``latency`` after the
instant it describes.  At a microsecond where several fall, the IMU comes first (the navigator's
rule), then the barometer and the GNSS sample, then delivered fixes, and the MCU loop reads last.

What the MCU gets (``read``): attitude from the BNO055 fusion, rates through the Butterworth
filter, body velocity and position from the Kalman filter (zeros until armed), ``gnss_fix`` from
the last GNSS sentence, and ``estimator_ok``: disarmed, "ready to arm" (an IMU sample, a fix and a
pressure have been seen); armed, the filter's health (an accepted fix within 1 s, bounded sigma).

Arming.  The MCU asks :meth:`ready_to_arm` before it arms (a drone without a fix refuses, like
an autopilot's pre-arm check) and calls :meth:`on_arming` when its arming state changes; arming
freezes the navigator's origin (NED from the arming point), disarming (a failsafe too) drops it.

Starting in the air (``airborne=True``, the scenarios of ``quadgs sim``).  A drone in the air was
armed on the ground earlier, so the start is simulated, quickly and without the scheduler, as what
came before: the sensors are switched on ``WARMUP_S`` before t = 0 with the vehicle at rest on the
ground at the plant's NED origin (the arming point every scenario's references are given from);
the navigator builds its origin there, arms ``WARMUP_ARM_S`` after power-on and runs on the ground
until t = 0, so its covariance and accelerometer-bias estimate have converged.  At t = 0 the
estimate is moved by exactly the truth's displacement (origin -> start position, rest -> start
velocity): the filter starts at the start state *with the error it had on the ground*, not at the
truth.  The sensors' slow error processes (GNSS drift, BNO055 tilt error, baro drift) run on
through, so the fixes after t = 0 are consistent with that origin and that error.  Fixes still in
flight at t = 0 describe the ground and are dropped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from firmware_sim.estimation import KfDesign, NavConfig, Navigator, zoh_design
from firmware_sim.plant.truth import RigidBodyTruth
from firmware_sim.scheduler import Scheduler
from firmware_sim.sensors import (
    Bmp280,
    Bmp280Config,
    Bno055,
    Bno055Config,
    Gnss,
    GnssConfig,
    GnssReading,
)
from protocol.frames import rot_body_to_ned

from .state_source import SAMPLE_PRIORITY, StateReport, report_from_values

#: An air start: the sensors are switched on this long before t = 0 ...
WARMUP_S = 10.0
#: ... and the drone arms this long after power-on (first fix at 1 s, then 2 s of fixes to
#: average into the origin).
WARMUP_ARM_S = 3.0

#: The rate filter's cut-off on this vehicle, Hz.  The thesis's 10 Hz (at 100 Hz) lags the rate
#: feedback by ~25 deg at the roll/pitch loop's crossover (~3 Hz with the 40 ms motors and the
#: link's one-cycle delay, predictor on): with the LQR that models the motor lag the phase
#: margin is 15 deg at 10 Hz and 33 deg at 30 Hz (a 12-state LQR goes unstable at 10 Hz);
#: ``python -m groundstation.control.loop_margins``.  10 Hz stays selectable
#: (``rate_cutoff_hz``).
DEFAULT_RATE_CUTOFF_HZ = 30.0

#: ``fix_listener(t_fix_us, fix_ned_m, true_pos_ned_m)``: every fix the armed filter is given,
#: in the arming-origin frame, beside the truth at the instant it describes (for raw-GNSS error
#: figures; the firmware itself never looks at the truth).
FixListener = Callable[[int, np.ndarray, np.ndarray], None]


@dataclass(frozen=True)
class SensorSuite:
    """The KTH drone's three sensors (defaults: the models' datasheet-based configurations)."""

    bno: Bno055Config = field(default_factory=Bno055Config)
    gnss: GnssConfig = field(default_factory=GnssConfig)
    baro: Bmp280Config = field(default_factory=Bmp280Config)


class EstimatorStateSource:
    """Sensors sampled on the scheduler, the navigator behind them, a StateSource in front.

    Parameters
    ----------
    scheduler : Scheduler
    truth : callable
        ``truth() -> RigidBodyTruth`` at the current simulated time (the plant's ``truth``).
    seeds : numpy.random.SeedSequence
        The vehicle's sensor stream; spawned into BNO055, GNSS, BMP280 generators in that order.
    design : KfDesign
        The position filter (ours, :func:`~firmware_sim.estimation.zoh_design`, by default).
    sensors : SensorSuite, optional
    airborne : bool
        The scenario starts in the air: simulate the ground warm-up (module docstring).
    gravity_m_s2 : float
        The plant's gravity, for the specific force at rest during the warm-up.
    rate_cutoff_hz : float
        The Butterworth rate filter's cut-off (:data:`DEFAULT_RATE_CUTOFF_HZ`; thesis 10 Hz).

    Attributes
    ----------
    nav : Navigator
    fix_listener : FixListener or None
    """

    def __init__(self, scheduler: Scheduler, truth: Callable[[], RigidBodyTruth],
                 seeds: np.random.SeedSequence, *, design: KfDesign | None = None,
                 sensors: SensorSuite | None = None, airborne: bool = False,
                 gravity_m_s2: float = 9.80665,
                 rate_cutoff_hz: float = DEFAULT_RATE_CUTOFF_HZ):
        self._sched = scheduler
        self._truth_fn = truth
        suite = sensors or SensorSuite()
        rng_bno, rng_gnss, rng_baro = (np.random.default_rng(s) for s in seeds.spawn(3))
        t0_us = scheduler.now_us()
        warmup_us = round(WARMUP_S * 1e6) if airborne else 0
        self.bno = Bno055(suite.bno, rng_bno)
        self.gnss = Gnss(suite.gnss, rng_gnss, power_on_us=t0_us - warmup_us)
        self.baro = Bmp280(suite.baro, rng_baro)
        self.nav = Navigator(NavConfig(declination_deg=suite.bno.declination_deg,
                                       design=design or zoh_design(),
                                       imu_rate_hz=suite.bno.rate_hz,
                                       rate_cutoff_hz=rate_cutoff_hz))
        self.fix_listener: FixListener | None = None
        self.counts = {"imu": 0, "baro": 0, "gnss": 0, "fixes_delivered": 0,
                       "fixes_dropped_at_start": 0}
        self._imu_t_us = t0_us
        self._truth_t_us: int | None = None
        self._truth: RigidBodyTruth | None = None
        self._version = 0
        self._cached: tuple[tuple[int, bool, bool], StateReport] | None = None
        if airborne:
            self._warm_up(t0_us, warmup_us, gravity_m_s2)
        p = SAMPLE_PRIORITY
        scheduler.every(self.bno.period_us, self._on_imu, priority=p, name="bno055")
        scheduler.every(self.baro.period_us, self._on_baro, priority=p + 1, name="bmp280")
        scheduler.every(self.gnss.period_us, self._on_gnss, priority=p + 1, name="gnss")

    # -- the StateSource interface ---------------------------------------------------------
    def read(self, now_us: int) -> StateReport:
        nav = self.nav
        ok = nav.healthy(now_us) if nav.armed else nav.ready_to_arm
        key = (self._version, ok, nav.gnss_fix)
        if self._cached is None or self._cached[0] != key:
            # the MCU reads twice a cycle (once per state packet): one report serves both
            report = report_from_values((self._imu_t_us, *nav.state12().tolist(), nav.gnss_fix,
                                         ok))
            self._cached = (key, report)
        return self._cached[1]

    def ready_to_arm(self, now_us: int) -> bool:
        return self.nav.ready_to_arm

    def on_arming(self, armed: bool, now_us: int) -> None:
        if armed and not self.nav.armed and self.nav.ready_to_arm:
            self.nav.arm()
        elif not armed and self.nav.armed:
            self.nav.disarm()
        self._version += 1

    def stats(self) -> dict:
        """Sample counts and filter rejections, for the run's JSON."""
        kf = self.nav.kf
        return {"design": self.nav.config.design.name, **self.counts,
                "rejected": dict(kf.rejected), "stale_fixes": kf.stale_fixes,
                "armed": self.nav.armed}

    # -- scheduler tasks -------------------------------------------------------------------
    def _truth_now(self, now_us: int) -> RigidBodyTruth:
        if self._truth_t_us != now_us:          # one truth record per microsecond, shared
            self._truth = self._truth_fn()
            self._truth_t_us = now_us
        return self._truth

    def _on_imu(self, now_us: int) -> None:
        self._imu(self._truth_now(now_us))

    def _on_baro(self, now_us: int) -> None:
        self._baro(self._truth_now(now_us))

    def _on_gnss(self, now_us: int) -> None:
        truth = self._truth_now(now_us)
        reading = self.gnss.sample(truth)
        self.counts["gnss"] += 1
        pos = truth.pos_ned_m
        self._sched.at(reading.t_us, lambda _now: self._deliver(reading, pos),
                       priority=SAMPLE_PRIORITY + 2, name="gnss-nmea")

    # -- the three inputs, shared by the tasks and the warm-up ----------------------------
    def _imu(self, truth: RigidBodyTruth) -> None:
        self.nav.on_imu(self.bno.sample(truth))
        self._imu_t_us = truth.t_us
        self.counts["imu"] += 1
        self._version += 1

    def _baro(self, truth: RigidBodyTruth) -> None:
        self.nav.on_baro(self.baro.sample(truth))
        self.counts["baro"] += 1
        self._version += 1

    def _deliver(self, reading: GnssReading, true_pos_ned_m: np.ndarray) -> None:
        nav = self.nav
        nav.on_gnss(reading)
        self.counts["fixes_delivered"] += 1
        self._version += 1
        if self.fix_listener is not None and nav.armed and reading.fix:
            self.fix_listener(reading.t_fix_us, nav.origin.gnss_ned(reading), true_pos_ned_m)

    # -- an air start ----------------------------------------------------------------------
    def _warm_up(self, t0_us: int, warmup_us: int, gravity_m_s2: float) -> None:
        """Power on ``warmup_us`` before ``t0_us`` at rest on the ground at the origin, arm,
        converge, then move the estimate to where the vehicle starts (module docstring)."""
        start = self._truth_fn()
        ground = _resting_truth(start, gravity_m_s2)
        imu_us, baro_us, gnss_us = self.bno.period_us, self.baro.period_us, self.gnss.period_us
        arm_us = t0_us - warmup_us + round(WARMUP_ARM_S * 1e6)
        pending: list[tuple[GnssReading, np.ndarray]] = []
        for t_us in range(t0_us - warmup_us, t0_us, imu_us):
            truth = replace(ground, t_us=t_us)
            self._imu(truth)
            if t_us % baro_us == 0:
                self._baro(truth)
            if t_us % gnss_us == 0:
                pending.append((self.gnss.sample(truth), truth.pos_ned_m))
            for item in [p for p in pending if p[0].t_us <= t_us]:
                pending.remove(item)
                self._deliver(*item)
            if t_us == arm_us:
                self.on_arming(True, t_us)
        self.counts["fixes_dropped_at_start"] = len(pending)
        self.nav.translate(start.pos_ned_m - ground.pos_ned_m,
                           start.vel_ned_m_s - ground.vel_ned_m_s)
        self._version += 1


def _resting_truth(start: RigidBodyTruth, gravity_m_s2: float) -> RigidBodyTruth:
    """The vehicle at rest on the ground at the NED origin, level, heading as at ``start``."""
    zero = np.zeros(3)
    euler = np.array([0.0, 0.0, float(start.euler_rad[2])])
    f_spec = rot_body_to_ned(*euler).T @ np.array([0.0, 0.0, -gravity_m_s2])
    return replace(start, euler_rad=euler, rates_frd_rad_s=zero, vel_frd_m_s=zero,
                   pos_ned_m=zero, vel_ned_m_s=zero, accel_ned_m_s2=zero,
                   specific_force_frd_m_s2=f_spec, rotor_rad_s=np.zeros(4), on_ground=True)
