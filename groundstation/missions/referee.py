"""The rules of the missions, judged on the true state: gates passed, checkpoints reached,
crashes.  Pure classes, fed one true position (and attitude) per control period.

Gate pass (AE353): a gate counts when the vehicle's side of the gate's plane flips from behind
to in front (the gate's direction) and the crossing point, interpolated between the two
samples, lies within the pass radius of the centre.  Crossing elsewhere, or backwards, does not
count: the gate stays the next one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .course import Checkpoint, Gate, Room


@dataclass
class GatePass:
    index: int
    t_s: float
    miss_m: float


class GateReferee:
    """Judges the gates in order; :attr:`next_index` is the gate to fly through next."""

    def __init__(self, gates: tuple[Gate, ...]):
        self.gates = gates
        self.next_index = 0
        self.passes: list[GatePass] = []
        self.misses = 0
        self._prev: tuple[float, list[float]] | None = None
        self._geometry = [(g.center_ned_m.tolist(), g.direction_ned.tolist()) for g in gates]

    @property
    def finished(self) -> bool:
        return self.next_index >= len(self.gates)

    def observe(self, t_s: float, pos_ned_m: np.ndarray) -> GatePass | None:
        """One sample; returns the pass it completes, if any."""
        p1 = pos_ned_m.tolist()
        prev, self._prev = self._prev, (t_s, p1)
        if prev is None or self.finished:
            return None
        gate = self.gates[self.next_index]
        t0, p0 = prev
        (cx, cy, cz), (dx, dy, dz) = self._geometry[self.next_index]
        s0 = (p0[0] - cx) * dx + (p0[1] - cy) * dy + (p0[2] - cz) * dz
        s1 = (p1[0] - cx) * dx + (p1[1] - cy) * dy + (p1[2] - cz) * dz
        if not (s0 < 0.0 <= s1):
            return None
        frac = s0 / (s0 - s1)
        miss = math.dist([p0[i] + frac * (p1[i] - p0[i]) for i in range(3)], (cx, cy, cz))
        if miss > gate.pass_radius_m:
            self.misses += 1
            return None
        done = GatePass(self.next_index, t0 + frac * (t_s - t0), miss)
        self.passes.append(done)
        self.next_index += 1
        return done

    def splits_s(self) -> list[float]:
        """Time from the start (or the previous gate) to each gate passed."""
        times = [p.t_s for p in self.passes]
        return [t - (times[i - 1] if i else 0.0) for i, t in enumerate(times)]


class CheckpointReferee:
    """Checkpoints in order, each within its time of the previous one (or the start)."""

    def __init__(self, checkpoints: tuple[Checkpoint, ...]):
        self.checkpoints = checkpoints
        self.reached_at_s: list[float] = []
        self.late: int | None = None

    @property
    def next_index(self) -> int:
        return len(self.reached_at_s)

    @property
    def finished(self) -> bool:
        return self.next_index >= len(self.checkpoints)

    def observe(self, t_s: float, pos_ned_m) -> bool:
        """One sample; True when it reaches the next checkpoint.  A checkpoint not reached
        within its slot sets :attr:`late` (its index)."""
        if self.finished or self.late is not None:
            return False
        cp = self.checkpoints[self.next_index]
        since = self.reached_at_s[-1] if self.reached_at_s else 0.0
        d = pos_ned_m - cp.position_ned_m
        if float(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) <= cp.radius_m ** 2:
            self.reached_at_s.append(t_s)
            return True
        if t_s - since > cp.time_s:
            self.late = self.next_index
        return False

    def splits_s(self) -> list[float]:
        times = self.reached_at_s
        return [t - (times[i - 1] if i else 0.0) for i, t in enumerate(times)]


@dataclass(frozen=True)
class CrashRules:
    """When a flight counts as crashed.

    Attributes
    ----------
    room : Room or None
        Leaving it (with ``margin_m``) is a crash.
    max_tilt_deg : float
    ground_speed_m_s : float or None
        Touching the ground faster than this is a crash; None: any touchdown after take-off
        (the race).
    takeoff_alt_m : float
        Touchdowns count only once the vehicle has been this high.
    """

    room: Room | None
    max_tilt_deg: float = 80.0
    ground_speed_m_s: float | None = None
    takeoff_alt_m: float = 0.3
    margin_m: float = 0.0


class CrashWatch:
    """Applies :class:`CrashRules` to the true state; :attr:`reason` once crashed."""

    def __init__(self, rules: CrashRules, touchdowns0: int = 0):
        self.rules = rules
        self.reason: str | None = None
        self.max_tilt_deg = 0.0
        self._cos_limit = math.cos(math.radians(rules.max_tilt_deg))
        self._touchdowns = touchdowns0
        self._airborne = False

    def observe(self, x12: np.ndarray, touchdowns: int, touchdown_speed_m_s: float) -> bool:
        """One sample of the true state; True when it crashes now."""
        if self.reason is not None:
            return False
        values = x12.tolist()
        roll, pitch = values[0], values[1]
        if not math.isfinite(sum(values)):
            return self._crash("diverged")
        cos_tilt = math.cos(roll) * math.cos(pitch)
        # max(-1.0, min(1.0, cos_tilt)) and max(self.max_tilt_deg, tilt) by the builtins'
        # very comparisons, without their calls (every cycle)
        bounded = cos_tilt if cos_tilt < 1.0 else 1.0
        bounded = bounded if bounded > -1.0 else -1.0
        tilt = math.degrees(math.acos(bounded))
        if tilt > self.max_tilt_deg:
            self.max_tilt_deg = tilt
        if cos_tilt < self._cos_limit:
            return self._crash("tilt")
        alt = -values[11]
        if alt > self.rules.takeoff_alt_m:
            self._airborne = True
        if touchdowns > self._touchdowns:
            self._touchdowns = touchdowns
            fast = (self.rules.ground_speed_m_s is None
                    or abs(touchdown_speed_m_s) > self.rules.ground_speed_m_s)
            if self._airborne and fast:
                return self._crash("ground")
        room = self.rules.room
        if room is not None and not room.contains(values[9:12], self.rules.margin_m):
            return self._crash("room")
        return False

    def _crash(self, reason: str) -> bool:
        self.reason = reason
        return True
