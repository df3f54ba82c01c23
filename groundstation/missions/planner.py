"""Trajectories through waypoints: minimum-snap polynomials with limit-respecting timing.

:func:`min_snap` fits one 7th-order polynomial per segment and axis through the waypoints,
continuous up to jerk, minimising the integral of the squared snap (Mellinger and Kumar's cost,
solved as Richter, Bry and Roy's unconstrained QP: the free derivatives at the inner waypoints
in closed form).  Snap is what a quadrotor's torques set (thrust direction and magnitude follow
acceleration, body rates jerk, torques snap), so this is the smoothest path the torque limit
allows.

:func:`plan_through` chooses the segment times: it starts from times proportional to the
distances, then repeatedly stretches or shrinks each segment by how far its own peak speed,
acceleration and jerk are from the limits, and finally scales all times by one factor so that
every limit holds.  :class:`RestToRest` is the one-segment case (start and end at rest), used for
checkpoints and returns.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from ..control.reference import FlatPoint

ORDER = 8            # coefficients per segment (degree 7)
N_FIXED = 4          # position, velocity, acceleration, jerk at each waypoint
#: How many sampled points a trajectory keeps for a second call at the same time (a race's
#: plan is sampled at the same ~1000 instants by every trial of a batch).
MAX_KEPT_SAMPLES = 8192
#: The exponents of one segment's powers of tau (built once: sampled every cycle).
_POWERS = np.arange(ORDER)


@dataclass(frozen=True)
class FlatSnapPoint(FlatPoint):
    """A flat-output point with its jerk (m/s^3) and snap (m/s^4): what body-rate and torque
    feed-forward need (:mod:`.feedforward`)."""

    jerk_ned_m_s3: np.ndarray
    snap_ned_m_s4: np.ndarray


@dataclass(frozen=True)
class Limits:
    """What the timing must respect: peak speed (m/s), acceleration (m/s^2), jerk (m/s^3)."""

    speed_m_s: float = 10.0
    accel_m_s2: float = 10.0
    jerk_m_s3: float = 40.0


def _deriv_row(r: int, tau: float) -> np.ndarray:
    """d^r/dtau^r of [1, tau, ..., tau^7]."""
    row = np.zeros(ORDER)
    for k in range(r, ORDER):
        row[k] = math.factorial(k) / math.factorial(k - r) * tau ** (k - r)
    return row


def _endpoint_matrix(t_s: float) -> np.ndarray:
    return np.vstack([_deriv_row(r, 0.0) for r in range(N_FIXED)]
                     + [_deriv_row(r, t_s) for r in range(N_FIXED)])


def _snap_cost(t_s: float) -> np.ndarray:
    q = np.zeros((ORDER, ORDER))
    for k in range(4, ORDER):
        for j in range(4, ORDER):
            p = k + j - 7
            q[k, j] = (math.factorial(k) / math.factorial(k - 4)
                       * math.factorial(j) / math.factorial(j - 4) * t_s ** p / p)
    return q


@dataclass(frozen=True)
class PiecewisePolynomial:
    """A trajectory of polynomial segments; ``sample(t)`` gives a :class:`FlatPoint` (yaw 0).

    Attributes
    ----------
    times_s : ndarray (n,)
        Segment durations.
    coeffs : ndarray (n, 3, 8)
        Per segment and NED axis, the coefficients of tau^0 ... tau^7.
    """

    times_s: np.ndarray
    coeffs: np.ndarray
    yaw_rad: float = 0.0
    _starts: tuple = field(init=False, repr=False, compare=False)
    _stacked: np.ndarray = field(init=False, repr=False, compare=False)
    _samples: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        starts = np.concatenate([[0.0], np.cumsum(self.times_s)])
        object.__setattr__(self, "_starts", tuple(starts.tolist()))
        # per segment, the coefficients of position ... snap stacked (n, 5, 3, 8): one matrix
        # product gives all five at a time
        stacked = np.zeros((len(self.times_s), 5, 3, ORDER))
        c = self.coeffs
        for r in range(5):
            scale = np.array([math.factorial(k) / math.factorial(k - r) if k >= r else 0.0
                              for k in range(ORDER)])
            stacked[:, r, :, :ORDER - r] = (c * scale)[:, :, r:]
        object.__setattr__(self, "_stacked", stacked)
        object.__setattr__(self, "_samples", {})

    @property
    def duration_s(self) -> float:
        return self._starts[-1]

    def segment_at(self, t_s: float) -> tuple[int, float]:
        n = len(self.times_s)
        if t_s <= 0.0:
            return 0, 0.0
        if t_s >= self._starts[-1]:
            return n - 1, float(self.times_s[-1])
        i = min(bisect_right(self._starts, t_s) - 1, n - 1)
        return i, t_s - self._starts[i]

    def derivatives(self, t_s: float) -> np.ndarray:
        """(5, 3): position, velocity, acceleration, jerk and snap (NED) at ``t_s``; before
        the start and after the end the trajectory holds its end points at rest."""
        i, tau = self.segment_at(t_s)
        out = self._stacked[i] @ (tau ** _POWERS)
        if t_s >= self._starts[-1] or t_s < 0.0:
            out[1:] = 0.0
        return out

    def sample(self, t_s: float) -> FlatSnapPoint:
        """The point at ``t_s``; read-only, and the very object a second call at the same
        ``t_s`` returns (every trial of a batch samples one plan on one clock)."""
        samples = self._samples
        point = samples.get(t_s)
        if point is None:
            d = self.derivatives(t_s)
            d.flags.writeable = False
            point = FlatSnapPoint(d[0], d[1], d[2], self.yaw_rad, d[3], d[4])
            if len(samples) >= MAX_KEPT_SAMPLES:
                samples.clear()
            samples[t_s] = point
        return point

    def peaks(self, n_per_segment: int = 40) -> np.ndarray:
        """(n, 3): each segment's peak speed, acceleration and jerk magnitude."""
        out = np.zeros((len(self.times_s), 3))
        k = np.arange(ORDER, dtype=float)
        for i, t_seg in enumerate(self.times_s):
            pw = np.linspace(0.0, t_seg, n_per_segment)[:, None] ** k
            # (samples, derivative, axis) for velocity, acceleration, jerk
            d = np.einsum("sk,rak->sra", pw, self._stacked[i, 1:4])
            out[i] = np.linalg.norm(d, axis=2).max(axis=0)
        return out


def _solve(waypoints_ned_m, times_s, start_derivs, end_derivs):
    """The QP's solution: the waypoint derivatives (4 (n + 1), 3), the per-segment inverse
    endpoint maps, and the snap cost summed over the axes."""
    pts = np.asarray(waypoints_ned_m, float)
    times = np.asarray(times_s, float)
    n_wp = len(times) + 1
    size = N_FIXED * n_wp
    h = np.zeros((size, size))
    inverses = []
    for i, t_seg in enumerate(times):
        a_inv = np.linalg.inv(_endpoint_matrix(t_seg))
        inverses.append(a_inv)
        idx = slice(N_FIXED * i, N_FIXED * (i + 2))
        h[idx, idx] += a_inv.T @ _snap_cost(t_seg) @ a_inv
    d = np.zeros((size, 3))
    fixed = np.zeros(size, bool)
    d[0::N_FIXED] = pts
    fixed[0::N_FIXED] = True
    d[1:4] = 0.0 if start_derivs is None else np.asarray(start_derivs, float)
    d[size - 3:] = 0.0 if end_derivs is None else np.asarray(end_derivs, float)
    fixed[1:4] = fixed[size - 3:] = True
    free = ~fixed
    if free.any():
        d[free] = np.linalg.solve(h[np.ix_(free, free)], -h[np.ix_(free, fixed)] @ d[fixed])
    return d, inverses, float(np.einsum("ia,ij,ja->", d, h, d))


def min_snap(waypoints_ned_m, times_s, *, start_derivs=None, end_derivs=None
             ) -> PiecewisePolynomial:
    """The minimum-snap trajectory through ``waypoints_ned_m`` ((n + 1, 3)) with segment
    durations ``times_s`` ((n,)).

    ``start_derivs`` / ``end_derivs``: (3, 3) velocity, acceleration and jerk rows at the ends
    (zeros, i.e. at rest, by default).  Inner velocities, accelerations and jerks are free.
    """
    times = np.asarray(times_s, float)
    d, inverses, _ = _solve(waypoints_ned_m, times, start_derivs, end_derivs)
    coeffs = np.empty((len(times), 3, ORDER))
    for i, a_inv in enumerate(inverses):
        coeffs[i] = (a_inv @ d[N_FIXED * i:N_FIXED * (i + 2)]).T
    return PiecewisePolynomial(times, coeffs)


def snap_cost(waypoints_ned_m, times_s, *, start_derivs=None, end_derivs=None) -> float:
    """The integral of the squared snap of :func:`min_snap`'s trajectory, m^2/s^7."""
    return _solve(waypoints_ned_m, times_s, start_derivs, end_derivs)[2]


def distribute_times(waypoints_ned_m, total_s: float, *, iterations: int = 40,
                     start_derivs=None, end_derivs=None) -> np.ndarray:
    """Segment times adding up to ``total_s`` that minimise the snap cost (Mellinger and
    Kumar's time allocation): gradient descent on the log-cost over softmax weights."""
    pts = np.asarray(waypoints_ned_m, float)
    dist = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    logits = np.log(np.maximum(dist, 1e-3))

    def times_of(w):
        e = np.exp(w - w.max())
        return total_s * e / e.sum()

    def cost(w):
        return math.log(snap_cost(pts, times_of(w), start_derivs=start_derivs,
                                  end_derivs=end_derivs))

    current = cost(logits)
    step, h = 0.5, 1e-4
    for _ in range(iterations):
        grad = np.array([(cost(logits + h * np.eye(len(dist))[i]) - current) / h
                         for i in range(len(dist))])
        while step > 1e-4:
            trial = logits - step * grad
            value = cost(trial)
            if value < current:
                logits, current = trial, value
                step *= 1.5
                break
            step *= 0.5
        else:
            break
    return times_of(logits)


def _ratio(peaks: np.ndarray, limits: Limits) -> np.ndarray:
    """Per segment, the time factor that would bring its worst peak onto its limit."""
    return np.maximum.reduce([peaks[:, 0] / limits.speed_m_s,
                              np.sqrt(peaks[:, 1] / limits.accel_m_s2),
                              np.cbrt(peaks[:, 2] / limits.jerk_m_s3)])


def plan_through(waypoints_ned_m, limits: Limits, *, iterations: int = 12,
                 start_derivs=None, end_derivs=None) -> PiecewisePolynomial:
    """Minimum-snap through the waypoints, timed to the limits (see the module docstring)."""
    pts = np.asarray(waypoints_ned_m, float)
    dist = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    times = distribute_times(pts, float(dist.sum()) / limits.speed_m_s,
                             start_derivs=start_derivs, end_derivs=end_derivs)
    best: tuple[float, np.ndarray] | None = None
    for _ in range(iterations):
        ratio = _ratio(min_snap(pts, times, start_derivs=start_derivs,
                                end_derivs=end_derivs).peaks(), limits)
        worst = float(ratio.max())
        feasible = times * worst        # every limit holds, the tightest one exactly
        if best is None or feasible.sum() < best[0]:
            best = (float(feasible.sum()), feasible)
        # shorten the segments with slack (not past 30 % a step: a segment's peaks depend on
        # its neighbours' times too, so large steps oscillate)
        times = feasible * np.clip(np.sqrt(ratio / worst), 0.7, 1.0)
    return min_snap(pts, best[1], start_derivs=start_derivs, end_derivs=end_derivs)


class RestToRest:
    """From ``start`` to ``end`` (NED) at rest at both ends, one minimum-snap segment timed to
    ``limits``; holds ``end`` afterwards.  ``t0_s`` shifts its clock."""

    def __init__(self, start_ned_m, end_ned_m, limits: Limits, *, t0_s: float = 0.0,
                 min_time_s: float = 0.3):
        start = np.asarray(start_ned_m, float)
        end = np.asarray(end_ned_m, float)
        dist = float(np.linalg.norm(end - start))
        # the rest-to-rest minimum-snap shape's peak speed, acceleration and jerk per metre
        # and second (its normalised profile): 2.1875 d/T, 7.5132 d/T^2, 52.5 d/T^3
        t_s = max(2.1875 * dist / limits.speed_m_s,
                  math.sqrt(7.5132 * dist / limits.accel_m_s2),
                  (52.5 * dist / limits.jerk_m_s3) ** (1.0 / 3.0), min_time_s)
        self.t0_s = t0_s
        self.end_ned_m = end
        self.poly = min_snap(np.vstack([start, end]), [t_s])

    @property
    def duration_s(self) -> float:
        return self.poly.duration_s

    def sample(self, t_s: float) -> FlatPoint:
        return self.poly.sample(t_s - self.t0_s)
