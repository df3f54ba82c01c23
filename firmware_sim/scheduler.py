"""The simulation kernel: one integer-microsecond clock and the tasks that run on it.

Everything airborne (plant, sensors, MCU loops, radio) runs on a :class:`Scheduler`.  It is a
discrete-event kernel: periodic tasks, one-shot timers and *processes* (generators that ``yield``
how many microseconds they block, the way ``RF24::write()`` blocks the Arduino loop) are ordered
by ``(time, priority, insertion order)``, so a run is bit-identical for a seed.

Continuous parts (the rigid body) are *worlds*: before any event at time ``t`` runs, every world
is advanced to ``t`` in its own fixed steps.  That is lockstep with a 1 kHz plant, without paying
a Python call per plant step.  An event scheduled with ``world=False`` (the radio, the serial line,
the ground MCU, the ground station: code that never looks at a world) skips that advance; code
that touches a world from such an event calls :meth:`Scheduler.sync_worlds` first.  A world
advanced later in one call integrates the very steps it would have integrated in several (its
state changes only on its step grid), so this changes the cost of a run, never its result.

The same kernel runs in lockstep (as fast as the CPU allows) or paced to the wall clock
(:class:`WallPacer`); components never read a clock themselves, they are handed ``now_us``.
"""

from __future__ import annotations

import heapq
import itertools
import time
from bisect import bisect_left
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Protocol

US_PER_S = 1_000_000
#: In real time, an event more than this behind the wall clock counts as late, µs.
LATE_THRESHOLD_US = 1_000
#: Upper edges of the lateness histogram's bins, µs (a bin holds lateness above the previous
#: edge up to its own; one more bin holds the rest).  The first bin is the events on time.
LATE_BIN_EDGES_US = (LATE_THRESHOLD_US, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000)
#: The bins' names, in ms: "<=1", "1-2", ..., "50-100", ">100".
LATE_BIN_LABELS_MS = (f"<={LATE_BIN_EDGES_US[0] // 1000}",
                      *(f"{lo // 1000}-{hi // 1000}" for lo, hi in pairwise(LATE_BIN_EDGES_US)),
                      f">{LATE_BIN_EDGES_US[-1] // 1000}")


def s_to_us(t_s: float) -> int:
    """Seconds to integer microseconds, rounded to nearest."""
    return int(round(t_s * US_PER_S))


class SimClock:
    """The simulated clock: integer microseconds, advanced only by its scheduler."""

    __slots__ = ("_now_us",)

    def __init__(self, start_us: int = 0):
        self._now_us = int(start_us)

    def now_us(self) -> int:
        return self._now_us

    def now_s(self) -> float:
        return self._now_us / US_PER_S


class World(Protocol):
    """A continuous-time part advanced in its own fixed steps (the plant)."""

    def advance_to(self, t_us: int) -> None: ...


class Signal:
    """Something a process can wait for: ``yield signal`` resumes it at the next ``fire()``."""

    __slots__ = ("_sched", "_waiters", "name")

    def __init__(self, scheduler: Scheduler, name: str = ""):
        self._sched = scheduler
        self._waiters: list[Process] = []
        self.name = name

    def fire(self) -> None:
        waiters = self._waiters
        if not waiters:
            return                      # most fires wake nobody: no new list for them
        self._waiters = []
        sched = self._sched
        for proc in waiters:
            sched._resume_soon(proc)


@dataclass(eq=False, slots=True)
class Handle:
    """A scheduled callback; ``cancel()`` stops it (a periodic one stops repeating)."""

    name: str
    cancelled: bool = False
    #: the worlds are advanced to the event's time before it runs (False: see the module docs)
    world: bool = True

    def cancel(self) -> None:
        self.cancelled = True


@dataclass(eq=False, slots=True)
class Task(Handle):
    """A periodic callback ``fn(now_us)``."""

    period_us: int = 0
    fn: Callable[[int], object] | None = None
    priority: int = 0
    runs: int = 0
    late_us_max: int = 0


@dataclass(eq=False, slots=True)
class Process(Handle):
    """A generator that yields microseconds to block for, or a :class:`Signal` to wait on."""

    gen: Generator | None = None
    priority: int = 0
    finished: bool = False
    result: object = None


#: The handle shared by every :meth:`Scheduler.call_at` event (none of them is cancelled).
_UNCANCELLED_NO_WORLD = Handle(name="call_at", world=False)


@dataclass
class _Stats:
    """What a run did: events dispatched and, when paced, how far behind the wall clock.

    ``late_histogram[i]`` counts the paced events whose lateness falls in bin ``i``
    (:data:`LATE_BIN_EDGES_US`, :data:`LATE_BIN_LABELS_MS`); the bins after the first add up to
    ``late_events``.
    """

    events: int = 0
    late_events: int = 0
    late_us_max: int = 0
    #: the simulated time of the latest event (µs): when the run fell furthest behind
    late_max_at_us: int = 0
    late_histogram: list[int] = field(
        default_factory=lambda: [0] * len(LATE_BIN_LABELS_MS))


class Scheduler:
    """Runs tasks, timers and processes on one :class:`SimClock`.

    Parameters
    ----------
    clock : SimClock, optional
        The clock to drive; a new one starting at 0 µs by default.

    Notes
    -----
    Ties at the same microsecond run in ``priority`` order (lower first), then in the order they
    were scheduled.  Use priorities to say "the sensors sample before the MCU loop reads them".
    """

    def __init__(self, clock: SimClock | None = None):
        self.clock = clock if clock is not None else SimClock()
        self._queue: list[tuple[int, int, int, object]] = []
        self._seq = itertools.count(1)      # insertion order, the last tie-break
        self._worlds: list[World] = []
        self._world_us = self.clock._now_us      # the time the worlds have been advanced to
        self._stopped = False
        self.stats = _Stats()

    # -- what runs ------------------------------------------------------------------------
    def now_us(self) -> int:
        return self.clock._now_us

    def add_world(self, world: World) -> None:
        """Advance ``world`` to each event's time before the event runs."""
        self.sync_worlds()
        self._worlds.append(world)

    def sync_worlds(self) -> None:
        """Advance every world to now (an event scheduled with ``world=False`` that reads or
        drives one after all calls this first)."""
        now = self.clock._now_us
        if self._world_us < now:
            for world in self._worlds:
                world.advance_to(now)
            self._world_us = now

    def every(
        self,
        period_us: int,
        fn: Callable[[int], object],
        *,
        phase_us: int = 0,
        priority: int = 0,
        name: str = "",
        world: bool = True,
    ) -> Task:
        """Call ``fn(now_us)`` every ``period_us``, first at ``now + phase_us``."""
        period_us = int(period_us)
        if period_us <= 0:
            raise ValueError(f"task period must be positive, got {period_us} µs")
        task = Task(name=name or getattr(fn, "__name__", "task"), period_us=period_us, fn=fn,
                    priority=priority, world=world)
        self._push(self.now_us() + int(phase_us), priority, task)
        return task

    def at(self, t_us: int, fn: Callable[[int], object], *, priority: int = 0,
           name: str = "", world: bool = True) -> Handle:
        """Call ``fn(now_us)`` once at absolute time ``t_us`` (not before now)."""
        handle = Handle(name=name or getattr(fn, "__name__", "timer"), world=world)
        self._push(max(int(t_us), self.now_us()), priority, (handle, fn))
        return handle

    def call_at(self, t_us: int, fn: Callable[[int], object], *, priority: int = 0) -> None:
        """Call ``fn(now_us)`` once at ``t_us`` (not before now), for code that never cancels
        it and never looks at a world: no handle is made."""
        heapq.heappush(self._queue, (max(t_us, self.clock._now_us), priority, next(self._seq),
                                     (_UNCANCELLED_NO_WORLD, fn)))

    def after(self, delay_us: int, fn: Callable[[int], object], *, priority: int = 0,
              name: str = "", world: bool = True) -> Handle:
        """Call ``fn(now_us)`` once, ``delay_us`` from now."""
        return self.at(self.now_us() + int(delay_us), fn, priority=priority, name=name,
                       world=world)

    def spawn(self, gen: Generator, *, priority: int = 0, name: str = "",
              delay_us: int = 0, world: bool = True) -> Process:
        """Start a process; it first runs ``delay_us`` from now."""
        proc = Process(name=name or getattr(gen, "__name__", "process"), gen=gen,
                       priority=priority, world=world)
        self._push(self.now_us() + int(delay_us), priority, proc)
        return proc

    def signal(self, name: str = "") -> Signal:
        return Signal(self, name)

    def stop(self) -> None:
        """Make the running ``run_until`` return after the current event."""
        self._stopped = True

    # -- running --------------------------------------------------------------------------
    def run_for(self, duration_us: int, pacer: WallPacer | None = None) -> None:
        self.run_until(self.now_us() + int(duration_us), pacer)

    def run_until(self, t_end_us: int, pacer: WallPacer | None = None) -> None:
        """Run every event up to and including ``t_end_us``; leave the clock at ``t_end_us``.

        With a ``pacer`` the run waits for the wall clock before each event (real time);
        without one it runs as fast as the CPU allows (lockstep).
        """
        t_end_us = int(t_end_us)
        self._stopped = False
        if pacer is not None:
            pacer.start(self.clock._now_us)
        self._run_events(t_end_us, pacer)
        clock = self.clock
        if not self._stopped and t_end_us > clock._now_us:
            if pacer is not None:
                pacer.wait_until(t_end_us)
            clock._now_us = t_end_us
        self.sync_worlds()              # whoever looks after the run sees the worlds at now

    def _run_events(self, t_end_us: int, pacer: WallPacer | None) -> None:
        # the per-event path, dispatch inlined: a call per event costs as much as the heap
        queue, clock, worlds = self._queue, self.clock, self._worlds
        heappop, heappush, seq = heapq.heappop, heapq.heappush, self._seq
        events = 0
        try:
            while queue and queue[0][0] <= t_end_us and not self._stopped:
                t_us, _prio, _seq, item = heappop(queue)
                kind = type(item)
                handle = item[0] if kind is tuple else item
                if handle.cancelled:
                    continue
                if pacer is not None:
                    self._pace(pacer, t_us)
                if t_us > clock._now_us:
                    clock._now_us = t_us
                if handle.world and self._world_us < t_us:
                    for world in worlds:
                        world.advance_to(t_us)
                    self._world_us = t_us
                events += 1
                if kind is Process:
                    try:
                        wait = next(item.gen)
                    except StopIteration as stop:
                        item.finished = True
                        item.result = stop.value
                        continue
                    if type(wait) is int and wait >= 0:
                        heappush(queue, (clock._now_us + wait, item.priority, next(seq), item))
                    else:
                        self._block(item, wait)
                elif kind is Task:
                    item.runs += 1
                    item.fn(t_us)
                    if not item.cancelled:
                        heappush(queue, (t_us + item.period_us, item.priority, next(seq), item))
                else:
                    item[1](t_us)
        finally:
            self.stats.events += events   # counted in a local: one attribute write per run

    def pending(self) -> int:
        return len(self._queue)

    # -- internals ------------------------------------------------------------------------
    def _push(self, t_us: int, priority: int, item: object) -> None:
        heapq.heappush(self._queue, (t_us, priority, next(self._seq), item))

    def _resume_soon(self, proc: Process) -> None:
        heapq.heappush(self._queue, (self.clock._now_us, proc.priority, next(self._seq), proc))

    def _pace(self, pacer: WallPacer, t_us: int) -> None:
        stats = self.stats
        late = pacer.wait_until(t_us)
        if late > LATE_THRESHOLD_US:  # below this it is the sleep's own granularity
            stats.late_events += 1
            if late > stats.late_us_max:
                stats.late_us_max = late
                stats.late_max_at_us = t_us
            stats.late_histogram[bisect_left(LATE_BIN_EDGES_US, late)] += 1
        else:
            stats.late_histogram[0] += 1

    def _block(self, proc: Process, wait: object) -> None:
        """What a process yielded, other than a plain non-negative int of µs."""
        if isinstance(wait, Signal):
            wait._waiters.append(proc)
            return
        delay = int(wait)
        if delay < 0:
            raise ValueError(f"process {proc.name!r} yielded a negative delay {delay} µs")
        self._push(self.clock._now_us + delay, proc.priority, proc)


class WallPacer:
    """Paces a :class:`Scheduler` to the wall clock (the real-time run mode).

    Parameters
    ----------
    speed : float
        Simulated seconds per wall second (1.0 is real time).
    sleep : callable, optional
        Injected for tests; ``time.sleep`` by default.
    monotonic_ns : callable, optional
        Injected for tests; ``time.monotonic_ns`` by default.
    """

    def __init__(self, speed: float = 1.0, *, sleep: Callable[[float], None] = time.sleep,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns):
        if speed <= 0:
            raise ValueError("pacer speed must be positive")
        self.speed = float(speed)
        self._sleep = sleep
        self._mono_ns = monotonic_ns
        self._wall0_ns = 0
        self._sim0_us = 0
        self._started = False

    def start(self, sim_now_us: int) -> None:
        if not self._started:
            self._wall0_ns = self._mono_ns()
            self._sim0_us = sim_now_us
            self._started = True

    def wall_elapsed_s(self) -> float:
        return (self._mono_ns() - self._wall0_ns) / 1e9

    def wait_until(self, sim_t_us: int) -> int:
        """Sleep until the wall clock reaches ``sim_t_us``; return how late we are (µs)."""
        target_ns = self._wall0_ns + int((sim_t_us - self._sim0_us) * 1000 / self.speed)
        now_ns = self._mono_ns()
        if target_ns > now_ns:
            self._sleep((target_ns - now_ns) / 1e9)
            return 0
        return (now_ns - target_ns) // 1000
