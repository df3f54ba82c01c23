"""One trial of a mission, from a picklable :class:`TrialSpec` to a dict of plain values.

:func:`run_trial` is what the Monte Carlo runner sends to its executor (a process pool, a Dask
cluster): a top-level function of a frozen spec, deterministic for the spec's seed.  The
trial's :class:`numpy.random.SeedSequence` is spawned into four streams: the vehicle (its
radio, serial line), the sensors watching it, the mission (a target's path, a disturbance) and
nothing else yet; so a trial's result does not depend on which worker ran it or in what order.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from protocol.preset import VehicleParams, load_preset

from .controllers import (
    DisturbanceFeedforward,
    controller_choice,
    install_controller,
    resolve_sensors,
)
from .course import Course
from .mission import MissionOptions, TrialContext, mission_class
from .record import TrialRecorder

STREAM_VEHICLE, STREAM_SENSORS, STREAM_MISSION, STREAM_USER = range(4)
N_STREAMS = 4
#: The flight runs this long past the mission's time limit at most (the referee ends it).
LIMIT_MARGIN_S = 1.0


@dataclass(frozen=True)
class TrialSpec:
    """Everything one trial needs (crosses to a worker process).

    Attributes
    ----------
    mission : str
    course : Course
    options : MissionOptions
    seed : numpy.random.SeedSequence
        This trial's child of the batch seed.
    index : int
    """

    mission: str
    course: Course
    options: MissionOptions
    seed: np.random.SeedSequence
    index: int = 0


@lru_cache(maxsize=8)
def cached_preset(name_or_path: str) -> VehicleParams:
    """A preset loaded once per process."""
    return load_preset(name_or_path)


def run_trial(spec: TrialSpec) -> dict:
    """Fly one trial; its figures (plain JSON values; ``series`` arrays when kept)."""
    wall0 = time.perf_counter()
    opts = spec.options
    params = cached_preset(opts.preset)
    streams = trial_streams(spec.seed)
    ctx = TrialContext(spec.course, params, opts,
                       np.random.default_rng(streams[STREAM_MISSION]), spec.index)
    mission = mission_class(spec.mission)(ctx)
    choice = controller_choice(opts.controller)
    user = None
    if opts.controller_module is not None:
        from .user_controller import load_user_controller

        user = load_user_controller(opts.controller_module)
        sensors = "markers"
    else:
        sensors = resolve_sensors(choice, opts.sensors, params)
    # the simulated vehicle's rig, imported when a trial flies: the rig's measurement feed
    # imports this package's measurement types, so importing the rig at this module's import
    # would make a cycle for whoever imports the feed first
    from ..sim.mission_rig import MissionRig

    rig = MissionRig(params, mission.pilot(), link=opts.link, controller=choice.design,
                     seed=int(streams[STREAM_VEHICLE].generate_state(1)[0]),
                     start_ned_m=spec.course.start_ned_m,
                     sensor=None if sensors == "state" else sensors,
                     sensor_rng=np.random.default_rng(streams[STREAM_SENSORS]),
                     rotate_markers=opts.rotate_markers)
    mission.setup(rig)
    state0 = np.zeros(12)
    state0[9:12] = spec.course.start_ned_m
    if user is not None:
        from .user_controller import install_user_controller

        autopilot = install_user_controller(rig.flight, params, user, mission, rig.feed.inbox)
    else:
        weights = {k: v for k, v in (("q_diag", opts.q_diag), ("r_diag", opts.r_diag),
                                      ("q_int_diag", opts.q_int_diag)) if v is not None}
        autopilot = install_controller(rig.flight, params, sensors,
                                       rig.feed.inbox if rig.feed else None, state0,
                                       opts.predictor, weights,
                                       rotate_markers=opts.rotate_markers)
    if getattr(mission, "rejects_disturbance", False) and user is None:
        autopilot.pilot = DisturbanceFeedforward(autopilot.pilot, params, autopilot.loop)
    recorder = TrialRecorder()
    pilot = autopilot.pilot

    def tick(now_us: int) -> None:
        t_s = now_us / 1e6
        x12 = rig.true_state12()
        ref = pilot.reference
        est_t_us = getattr(autopilot, "estimate_t_us", None)
        recorder.record(t_s, x12, autopilot.last_state,
                        None if ref is None else ref.pos_ned_m, rig.applied_wrench(),
                        rig.actuator_fraction(), None if est_t_us is None else est_t_us / 1e6)
        if mission.done(t_s, x12) or getattr(autopilot, "failed", None):
            rig.stop("mission over")

    rig.every(params.rates.control_period_us, tick)
    rig.run(limit_s=mission.time_limit_s() + LIMIT_MARGIN_S)
    out = {"index": spec.index, "seed": _seed_text(spec.seed)}
    out.update(mission.figures())
    out.update(recorder.figures(until_s=mission.rmse_until_s()))
    out["outcome"] = _outcome(out, autopilot)
    if user is not None:
        out["controller_report"] = autopilot.report()
    out["sim_s"] = rig.now_us() / 1e6
    out["wall_s"] = time.perf_counter() - wall0
    if spec.index < opts.keep_series:
        out["series"] = recorder.series()
    return out


def trial_streams(seed: np.random.SeedSequence) -> list[np.random.SeedSequence]:
    """The trial's streams: what ``seed.spawn(N_STREAMS)`` gives the first time, but without
    touching ``seed`` (spawning again would give new children; a spec may run twice)."""
    return [np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, k),
                                   pool_size=seed.pool_size) for k in range(N_STREAMS)]


def _outcome(figures: dict, autopilot) -> str:
    failed = getattr(autopilot, "failed", None)
    if failed:
        return f"controller {failed}"
    if figures.get("finished"):
        return "finished"
    if figures.get("crash"):
        return f"crashed ({figures['crash']})"
    return figures.get("failure") or "time limit"


def _seed_text(seed: np.random.SeedSequence) -> str:
    """The trial's seed as ``ENTROPY/spawn-key`` (enough to fly it again)."""
    return f"{seed.entropy}/{'.'.join(str(k) for k in seed.spawn_key)}"


def trial_specs(mission: str, course: Course | list[Course], options: MissionOptions,
                trials: int, seed: int) -> list[TrialSpec]:
    """The batch's specs: trial i gets child i of ``SeedSequence(seed)`` (and course i when
    ``course`` is a list, for robustness runs on random courses)."""
    children = np.random.SeedSequence(seed).spawn(trials)
    courses = course if isinstance(course, list) else [course] * trials
    return [TrialSpec(mission, courses[i], options, children[i], i) for i in range(trials)]
