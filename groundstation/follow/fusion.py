"""What the car-state filters share: 100 Hz inputs, a short step history, fixes applied late.

Both filters (:mod:`.complementary`, :mod:`.ekf`) dead-reckon the car from its chassis yaw rate
and wheel speed and correct it with the VBOX's 10 Hz fixes.  This base class owns the timing, so
the filters are only their state, their propagation and their correction:

- **Inputs.**  ``ChassisMotion`` (yaw rate) and ``WheelSpeeds`` (speed) arrive at 100 Hz, not
  necessarily at the same instant.  The latest value of each is held.  A propagation step is
  taken to an input's time once something later arrives (then every input of that instant is
  in), integrating by the trapezoid between the previous step's inputs and these.
- **History.**  The steps of the last ``history_s`` are kept with their inputs and states.
- **Latency.**  A fix arrives ``gnss_latency_s`` after the instant it describes.  The base class
  inserts a step at that instant (inputs interpolated), lets the filter correct the state there,
  and re-propagates every later step from the stored inputs, so the correction lands where the
  car was when the fix was taken, not where it is when the fix arrives.
- **Estimates** at any time are the last step at or before it, propagated with the inputs known
  (held beyond the newest); asking never changes the filter.

Times are integer µs on the measurements' clock; no clock is read here.  Measurements older
than the newest input (a reordered stream) are counted and dropped, as are fixes older than the
history, fixes the VBOX marks unusable and fixes far from the estimate (a gate; a run of them
restarts the filter, which is then what was wrong).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from typing import Any

from protocol.errors import ConfigError

from .geodesy import GeodeticOrigin, NedToGeodetic
from .measurements import CarEstimate, CarMeasurement, ChassisMotion, GnssFix, WheelSpeeds

TWO_PI = 2.0 * math.pi


def wrap_pi(angle_rad: float) -> float:
    """The angle in [-pi, pi)."""
    return (angle_rad + math.pi) % TWO_PI - math.pi


def dead_reckon(north_m: float, east_m: float, heading_rad: float, yaw_rate_rad_s: float,
                speed0_m_s: float, speed1_m_s: float,
                dt_s: float) -> tuple[float, float, float]:
    """One trapezoid step of the thesis's eq. 4.7, 4.10-4.11: heading from the yaw rate, then
    position from speed along the headings at both ends of the step.

    ``yaw_rate_rad_s`` is the step's mean, bias already removed; the speeds are those at the
    step's start and end (scale already applied).  Returns (north, east, heading) at the end.
    """
    heading1 = heading_rad + yaw_rate_rad_s * dt_s
    half = 0.5 * dt_s
    north1 = north_m + half * (speed0_m_s * math.cos(heading_rad)
                               + speed1_m_s * math.cos(heading1))
    east1 = east_m + half * (speed0_m_s * math.sin(heading_rad) + speed1_m_s * math.sin(heading1))
    return north1, east1, heading1


@dataclass(frozen=True)
class GnssObservation:
    """A usable fix in the filter's local frame, at the instant it describes.

    Attributes
    ----------
    t_us : int
        The instant (arrival minus latency).
    north_m, east_m : float
    speed_m_s : float or None
        Ground speed (None when the fix has none).
    heading_rad : float or None
        Course over ground; None when absent or when the car is too slow for it to mean much.
    yaw_rate_rad_s, wheel_speed_m_s : float
        The chassis inputs at that instant, as measured (interpolated between samples).
    """

    t_us: int
    north_m: float
    east_m: float
    speed_m_s: float | None
    heading_rad: float | None
    yaw_rate_rad_s: float
    wheel_speed_m_s: float


@dataclass
class FusionStep:
    """One point of the history: the inputs as measured at ``t_us`` and the state there."""

    t_us: int
    yaw_rate_rad_s: float       # as measured, bias included
    speed_m_s: float            # wheel speed as measured, scale error included
    state: Any = None           # the filter's state at t_us; None before the first fix


class DelayedFixFilter:
    """Base of the car-state filters (see the module docstring); subclasses give the state.

    Parameters
    ----------
    gnss_latency_s : float
        From the instant a fix describes to its arrival (the VBOX's fixed latency plus the bus).
    origin : GeodeticOrigin, optional
        The local frame's origin; by default the first usable fix.  Give the drone's origin to
        get car and drone in one frame.
    history_s : float, optional
        How much history to keep; at least the latency plus a fix period (default: the larger of
        0.5 s and three latencies).
    min_heading_speed_m_s : float
        Below this GNSS speed the fix's course is ignored (it is mostly noise).
    standstill_speed_m_s : float
        Wheel speeds at or below this at both ends of a step mean the car stands still: its
        heading is held and the yaw-rate sensor's output is its bias.
    gate_m : float
        A fix farther than this from the estimate is rejected (a multipath jump, a corrupt
        frame that decoded); the VBOX's own errors are a few metres at worst.
    reset_after_rejects : int
        So many rejections in a row restart the filter from the next fix.

    Attributes
    ----------
    origin : GeodeticOrigin or None
    stats : dict
        Counters: ``chassis``, ``wheels``, ``fixes``, ``fixes_unusable``, ``fixes_too_old``,
        ``fixes_rejected``, ``resets``, ``out_of_order``, ``inputs_invalid`` (NaN or infinite
        values).
    """

    def __init__(self, *, gnss_latency_s: float, origin: GeodeticOrigin | None = None,
                 history_s: float | None = None, min_heading_speed_m_s: float = 2.0,
                 standstill_speed_m_s: float = 0.05, gate_m: float = 25.0,
                 reset_after_rejects: int = 20):
        if not (math.isfinite(gnss_latency_s) and gnss_latency_s >= 0.0):
            raise ConfigError(f"gnss_latency_s must be >= 0, got {gnss_latency_s!r}")
        self.latency_us = round(gnss_latency_s * 1e6)
        history_s = max(0.5, 3.0 * gnss_latency_s) if history_s is None else history_s
        self._history_us = max(round(history_s * 1e6), self.latency_us + 200_000)
        self.min_heading_speed_m_s = min_heading_speed_m_s
        self.standstill_speed_m_s = standstill_speed_m_s
        self.gate_m, self.reset_after_rejects = gate_m, reset_after_rejects
        self._rejects = 0
        self.origin = origin
        self._to_geodetic = NedToGeodetic(origin) if origin is not None else None
        self._steps: list[FusionStep] = []
        self._pending_us: int | None = None       # newest input time not yet stepped to
        self._yaw_rate: float | None = None
        self._speed: float | None = None
        self._initialised = False
        self.stats = {"chassis": 0, "wheels": 0, "fixes": 0, "fixes_unusable": 0,
                      "fixes_too_old": 0, "fixes_rejected": 0, "resets": 0, "out_of_order": 0,
                      "inputs_invalid": 0}

    # -- what a filter provides ------------------------------------------------------------

    def _initial_state(self, obs: GnssObservation) -> Any:
        raise NotImplementedError

    def _propagate(self, state: Any, step0: FusionStep, step1: FusionStep, dt_s: float) -> Any:
        """The state ``dt_s`` after ``state``, with the inputs of the steps at both ends."""
        raise NotImplementedError

    def _correct(self, state: Any, obs: GnssObservation) -> Any:
        raise NotImplementedError

    def _local(self, state: Any, yaw_rate_rad_s: float,
               speed_m_s: float) -> tuple[float, float, float, float, float, float]:
        """(north, east, heading, speed, yaw rate, yaw-rate bias) of ``state`` with the given
        measured inputs."""
        raise NotImplementedError

    # -- measurements -----------------------------------------------------------------------

    def update(self, measurement: CarMeasurement) -> None:
        """Take one measurement (in time order; see the module docstring)."""
        if isinstance(measurement, ChassisMotion):
            self.stats["chassis"] += 1
            self._on_input(measurement.t_us, yaw_rate=measurement.yaw_rate_rad_s)
        elif isinstance(measurement, WheelSpeeds):
            self.stats["wheels"] += 1
            self._on_input(measurement.t_us, speed=measurement.speed_m_s)
        elif isinstance(measurement, GnssFix):
            self.stats["fixes"] += 1
            self._on_fix(measurement)
        else:
            raise TypeError(f"not a car measurement: {type(measurement).__name__}")

    def _newest_us(self) -> int | None:
        if self._pending_us is not None:
            return self._pending_us
        return self._steps[-1].t_us if self._steps else None

    def _on_input(self, t_us: int, *, yaw_rate: float | None = None,
                  speed: float | None = None) -> None:
        value = yaw_rate if yaw_rate is not None else speed
        if not math.isfinite(value):
            self.stats["inputs_invalid"] += 1
            return
        newest = self._newest_us()
        if newest is not None and (t_us < newest
                                   or (t_us == newest and self._pending_us is None)):
            self.stats["out_of_order"] += 1
            return
        if self._pending_us is not None and t_us > self._pending_us:
            self._commit()
        if yaw_rate is not None:
            self._yaw_rate = yaw_rate
        else:
            self._speed = speed
        self._pending_us = t_us

    def _held(self) -> FusionStep:
        return FusionStep(self._pending_us if self._pending_us is not None else 0,
                     0.0 if self._yaw_rate is None else self._yaw_rate,
                     0.0 if self._speed is None else self._speed)

    def _commit(self) -> None:
        step = self._held()
        self._pending_us = None
        if self._steps and self._steps[-1].state is not None:
            last = self._steps[-1]
            step.state = self._propagate(last.state, last, step, (step.t_us - last.t_us) * 1e-6)
        self._steps.append(step)
        cut = bisect_right(self._steps, step.t_us - self._history_us, key=lambda s: s.t_us)
        if cut > 0:
            del self._steps[:min(cut, len(self._steps) - 1)]

    # -- fixes ------------------------------------------------------------------------------

    def _observation(self, fix: GnssFix, step: FusionStep) -> GnssObservation:
        alt = fix.alt_m if fix.alt_m is not None and math.isfinite(fix.alt_m) else None
        north, east, _ = self.origin.to_ned(fix.lat_deg, fix.lon_deg,
                                            self.origin.alt_m if alt is None else alt)
        speed = fix.speed_m_s if fix.speed_m_s is not None and math.isfinite(
            fix.speed_m_s) else None
        heading = fix.heading_rad
        if (heading is None or not math.isfinite(heading) or speed is None
                or speed < self.min_heading_speed_m_s):
            heading = None
        return GnssObservation(step.t_us, north, east, speed, heading, step.yaw_rate_rad_s,
                               step.speed_m_s)

    def _on_fix(self, fix: GnssFix) -> None:
        if not (fix.usable and math.isfinite(fix.lat_deg) and math.isfinite(fix.lon_deg)
                and abs(fix.lat_deg) <= 90.0 and abs(fix.lon_deg) <= 180.0):
            self.stats["fixes_unusable"] += 1
            return
        if self._pending_us is not None and fix.t_us >= self._pending_us:
            self._commit()
        if self.origin is None:
            alt = fix.alt_m if fix.alt_m is not None and math.isfinite(fix.alt_m) else 0.0
            self.origin = GeodeticOrigin(fix.lat_deg, fix.lon_deg, alt)
            self._to_geodetic = NedToGeodetic(self.origin)
        index = self._step_at(fix.t_us - self.latency_us)
        step = self._steps[index] if index is not None else None
        if step is None or (step.state is None and self._initialised):
            self.stats["fixes_too_old"] += 1
            return
        obs = self._observation(fix, step)
        if step.state is None:
            step.state = self._initial_state(obs)
            self._initialised = True
        elif self._outlier(step, obs):
            return
        else:
            step.state = self._correct(step.state, obs)
        for i in range(index + 1, len(self._steps)):
            prev, cur = self._steps[i - 1], self._steps[i]
            cur.state = self._propagate(prev.state, prev, cur, (cur.t_us - prev.t_us) * 1e-6)

    def _outlier(self, step: FusionStep, obs: GnssObservation) -> bool:
        """Whether the fix is too far from the estimate to take (counted); after
        ``reset_after_rejects`` in a row the estimate is the one that is wrong, and the fix
        restarts the filter instead."""
        north, east, *_ = self._local(step.state, step.yaw_rate_rad_s, step.speed_m_s)
        if math.hypot(obs.north_m - north, obs.east_m - east) <= self.gate_m:
            self._rejects = 0
            return False
        self._rejects += 1
        if self._rejects < self.reset_after_rejects:
            self.stats["fixes_rejected"] += 1
            return True
        self._rejects = 0
        self.stats["resets"] += 1
        step.state = self._initial_state(obs)
        return False                              # re-propagate from the restart

    def _inputs_at(self, t_us: int, i: int) -> FusionStep:
        """The inputs at ``t_us``, after step ``i`` (or before every step, ``i`` = -1)."""
        steps = self._steps
        if i < 0:
            first = steps[0] if steps else self._held()
            return FusionStep(t_us, first.yaw_rate_rad_s, first.speed_m_s)
        a = steps[i]
        b = steps[i + 1] if i + 1 < len(steps) else (
            self._held() if self._pending_us is not None else None)
        if b is None or t_us >= b.t_us:
            b = b or a
            return FusionStep(t_us, b.yaw_rate_rad_s, b.speed_m_s)
        w = (t_us - a.t_us) / (b.t_us - a.t_us)
        return FusionStep(t_us, a.yaw_rate_rad_s + w * (b.yaw_rate_rad_s - a.yaw_rate_rad_s),
                          a.speed_m_s + w * (b.speed_m_s - a.speed_m_s))

    def _step_at(self, t_us: int) -> int | None:
        """The index of the step at ``t_us``, inserted if needed; None when older than the
        history (and the filter has started)."""
        steps = self._steps
        i = bisect_right(steps, t_us, key=lambda s: s.t_us) - 1
        if i >= 0 and steps[i].t_us == t_us:
            return i
        if i < 0 and self._initialised:
            return None
        step = self._inputs_at(t_us, i)
        if i >= 0 and steps[i].state is not None:
            step.state = self._propagate(steps[i].state, steps[i], step,
                                         (t_us - steps[i].t_us) * 1e-6)
        steps.insert(i + 1, step)
        return i + 1

    # -- estimates --------------------------------------------------------------------------

    def estimate(self, t_us: int) -> CarEstimate | None:
        """The car at ``t_us`` (None before the first usable fix, or before the history)."""
        steps = self._steps
        i = bisect_right(steps, t_us, key=lambda s: s.t_us) - 1
        if i < 0 or steps[i].state is None:
            return None
        base = steps[i]
        state = base.state
        if base.t_us < t_us:
            if (i + 1 == len(steps) and self._pending_us is not None
                    and self._pending_us < t_us):
                pending = self._held()
                state = self._propagate(state, base, pending,
                                        (pending.t_us - base.t_us) * 1e-6)
                base = pending
            end = self._inputs_at(t_us, i) if base is steps[i] else FusionStep(
                t_us, base.yaw_rate_rad_s, base.speed_m_s)
            state = self._propagate(state, base, end, (t_us - base.t_us) * 1e-6)
            base = end
        north, east, heading, speed, yaw_rate, bias = self._local(
            state, base.yaw_rate_rad_s, base.speed_m_s)
        lat, lon = self._to_geodetic(north, east)
        return CarEstimate(t_us, north, east, lat, lon, heading % TWO_PI, speed, yaw_rate, bias)
