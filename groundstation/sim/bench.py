"""``make bench``: rates and ratios, each beside a baseline measured in the same run.

Benchmarks report; they never pass or fail.  Every figure is a ``(name, value, unit)`` row; the
CLI prints them one per line and writes them all to JSON.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Iterator

import numpy as np

from firmware_sim.plant import Plant
from firmware_sim.plant.reference_numpy import NumpyPlant
from firmware_sim.scheduler import s_to_us
from protocol.preset import load_preset
from protocol.wire_format import WireFormat

from ..control.controller import LqrController
from ..control.lqr import design_lqr
from ..control.reference import hover_reference
from .runner import SimOptions, run_scenario

Row = tuple[str, float, str]


#: Timed runs per figure; the fastest is reported (timeit's rule: the slower ones measure what
#: else the machine was doing, not the code).
REPEATS = 3


def _timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _best_of(fn: Callable[[], object], repeats: int = REPEATS) -> float:
    """The shortest of ``repeats`` timings of ``fn`` (each call must leave ``fn`` repeatable)."""
    return min(_timed(fn) for _ in range(repeats))


def _hover_start():
    x = np.zeros(12)
    x[9:12] = (0.3, -0.3, -1.75)
    x[0] = np.radians(10.0)
    return x


def plant_figures(sim_s: float = 30.0, baseline_s: float = 3.0) -> Iterator[Row]:
    """Plant alone: compiled RK4 advanced in 10 ms chunks vs per-step numpy, and the plant with
    the kth drone's power train (BLDC motors on the LiPo) beside the plain one."""
    params = load_preset("kth")
    plant = Plant(params, state12=_hover_start(), hovering=True)
    plant.advance_to(10_000)  # compile/load outside the timing
    period = params.rates.control_period_us
    n = int(sim_s * 1e6 / period)

    def chunks(p: Plant):
        def run():
            t0 = p.t_us
            for k in range(n):
                p.advance_to(t0 + (k + 1) * period)
        return run

    rtf = sim_s / _best_of(chunks(plant))
    # the power train beside the plain plant, both started level and high enough to stay in
    # the air for the whole run (resting on the ground skips the integration)
    level = np.zeros(12)
    level[11] = -200.0
    plain_level = Plant(params, state12=level, hovering=True)
    powered = Plant(load_preset("kth", setup="kth"), state12=level, hovering=True)
    for p in (plain_level, powered):
        p.advance_to(10_000)
    rtf_level = sim_s / _best_of(chunks(plain_level))
    rtf_powered = sim_s / _best_of(chunks(powered))
    slow = NumpyPlant(params, _hover_start(), hover_command=plant.hover_command())
    steps = int(baseline_s * params.rates.plant_hz)
    rtf_base = baseline_s / _best_of(lambda: [slow.step() for _ in range(steps)])
    yield "plant_rtf", rtf, "x"
    yield "plant_rtf_numpy_baseline", rtf_base, "x"
    yield "plant_speedup", rtf / rtf_base, "ratio"
    yield "plant_step_us", 1e6 / (rtf * params.rates.plant_hz), "us"
    yield "plant_powered_rtf", rtf_powered, "x"
    yield "plant_powered_vs_plain", rtf_powered / rtf_level, "ratio"


def closed_loop_figures(sim_s: float = 30.0, baseline_s: float = 3.0) -> Iterator[Row]:
    """Plant 1 kHz + LQR 100 Hz: the real ``quadgs sim`` path vs a naive numpy loop."""
    params = load_preset("kth")
    run_scenario(params, SimOptions("hover", duration_s=0.1))  # warm up
    rtf = max(run_scenario(params, SimOptions("hover", duration_s=sim_s))["sim_rtf"]
              for _ in range(REPEATS))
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

    rtf_base = baseline_s / _best_of(naive)
    yield "closed_loop_rtf", rtf, "x"
    yield "closed_loop_rtf_numpy_baseline", rtf_base, "x"
    yield "closed_loop_speedup", rtf / rtf_base, "ratio"


def _rate(fn: Callable[[], object], n: int) -> float:
    """Calls per second of ``fn`` over ``n`` calls."""
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return n / (time.perf_counter() - t0)


def codec_figures(n: int = 20_000) -> Iterator[Row]:
    """Per-cycle codecs: frames/s, the binary state encoder beside its checked slow path."""
    from protocol import state_packets as sp
    from protocol.pwm import PwmCommand, decode_pwm, encode_pwm
    from protocol.serial_frame import FRAME_STATE, SerialFramer

    sample = sp.StateSample(seq=7, t_ms=1234, roll_rad=0.03, pitch_rad=-0.04, yaw_rad=1.57,
                            p_rad_s=0.02, q_rad_s=-0.06, r_rad_s=0.98, u_m_s=1.0, v_m_s=-0.25,
                            w_m_s=0.03, x_m=12.3, y_m=-6.8, z_m=-1.5, vbat_v=15.2, armed=True,
                            failsafe=False, gnss_fix=True, estimator_ok=True)
    l_pkt, q_pkt = sp.encode_state(sample)
    cmd = PwmCommand(7, (1500, 1510, 1490, 1505))
    payload = encode_pwm(cmd)
    framer = SerialFramer()
    wire = framer.encode(FRAME_STATE, l_pkt + q_pkt) * 100
    enc = _rate(lambda: sp.encode_state(sample), n)
    enc_checked = _rate(lambda: sp._encode_binary_checked(sample), n)
    yield "state_binary_encode", enc, "pairs/s"
    yield "state_binary_encode_checked_baseline", enc_checked, "pairs/s"
    yield "state_binary_encode_speedup", enc / enc_checked, "ratio"
    yield "state_binary_decode", _rate(lambda: sp.decode_state(l_pkt, q_pkt), n), "pairs/s"
    yield "state_ascii_encode", _rate(lambda: sp.encode_state(sample, WireFormat.ASCII), n), \
        "pairs/s"
    yield "pwm_binary_encode", _rate(lambda: encode_pwm(cmd), n), "payloads/s"
    yield "pwm_binary_decode", _rate(lambda: decode_pwm(payload), n), "payloads/s"

    def deframe():
        framer.feed(wire)
        while framer.next_frame() is not None:
            pass

    yield "serial_deframe", 100 * _rate(deframe, max(1, n // 100)), "frames/s"


def link_figures() -> Iterator[Row]:
    """Loop-rate limits of the link: radio (measured by emulation and by formula), serial."""
    from firmware_sim.radio import RadioConfig, lq_cycle_time_us, max_loop_rate_hz
    from protocol.nrf24 import DATA_RATES_BPS, airtime_us

    binary, ascii_ = WireFormat.BINARY, WireFormat.ASCII
    for name, bps in DATA_RATES_BPS.items():
        cfg = RadioConfig(data_rate_bps=bps)
        measured = max_loop_rate_hz(bps)
        formula = 1e6 / lq_cycle_time_us(cfg)
        # the bare physics: four 130 µs turnarounds and the four frames on air (L, its ACK
        # with the PWM, Q, its empty ACK)
        len_l, len_q = binary.state_packet_lengths
        air = sum(airtime_us(n, data_rate_bps=bps)
                  for n in (len_l, binary.pwm_format.payload_length, len_q, 0))
        yield f"radio_loop_rate_{name}", measured, "Hz"
        yield f"radio_loop_rate_{name}_formula", formula, "Hz"
        # the thesis's ascii packets (L 25, Q 28, PWM 15 bytes), beside the binary ones
        len_l, len_q = ascii_.state_packet_lengths
        yield f"radio_loop_rate_{name}_ascii_formula", 1e6 / lq_cycle_time_us(
            cfg, l_len=len_l, q_len=len_q, ack_len=ascii_.pwm_format.payload_length), "Hz"
        yield f"radio_only_limit_{name}", 1e6 / (4 * 130 + air), "Hz"
    for fmt in WireFormat:
        yield f"serial_loop_rate_115200_{fmt}", _serial_delivered_hz(fmt), "Hz"
        yield f"serial_limit_115200_{fmt}", _serial_bound_hz(fmt), "Hz"


def _serial_bound_hz(fmt: WireFormat, baud: int = 115_200) -> float:
    """The line's byte rate less the 1 Hz 'T' and 'H' frames, over one 'S' frame per cycle."""
    from protocol.serial_frame import SerialFramer
    from protocol.serial_messages import Heartbeat, LinkTelemetry

    f = SerialFramer()
    s_len = len(f.encode(0x53, bytes(fmt.state_payload_length)))
    per_s = len(f.encode(0x54, LinkTelemetry(0).encode())) + len(
        f.encode(0x48, Heartbeat("ground_mcu").encode()))
    return (baud / 10 - per_s) / s_len


def _serial_delivered_hz(fmt: WireFormat, sim_s: float = 3.0) -> float:
    """Run the drone loop faster than the serial line can carry and count what arrives."""
    from firmware_sim.scheduler import Scheduler
    from firmware_sim.vehicle import ArduinoVehicle
    from protocol.serial_frame import FRAME_STATE, SerialFramer

    sched = Scheduler()
    vehicle = ArduinoVehicle(sched, load_preset("kth"), fmt=fmt, mcu_hz=400, estimator="truth")
    framer = SerialFramer()
    states = [0]

    def drain(now_us):
        framer.feed(vehicle.host.read_available())
        while (frame := framer.next_frame()) is not None:
            states[0] += frame.type == FRAME_STATE

    sched.every(1_000, drain)
    sched.run_until(s_to_us(1.0))  # past boot
    states[0] = 0
    sched.run_until(s_to_us(1.0 + sim_s))
    return states[0] / sim_s


#: The three stacks of the speed figures: (name, link, the drone's state source).
STACKS = (("ideal_link", "ideal", "truth"), ("full_link", "nrf24", "truth"),
          ("real_stack", "nrf24", "kf"))


def same_figures(today: dict, baseline: dict) -> bool:
    """Both trees flew the same flight: every figure both report is equal (a result may have
    gained a field since the baseline, at any depth; one it lost, or that differs, is not the
    same flight)."""
    if isinstance(today, dict) and isinstance(baseline, dict):
        return baseline.keys() <= today.keys() and all(same_figures(today[k], baseline[k])
                                                       for k in baseline)
    return today == baseline


def speed_figures(sim_s: float = 10.0) -> Iterator[Row]:
    """The lockstep hover on each stack, today's code beside the code before the speed work
    (:mod:`.baseline`), each measured by :mod:`.bench_driver` in a child process of its own,
    one after the other; then the start-up of ``quadgs sim hover --duration 0.1`` and where
    each stack's cycle goes, stage by stage, on both trees.  ``*_same_figures`` is 1 when
    both trees flew the very same flight (:func:`same_figures`).  Without a git
    checkout there is no baseline: today's figures only."""
    from .baseline import ROOT, baseline_tree, run_driver, startup_s

    trees = {"": ROOT}
    base = baseline_tree()
    if base is not None:
        trees["_baseline"] = base
    for name, link, estimator in STACKS:
        got = {suffix: run_driver(tree, "hover", link=link, estimator=estimator,
                                  seconds=sim_s, repeats=REPEATS)
               for suffix, tree in trees.items()}
        for suffix, figures in got.items():
            yield f"{name}_rtf{suffix}", figures["rtf"], "x"
            yield f"{name}_cpu_rtf{suffix}", figures["cpu_rtf"], "x"
        if base is not None:
            yield f"{name}_speedup", got[""]["rtf"] / got["_baseline"]["rtf"], "ratio"
            yield f"{name}_cpu_speedup", got[""]["cpu_rtf"] / got["_baseline"]["cpu_rtf"], \
                "ratio"
            yield f"{name}_same_figures", float(same_figures(got[""]["figures"],
                                                             got["_baseline"]["figures"])), "bool"
    startup = {suffix: startup_s(tree) for suffix, tree in trees.items()}
    for suffix, wall_s in startup.items():
        yield f"startup_sim_hover{suffix}_s", wall_s, "s"
    if base is not None:
        yield "startup_speedup", startup["_baseline"] / startup[""], "ratio"
    for name, link, estimator in STACKS:
        for suffix, tree in trees.items():
            prof = run_driver(tree, "stages", link=link, estimator=estimator, seconds=5)
            for stage, us in sorted(prof["stage_us"].items(), key=lambda kv: -kv[1]):
                yield f"{name}{suffix}_stage_{_slug(stage)}", us, "us/cycle"
            yield f"{name}{suffix}_cycle", prof["wall_us_per_cycle"], "us/cycle"
            yield f"{name}{suffix}_events", prof["events_per_cycle"], "events/cycle"
            yield f"{name}{suffix}_python_calls", prof["calls_per_cycle"], "calls/cycle"
            yield f"{name}{suffix}_constructions", prof["allocations_per_cycle"], \
                "objects/cycle"


def _slug(text: str) -> str:
    return re.sub(r"\W+", "_", text).strip("_")


#: The executors of the race figures: worker processes (0: a Dask LocalCluster of two).
RACE_WORKERS = ((1, "1w"), (2, "2w"), (0, "dask2w"))


def mission_figures(trials: int = 100) -> Iterator[Row]:
    """``quadgs mission race``'s throughput: ``trials`` trials of the seven-gate race (AE353,
    LQG on the mocap observer) on the ideal and the nRF24 link, in one process, a forked pool
    of two and a Dask ``LocalCluster`` of two worker processes; beside it the code before the
    speed work on the pool of two (each in a child process, :mod:`.bench_driver`)."""
    from .baseline import ROOT, baseline_tree, run_driver

    base = baseline_tree()
    for link in ("ideal", "nrf24"):
        for workers, label in RACE_WORKERS:
            got = run_driver(ROOT, "race", link=link, trials=trials, workers=workers)
            yield f"mission_race_{link}_{label}_trials_per_s", got["trials_per_s"], "trials/s"
            yield f"mission_race_{link}_{label}_wall_s", got["wall_s"], "s"
            yield f"mission_race_{link}_{label}_finished", got["finished"], "trials"
            if workers == 2 and base is not None:
                before = run_driver(base, "race", link=link, trials=trials, workers=workers)
                yield f"mission_race_{link}_{label}_trials_per_s_baseline", \
                    before["trials_per_s"], "trials/s"
                yield f"mission_race_{link}_{label}_speedup", \
                    got["trials_per_s"] / before["trials_per_s"], "ratio"


SECTIONS: dict[str, Callable[[], Iterator[Row]]] = {
    "plant": plant_figures,
    "closed_loop": closed_loop_figures,
    "codecs": codec_figures,
    "link": link_figures,
    "speed": speed_figures,
    "missions": mission_figures,
}


def run_bench(sections: list[str] | None = None) -> Iterator[Row]:
    for name, section in SECTIONS.items():
        if sections and name not in sections:
            continue
        yield from section()
