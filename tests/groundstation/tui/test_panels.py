"""What the panels say, from snapshots: the braille track plot, the link panel, the header."""

import dataclasses

import pytest

from groundstation.events import CarSeen
from groundstation.links.base import LinkStatus
from groundstation.tui.panels import render_header, render_link, render_motors, track_panel_render
from groundstation.tui.snapshot import FlightView
from groundstation.tui.track_plot import plot_bounds, render_track
from tests.groundstation.tui.sim_backend import SimBackend


def dots(text) -> set[tuple[int, int]]:
    """(row, col) of every braille dot in a rendered plot."""
    bits = {0x01: (0, 0), 0x02: (1, 0), 0x04: (2, 0), 0x40: (3, 0),
            0x08: (0, 1), 0x10: (1, 1), 0x20: (2, 1), 0x80: (3, 1)}
    out = set()
    for r, line in enumerate(text.plain.split("\n")):
        for c, ch in enumerate(line):
            code = ord(ch) - 0x2800
            if 0 < code <= 0xFF:
                out |= {(4 * r + dr, 2 * c + dc) for b, (dr, dc) in bits.items() if code & b}
    return out


def test_north_is_up_east_is_right_at_one_scale():
    # a point 1 m north and one 1 m east of the origin, origin itself
    pts = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    text = render_track([], pts, 20, 5)
    (r0, c0), (rn, cn), (re, ce) = _by_role(dots(text))
    assert cn == c0 and rn < r0          # north: same column, higher up
    assert re == r0 and ce > c0          # east: same row, to the right
    assert r0 - rn == ce - c0            # the same metres per dot both ways


def _by_role(found):
    found = sorted(found)
    north = min(found)                               # the top row
    origin_row = max(r for r, _ in found)
    origin = min((d for d in found if d[0] == origin_row), key=lambda d: d[1])
    east = max((d for d in found if d[0] == origin_row), key=lambda d: d[1])
    return origin, north, east


def test_bounds_keep_a_minimum_span_and_fit_every_point():
    top, left, scale = plot_bounds([(0.0, 0.0)], 20, 5)
    assert scale * (2 * 20 - 1) >= 2.0 - 1e-9       # at least 2 m across
    pts = [(-10.0, -5.0), (10.0, 5.0)]
    top, left, scale = plot_bounds(pts, 40, 10)
    assert top >= 10.0 and left <= -5.0
    assert top - scale * (4 * 10 - 1) <= -10.0 and left + scale * (2 * 40 - 1) >= 5.0


def test_the_newest_estimate_is_marked_and_nan_is_skipped():
    text = render_track([(0.0, 0.0), (float("nan"), 1.0), (0.5, 0.5)], [], 10, 4)
    styles = [str(span.style) for span in text.spans]
    assert "bold white on red" in styles
    assert len(dots(text)) >= 2


@pytest.fixture(scope="module")
def hovering():
    b = SimBackend()
    b.advance(0.3)
    b.press("t")
    b.advance(4.0)
    return b


def test_link_panel_figures_and_the_lost_banner(hovering):
    snap = hovering.snapshot()
    text = render_link(snap).plain
    assert "link up" in text and "state" in text and "100.0 /s" in text
    assert "loss" in text and "0.0 %" in text
    assert "rtt" in text and "ack age" in text and "failsafe  ok" in text
    lost = dataclasses.replace(snap, health=dataclasses.replace(
        snap.health, status=LinkStatus.LOST, failsafe_countdown_s=0.12))
    text = render_link(lost).plain
    assert text.startswith(" LINK LOST") and "failsafe in 0.12 s" in text
    starved = dataclasses.replace(lost, health=dataclasses.replace(lost.health,
                                                                   failsafe_countdown_s=0.0))
    assert "0.00 s: motors OFF" in render_link(starved).plain


def test_motor_bars_scale_with_pwm(hovering):
    snap = hovering.snapshot()
    lines = render_motors(snap, 40).plain.splitlines()
    assert all(line.startswith(f"M{i} ") for i, line in enumerate(lines[:4], start=1))
    full = dataclasses.replace(snap, pwm_us=(2000, 1500, 1000, 1250))
    bars = [line.count("█") for line in render_motors(full, 40).plain.splitlines()[:4]]
    assert bars[0] == 29 and bars[2] == 0 and bars[1] == pytest.approx(14.5, abs=0.6)
    assert bars[3] == pytest.approx(7.25, abs=0.6)


def test_a_followed_car_is_its_own_layer_and_widens_the_view():
    # the drone near the origin, the car 40 m east: the plot must reach the car, in its colour
    est = [(0.0, 0.0), (0.0, 1.0)]
    car = [(0.0, 40.0), (0.0, 41.0)]
    text = render_track(est, [], 40, 8, car=car)
    car_cells = [span for span in text.spans if str(span.style) == "bold magenta"]
    assert car_cells, "the car's dots are not drawn in the car's colour"
    found = dots(text)
    assert max(c for _, c in found) - min(c for _, c in found) >= 70   # both ends on the plot
    # without the car the drone alone is drawn at the minimum span
    alone = render_track(est, [], 40, 8)
    assert not [span for span in alone.spans if str(span.style) == "bold magenta"]


def test_the_view_keeps_the_cars_track_and_the_header_names_it(hovering):
    view = FlightView()   # a view of its own: the module's hovering flight stays unchanged
    status = hovering._status()
    assert view.snapshot(status).car is None
    assert "car" not in render_header(view.snapshot(status), "sim").plain
    for i in range(3):
        view(CarSeen(i * 200_000, 30.0 + i, -5.0, 27.5, 19.6))
    snap = view.snapshot(status)
    assert snap.car.speed_m_s == 27.5
    assert snap.track_car == ((30.0, -5.0), (31.0, -5.0), (32.0, -5.0))
    assert "car 27.5 m/s at   20 m" in render_header(snap, "sim").plain
    assert "car" in track_panel_render(snap, 40, 10).plain.splitlines()[-1]


def test_the_header_says_which_axis_the_rig_leaves_free(hovering):
    snap = FlightView().snapshot(hovering._status())
    assert "RIG" not in render_header(snap, "sim").plain
    header = render_header(snap, "sim", "pitch")
    assert "RIG: pitch free" in header.plain
    assert any(str(span.style) == "bold black on yellow" for span in header.spans)
