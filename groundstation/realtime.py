"""The one wall-clock loop: a flight session polled in real time, for every real-time flight.

``quadgs fly --headless`` against a port and the TUI's flight core both run a session here. The
loop sleeps until the link's descriptor is readable (a state is read tens of µs after it arrives
and answered at once; without a descriptor it polls every :data:`POLL_PERIOD_S`), runs the caller's
``service`` between polls (the TUI's flight core reads its key queue and publishes snapshots
there), and keeps the garbage collector off the loop: everything built before the flight is frozen
out of the collector's sight (``gc.freeze``), automatic collection is off, and the young
generations are collected in the loop's own idle time, timed. A full collection of a process with
numpy, scipy and pymavlink loaded took up to 150 ms with the GIL held: 15 missed control cycles.

SIGINT: the first lands (Esc), the second kills the motors and stops (the session's quit-now: the
kill is held long enough to reach the drone). The signal only sets a flag; the loop acts on it
between polls, never in the middle of one.
"""

from __future__ import annotations

import gc
import select
import signal
import threading
import time
from collections.abc import Callable

from .events import LoopReport

POLL_PERIOD_S = 0.001
#: With descriptors to wake on, the loop's timers (LINK LOST, heartbeats, script keys) need no
#: finer step than this.
WAKE_PERIOD_S = 0.005
#: The loop's timing is published (a LoopReport event) this often, over the last answers.
REPORT_PERIOD_US = 1_000_000
REPORT_ANSWERS = 1000
#: Young-generation collections, timed, at these periods of loop time.
GC_PERIODS_US = {0: 100_000, 1: 1_000_000, 2: 30_000_000}


class GcPacer:
    """Runs the collector's generations at fixed periods, timed (see the module docstring)."""

    def __init__(self, clock_ns: Callable[[], int] = time.perf_counter_ns):
        self._clock_ns = clock_ns
        self._due = {gen: 0 for gen in GC_PERIODS_US}
        self.collections = 0
        self.max_ms = 0.0
        self._was_enabled = gc.isenabled()

    def start(self) -> None:
        gc.collect()
        gc.freeze()
        gc.disable()

    def step(self, now_us: int) -> None:
        for gen in (2, 1, 0):
            if now_us >= self._due[gen]:
                for g in range(gen + 1):
                    self._due[g] = now_us + GC_PERIODS_US[g]
                t0 = self._clock_ns()
                gc.collect(gen)
                self.max_ms = max(self.max_ms, (self._clock_ns() - t0) / 1e6)
                self.collections += 1
                return

    def stop(self) -> None:
        gc.unfreeze()
        if self._was_enabled:
            gc.enable()


class WallClock:
    """Real time: :meth:`run` polls a session on the wall clock until it is done.

    Parameters
    ----------
    clock_ns : callable
        A monotonic clock in ns (tests pass a fake, with its ``sleep``).
    sleep : callable
        Sleeps for a number of seconds.
    poll_period_s : float
    handle_sigint : bool
        Take over SIGINT during the run (see the module docstring); only in the main thread.
    """

    realtime = True

    def __init__(self, *, clock_ns: Callable[[], int] = time.monotonic_ns,
                 sleep: Callable[[float], None] = time.sleep,
                 poll_period_s: float = POLL_PERIOD_S, handle_sigint: bool = True):
        self.clock_ns = clock_ns
        self._sleep = sleep
        self.poll_period_s = poll_period_s
        self.handle_sigint = handle_sigint
        self._t0_ns = clock_ns()
        self.gc = GcPacer(clock_ns)
        self._interrupts = 0
        self._tasks: list[list] = []         # [period_us, due_us, fn]

    def now_us(self) -> int:
        """µs since this clock was made (the session's time)."""
        return (self.clock_ns() - self._t0_ns) // 1000

    def attach(self, session) -> None:
        pass  # the loop polls the session itself

    def every(self, period_us: int, fn: Callable[[int], object]) -> None:
        """Run ``fn(now_us)`` every ``period_us`` of loop time, after the polls."""
        self._tasks.append([int(period_us), 0, fn])

    def run(self, session, *, limit_s: float | None = None,
            service: Callable[[int], None] | None = None,
            wake_fds: tuple[int, ...] = ()) -> None:
        """Poll ``session`` until it is done; ``service(now_us)`` runs after every poll.

        With ``wake_fds`` the loop sleeps until one of them is readable (a state arrived, a
        key) or :data:`WAKE_PERIOD_S` has passed; without, it polls every ``poll_period_s``.
        """
        limit_us = None if limit_s is None else round(limit_s * 1e6)
        fds = list(wake_fds)
        self._interrupts = 0
        previous = self._take_sigint()
        self.gc.start()
        handled = 0
        report_due = REPORT_PERIOD_US
        timer = session.timer
        try:
            while not session.done:
                now_us = self.now_us()
                if self._interrupts > handled:
                    handled = self._interrupts
                    self._interrupted(session, now_us, handled)
                session.poll(now_us)
                if session.done:
                    break
                for task in self._tasks:
                    if now_us >= task[1]:
                        task[1] = now_us + task[0]
                        task[2](now_us)
                if service is not None:
                    service(now_us)
                if limit_us is not None and now_us >= limit_us:
                    session.stop("time limit")
                self.gc.step(now_us)
                if timer is not None and now_us >= report_due:
                    report_due = now_us + REPORT_PERIOD_US
                    timer.gc_max_ms, timer.gc_collections = self.gc.max_ms, self.gc.collections
                    session.publish(LoopReport(now_us, timer.summary(last=REPORT_ANSWERS)))
                if fds:
                    select.select(fds, (), (), WAKE_PERIOD_S)
                else:
                    self._sleep(self.poll_period_s)
        finally:
            self.gc.stop()
            if timer is not None:
                timer.gc_max_ms, timer.gc_collections = self.gc.max_ms, self.gc.collections
            if previous is not None:
                signal.signal(signal.SIGINT, previous)

    # ------------------------------------------------------------------ SIGINT

    def _take_sigint(self):
        if not self.handle_sigint or threading.current_thread() is not threading.main_thread():
            return None

        def on_sigint(_signum, _frame):
            self._interrupts += 1

        return signal.signal(signal.SIGINT, on_sigint)

    def _interrupted(self, session, now_us: int, count: int) -> None:
        if count == 1 and session.link.peer_seen:
            session.note("Ctrl+C: landing (Ctrl+C again: kill the motors and stop now)",
                         now_us, severity=4, source="key")
            session.press("esc", now_us)
        else:
            session.quit_now(now_us, "Ctrl+C")
