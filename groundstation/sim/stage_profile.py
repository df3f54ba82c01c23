"""Where a lockstep flight's wall time goes, by stage of the stack, per 10 ms control cycle.

A flight is run once under :mod:`cProfile`; every function's own time (``tottime``) is charged
to the stage its source file belongs to (:data:`STAGES`, by path).  Time spent in a built-in or
an extension (a numpy ufunc, ``heapq``, a numba kernel) has no file of ours, so it is charged to
the stage of the function that called it, call site by call site (the profile records the time
of each caller separately).  The shares are then scaled to the flight's unprofiled CPU time per
cycle, so the table adds up to what a cycle really costs; the profiler's own overhead, which
falls on Python calls more than on compiled work, makes the split approximate.

Besides the table: events the kernel dispatched per cycle, Python function calls per cycle and
per event, and object constructions per cycle (the calls of ``__init__``/``__new__`` and of the
numpy array constructors and copies: the allocation churn a cycle causes).
"""

from __future__ import annotations

import cProfile
import pstats
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass

#: (path fragment, stage), first match wins; a path matching none is "other".
STAGES: tuple[tuple[str, str], ...] = (
    ("firmware_sim/plant/", "plant"),
    ("firmware_sim/sensors/", "sensors"),
    ("firmware_sim/estimation/", "drone estimator"),
    ("filterpy/", "drone estimator"),
    ("firmware_sim/mcu/estimator_source", "drone estimator"),
    ("firmware_sim/mcu/ground", "ground MCU"),
    ("firmware_sim/mcu/stage_machine", "ground MCU"),
    ("firmware_sim/mcu/ack_slot", "ground MCU"),
    ("firmware_sim/mcu/", "drone MCU"),
    ("firmware_sim/radio/", "radio"),
    ("protocol/nrf24", "radio"),
    ("firmware_sim/serial_line", "serial line"),
    ("firmware_sim/scheduler", "kernel"),
    ("groundstation/sim/ideal_link", "ideal link"),
    ("protocol/state_packets", "codecs"),
    ("protocol/pwm", "codecs"),
    ("protocol/serial_frame", "codecs"),
    ("protocol/serial_messages", "codecs"),
    ("protocol/wire_format", "codecs"),
    ("/cobs/", "codecs"),
    ("groundstation/links/", "laptop link"),
    ("groundstation/control/", "control"),
    ("protocol/mixer", "control"),
    ("protocol/frames", "control"),
    ("groundstation/autopilot", "control"),
    ("groundstation/session", "session"),
    ("groundstation/events", "session"),
    ("groundstation/sim/embedded_link", "session"),
    ("groundstation/sim/metrics", "metrics (harness)"),
    ("groundstation/sim/runner", "metrics (harness)"),
)

#: Built-ins and extension functions counted as object constructions.
_ALLOCATORS = ("<built-in method numpy.array>", "<built-in method numpy.zeros>",
               "<built-in method numpy.empty>", "<method 'copy' of 'numpy.ndarray' objects>",
               "<method 'tolist' of 'numpy.ndarray' objects>")


def stage_of(path: str) -> str | None:
    """The stage a source file belongs to; None for a built-in (no file)."""
    if path == "~" or path.startswith("<"):
        return None
    path = path.replace("\\", "/")
    for fragment, stage in STAGES:
        if fragment in path:
            return stage
    return "other"


@dataclass
class StageProfile:
    """One profiled flight, per control cycle.

    Attributes
    ----------
    cycles : int
    wall_us_per_cycle : float
        The unprofiled flight's CPU time per cycle (its process's; single-threaded, so its
        wall time on an idle core).
    stage_us : dict of str to float
        Each stage's share of ``wall_us_per_cycle``, µs.
    events_per_cycle, calls_per_cycle, calls_per_event, allocations_per_cycle : float
    """

    cycles: int
    wall_us_per_cycle: float
    stage_us: dict[str, float]
    events_per_cycle: float
    calls_per_cycle: float
    calls_per_event: float
    allocations_per_cycle: float

    def table(self) -> str:
        """The stages, costliest first, as aligned text."""
        rows = sorted(self.stage_us.items(), key=lambda kv: -kv[1])
        width = max(len(name) for name, _ in rows)
        lines = [f"{'stage':<{width}}  us/cycle  share"]
        for name, us in rows:
            lines.append(f"{name:<{width}}  {us:8.1f}  {100 * us / self.wall_us_per_cycle:4.0f} %")
        lines.append(f"{'total':<{width}}  {self.wall_us_per_cycle:8.1f}")
        lines.append(f"events/cycle {self.events_per_cycle:.1f}, Python calls/cycle "
                     f"{self.calls_per_cycle:.0f} ({self.calls_per_event:.0f}/event), "
                     f"constructions/cycle {self.allocations_per_cycle:.0f}")
        return "\n".join(lines)


def _charge(stats: pstats.Stats) -> tuple[dict[str, float], int, int]:
    """Own time per stage (s), total primitive calls, constructions."""
    per_stage: dict[str, float] = defaultdict(float)
    calls = allocations = 0
    for func, (_cc, nc, tt, _ct, callers) in stats.stats.items():
        path, _line, name = func
        calls += nc
        if name in ("__init__", "__new__") or name in _ALLOCATORS:
            allocations += nc
        stage = stage_of(path)
        if stage is not None:
            per_stage[stage] += tt
            continue
        charged = 0.0
        for caller, (_c, _n, caller_tt, _ct2) in callers.items():
            caller_stage = stage_of(caller[0]) or "other"
            per_stage[caller_stage] += caller_tt
            charged += caller_tt
        if tt > charged:
            per_stage["other"] += tt - charged
    return per_stage, calls, allocations


def profile_flight(make_run: Callable[[], object], run: Callable[[object], None], *,
                   cycles: Callable[[object], int], events: Callable[[object], int],
                   plain_runs: int = 3) -> StageProfile:
    """Profile one flight and time identical ones without the profiler (the least CPU time of
    ``plain_runs``: on a shared machine the process's CPU time is steadier than the wall
    clock, and the least is the one others disturbed least).

    Parameters
    ----------
    make_run : callable
        Builds a fresh flight (not timed).
    run : callable
        ``run(flight)`` flies it.
    cycles, events : callable
        Control cycles flown and kernel events dispatched by a flown flight.
    """
    wall_s = float("inf")
    for _ in range(plain_runs):
        plain = make_run()
        t0 = time.process_time()
        run(plain)
        wall_s = min(wall_s, time.process_time() - t0)
    profiled = make_run()
    profiler = cProfile.Profile()
    profiler.enable()
    run(profiled)
    profiler.disable()
    stats = pstats.Stats(profiler)
    per_stage, calls, allocations = _charge(stats)
    n = max(1, cycles(plain))
    total = sum(per_stage.values()) or 1.0
    wall_us = 1e6 * wall_s / n
    n_events = events(plain)
    return StageProfile(
        cycles=n, wall_us_per_cycle=wall_us,
        stage_us={k: wall_us * v / total for k, v in per_stage.items()},
        events_per_cycle=n_events / n, calls_per_cycle=calls / n,
        calls_per_event=calls / max(1, n_events), allocations_per_cycle=allocations / n)
