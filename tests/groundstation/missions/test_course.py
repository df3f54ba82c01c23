"""Course files: the shipped ones, z-up to NED, and one-line errors on bad files."""

import numpy as np
import pytest

from groundstation.missions.course import load_course, parse_course, shipped_courses
from groundstation.missions.random_course import random_courses
from protocol.errors import ConfigError

GATES = """
name = "t"
kind = "gates"
frame = "z-up"
start = [0.0, 0.0, 0.0]
pass_radius_m = 1.5
time_limit_s = 60.0
[[gate]]
center = [8.0, 2.0, 3.0]
direction = [0.0, 2.0, 0.0]
"""


@pytest.mark.parametrize("name", shipped_courses())
def test_every_shipped_course_loads(name):
    course = load_course(name)
    assert course.name == name
    assert course.gates or course.checkpoints or course.target is not None


def test_z_up_maps_to_ned_and_directions_are_unit():
    gate = parse_course(GATES).gates[0]
    np.testing.assert_allclose(gate.center_ned_m, [8.0, -2.0, -3.0])
    np.testing.assert_allclose(gate.direction_ned, [0.0, -1.0, 0.0])
    assert gate.pass_radius_m == 1.5


def test_leuven_course_matches_the_shared_file():
    course = load_course("leuven-group14")
    assert len(course.checkpoints) == 7
    np.testing.assert_allclose(course.checkpoints[3].position_ned_m, [-2.5, 2.5, -1.5])
    assert course.checkpoints[0].radius_m == 0.08 and course.checkpoints[0].time_s == 7.0


def test_own_seven_gate_course_is_about_a_hundred_metres():
    course = load_course("ae353-seven-gates")
    assert len(course.gates) == 7
    assert 95.0 <= course.path_length_m() <= 105.0


@pytest.mark.parametrize("text, key", [
    (GATES.replace('kind = "gates"', 'kind = "rings"'), "kind"),
    (GATES.replace("direction = [0.0, 2.0, 0.0]", "direction = [0.0, 0.0, 0.0]"),
     "gate[0].direction"),
    (GATES.replace("center = [8.0, 2.0, 3.0]", "center = [8.0, 2.0]"), "gate[0].center"),
    (GATES.replace("time_limit_s = 60.0", "time_limit_s = -1"), "time_limit_s"),
    (GATES.replace("pass_radius_m = 1.5", ""), "gate[0].pass_radius_m"),
    (GATES.replace('frame = "z-up"', 'frame = "enu"'), "frame"),
])
def test_bad_course_names_the_key(text, key):
    with pytest.raises(ConfigError) as err:
        parse_course(text, source="c.toml")
    assert err.value.key == key and "c.toml" in str(err.value)
    assert "\n" not in str(err.value)


def test_not_toml_and_missing_file_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        parse_course("name = ")
    with pytest.raises(ConfigError, match="no such course file"):
        load_course(tmp_path / "nope.toml")


def test_random_gate_courses_are_seeded_and_spaced():
    a = random_courses("random:5", 3, seed=4, kind="gates")
    b = random_courses("random:5", 3, seed=4, kind="gates")
    assert [g.center_ned_m.tolist() for g in a[2].gates] == \
        [g.center_ned_m.tolist() for g in b[2].gates]
    assert a[0].gates[0].center_ned_m.tolist() != a[1].gates[0].center_ned_m.tolist()
    for course in a:
        pts = course.waypoints_ned_m()
        gaps = np.linalg.norm(pts[:, None, :2] - pts[None, :, :2], axis=2) + np.eye(6) * 99
        assert gaps.min() >= 8.0
        assert all(course.room.contains(p) for p in pts)
        assert all(abs(np.linalg.norm(g.direction_ned) - 1.0) < 1e-12 for g in course.gates)


def test_random_course_count_is_checked():
    with pytest.raises(ConfigError):
        random_courses("random:x", 1, seed=0, kind="gates")
