"""``quadgs mission race``: the AE353 gate race.

The pilot flies one minimum-snap trajectory from the start through every gate centre to a stop
beyond the last gate, timed to the planner's limits (:mod:`.planner`); the controller tracks it
with body-rate and torque feed-forward (:mod:`.feedforward`), on what the preset's sensors give
(the mocap markers through the observer, by default).  The referee (:mod:`.referee`) applies
the AE353 pass rule, times the lap and each gate, and ends the flight at the last gate, at a
crash (the ground after take-off, leaving the room, too much tilt) or at the course's time
limit.  ``lap_time_per_m_s`` divides the lap by the course's straight-line length (start ->
gate 1 -> ... -> last gate), so courses compare.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..autopilot import TrajectoryPilot
from .course import Course
from .mission import TrialContext, register
from .planner import Limits, PiecewisePolynomial, plan_through
from .referee import CrashRules, CrashWatch, GateReferee

#: The planner's default limits for the race: measured on the AE353 preset through the
#: observer, 100 % finished with the tilt below 60 degrees (see the package's README).
RACE_LIMITS = Limits(speed_m_s=14.0, accel_m_s2=14.0, jerk_m_s3=60.0)
#: How far past the last gate the trajectory comes to rest, m (less if the room is smaller).
BRAKE_M = 8.0


def race_waypoints(course: Course) -> np.ndarray:
    """Start, gate centres, and a stop ``BRAKE_M`` beyond the last gate (inside the room)."""
    last = course.gates[-1]
    brake = BRAKE_M
    if course.room is not None:
        while brake > 1.0 and not course.room.contains(last.center_ned_m
                                                       + brake * last.direction_ned, -1.0):
            brake *= 0.8
    return np.vstack([course.waypoints_ned_m(), last.center_ned_m + brake * last.direction_ned])


@lru_cache(maxsize=32)
def _plan(points: tuple, limits: Limits) -> PiecewisePolynomial:
    pts = np.array(points).reshape(-1, 3)
    traj = plan_through(pts, limits)
    # a first leg that dips below the start (NED z above it) would hit the ground: climb first
    t = np.linspace(0.0, traj.times_s[0], 50)
    if max(traj.derivatives(s)[0][2] for s in t) > pts[0][2] + 0.02:
        pts = np.vstack([pts[:1], pts[:1] + [0.0, 0.0, -1.0], pts[1:]])
        traj = plan_through(pts, limits)
    return traj


def plan_race(course: Course, limits: Limits = RACE_LIMITS) -> PiecewisePolynomial:
    """The race trajectory (cached per process for a course and limits)."""
    return _plan(tuple(race_waypoints(course).ravel().tolist()), limits)


def limits_from(options, default: Limits) -> Limits:
    return Limits(options.speed_m_s or default.speed_m_s,
                  options.accel_m_s2 or default.accel_m_s2,
                  options.jerk_m_s3 or default.jerk_m_s3)


@register
class Race:
    """The gate race (see the module docstring)."""

    name = "race"
    course_kind = "gates"
    default_preset = "ae353"
    default_controller = "lqg"
    metrics = ("lap_time_s", "lap_time_per_m_s", "rmse_est_m", "rmse_des_m", "gate_split_s",
               "max_tilt_deg")

    @classmethod
    def prepare(cls, course: Course, options) -> None:
        """Plan once before the trials (a forked pool's workers inherit the plan)."""
        plan_race(course, limits_from(options, RACE_LIMITS))

    def __init__(self, ctx: TrialContext):
        self.ctx = ctx
        self.course = ctx.course
        self.limits = limits_from(ctx.options, RACE_LIMITS)
        self.trajectory = plan_race(self.course, self.limits)
        self.referee = GateReferee(self.course.gates)
        self.crash: CrashWatch | None = None
        self.rig = None
        self.end_s: float | None = None

    def pilot(self):
        return TrajectoryPilot(self.trajectory)

    def setup(self, rig) -> None:
        self.rig = rig
        room = self.course.room
        self.crash = CrashWatch(CrashRules(room, max_tilt_deg=self.ctx.options.max_tilt_deg),
                                rig.touchdowns)

    def time_limit_s(self) -> float:
        return self.course.time_limit_s

    def target(self):
        gates = self.course.gates
        i = min(self.referee.next_index, len(gates) - 1)
        return gates[i].center_ned_m, gates[i].direction_ned, i == len(gates) - 1

    def done(self, t_s: float, x12: np.ndarray) -> bool:
        self.referee.observe(t_s, x12[9:12])
        crashed = self.crash.observe(x12, self.rig.touchdowns, self.rig.last_touchdown_speed_m_s)
        if self.referee.finished or crashed or t_s >= self.course.time_limit_s:
            self.end_s = t_s
            return True
        return False

    def figures(self) -> dict:
        ref = self.referee
        finished = ref.finished and self.crash.reason is None
        lap = ref.passes[-1].t_s if ref.finished else None
        length = self.course.path_length_m()
        return {
            "finished": finished,
            "lap_time_s": lap,
            "lap_time_per_m_s": lap / length if lap is not None else None,
            "gates_passed": len(ref.passes),
            "gate_split_s": ref.splits_s(),
            "gate_miss_m": [p.miss_m for p in ref.passes],
            "crash": self.crash.reason,
            "max_tilt_deg": self.crash.max_tilt_deg,
        }

    def rmse_until_s(self) -> float | None:
        """The RMSE figures cover the flight up to the finish (or its end)."""
        return self.referee.passes[-1].t_s if self.referee.finished else self.end_s
