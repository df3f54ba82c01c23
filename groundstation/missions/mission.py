"""The mission seam: setup, pilot, done, figures; one registry of mission kinds.

A mission is a class built once per trial from a :class:`TrialContext` (the course, the
vehicle's preset, the options and the trial's own random stream).  The trial runner
(:mod:`.trial`) asks it, in order:

1. :meth:`Mission.pilot` -- what to fly (a :class:`~groundstation.autopilot.Pilot`);
2. :meth:`Mission.setup` -- with the flight assembled (the rig): payloads, targets, anything
   that happens to the vehicle;
3. :meth:`Mission.done` -- once per control period, with the true state, after the cycle's
   answer: the referee; True ends the flight;
4. :meth:`Mission.figures` -- the trial's figures for the JSON (DESIGN.md §7).

Optional: a classmethod ``prepare(course, options)`` runs once before the trials (the race
plans its trajectory there, so a forked pool's workers inherit it), and
``rejects_disturbance = True`` asks the autopilot to estimate and cancel a steady external force
(:class:`~.controllers.DisturbanceFeedforward`).

:meth:`Mission.target` is what a user controller is told about where to go (the AE353
``next_gate``, ``dir_gate``, ``is_last_gate``).  Adding a mission is one class and one
:func:`register` call (race, checkpoints and capture register themselves in
:mod:`groundstation.missions`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from protocol.errors import ConfigError
from protocol.preset import VehicleParams

from .course import Course


@dataclass(frozen=True)
class MissionOptions:
    """What every trial of a batch is flown with (picklable: it crosses to the workers).

    Attributes
    ----------
    preset : str
        A shipped preset name or a preset file path.
    controller : str
        ``lqr``, ``lqr-i`` or ``lqg`` (:mod:`.controllers`).
    sensors : str
        ``auto``, ``state``, ``markers`` or ``outputs``.
    link : str
        ``ideal`` or ``nrf24``.
    predictor : str
        The observer's predictor (``rigid-body`` or ``hover``).
    rotate_markers : bool
        False reproduces the course simulator's markers that do not turn with the body.
    speed_m_s, accel_m_s2, jerk_m_s3 : float or None
        The planner's limits (None: the mission's defaults).
    payload_kg, payload_at_s : float
        A payload picked up at that time (the controller is not told).
    controller_module : str or None
        A user controller file with the AE353 template's interface.
    max_tilt_deg : float
        More tilt than this is a crash.
    keep_series : int
        Return the time series of this many first trials (for the plots).
    q_diag, r_diag, q_int_diag : tuple of float or None
        LQR weights instead of the preset's (12, 4 and 3 values).
    """

    preset: str = "ae353"
    controller: str = "lqg"
    sensors: str = "auto"
    link: str = "ideal"
    predictor: str = "rigid-body"
    rotate_markers: bool = True
    speed_m_s: float | None = None
    accel_m_s2: float | None = None
    jerk_m_s3: float | None = None
    payload_kg: float = 0.0
    payload_at_s: float = 0.0
    controller_module: str | None = None
    max_tilt_deg: float = 80.0
    keep_series: int = 0
    q_diag: tuple[float, ...] | None = None
    r_diag: tuple[float, ...] | None = None
    q_int_diag: tuple[float, ...] | None = None


@dataclass
class TrialContext:
    """What a mission is built from, per trial.

    Attributes
    ----------
    course : Course
    params : VehicleParams
    options : MissionOptions
    rng : numpy.random.Generator
        The mission's own randomness (a target's path, a disturbance), from the trial seed.
    index : int
        The trial's number in the batch.
    """

    course: Course
    params: VehicleParams
    options: MissionOptions
    rng: np.random.Generator
    index: int = 0


class Mission(Protocol):
    """One kind of mission (see the module docstring).

    Attributes
    ----------
    name : str
        The ``quadgs mission`` subcommand.
    course_kind : str
        The course kind it flies (``gates``, ``checkpoints``, ``capture``).
    default_preset, default_controller : str
    metrics : tuple of str
        Per-trial figures summarised as ``{mean, p50, p95, max}`` (lists per element).
    """

    name: ClassVar[str]
    course_kind: ClassVar[str]
    default_preset: ClassVar[str]
    default_controller: ClassVar[str]
    metrics: ClassVar[tuple[str, ...]]

    def __init__(self, ctx: TrialContext) -> None: ...

    def pilot(self): ...

    def setup(self, rig) -> None: ...

    def done(self, t_s: float, x12: np.ndarray) -> bool: ...

    def figures(self) -> dict: ...

    def time_limit_s(self) -> float: ...

    def target(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """(next position NED, its direction, whether it is the last) for user controllers."""
        ...


MISSIONS: dict[str, type] = {}


def register(mission: type) -> type:
    """Add a mission class (usable as a decorator); its name must be new."""
    if mission.name in MISSIONS:
        raise ValueError(f"mission {mission.name!r} is already registered")
    MISSIONS[mission.name] = mission
    return mission


def mission_class(name: str) -> type:
    try:
        return MISSIONS[name]
    except KeyError:
        raise ConfigError(f"unknown mission {name!r} (choose from {', '.join(MISSIONS)})"
                          ) from None


def check_course(mission: type, course: Course) -> None:
    """The course must be of the kind the mission flies (one line otherwise)."""
    if course.kind != mission.course_kind:
        raise ConfigError(f"a {mission.name} needs a course of kind {mission.course_kind!r}, "
                          f"not {course.kind!r}", source=course.source, key="kind")
