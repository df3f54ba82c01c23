"""How regular the ground station's control loop is, measured on the wall clock.

:class:`LoopTimer` wraps the link's state handler (``SerialLink.on_state``): for every 'S' frame
the laptop handles it notes when handling started and how long the control computation took.
The interval between handled frames should be the drone's cycle (10 ms for the kth preset); its
spread is the jitter of the whole chain (the vehicle's own timing included).  :meth:`tick`, called
at every poll, measures the laptop's part alone: the gap between two polls is how late the
control loop can be to notice a frame, e.g. while a TUI renders in the same process.  Figures,
not pass/fail: ``make bench`` style.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

import numpy as np

#: Frames kept for the summary (ten minutes at 100 Hz).
DEFAULT_CAPACITY = 60_000
#: A gap between frames this long is a link outage (the link's LINK LOST time), not jitter.
OUTAGE_NS = 250_000_000


class LoopTimer:
    """Intervals between handled state frames and the compute time of each.

    Parameters
    ----------
    clock_ns : callable
        A monotonic clock in ns (``time.perf_counter_ns``; tests pass a fake).
    capacity : int
        Frames kept (the oldest are forgotten).
    outage_ns : int
        Longer gaps between frames are counted as ``outages`` and left out of the intervals.
    """

    def __init__(self, clock_ns: Callable[[], int] = time.perf_counter_ns,
                 capacity: int = DEFAULT_CAPACITY, outage_ns: int = OUTAGE_NS):
        self._clock_ns = clock_ns
        self.outage_ns = int(outage_ns)
        self.outages = 0
        self.intervals_ns: deque[int] = deque(maxlen=capacity)
        self.compute_ns: deque[int] = deque(maxlen=capacity)
        self.poll_gaps_ns: deque[int] = deque(maxlen=capacity)
        self.frames = 0
        self.polls = 0
        self._last_start_ns: int | None = None
        self._last_poll_ns: int | None = None

    def tick(self) -> None:
        """A poll of the link starts now."""
        now = self._clock_ns()
        if self._last_poll_ns is not None:
            self.poll_gaps_ns.append(now - self._last_poll_ns)
        self._last_poll_ns = now
        self.polls += 1

    def wrap(self, handler: Callable[[bytes, bytes, int], bytes | None]):
        """``handler`` with its calls timed (same signature and return value)."""

        def timed(l_pkt: bytes, q_pkt: bytes, now_us: int) -> bytes | None:
            start = self._clock_ns()
            try:
                return handler(l_pkt, q_pkt, now_us)
            finally:
                self.note(start, self._clock_ns())

        return timed

    def note(self, start_ns: int, end_ns: int) -> None:
        """One handled frame: handling started at ``start_ns`` and ended at ``end_ns``."""
        if self._last_start_ns is not None:
            gap = start_ns - self._last_start_ns
            if gap >= self.outage_ns:
                self.outages += 1
            else:
                self.intervals_ns.append(gap)
        self._last_start_ns = start_ns
        self.compute_ns.append(end_ns - start_ns)
        self.frames += 1

    def summary(self, last: int | None = None) -> dict:
        """Interval and compute-time statistics in ms (over the ``last`` frames, or all kept).

        ``interval_ms`` has ``mean``, ``std``, ``p50``, ``p95``, ``p99``, ``max`` and ``min``;
        ``compute_ms`` and ``poll_gap_ms`` the same; ``late_pct`` is the share of intervals
        longer than 1.5x the median (a frame handled late, or one missed).
        """
        out = {"frames": self.frames, "polls": self.polls, "outages": self.outages}
        arrays = {}
        for name, data in (("interval_ms", self.intervals_ns), ("compute_ms", self.compute_ns),
                           ("poll_gap_ms", self.poll_gaps_ns)):
            values = np.fromiter(data, dtype=np.int64, count=len(data))
            if last is not None:
                values = values[-last:]
            arrays[name] = values
            out[name] = _stats(values / 1e6)
        intervals = arrays["interval_ms"]
        out["late_pct"] = (None if intervals.size == 0 else
                           round(100.0 * float(np.mean(intervals > 1.5 * np.median(intervals))),
                                 3))
        return out


def _stats(ms: np.ndarray) -> dict | None:
    if ms.size == 0:
        return None
    p50, p95, p99 = np.percentile(ms, [50, 95, 99])
    return {"mean": round(float(ms.mean()), 4), "std": round(float(ms.std()), 4),
            "p50": round(float(p50), 4), "p95": round(float(p95), 4),
            "p99": round(float(p99), 4), "max": round(float(ms.max()), 4),
            "min": round(float(ms.min()), 4)}


def timing_line(summary: dict) -> str:
    """One line for a terminal: interval p50/p99/max and compute p50/max."""
    iv, cp = summary.get("interval_ms"), summary.get("compute_ms")
    if iv is None or cp is None:
        return f"loop: {summary.get('frames', 0)} state frames handled"
    gap = summary.get("poll_gap_ms")
    polls = "" if gap is None else (f"; poll gap p50 {gap['p50']:.2f} ms p99 {gap['p99']:.2f} "
                                    f"ms max {gap['max']:.2f} ms")
    return (f"loop: {summary['frames']} state frames, interval p50 {iv['p50']:.2f} ms "
            f"p99 {iv['p99']:.2f} ms max {iv['max']:.2f} ms (std {iv['std']:.2f}), "
            f"control p50 {cp['p50']:.3f} ms max {cp['max']:.2f} ms{polls}")
