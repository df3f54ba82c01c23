"""``make bench``: rates and ratios, each beside a baseline measured in the same run.

Benchmarks report; they never pass or fail.  Every figure is a ``(name, value, unit)`` row; the
CLI prints them one per line and writes them all to JSON.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import numpy as np

from firmware_sim.plant import Plant
from firmware_sim.plant.reference_numpy import NumpyPlant
from protocol.preset import load_preset

from ..control.controller import LqrController
from ..control.lqr import design_lqr
from ..control.reference import hover_reference
from .runner import SimOptions, run_scenario

Row = tuple[str, float, str]


def _timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _hover_start():
    x = np.zeros(12)
    x[9:12] = (0.3, -0.3, -1.75)
    x[0] = np.radians(10.0)
    return x


def plant_figures(sim_s: float = 30.0, baseline_s: float = 3.0) -> Iterator[Row]:
    """Plant alone: compiled RK4 advanced in 10 ms chunks vs per-step numpy."""
    params = load_preset("kth")
    plant = Plant(params, state12=_hover_start(), hovering=True)
    plant.advance_to(10_000)  # compile/load outside the timing
    period = params.rates.control_period_us
    n = int(sim_s * 1e6 / period)

    def fast():
        for k in range(n):
            plant.advance_to(10_000 + (k + 1) * period)

    rtf = sim_s / _timed(fast)
    slow = NumpyPlant(params, _hover_start(), hover_command=plant.hover_command())
    steps = int(baseline_s * params.rates.plant_hz)
    rtf_base = baseline_s / _timed(lambda: [slow.step() for _ in range(steps)])
    yield "plant_rtf", rtf, "x"
    yield "plant_rtf_numpy_baseline", rtf_base, "x"
    yield "plant_speedup", rtf / rtf_base, "ratio"
    yield "plant_step_us", 1e6 / (rtf * params.rates.plant_hz), "us"


def closed_loop_figures(sim_s: float = 30.0, baseline_s: float = 3.0) -> Iterator[Row]:
    """Plant 1 kHz + LQR 100 Hz: the real ``quadgs sim`` path vs a naive numpy loop."""
    params = load_preset("kth")
    run_scenario(params, SimOptions("hover", duration_s=0.1))  # warm up
    result = run_scenario(params, SimOptions("hover", duration_s=sim_s))
    controller = LqrController(design_lqr(params), params)
    ref = hover_reference(params, [0.0, 0.0, -2.0])
    plant = NumpyPlant(params, _hover_start())
    plant.cmd = Plant(params, hovering=True, state12=_hover_start()).hover_command()
    ratio = params.rates.plant_hz // params.rates.control_hz
    dt_s = 1.0 / params.rates.control_hz

    def naive():
        for k in range(int(baseline_s * params.rates.plant_hz)):
            if k % ratio == 0:
                pwm = controller.pwm(plant.x[:12], ref, dt_s)
                plant.cmd = controller.actuation.command_from_pwm(pwm)
            plant.step()

    rtf_base = baseline_s / _timed(naive)
    yield "closed_loop_rtf", result["sim_rtf"], "x"
    yield "closed_loop_rtf_numpy_baseline", rtf_base, "x"
    yield "closed_loop_speedup", result["sim_rtf"] / rtf_base, "ratio"


SECTIONS: dict[str, Callable[[], Iterator[Row]]] = {
    "plant": plant_figures,
    "closed_loop": closed_loop_figures,
}


def run_bench(sections: list[str] | None = None) -> Iterator[Row]:
    for name, section in SECTIONS.items():
        if sections and name not in sections:
            continue
        yield from section()
