"""``quadgs sim step --rig AXIS``: a step on the tuning rig, beside the linear model's.

On the rig (KTH thesis Fig. 26-27) one axis is free.  A roll, pitch or height rig takes a
position step (y, x or a climb): the position cannot follow, so the LQR's answer settles at the
attitude (or height) where its gains balance; a yaw rig takes a heading step.  The same step is
run through the linear model the LQR was designed on, restricted to the same free states
(discrete, at the loop rate, with the design's motor lag), so the figures show how far the
nonlinear vehicle with its real motors is from the design.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from firmware_sim.plant.rig import RIG_FREE_STATES
from protocol.errors import ConfigError
from protocol.preset import VehicleParams
from protocol.state_vector import N_STATES, STATE_NAMES, YAW, X, Y, Z

from ..control.discretise import zoh
from ..control.lqr import design_for_controller
from ..control.reference import FlatPoint
from .runner import ScenarioRun, SimOptions
from .scenarios import HOME_NED_M, STEP_AT_S, Scenario

#: Where each rig's step goes: the position state stepped (None: a heading step) and its
#: default size (m, or rad for yaw).  A climb is a negative z step.
RIG_STEPS = {"roll": (Y, 0.5), "pitch": (X, 0.5), "yaw": (None, math.radians(30.0)),
             "z": (Z, -0.5)}
RIG_DURATION_S = 6.0


@dataclass(frozen=True)
class RigStep:
    """Hold ``start``, then at ``t_step_s`` step one position axis by ``delta`` (m) or the
    heading by ``yaw_step_rad``."""

    start_ned_m: np.ndarray
    delta_ned_m: np.ndarray
    yaw_step_rad: float
    t_step_s: float

    def sample(self, t_s: float) -> FlatPoint:
        zero = np.zeros(3)
        if t_s < self.t_step_s:
            return FlatPoint(np.asarray(self.start_ned_m, float), zero, zero, 0.0)
        return FlatPoint(np.asarray(self.start_ned_m, float) + self.delta_ned_m, zero, zero,
                         self.yaw_step_rad)


def rig_step(axis: str, step: float | None = None) -> tuple[RigStep, np.ndarray]:
    """The rig's step trajectory and the 12-state reference after the step."""
    if axis not in RIG_STEPS:
        raise ConfigError(f"unknown rig axis {axis!r} (choose from {', '.join(RIG_STEPS)})",
                          key="--rig")
    pos_state, default = RIG_STEPS[axis]
    size = default if step is None else math.copysign(step, default)
    delta = np.zeros(3)
    ref = np.zeros(N_STATES)
    ref[X:Z + 1] = HOME_NED_M
    yaw_step = 0.0
    if pos_state is None:
        yaw_step = size
        ref[YAW] = size
    else:
        delta[pos_state - X] = size
        ref[pos_state] += size
    return RigStep(HOME_NED_M.copy(), delta, yaw_step, STEP_AT_S), ref


def linear_rig_response(params: VehicleParams, axis: str, ref_after: np.ndarray,
                        times_s: np.ndarray, controller: str = "lqr") -> np.ndarray:
    """The free angle (or height) of the linear closed loop, sampled at ``times_s``.

    The design's discrete gain on its continuous model discretised at the loop rate, with the
    states the rig holds kept at their start; position errors clipped as the controller clips
    them.  Integral action is left out (the ``lqr-i`` gain's integrator columns are not run):
    compare against ``lqr`` or ``lqr-c``.
    """
    design = design_for_controller(params, controller)
    model = design.model
    dt_s = params.rates.control_period_us / 1e6
    ad, bd = zoh(model.A, model.B, dt_s)
    n = model.n_states
    free = np.zeros(n, dtype=bool)
    free[list(RIG_FREE_STATES[axis])] = True
    free[N_STATES:] = True                     # the motors move on any rig
    k = design.K[:, :n]
    d = np.zeros(n)
    d[X:Z + 1] = HOME_NED_M
    ref0 = d[:N_STATES].copy()
    out_state = RIG_FREE_STATES[axis][0]
    out = np.empty(len(times_s))
    t_k, j = 0.0, 0
    while j < len(times_s):
        while j < len(times_s) and times_s[j] <= t_k + 1e-9:
            out[j] = d[out_state]
            j += 1
        ref = ref_after if t_k >= STEP_AT_S else ref0
        e = d.copy()
        e[:N_STATES] -= ref
        e[X:Z + 1] = np.clip(e[X:Z + 1], -0.6, 0.6)
        du = -k @ e
        nxt = ad @ e + bd @ du
        nxt[:N_STATES] += ref
        d = np.where(free, nxt, d)
        t_k += dt_s
    return out


def run_rig_step(params: VehicleParams, axis: str, options: SimOptions, *,
                 step: float | None = None, duration_s: float = RIG_DURATION_S) -> dict:
    """Fly the rig step (``step`` 0: hold still) on the whole stack of ``options`` and run the
    linear model beside it.

    Besides the step figures: the RMS of the free axis's rate (true, and as the controller saw
    it: through the drone's Butterworth filter when it runs an estimator) from the step on
    (deg/s; m/s on the height rig), and
    the largest excursion of the free state from its reference, for the spike studies.
    """
    traj, ref_after = rig_step(axis, step)
    state0 = np.zeros(N_STATES)
    state0[X:Z + 1] = HOME_NED_M
    scenario = Scenario("rig-step", state0, traj, duration_s, STEP_AT_S, HOME_NED_M + 0.0)
    run = ScenarioRun(params, scenario, dataclasses.replace(options, rig=axis))
    out_state, rate_state = RIG_FREE_STATES[axis][0], _rate_state(axis)
    times, values, rates, seen = [], [], [], []

    def sample(now_us: int) -> None:
        times.append(now_us / 1e6)
        values.append(float(run.plant.x[out_state]))
        rates.append(float(run.plant.x[rate_state]))
        view = run.session.autopilot.last_state
        seen.append(float(view[rate_state]) if view is not None else 0.0)

    run.flight.clock.scheduler.every(params.rates.control_period_us, sample, priority=21,
                                     name="rig")
    wall0 = time.perf_counter()
    run.run()
    wall_s = time.perf_counter() - wall0
    t = np.asarray(times)
    sim = np.asarray(values)
    lin = linear_rig_response(params, axis, ref_after, t, options.controller)
    start = float(state0[out_state])
    after = t >= STEP_AT_S
    ref_free = np.where(after, ref_after[out_state], start)
    return {"preset": params.name, "setup": params.power.name if params.power else None,
            "scenario": "rig-step", "rig": axis, "controller": options.controller,
            "link": options.link, "estimator": options.estimator,
            "rate_cutoff_hz": options.rate_cutoff() if options.estimator != "truth" else None,
            "spikes": options.spikes, "spike_count": _spike_count(run),
            "state": STATE_NAMES[out_state],
            "nonlinear": step_figures(t, sim, start), "linear": step_figures(t, lin, start),
            "max_abs_difference": float(np.max(np.abs(sim - lin))),
            "rms_difference": float(np.sqrt(np.mean((sim - lin) ** 2))),
            "rate": {"state": STATE_NAMES[rate_state], "unit": _rate_unit(axis),
                     "rms_true": _rms(np.asarray(rates)[after], axis),
                     "rms_seen": _rms(np.asarray(seen)[after], axis)},
            "max_excursion": float(np.max(np.abs(sim - ref_free))),
            "locked_held": bool(np.allclose(run.plant.x[_locked(axis)], state0[_locked(axis)])),
            "sim_rtf": duration_s / wall_s if wall_s > 0 else float("inf"),
            "series": {"t_s": t.tolist(), "nonlinear": sim.tolist(), "linear": lin.tolist()}}


def _rate_state(axis: str) -> int:
    return RIG_FREE_STATES[axis][1]


def _spike_count(run: ScenarioRun) -> int:
    spikes = run.plant.spikes
    return 0 if spikes is None else spikes.count


def _rate_unit(axis: str) -> str:
    return "m/s" if axis == "z" else "deg/s"


def _rms(values: np.ndarray, axis: str) -> float:
    """RMS of a rate, deg/s (m/s for the height rig's w)."""
    rms = float(np.sqrt(np.mean(values ** 2))) if values.size else 0.0
    return rms if axis == "z" else math.degrees(rms)


def _locked(axis: str) -> list[int]:
    return [i for i in range(N_STATES) if i not in RIG_FREE_STATES[axis]]


def step_figures(t_s: np.ndarray, y: np.ndarray, start: float) -> dict:
    """Final value (mean of the last second), peak overshoot (% of the change) and the
    10-90 % rise time of a step response starting at ``start``."""
    final = float(np.mean(y[t_s >= t_s[-1] - 1.0]))
    change = final - start
    after = t_s >= STEP_AT_S
    ya, ta = y[after], t_s[after]
    if abs(change) < 1e-12:
        return {"final": final, "overshoot_pct": 0.0, "rise_time_s": None}
    frac = (ya - start) / change
    peak = float(frac.max())
    t10 = ta[np.argmax(frac >= 0.1)] if np.any(frac >= 0.1) else None
    t90 = ta[np.argmax(frac >= 0.9)] if np.any(frac >= 0.9) else None
    rise = float(t90 - t10) if t10 is not None and t90 is not None else None
    return {"final": final, "overshoot_pct": max(0.0, (peak - 1.0) * 100.0),
            "rise_time_s": rise}
