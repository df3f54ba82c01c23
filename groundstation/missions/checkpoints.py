"""``quadgs mission checkpoints``: the Leuven case study's checkpoints, with or without payload.

The vehicle must enter each checkpoint's sphere (0.08 m on the Leuven course) in order, each
within its slot (7 s) of the previous one (or of the start); the last one is on the floor.  A
payload can be picked up at any time (``--payload-kg 0.1 --payload-at-s 0``, the case study's
§4.2): the plant's mass changes, the controller is not told.  The pilot flies one
minimum-snap leg per checkpoint, timed to the limits; a leg starts when the referee has counted
the previous checkpoint, from where the reference is then and with its velocity, acceleration
and jerk (so the reference stays smooth); a leg that ends before its checkpoint is counted holds
the checkpoint.  Figures: the time to each checkpoint (the case study's "from checkpoint i to
i+1"), their average (its "average time"), how many were reached, and the largest input as a
fraction of full throttle (the case study's limit is v^2 <= 100 V^2, i.e. full throttle).
"""

from __future__ import annotations

import math

import numpy as np

from ..control.reference import FlatPoint
from ..teleop.modes import Mode
from .course import Course
from .mission import TrialContext, register
from .planner import Limits, min_snap
from .race import limits_from
from .referee import CheckpointReferee, CrashRules, CrashWatch

#: The planner's default limits on the Leuven vehicle (20 Hz loop, T/W 2.45).
CHECKPOINT_LIMITS = Limits(speed_m_s=3.0, accel_m_s2=4.0, jerk_m_s3=12.0)
#: A touchdown faster than this is a crash (the last checkpoint is on the floor), m/s.
HARD_LANDING_M_S = 1.0


def leg_time_s(distance_m: float, limits: Limits, *, min_time_s: float = 0.5) -> float:
    """The rest-to-rest minimum-snap leg's duration that keeps its peaks within ``limits``
    (its normalised profile: peak speed 2.1875 d/T, acceleration 7.5132 d/T^2, jerk
    52.5 d/T^3)."""
    return max(2.1875 * distance_m / limits.speed_m_s,
               math.sqrt(7.5132 * distance_m / limits.accel_m_s2),
               (52.5 * distance_m / limits.jerk_m_s3) ** (1.0 / 3.0), min_time_s)


class CheckpointPilot:
    """Flies the checkpoints one leg at a time (see the module docstring)."""

    mode = Mode.TRACK
    finished = settled = False

    def __init__(self, course: Course, referee: CheckpointReferee, limits: Limits):
        self.points = [c.position_ned_m for c in course.checkpoints]
        self.referee = referee
        self.limits = limits
        self.reference: FlatPoint | None = None
        self._leg_index = -1
        self._leg = None
        self._leg_t0_s = 0.0

    def _start_leg(self, index: int, t_s: float) -> None:
        ref = self.reference
        start = ref.pos_ned_m if ref is not None else None
        derivs = None
        if ref is not None and hasattr(ref, "jerk_ned_m_s3"):
            derivs = np.vstack([ref.vel_ned_m_s, ref.acc_ned_m_s2, ref.jerk_ned_m_s3])
        if start is None:
            start = self._start
        end = self.points[index]
        duration = leg_time_s(float(np.linalg.norm(end - start)), self.limits)
        self._leg = min_snap(np.vstack([start, end]), [duration], start_derivs=derivs)
        self._leg_index = index
        self._leg_t0_s = t_s

    def begin(self, start_ned_m) -> None:
        self._start = np.asarray(start_ned_m, float)

    def setpoint(self, now_us: int, x, sample):
        t_s = now_us / 1e6
        index = min(self.referee.next_index, len(self.points) - 1)
        if index != self._leg_index:
            self._start_leg(index, t_s)
        self.reference = self._leg.sample(t_s - self._leg_t0_s)
        return self.reference

    def command(self, now_us: int, sample) -> str:
        return "arm" if sample.armed is False else "none"


@register
class Checkpoints:
    """The Leuven checkpoints (see the module docstring)."""

    name = "checkpoints"
    course_kind = "checkpoints"
    default_preset = "leuven"
    default_controller = "lqr"
    metrics = ("checkpoint_time_s", "mean_checkpoint_time_s", "total_time_s", "reached",
               "max_input", "rmse_est_m", "rmse_des_m")

    def __init__(self, ctx: TrialContext):
        self.ctx = ctx
        self.course = ctx.course
        self.referee = CheckpointReferee(self.course.checkpoints)
        self.limits = limits_from(ctx.options, CHECKPOINT_LIMITS)
        self._pilot = CheckpointPilot(self.course, self.referee, self.limits)
        self._pilot.begin(self.course.start_ned_m)
        self.crash: CrashWatch | None = None
        self.rig = None
        self.end_s: float | None = None

    def pilot(self):
        return self._pilot

    def setup(self, rig) -> None:
        self.rig = rig
        opts = self.ctx.options
        if opts.payload_kg > 0.0:
            rig.add_payload(opts.payload_kg, opts.payload_at_s)
        self.crash = CrashWatch(CrashRules(self.course.room, max_tilt_deg=opts.max_tilt_deg,
                                           ground_speed_m_s=HARD_LANDING_M_S, margin_m=0.05),
                                rig.touchdowns)

    def time_limit_s(self) -> float:
        return self.course.time_limit_s

    def target(self):
        cps = self.course.checkpoints
        i = min(self.referee.next_index, len(cps) - 1)
        prev = cps[i - 1].position_ned_m if i else self.course.start_ned_m
        d = cps[i].position_ned_m - prev
        n = float(np.linalg.norm(d))
        return cps[i].position_ned_m, d / n if n > 0 else np.array([1.0, 0.0, 0.0]), \
            i == len(cps) - 1

    def done(self, t_s: float, x12: np.ndarray) -> bool:
        self.referee.observe(t_s, x12[9:12])
        crashed = self.crash.observe(x12, self.rig.touchdowns, self.rig.last_touchdown_speed_m_s)
        if self.referee.finished or self.referee.late is not None or crashed \
                or t_s >= self.course.time_limit_s:
            self.end_s = t_s
            return True
        return False

    def figures(self) -> dict:
        ref = self.referee
        splits = ref.splits_s()
        finished = ref.finished and self.crash.reason is None
        failure = None
        if ref.late is not None:
            slot = self.course.checkpoints[ref.late].time_s
            failure = f"checkpoint {ref.late + 1} not reached in {slot:g} s"
        return {
            "finished": finished,
            "reached": len(splits),
            "checkpoints": len(self.course.checkpoints),
            "checkpoint_time_s": splits,
            "mean_checkpoint_time_s": (sum(splits) / len(splits)) if finished else None,
            "total_time_s": ref.reached_at_s[-1] if finished else None,
            "crash": self.crash.reason,
            "failure": failure,
            "max_tilt_deg": self.crash.max_tilt_deg,
        }

    def rmse_until_s(self) -> float | None:
        return self.end_s
