"""Course files: gates for the race, checkpoints for the Leuven mission, an arena for capture.

A course is a TOML file (the format of ``shared/data/courses/``; documented with examples in
``groundstation/missions/courses/README.md``).  Every course has ``name``, ``kind`` (``gates``,
``checkpoints`` or ``capture``), ``frame`` (``"z-up"``: x forward, y left, z up, mapped to NED as
(x, -y, -z) (DESIGN.md §3); or ``"ned"``), ``start`` and ``time_limit_s``, and optionally
``room = [[x_min, x_max], [y_min, y_max], [z_min, z_max]]`` (in the file's frame).  Inside, every
position is NED (m).

:func:`load_course` takes a shipped course name (``ae353-seven-gates``, ``leuven-group14``,
``wpi-capture``, ``example-gates``) or a path; anything wrong raises
:class:`~protocol.errors.ConfigError` naming the file and the dotted key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from protocol.errors import ConfigError
from protocol.frames import zup_to_ned

FRAMES = ("z-up", "ned")
KINDS = ("gates", "checkpoints", "capture")


@dataclass(frozen=True)
class Room:
    """An axis-aligned box in NED, m (``lo`` <= p <= ``hi`` per axis)."""

    lo_ned_m: tuple[float, float, float]
    hi_ned_m: tuple[float, float, float]

    def contains(self, pos_ned_m, margin_m: float = 0.0) -> bool:
        lo, hi = self.lo_ned_m, self.hi_ned_m
        x, y, z = pos_ned_m
        return (lo[0] - margin_m <= x <= hi[0] + margin_m
                and lo[1] - margin_m <= y <= hi[1] + margin_m
                and lo[2] - margin_m <= z <= hi[2] + margin_m)


@dataclass(frozen=True)
class Gate:
    """A gate: its centre (NED, m), the unit direction it is flown through, its pass radius."""

    center_ned_m: np.ndarray
    direction_ned: np.ndarray
    pass_radius_m: float


@dataclass(frozen=True)
class Checkpoint:
    """A checkpoint: reached inside ``radius_m`` of ``position_ned_m`` within ``time_s``."""

    position_ned_m: np.ndarray
    radius_m: float
    time_s: float


@dataclass(frozen=True)
class TargetSpec:
    """The capture target's random smooth trajectory: inside ``box`` (NED), at most
    ``speed_max_m_s``, starting ``start_distance_m`` (range) from the nest."""

    box: Room
    speed_max_m_s: float
    waypoints: int
    start_distance_m: tuple[float, float]


@dataclass(frozen=True)
class Course:
    """A parsed course (positions NED, m).

    Attributes
    ----------
    name, kind, source : str
    start_ned_m : ndarray (3,)
    time_limit_s : float
    room : Room or None
    gates : tuple of Gate
        (``kind == "gates"``)
    checkpoints : tuple of Checkpoint
        (``kind == "checkpoints"``)
    nest_ned_m : ndarray (3,) or None
        Where the capture mission returns to (``kind == "capture"``).
    capture_radius_m, return_radius_m, return_limit_s : float
    force_max_n, moment_max_nm : float
        Bounds of the post-capture disturbance.
    target : TargetSpec or None
    """

    name: str
    kind: str
    source: str
    start_ned_m: np.ndarray
    time_limit_s: float
    room: Room | None = None
    gates: tuple[Gate, ...] = ()
    checkpoints: tuple[Checkpoint, ...] = ()
    nest_ned_m: np.ndarray | None = None
    capture_radius_m: float = 0.5
    return_radius_m: float = 0.5
    return_limit_s: float = 20.0
    force_max_n: float = 2.0
    moment_max_nm: float = 1.0
    target: TargetSpec | None = None

    def waypoints_ned_m(self) -> np.ndarray:
        """(n + 1, 3): the start, then every gate centre or checkpoint, m."""
        points = [g.center_ned_m for g in self.gates] or [
            c.position_ned_m for c in self.checkpoints]
        return np.vstack([self.start_ned_m, *points]) if points else self.start_ned_m[None]

    def path_length_m(self) -> float:
        """Straight-line length start -> gate 1 -> ... (or through the checkpoints), m."""
        pts = self.waypoints_ned_m()
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


SHIPPED = {"ae353-seven-gates": "ae353_seven_gates.toml", "leuven-group14": "leuven_group14.toml",
           "wpi-capture": "wpi_capture.toml", "example-gates": "example_gates.toml"}


def shipped_courses() -> tuple[str, ...]:
    return tuple(SHIPPED)


def load_course(name_or_path: str | Path) -> Course:
    """A shipped course by name or any course file by path (see the module docstring).

    Raises
    ------
    ConfigError
        Missing, unreadable, not TOML, or a key missing or out of range.
    """
    text_name = str(name_or_path)
    if text_name in SHIPPED:
        ref = resources.files("groundstation.missions") / "courses" / SHIPPED[text_name]
        return parse_course(ref.read_text(encoding="utf-8"), source=SHIPPED[text_name])
    path = Path(text_name)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"no such course file (shipped: {', '.join(SHIPPED)})",
                          source=text_name) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read course file ({exc.__class__.__name__})",
                          source=text_name) from exc
    return parse_course(text, source=str(path))


def parse_course(text: str, *, source: str = "<course>") -> Course:
    """Parse and validate course TOML text (see :func:`load_course`)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", source=source) from exc
    r = _CourseReader(doc, source)
    kind = r.choice("kind", KINDS)
    frame = r.choice("frame", FRAMES)
    to_ned = zup_to_ned if frame == "z-up" else (lambda v: np.array(v, dtype=float))
    common = {"name": r.text("name"), "kind": kind, "source": source,
              "start_ned_m": to_ned(r.vec3("start")),
              "time_limit_s": r.positive("time_limit_s"),
              "room": _room(r, "room", to_ned) if "room" in doc else None}
    if kind == "gates":
        course = Course(**common, gates=_gates(r, to_ned))
    elif kind == "checkpoints":
        course = Course(**common, checkpoints=_checkpoints(r, to_ned))
    else:
        course = _capture(r, to_ned, common)
    if course.room is not None and not course.room.contains(course.start_ned_m, 1e-9):
        raise ConfigError("the start is outside the room", source=source, key="start")
    return course


def _gates(r: _CourseReader, to_ned) -> tuple[Gate, ...]:
    default_radius = r.positive("pass_radius_m", default=None)
    out = []
    for i, _ in enumerate(r.tables("gate")):
        key = f"gate[{i}]"
        direction = to_ned(r.vec3(f"{key}.direction"))
        norm = float(np.linalg.norm(direction))
        if norm < 1e-9:
            r.fail(f"{key}.direction", "must not be the zero vector")
        radius = r.positive(f"{key}.pass_radius_m", default=default_radius)
        if radius is None:
            r.fail(f"{key}.pass_radius_m", "missing key (and no course pass_radius_m)")
        out.append(Gate(to_ned(r.vec3(f"{key}.center")), direction / norm, radius))
    return tuple(out)


def _checkpoints(r: _CourseReader, to_ned) -> tuple[Checkpoint, ...]:
    radius = r.positive("radius_m")
    slot = r.positive("time_per_checkpoint_s")
    out = []
    for i, _ in enumerate(r.tables("checkpoint")):
        key = f"checkpoint[{i}]"
        out.append(Checkpoint(to_ned(r.vec3(f"{key}.position")),
                              r.positive(f"{key}.radius_m", default=radius),
                              r.positive(f"{key}.time_s", default=slot)))
    return tuple(out)


def _capture(r: _CourseReader, to_ned, common: dict) -> Course:
    lo, hi = r.pair("target.start_distance_m")
    target = TargetSpec(box=_room(r, "target.box", to_ned),
                        speed_max_m_s=r.positive("target.speed_max_m_s"),
                        waypoints=r.count("target.waypoints"),
                        start_distance_m=(lo, hi))
    return Course(**common, nest_ned_m=to_ned(r.vec3("nest")),
                  capture_radius_m=r.positive("capture_radius_m"),
                  return_radius_m=r.positive("return_radius_m"),
                  return_limit_s=r.positive("return_limit_s"),
                  force_max_n=r.nonneg("disturbance.force_max_n"),
                  moment_max_nm=r.nonneg("disturbance.moment_max_nm"), target=target)


def _room(r: _CourseReader, key: str, to_ned) -> Room:
    rows = r.get(key)
    if not isinstance(rows, list) or len(rows) != 3:
        r.fail(key, "must be [[x_min, x_max], [y_min, y_max], [z_min, z_max]]")
    bounds = []
    for i in range(3):
        lo, hi = r.pair(f"{key}[{i}]", rows[i])
        if hi <= lo:
            r.fail(f"{key}[{i}]", "the upper bound must be above the lower one")
        bounds.append((lo, hi))
    a = to_ned([b[0] for b in bounds])
    b = to_ned([b[1] for b in bounds])
    return Room(tuple(float(v) for v in np.minimum(a, b)),
                tuple(float(v) for v in np.maximum(a, b)))


class _CourseReader:
    """Typed access to a parsed course, raising ConfigError with the dotted key."""

    _MISSING = object()

    def __init__(self, doc: dict, source: str):
        self.doc = doc
        self.source = source

    def fail(self, key: str, what: str):
        raise ConfigError(what, source=self.source, key=key)

    def get(self, key: str, default=_MISSING):
        node = self.doc
        for part in key.replace("]", "").split("."):
            name, _, index = part.partition("[")
            if not isinstance(node, dict) or name not in node:
                if default is not self._MISSING:
                    return default
                self.fail(key, "missing key")
            node = node[name]
            if index:
                node = node[int(index)]
        return node

    def text(self, key: str) -> str:
        value = self.get(key)
        if not isinstance(value, str) or not value:
            self.fail(key, "must be a non-empty string")
        return value

    def choice(self, key: str, options: tuple[str, ...]) -> str:
        value = self.get(key)
        if value not in options:
            self.fail(key, f"must be one of {', '.join(options)}, got {value!r}")
        return value

    def number(self, key: str, value=_MISSING) -> float:
        value = self.get(key) if value is self._MISSING else value
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            self.fail(key, f"must be a finite number, got {value!r}")
        return float(value)

    def positive(self, key: str, default=_MISSING):
        value = self.get(key, default)
        if value is None and default is None:
            return None
        value = self.number(key, value)
        if value <= 0:
            self.fail(key, f"must be positive, got {value:g}")
        return value

    def nonneg(self, key: str) -> float:
        value = self.number(key)
        if value < 0:
            self.fail(key, f"must not be negative, got {value:g}")
        return value

    def count(self, key: str) -> int:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            self.fail(key, f"must be a positive integer, got {value!r}")
        return value

    def pair(self, key: str, value=_MISSING) -> tuple[float, float]:
        value = self.get(key) if value is self._MISSING else value
        if not isinstance(value, list) or len(value) != 2:
            self.fail(key, "must be a list of two numbers")
        return self.number(f"{key}[0]", value[0]), self.number(f"{key}[1]", value[1])

    def vec3(self, key: str) -> tuple[float, float, float]:
        value = self.get(key)
        if not isinstance(value, list) or len(value) != 3:
            self.fail(key, "must be a list of three numbers [x, y, z]")
        return tuple(self.number(f"{key}[{i}]", v) for i, v in enumerate(value))

    def tables(self, key: str) -> list:
        value = self.get(key)
        if not isinstance(value, list) or not value or not all(isinstance(v, dict)
                                                              for v in value):
            self.fail(key, f"needs at least one [[{key}]] table")
        return value
