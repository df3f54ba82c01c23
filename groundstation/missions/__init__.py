"""Missions and Monte Carlo: the AE353 gate race, the Leuven checkpoints with payload, the WPI
capture and return, each flown many times with seeds on any executor.

The seam (DESIGN.md §4): a mission is "setup, pilot, done, figures" (:mod:`.mission`); race,
checkpoints and capture are entries in :data:`MISSIONS`; :func:`prepare_batch` turns a command
line's choices into trial specs; :func:`.montecarlo.run_batch` runs them on a
:class:`concurrent.futures.Executor`; :mod:`.results` and :mod:`.plots` make the JSON and the
PNGs.  Course files: :mod:`.course` (format and examples in ``courses/README.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

from . import capture, checkpoints, race  # noqa: F401 - they register themselves
from .course import Course, load_course
from .mission import MISSIONS, MissionOptions, check_course, mission_class
from .trial import TrialSpec, cached_preset, trial_specs

__all__ = ["MISSIONS", "Batch", "MissionOptions", "TrialSpec", "load_course", "prepare_batch"]


@dataclass(frozen=True)
class Batch:
    """A batch ready to run: the mission class, its course (the first trial's, for a random
    course per trial), the options and one spec per trial."""

    mission: type
    course: Course
    options: MissionOptions
    specs: list[TrialSpec]


def prepare_batch(mission: str, *, course: str, trials: int, seed: int,
                  preset: str | None = None, controller: str | None = None,
                  **options) -> Batch:
    """Load and check everything a batch needs before any trial starts (a bad course, preset
    or controller module fails here, in one line), warm this process's caches (the workers of
    a forked pool inherit them) and make the specs.

    Raises
    ------
    ConfigError
    """
    from .controllers import controller_choice, resolve_sensors
    from .random_course import random_courses

    cls = mission_class(mission)
    opts = MissionOptions(preset=preset or cls.default_preset,
                          controller=controller or cls.default_controller, **options)
    params = cached_preset(opts.preset)
    choice = controller_choice(opts.controller)
    if opts.controller_module is not None:
        from .user_controller import load_user_controller

        load_user_controller(opts.controller_module)   # it must import and build here
        if params.mocap is None:
            from protocol.errors import ConfigError
            raise ConfigError(f"a controller module is fed mocap markers: preset "
                              f"{params.name} has none", key="--controller-module")
    else:
        sensors = resolve_sensors(choice, opts.sensors, params)
        if sensors != "state":
            from .controllers import make_observer

            make_observer(params, sensors, None)  # designs it once, here
    if course.startswith("random"):
        courses = random_courses(course, trials, seed, kind=cls.course_kind)
    else:
        courses = [load_course(course)]
    for c in courses:
        check_course(cls, c)
    prepare = getattr(cls, "prepare", None)
    if prepare is not None:
        prepare(courses[0], opts)
    specs = trial_specs(mission, courses if len(courses) > 1 else courses[0], opts, trials,
                        seed)
    return Batch(cls, courses[0], opts, specs)
