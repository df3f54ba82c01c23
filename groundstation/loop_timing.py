"""How regular the ground station's real-time loop is, measured on the wall clock.

:class:`LoopTimer` is told when each poll of the link starts (:meth:`LoopTimer.poll_started`)
and when each state has been answered (:meth:`LoopTimer.answered`, after the command was
written).  From that it keeps, per answered state:

interval
    Between the starts of two consecutive answers: the drone's cycle (10 ms for the kth
    preset) plus the jitter of the whole chain, the vehicle's own timing included.
latency
    State to command: from the poll that read the state to the write of its answer (decode,
    control law, encode, write).
compute
    The answer alone (control law and encode).
poll gap
    Between two polls: how late the loop can be to notice a state at all.

A gap of :data:`OUTAGE_NS` or more between answers is an *outage* (the link's LINK LOST time),
counted apart and left out of the intervals; an interval over 1.5 nominal periods is a *late
cycle*.  Figures, not pass/fail: ``make bench`` style.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from itertools import islice

import numpy as np

#: Answers kept for the summary (ten minutes at 100 Hz).
DEFAULT_CAPACITY = 60_000
#: A gap between answers this long is a link outage (the link's LINK LOST time), not jitter.
OUTAGE_NS = 250_000_000
#: An interval longer than this many nominal periods is a late cycle.
LATE_FACTOR = 1.5


class LoopTimer:
    """Interval, latency, compute time and poll gaps of a real-time loop (module docstring).

    Parameters
    ----------
    nominal_period_us : int
        The vehicle's cycle, µs (the preset's MCU period).
    clock_ns : callable
        A monotonic clock in ns (``time.perf_counter_ns``; tests pass a fake).
    capacity : int
        Answers kept (the oldest are forgotten; the counters keep counting).
    outage_ns : int
        Longer gaps between answers are counted as ``outages``.
    """

    def __init__(self, nominal_period_us: int = 10_000, *,
                 clock_ns: Callable[[], int] = time.perf_counter_ns,
                 capacity: int = DEFAULT_CAPACITY, outage_ns: int = OUTAGE_NS):
        self.clock_ns = clock_ns
        self.nominal_period_ns = int(nominal_period_us) * 1000
        self.outage_ns = int(outage_ns)
        self.late_ns = int(LATE_FACTOR * self.nominal_period_ns)
        self.outages = 0
        self.late_cycles = 0
        self.answers = 0
        self.polls = 0
        self.intervals_ns: deque[int] = deque(maxlen=capacity)
        self.latency_ns: deque[int] = deque(maxlen=capacity)
        self.compute_ns: deque[int] = deque(maxlen=capacity)
        self.poll_gaps_ns: deque[int] = deque(maxlen=capacity)
        self._poll_ns: int | None = None
        self._last_start_ns: int | None = None
        #: the loop's garbage collections (set by the loop that runs them)
        self.gc_max_ms = 0.0
        self.gc_collections = 0

    def poll_started(self) -> int:
        """A poll of the link starts now; returns the clock reading (ns)."""
        now = self.clock_ns()
        if self._poll_ns is not None:
            self.poll_gaps_ns.append(now - self._poll_ns)
        self._poll_ns = now
        self.polls += 1
        return now

    def answered(self, start_ns: int) -> None:
        """A state whose answer began at ``start_ns`` has just been written."""
        end = self.clock_ns()
        if self._last_start_ns is not None:
            gap = start_ns - self._last_start_ns
            if gap >= self.outage_ns:
                self.outages += 1
            else:
                self.intervals_ns.append(gap)
                if gap > self.late_ns:
                    self.late_cycles += 1
        self._last_start_ns = start_ns
        self.compute_ns.append(end - start_ns)
        self.latency_ns.append(end - (self._poll_ns if self._poll_ns is not None else start_ns))
        self.answers += 1

    def summary(self, last: int | None = None) -> dict:
        """Statistics in ms over the ``last`` answers (or all kept): ``interval_ms``,
        ``latency_ms``, ``compute_ms`` and ``poll_gap_ms`` each with ``p50``, ``p99``, ``max``
        (and ``mean``, ``std``, ``p95``, ``min``); the counters ``late_cycles``, ``outages``,
        ``answers`` and ``polls`` over the whole run."""
        out = {}
        for name, data in (("interval_ms", self.intervals_ns), ("latency_ms", self.latency_ns),
                           ("compute_ms", self.compute_ns), ("poll_gap_ms", self.poll_gaps_ns)):
            # only the newest ``last`` are read: the summary runs inside the loop every second
            # and a whole ten-minute deque would take milliseconds to convert
            n = len(data) if last is None else min(last, len(data))
            values = np.fromiter(islice(reversed(data), n), dtype=np.int64, count=n)
            out[name] = _stats(values / 1e6)
        out.update(late_cycles=self.late_cycles, outages=self.outages, answers=self.answers,
                   polls=self.polls, nominal_period_ms=self.nominal_period_ns / 1e6,
                   gc_max_ms=round(self.gc_max_ms, 4), gc_collections=self.gc_collections)
        return out


def _stats(ms: np.ndarray) -> dict | None:
    if ms.size == 0:
        return None
    p50, p95, p99 = np.percentile(ms, [50, 95, 99])
    return {"p50": round(float(p50), 4), "p99": round(float(p99), 4),
            "max": round(float(ms.max()), 4), "mean": round(float(ms.mean()), 4),
            "std": round(float(ms.std()), 4), "p95": round(float(p95), 4),
            "min": round(float(ms.min()), 4)}


def timing_line(summary: dict) -> str:
    """One line for a terminal: interval and latency p50/p99/max, late cycles, outages."""
    iv, lat = summary.get("interval_ms"), summary.get("latency_ms")
    if iv is None or lat is None:
        return f"loop: {summary.get('answers', 0)} states answered"
    return (f"loop: {summary['answers']} states, interval p50 {iv['p50']:.2f} ms "
            f"p99 {iv['p99']:.2f} ms max {iv['max']:.2f} ms; state-to-command p50 "
            f"{lat['p50']:.2f} ms p99 {lat['p99']:.2f} ms max {lat['max']:.2f} ms; "
            f"late cycles {summary['late_cycles']}, outages {summary['outages']}")
