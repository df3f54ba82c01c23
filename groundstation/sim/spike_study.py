"""Motor-current spikes against the rate filter and the LQR (KTH thesis Fig. 27, §12.6).

``python -m groundstation.sim.spike_study [--spikes SPEC] [--amplitudes A,B,...] [--json OUT]``

The thesis's rig test (pitch free) showed Dirac-like spikes in the pitch rate from a faulty ESC
and a loop that held at low throttle and lost it as the spikes grew.  This study isolates the
question: the plant with the kth drone's power train and a spike train, the drone's Butterworth
rate filter (or none) between the true rates and the controller, and the ground station's LQR
loop at 100 Hz with no link in between (no radio delay, no estimator: attitude and position are
the truth, so only the rate filter differs between the cases).  For each filter and spike
amplitude: the pitch-rate RMS the airframe really had and the one the controller saw, the
largest pitch, and whether the loop held (on the rig: pitch within :data:`HELD_PITCH_DEG`;
in free flight: tilt within it and the vehicle within :data:`HELD_POS_M` of its hover point).
"""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np

from firmware_sim.estimation.rate_filter import RateFilter
from firmware_sim.plant import Plant
from firmware_sim.plant.spikes import MotorSpikes, SpikeSpec
from protocol.cli import OneLineParser, run_cli
from protocol.preset import VehicleParams, load_preset
from protocol.state_vector import N_STATES, PITCH, POS_NED, RATES, ROLL, Q

from ..control.loop import ControlLoop
from ..control.lqr import design_for_controller
from ..control.reference import FlatPoint
from .scenarios import HOME_NED_M

HELD_PITCH_DEG = 30.0
HELD_POS_M = 1.0
DEFAULT_SPIKES = "rate_hz=4,amp_a=20,dur_ms=5"
FILTERS_HZ = (None, 30.0, 10.0)


@dataclasses.dataclass(frozen=True)
class SpikeCase:
    """One run: the rate filter's cut-off (None: no filter), the spikes (None: none), and
    whether the vehicle sits on the pitch rig."""

    cutoff_hz: float | None
    spikes: SpikeSpec | None
    rig: bool = True


def fly_case(params: VehicleParams, case: SpikeCase, *, duration_s: float = 20.0,
             seed: int = 0) -> dict:
    """Fly one case in lockstep; its figures."""
    state0 = np.zeros(N_STATES)
    state0[POS_NED] = HOME_NED_M
    step_us = params.rates.plant_step_us
    spikes = None if case.spikes is None else MotorSpikes(
        case.spikes, np.random.default_rng(np.random.SeedSequence(seed)), step_us)
    plant = Plant(params, state12=state0, hovering=True, on_ground=False,
                  rig="pitch" if case.rig else None, spikes=spikes)
    loop = ControlLoop(params, design_for_controller(params, "lqr"), command_delay_cycles=0)
    hold = FlatPoint(HOME_NED_M.copy(), np.zeros(3), np.zeros(3), 0.0)
    filt = None if case.cutoff_hz is None else RateFilter(case.cutoff_hz,
                                                          params.rates.control_hz)
    period_us = params.rates.control_period_us
    q_true, q_seen, tilt, pos_err = [], [], [], []
    for k in range(int(duration_s * 1e6) // period_us):
        x = plant.x[:N_STATES].copy()
        if filt is not None:
            x[RATES] = filt.step(*x[RATES].tolist())
        plant.apply_pwm(loop.step(x, hold).pwm_us)
        plant.advance_to((k + 1) * period_us)
        q_true.append(plant.x[Q])
        q_seen.append(x[Q])
        tilt.append(math.degrees(math.acos(min(1.0, math.cos(plant.x[ROLL])
                                               * math.cos(plant.x[PITCH])))))
        pos_err.append(float(np.linalg.norm(plant.x[POS_NED] - HOME_NED_M)))
        if not math.isfinite(plant.x[PITCH]) or tilt[-1] > 90.0:
            break
    max_tilt = max(tilt)
    held = max_tilt < HELD_PITCH_DEG and (case.rig or max(pos_err) < HELD_POS_M)
    return {"rig": "pitch" if case.rig else None, "cutoff_hz": case.cutoff_hz,
            "spikes": None if case.spikes is None else dataclasses.asdict(case.spikes),
            "spike_count": 0 if spikes is None else spikes.count,
            "q_rms_true_deg_s": _rms_deg(q_true), "q_rms_seen_deg_s": _rms_deg(q_seen),
            "max_tilt_deg": max_tilt, "max_pos_err_m": max(pos_err), "held": bool(held),
            "flown_s": len(tilt) * period_us / 1e6}


def _rms_deg(values) -> float:
    a = np.asarray(values, dtype=float)
    return float(np.degrees(np.sqrt(np.mean(a * a))))


def study(params: VehicleParams, spec: SpikeSpec, amplitudes_a: tuple[float, ...], *,
          duration_s: float = 20.0, seed: int = 0) -> list[dict]:
    """Every filter, without spikes and with each amplitude, on the rig and in free flight."""
    rows = []
    for rig in (True, False):
        for cutoff in FILTERS_HZ:
            for amp in (None, *amplitudes_a):
                spikes = None if amp is None else dataclasses.replace(spec, amplitude_a=amp)
                rows.append(fly_case(params, SpikeCase(cutoff, spikes, rig),
                                     duration_s=duration_s, seed=seed))
    return rows


def _line(r: dict) -> str:
    where = "rig pitch" if r["rig"] else "free     "
    filt = "no filter" if r["cutoff_hz"] is None else f"{r['cutoff_hz']:.0f} Hz    "
    amp = "no spikes" if r["spikes"] is None else f"{r['spikes']['amplitude_a']:5.0f} A  "
    return (f"{where} {filt} {amp} ({r['spike_count']:3d}): q RMS true "
            f"{r['q_rms_true_deg_s']:6.2f} seen {r['q_rms_seen_deg_s']:6.2f} deg/s, max tilt "
            f"{r['max_tilt_deg']:5.2f} deg, max position error {r['max_pos_err_m']:.3f} m, "
            f"{'held' if r['held'] else 'LOST'}")


def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(prog="spike_study", description="motor-current spikes against the rate "
                                                      "filter and the LQR")
    p.add_argument("--setup", default="kth", help="the kth preset's power-train setup")
    p.add_argument("--spikes", default=DEFAULT_SPIKES, metavar="SPEC")
    p.add_argument("--amplitudes", default="20,40,80", metavar="A,B,...",
                   help="spike amplitudes to try, A")
    p.add_argument("--duration", type=float, default=20.0, metavar="S")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="OUT")

    def run(args) -> int:
        from protocol.errors import ConfigError

        try:
            amps = tuple(float(a) for a in args.amplitudes.split(","))
        except ValueError:
            raise ConfigError("--amplitudes: comma-separated numbers",
                              key="--amplitudes") from None
        params = load_preset("kth", setup=args.setup)
        rows = study(params, SpikeSpec.parse(args.spikes), amps, duration_s=args.duration,
                     seed=args.seed)
        for r in rows:
            print(_line(r))
        if args.json:
            import json
            with open(args.json, "w", encoding="utf-8") as f:
                json.dump(rows, f, indent=1)
        return 0

    return run_cli("spike_study", lambda: run(p.parse_args(argv)))


if __name__ == "__main__":
    sys.exit(main())
