"""A top-down track plot in braille characters: north up, east right, equal scale.

A braille cell holds 2 x 4 dots and a terminal cell is about twice as tall as wide, so dots are
square and one scale serves both axes.  Two layers (estimate, reference), and a followed car's
track, are drawn into the same cells; a cell's colour says which layer its dots belong to.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from rich.text import Text

#: Bit of each dot in a braille cell, by (column 0..1, row 0..3) (Unicode braille patterns).
_DOT_BITS = ((0x01, 0x02, 0x04, 0x40), (0x08, 0x10, 0x20, 0x80))
_BRAILLE_BASE = 0x2800
MIN_SPAN_M = 2.0

STYLE_EST = "bold green"
STYLE_REF = "cyan"
STYLE_BOTH = "bold yellow"
STYLE_CAR = "bold magenta"
STYLE_NOW = "bold white on red"


def plot_bounds(points: Sequence[tuple[float, float]], width: int, height: int):
    """(north at the top row, east at the left column, metres per dot) fitting ``points``."""
    norths = [p[0] for p in points] or [0.0]
    easts = [p[1] for p in points] or [0.0]
    n_lo, n_hi, e_lo, e_hi = min(norths), max(norths), min(easts), max(easts)
    dots_w, dots_h = 2 * width, 4 * height
    scale = max((e_hi - e_lo) * 1.1, MIN_SPAN_M) / max(dots_w - 1, 1)
    scale = max(scale, max((n_hi - n_lo) * 1.1, MIN_SPAN_M) / max(dots_h - 1, 1))
    n_mid, e_mid = (n_lo + n_hi) / 2, (e_lo + e_hi) / 2
    return n_mid + scale * (dots_h - 1) / 2, e_mid - scale * (dots_w - 1) / 2, scale


def render_track(est: Sequence[tuple[float, float]], ref: Sequence[tuple[float, float]],
                 width: int, height: int, car: Sequence[tuple[float, float]] = ()) -> Text:
    """The plot as ``height`` lines of ``width`` cells; the newest estimate is marked; a
    followed car's track, when given, is a third layer (its cells take its colour)."""
    width, height = max(width, 1), max(height, 1)
    top_n, left_e, scale = plot_bounds(list(est) + list(ref) + list(car), width, height)
    cells = [[[0, 0, 0] for _ in range(width)] for _ in range(height)]  # est, ref, car bits

    def put(points, layer: int) -> None:
        for north, east in points:
            if not (math.isfinite(north) and math.isfinite(east)):
                continue
            col = round((east - left_e) / scale)
            row = round((top_n - north) / scale)
            if 0 <= col < 2 * width and 0 <= row < 4 * height:
                cells[row // 4][col // 2][layer] |= _DOT_BITS[col % 2][row % 4]

    put(ref, 1)
    put(est, 0)
    put(car, 2)
    now = None
    if est:
        north, east = est[-1]
        if math.isfinite(north) and math.isfinite(east):
            now = (round((top_n - north) / scale) // 4, round((east - left_e) / scale) // 2)
    text = Text(no_wrap=True, overflow="crop")
    run, run_style = [], None
    for r, line in enumerate(cells):
        for c, (e_bits, r_bits, c_bits) in enumerate(line):
            bits = e_bits | r_bits | c_bits
            if (r, c) == now:
                char, style = chr(_BRAILLE_BASE + (bits or 0xFF)), STYLE_NOW
            elif not bits:
                char, style = " ", None
            else:
                style = (STYLE_CAR if c_bits else STYLE_BOTH if e_bits and r_bits
                         else STYLE_EST if e_bits else STYLE_REF)
                char = chr(_BRAILLE_BASE + bits)
            if style != run_style:
                text.append("".join(run), run_style)  # one span per run of a style
                run, run_style = [], style
            run.append(char)
        if r < height - 1:
            run.append("\n")
    text.append("".join(run), run_style)
    return text

def scale_label(points: Sequence[tuple[float, float]], width: int, height: int) -> str:
    """E.g. ``"N up, E right, 0.05 m/dot"``."""
    _, _, scale = plot_bounds(points, max(width, 1), max(height, 1))
    return f"N up, E right, {scale:.2g} m/dot"
