"""Random courses from a seed, for robustness runs (``--course random`` or ``random:N``).

Gates: a start at the origin, then ``N`` gates (7 by default), each 10-18 m on from the last
after a turn of 20-80 degrees (either way), 1.5-4 m high, facing along the bisector of the legs
into and out of it, no two closer than 8 m; a room 10 m around them.  Checkpoints: ``N`` points
(7) in the Leuven room (6 m x 6 m x 3 m), 1.5-3.5 m apart, each reached within 0.08 m and 7 s.
Trial ``i`` flies the course of child ``i`` of ``SeedSequence([seed, COURSE_STREAM])``, a
stream apart from the trials' own seeds.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.errors import ConfigError

from .course import Checkpoint, Course, Gate, Room

COURSE_STREAM = 0x0C0

def random_courses(spec: str, trials: int, seed: int, *, kind: str) -> list[Course]:
    """One course per trial from ``spec`` (``random`` or ``random:N``)."""
    _, _, count = spec.partition(":")
    try:
        n = int(count) if count else 7
    except ValueError:
        raise ConfigError(f"not a gate count: {spec!r} (random or random:N)",
                          key="--course") from None
    if not 1 <= n <= 50:
        raise ConfigError(f"a random course has 1 to 50 points, not {n}", key="--course")
    children = np.random.SeedSequence([seed, COURSE_STREAM]).spawn(trials)
    make = {"gates": random_gate_course, "checkpoints": random_checkpoint_course}.get(kind)
    if make is None:
        raise ConfigError(f"no random course of kind {kind!r} (gates or checkpoints)",
                          key="--course")
    return [make(np.random.default_rng(c), n, name=f"random-{seed}-{i}")
            for i, c in enumerate(children)]


def random_gate_course(rng: np.random.Generator, n_gates: int = 7, *,
                       name: str = "random") -> Course:
    """A random gate course (see the module docstring); positions NED."""
    for _ in range(1000):
        points = [np.zeros(3)]
        heading = rng.uniform(-math.pi, math.pi)
        for _ in range(n_gates):
            heading += rng.choice([-1.0, 1.0]) * math.radians(rng.uniform(20.0, 80.0))
            leg = rng.uniform(10.0, 18.0)
            nxt = points[-1] + leg * np.array([math.cos(heading), math.sin(heading), 0.0])
            nxt[2] = -rng.uniform(1.5, 4.0)
            points.append(nxt)
        pts = np.array(points)
        gaps = np.linalg.norm(pts[:, None, :2] - pts[None, :, :2], axis=2)
        if (gaps + np.eye(len(pts)) * 1e3).min() >= 8.0:
            break
    gates = []
    for i in range(1, len(pts)):
        into = _unit(pts[i] - pts[i - 1])
        out = _unit(pts[i + 1] - pts[i]) if i + 1 < len(pts) else into
        d = into + out
        d[2] = 0.0
        gates.append(Gate(pts[i].copy(), _unit(d), 1.0))
    lo = pts.min(axis=0) - 10.0
    hi = pts.max(axis=0) + 10.0
    room = Room((float(lo[0]), float(lo[1]), -15.0), (float(hi[0]), float(hi[1]), 0.0))
    return Course(name, "gates", "<random>", np.zeros(3), 60.0, room=room, gates=tuple(gates))


def random_checkpoint_course(rng: np.random.Generator, n_points: int = 7, *,
                             name: str = "random") -> Course:
    """Random checkpoints in the Leuven room (see the module docstring); positions NED."""
    room = Room((-3.0, -3.0, -3.0), (3.0, 3.0, 0.0))
    points = [np.zeros(3)]
    while len(points) <= n_points:
        p = np.array([rng.uniform(-2.5, 2.5), rng.uniform(-2.5, 2.5), -rng.uniform(0.5, 2.5)])
        if 1.5 <= np.linalg.norm(p - points[-1]) <= 3.5:
            points.append(p)
    cps = tuple(Checkpoint(p, 0.08, 7.0) for p in points[1:])
    return Course(name, "checkpoints", "<random>", np.zeros(3), 7.0 * n_points + 1.0,
                  room=room, checkpoints=cps)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / float(np.linalg.norm(v))
