"""``quadgs mission capture``: intercept a target, capture it, bring it home (the WPI report).

The target flies a random smooth path (minimum-snap through random waypoints in the course's
box, at most the course's speed; it hovers at the last one), first seen at a random distance
from the nest.  The pilot pursues it: the reference chases the target, with the target's
velocity plus an approach speed that shrinks with the distance, within speed, acceleration and
jerk limits the slow WPI vehicle can follow (:class:`PursuitShaper`).  The referee counts a
capture when the true distance is within the capture radius (0.5 m); from then on the captured
target pulls with a random constant force (``|r| <= 2 N``, NED) and moment (``|n| <= 1 N*m``,
body): directions uniform on the sphere, magnitudes uniform up to the bounds, from the trial's
own stream.  The autopilot estimates the pull and tilts against it
(:class:`~.controllers.DisturbanceFeedforward`).  The pilot then flies home (a minimum-snap leg
from where the reference is, as it moves, to just above the nest); without a capture within the
course's time limit it goes home anyway, and the trial reports it.  Returned: within the return
radius of the nest within the return limit.
"""

from __future__ import annotations

import numpy as np

from ..control.reference import FlatPoint
from ..teleop.modes import Mode
from .checkpoints import leg_time_s
from .course import Course
from .mission import TrialContext, register
from .planner import Limits, min_snap, plan_through
from .referee import CrashRules, CrashWatch

#: The target's planner limits besides the course's speed: gentle (it is another drone).
TARGET_ACCEL_M_S2, TARGET_JERK_M_S3 = 0.6, 1.0
#: The pursuit's limits: the WPI vehicle's attitude is slow (1.24 kg m^2 against 0.6 N m of
#: roll torque: 10 degrees of tilt take over a second), so the reference it chases must keep
#: its acceleration and jerk small or the vehicle overshoots out of the room.
PURSUIT_LIMITS = Limits(speed_m_s=1.2, accel_m_s2=0.5, jerk_m_s3=0.4)
#: The pursuit reference's approach speed: k * (distance to the target).
APPROACH_GAIN_1_S = 0.5
#: The way home, and where it ends: this far above the nest.
RETURN_LIMITS = Limits(speed_m_s=1.0, accel_m_s2=0.4, jerk_m_s3=0.3)
HOVER_ABOVE_NEST_M = 0.3


def random_target_path(course: Course, rng: np.random.Generator):
    """The target's trajectory for one trial (see the module docstring)."""
    spec = course.target
    lo = np.array(spec.box.lo_ned_m)
    hi = np.array(spec.box.hi_ned_m)
    nest = course.nest_ned_m
    for _ in range(1000):
        first = rng.uniform(lo, hi)
        if spec.start_distance_m[0] <= np.linalg.norm(first - nest) <= spec.start_distance_m[1]:
            break
    points = [first] + [rng.uniform(lo, hi) for _ in range(spec.waypoints - 1)]
    return plan_through(np.array(points), Limits(spec.speed_max_m_s, TARGET_ACCEL_M_S2,
                                                 TARGET_JERK_M_S3))


def _random_vector(rng: np.random.Generator, max_norm: float) -> np.ndarray:
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    return direction * rng.uniform(0.0, max_norm)


class PursuitShaper:
    """A reference that chases a moving point within speed, acceleration and jerk limits.

    Each step it wants the target's velocity plus ``APPROACH_GAIN_1_S`` times the gap (at most
    the speed limit), accelerates towards that (at most the acceleration limit) and changes its
    acceleration at most at the jerk limit; so the vehicle behind it is asked for no more than
    its attitude can give.
    """

    def __init__(self, start_ned_m, limits: Limits):
        self.pos = np.asarray(start_ned_m, float).copy()
        self.vel = np.zeros(3)
        self.acc = np.zeros(3)
        self.limits = limits
        self._t_s: float | None = None

    def step(self, t_s: float, target_pos, target_vel) -> FlatPoint:
        dt = 0.0 if self._t_s is None else t_s - self._t_s
        self._t_s = t_s
        lim = self.limits
        want_v = _clip_norm(target_vel + APPROACH_GAIN_1_S * (target_pos - self.pos),
                            lim.speed_m_s)
        want_a = _clip_norm((want_v - self.vel) / 1.0, lim.accel_m_s2)
        self.acc = self.acc + _clip_norm(want_a - self.acc, lim.jerk_m_s3 * dt)
        self.vel = self.vel + self.acc * dt
        self.pos = self.pos + self.vel * dt
        return FlatPoint(self.pos.copy(), self.vel.copy(), self.acc.copy(), 0.0)


def _home_leg(ref: FlatPoint | None, x, home_ned_m, t_s: float):
    """From where the reference is, moving as it moves, to rest at home (minimum snap)."""
    if ref is None:
        start, derivs = np.asarray(x[9:12], float), None
    else:
        start = ref.pos_ned_m
        derivs = np.vstack([ref.vel_ned_m_s, ref.acc_ned_m_s2, np.zeros(3)])
    duration = leg_time_s(float(np.linalg.norm(home_ned_m - start)), RETURN_LIMITS)
    # a leg that starts moving needs room to turn round: a second more per m/s
    if derivs is not None:
        duration += float(np.linalg.norm(derivs[0]))
    return min_snap(np.vstack([start, home_ned_m]), [duration], start_derivs=derivs)


def _clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v * (limit / n) if n > limit else v


class CapturePilot:
    """Pursue the target, then fly home (see the module docstring)."""

    mode = Mode.TRACK
    finished = settled = False

    def __init__(self, mission: Capture):
        self.mission = mission
        self.reference: FlatPoint | None = None
        self._home = None
        self._home_t0_s = 0.0
        self._pursuit = PursuitShaper(mission.course.start_ned_m, PURSUIT_LIMITS)

    def setpoint(self, now_us: int, x, sample):
        t_s = now_us / 1e6
        m = self.mission
        if m.return_from_s is None:
            pos, vel = m.target_state(t_s)[:2]
            self.reference = self._pursuit.step(t_s, pos, vel)
            return self.reference
        if self._home is None:
            self._home = _home_leg(self.reference, x, m.home_ned_m, t_s)
            self._home_t0_s = t_s
        self.reference = self._home.sample(t_s - self._home_t0_s)
        return self.reference

    def command(self, now_us: int, sample) -> str:
        return "arm" if sample.armed is False else "none"


@register
class Capture:
    """Intercept, capture and return (see the module docstring)."""

    name = "capture"
    course_kind = "capture"
    default_preset = "wpi"
    default_controller = "lqr"
    metrics = ("capture_time_s", "return_time_s", "min_distance_m", "rmse_est_m")
    #: The autopilot estimates the captured target's pull and tilts against it
    #: (:class:`~.controllers.DisturbanceFeedforward`).
    rejects_disturbance = True

    def __init__(self, ctx: TrialContext):
        self.ctx = ctx
        self.course = ctx.course
        self.target_path = random_target_path(self.course, ctx.rng)
        self.force_ned_n = _random_vector(ctx.rng, self.course.force_max_n)
        self.moment_frd_nm = _random_vector(ctx.rng, self.course.moment_max_nm)
        self.home_ned_m = self.course.nest_ned_m + np.array([0.0, 0.0, -HOVER_ABOVE_NEST_M])
        self.capture_s: float | None = None
        self.return_from_s: float | None = None
        self.returned_s: float | None = None
        self.min_distance_m = float("inf")
        self.crash: CrashWatch | None = None
        self.rig = None
        self.end_s: float | None = None

    def target_state(self, t_s: float) -> np.ndarray:
        return self.target_path.derivatives(t_s)

    def pilot(self):
        return CapturePilot(self)

    def setup(self, rig) -> None:
        self.rig = rig
        opts = self.ctx.options
        if opts.payload_kg > 0.0:
            rig.add_payload(opts.payload_kg, opts.payload_at_s)
        self.crash = CrashWatch(CrashRules(self.course.room, max_tilt_deg=opts.max_tilt_deg,
                                           ground_speed_m_s=1.0), rig.touchdowns)

    def time_limit_s(self) -> float:
        return self.course.time_limit_s + self.course.return_limit_s

    def target(self):
        if self.return_from_s is not None:
            return self.home_ned_m, np.array([1.0, 0.0, 0.0]), True
        d = self.target_state(self.rig.now_us() / 1e6 if self.rig else 0.0)
        speed = float(np.linalg.norm(d[1]))
        return d[0], d[1] / speed if speed > 1e-9 else np.array([1.0, 0.0, 0.0]), False

    def done(self, t_s: float, x12: np.ndarray) -> bool:
        pos = x12[9:12]
        course = self.course
        if self.return_from_s is None:
            dist = float(np.linalg.norm(self.target_state(t_s)[0] - pos))
            self.min_distance_m = min(self.min_distance_m, dist)
            if dist <= course.capture_radius_m:
                self.capture_s = self.return_from_s = t_s
                self.rig.push(self.force_ned_n, self.moment_frd_nm)
            elif t_s >= course.time_limit_s:
                self.return_from_s = t_s
        elif self.returned_s is None and \
                float(np.linalg.norm(pos - course.nest_ned_m)) <= course.return_radius_m:
            self.returned_s = t_s
        crashed = self.crash.observe(x12, self.rig.touchdowns, self.rig.last_touchdown_speed_m_s)
        late = self.return_from_s is not None and t_s - self.return_from_s > course.return_limit_s
        if self.returned_s is not None or crashed or late:
            self.end_s = t_s
            return True
        return False

    def figures(self) -> dict:
        captured = self.capture_s is not None
        returned = self.returned_s is not None and self.crash.reason is None
        failure = None
        if not captured:
            failure = f"no capture within {self.course.time_limit_s:g} s"
        elif not returned and self.crash.reason is None:
            failure = f"not home within {self.course.return_limit_s:g} s"
        return {
            "finished": captured and returned,
            "captured": captured,
            "returned": returned,
            "capture_time_s": self.capture_s,
            "return_time_s": (self.returned_s - self.return_from_s) if returned else None,
            "min_distance_m": self.min_distance_m,
            "force_ned_n": self.force_ned_n.tolist() if captured else None,
            "moment_frd_nm": self.moment_frd_nm.tolist() if captured else None,
            "crash": self.crash.reason,
            "failure": failure,
            "max_tilt_deg": self.crash.max_tilt_deg,
        }

    def rmse_until_s(self) -> float | None:
        return self.end_s
