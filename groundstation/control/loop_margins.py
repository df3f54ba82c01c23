"""Stability margins of the LQR loop broken at one plant input, with what the drone adds to it.

The LQR is designed on the hover model (with the actuator lag as four more states when the
preset has one; the ground station then reconstructs them from the commands it sent) as if the
whole state reached it at once.  The flown loop differs in three ways, each of which costs phase
at the loop's crossover:

- the drone's 2nd-order Butterworth on p, q, r (KTH §12.2; direct form, state per axis);
- the link: the answer to the state sampled at cycle k is applied at cycle k+1 (one-cycle delay,
  :func:`groundstation.control.predictor.ack_payload_delay_s`), optionally with the ground station's
  latency compensation (the state predicted over the delay with the command being flown);
- the motors' first-order lag (the preset's ``motors.time_constant_s``): in the design when the
  design has actuator states, otherwise unmodelled.

:func:`broken_loop` builds the discrete loop transfer at the loop rate as one state-space model:
the loop is cut at plant input ``channel`` (0 fz, 1 tau_x, 2 tau_y, 3 tau_z), the other three
inputs stay closed, and ``L = -(controller output j) / (input j)`` so that the closed loop is
``1 / (1 + L)``.  :func:`loop_margins` reads python-control's ``stability_margins`` off it.  The
filter model is the drone's own design, ``scipy.signal.butter(2, fc, fs=100)``, the same call
the firmware's ``RateFilter`` makes (a test checks they agree).

``python -m groundstation.control.loop_margins`` prints the phase and gain margins of the loop as
designed, then with the filter, the delay and the predictor added one by one, for the design
with the motor lag and for the 12-state one.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import control
import numpy as np
from scipy import signal

from protocol.state_vector import N_STATES, P, R

from .discretise import zoh
from .lqr import LqrDesign, design_lqr

_RATES = tuple(range(P, R + 1))


def butterworth_rates(cutoff_hz: float, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """``(b, a)`` of the drone's rate filter (2nd-order Butterworth, bilinear, prewarped)."""
    return signal.butter(2, cutoff_hz, fs=fs_hz)


def phase_lag_deg(b, a, f_hz: float, fs_hz: float) -> float:
    """Phase lag of the digital filter ``(b, a)`` at ``f_hz`` (positive = behind), deg."""
    _, h = signal.freqz(b, a, worN=np.linspace(0.0, f_hz, 64), fs=fs_hz)
    return float(-np.degrees(np.unwrap(np.angle(h)))[-1])


@dataclass(frozen=True)
class LoopConfig:
    """What is in the loop besides the design model.

    Attributes
    ----------
    rate_filter : (b, a) or None
        Digital filter on p, q, r before the gain.
    delay_cycles : int
        0, or 1 for the ACK-payload link (the answer takes effect one cycle later).
    predictor_delay_s : float or None
        Latency compensation: the gain acts on the state predicted this far ahead with the
        command being flown (needs ``delay_cycles=1``).
    motor_time_constant_s : float
        First-order actuator lag on each wrench channel, s (0: none, as designed).
    """

    rate_filter: tuple[np.ndarray, np.ndarray] | None = None
    delay_cycles: int = 0
    predictor_delay_s: float | None = None
    motor_time_constant_s: float = 0.0

    def __post_init__(self):
        if self.delay_cycles not in (0, 1):
            raise ValueError("delay_cycles must be 0 or 1")
        if self.predictor_delay_s and not self.delay_cycles:
            raise ValueError("a predictor needs the one-cycle delay")


@dataclass(frozen=True)
class LoopMargins:
    """Margins of one broken loop.

    Attributes
    ----------
    phase_margin_deg : float
        The smallest phase margin over the gain crossovers (negative: unstable), deg.
    crossover_hz : float
        The gain crossover where it occurs, Hz.
    gain_margin : float
        Upper gain margin (factor, > 1), inf if the phase never crosses -180 deg above it.
    closed_loop_stable : bool
        All closed-loop poles inside the unit circle.
    spectral_radius : float
        Largest closed-loop pole magnitude.
    """

    phase_margin_deg: float
    crossover_hz: float
    gain_margin: float
    closed_loop_stable: bool
    spectral_radius: float


def _hover_part(design: LqrDesign) -> tuple[np.ndarray, np.ndarray]:
    """The 12-state rigid body (A, B from applied wrench) inside the design's model."""
    model = design.model
    if model.n_actuator_states:
        return model.A[:N_STATES, :N_STATES], model.A[:N_STATES, N_STATES:]
    return model.A, model.B


def _discrete_plant(design: LqrDesign, dt_s: float, tau_s: float):
    """ZOH model at the loop rate; with a motor lag the wrench becomes 4 extra states."""
    a, b = _hover_part(design)
    if tau_s > 0.0:
        n, m = a.shape[0], b.shape[1]
        a_aug = np.zeros((n + m, n + m))
        a_aug[:n, :n], a_aug[:n, n:], a_aug[n:, n:] = a, b, -np.eye(m) / tau_s
        b_aug = np.vstack([np.zeros((n, m)), np.eye(m) / tau_s])
        a, b = a_aug, b_aug
    return zoh(a, b, dt_s)


def broken_loop(design: LqrDesign, channel: int = 1, config: LoopConfig | None = None, *,
                dt_s: float | None = None) -> control.StateSpace:
    """The loop transfer ``L(z)`` cut at plant input ``channel`` (module docstring).

    State: plant (12, +4 with a motor lag), filter (2 per rate), the ground station's actuator
    model (4, when the design has actuator states: it runs on the commands the ground station
    computed, so it does not see the cut), delayed command (4).
    """
    cfg = config or LoopConfig()
    dt_s = dt_s or design.dt_s
    if not dt_s:
        raise ValueError("a continuous design needs the loop's dt_s")
    a, b = _discrete_plant(design, dt_s, cfg.motor_time_constant_s)
    k_x, k_w = design.K_state, design.K_act
    nx = a.shape[0]
    nf = 2 * len(_RATES) if cfg.rate_filter is not None else 0
    nw = 4 if k_w is not None else 0
    nd = 4 if cfg.delay_cycles else 0
    iw, idl = nx + nf, nx + nf + nw
    n = idl + nd
    # the state the gain sees: x with p, q, r replaced by the filter outputs, as rows over X
    seen = np.zeros((N_STATES, n))
    seen[:, :N_STATES] = np.eye(N_STATES)
    filt_rows = {}
    if cfg.rate_filter is not None:
        (b0, b1, b2), (_, a1, a2) = (np.asarray(c, float) for c in cfg.rate_filter)
        for idx, i in enumerate(_RATES):
            s1 = nx + 2 * idx
            seen[i, :] = 0.0
            seen[i, i], seen[i, s1] = b0, 1.0        # y = b0 x + s1 (direct form II transposed)
            filt_rows[i] = (s1, b1, b2, a1, a2)
    w_rows = np.zeros((nw, n))
    w_rows[:, iw:iw + nw] = np.eye(nw)
    d_rows = np.zeros((nd, n))
    d_rows[:, idl:] = np.eye(nd)
    # what the gain acts on: [x seen; w model], predicted over the delay if asked
    acted = np.vstack([seen, w_rows])
    if cfg.predictor_delay_s:
        a_m, b_m = design.model.A, design.model.B
        a_p, b_p = zoh(a_m, b_m, cfg.predictor_delay_s)
        acted = a_p @ acted + b_p @ d_rows          # driven by the command in flight
    k_all = np.hstack([k_x, k_w]) if nw else k_x
    ctrl = -k_all @ acted                            # controller output, rows over X
    applied = d_rows.copy() if nd else ctrl.copy()
    applied[channel, :] = 0.0                        # the cut: input j is the test signal
    big_a = np.zeros((n, n))
    big_a[:nx, :nx] = a
    big_a[:nx, :] += b @ applied
    big_b = np.zeros((n, 1))
    big_b[:nx, 0] = b[:, channel]
    for i, (s1, b1, b2, a1, a2) in filt_rows.items():
        x_row = np.zeros(n)
        x_row[i] = 1.0
        big_a[s1] = b1 * x_row - a1 * seen[i]
        big_a[s1, s1 + 1] += 1.0
        big_a[s1 + 1] = b2 * x_row - a2 * seen[i]
    if nw:
        # the ground station's first-order actuator model, fed the command it believes acts
        alpha = math.exp(-dt_s / design.model.actuator_tau_s)
        acting = d_rows if nd else ctrl
        big_a[iw:iw + nw] = alpha * w_rows + (1.0 - alpha) * acting
    if nd:
        big_a[idl:] = ctrl
        out = np.zeros((1, n))
        out[0, idl + channel] = 1.0
    else:
        out = ctrl[[channel]]
    return control.ss(big_a, big_b, -out, 0, dt_s)


def loop_margins(loop: control.StateSpace, n_points: int = 4000) -> LoopMargins:
    """Margins of ``loop`` from python-control's ``stability_margins`` on a dense grid."""
    nyquist = math.pi / loop.dt
    omega = np.logspace(-2, math.log10(nyquist * 0.9999), n_points)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")        # frd margins warn about grid-edge crossings
        gm, pm, _sm, _wpc, wgc, _wms = control.stability_margins(
            control.frd(loop, omega), returnall=True)
    pm, wgc, gm = np.atleast_1d(pm), np.atleast_1d(wgc), np.atleast_1d(gm)
    i = int(np.argmin(pm)) if len(pm) else None
    upper = gm[gm > 1.0]
    poles = np.linalg.eigvals(loop.A - loop.B @ loop.C)
    radius = float(np.max(np.abs(poles)))
    return LoopMargins(
        phase_margin_deg=float(pm[i]) if i is not None else math.inf,
        crossover_hz=float(wgc[i] / (2 * math.pi)) if i is not None else math.nan,
        gain_margin=float(upper.min()) if len(upper) else math.inf,
        closed_loop_stable=radius < 1.0, spectral_radius=radius)


def margin_table(params, *, channel: int = 1, cutoff_hz: float = 10.0,
                 predictor_delay_s: float | None = None) -> list[tuple[str, LoopMargins]]:
    """Margins on the flown plant (with the preset's motor lag): the loop as designed,
    + filter, + delay (+ predictor); for the design that models the motor lag (the default)
    and for the 12-state design that does not."""
    fs = params.rates.control_hz
    filt = butterworth_rates(cutoff_hz, fs)
    pred = predictor_delay_s or 1.0 / fs
    tau = params.motors.time_constant_s if params.actuation == "rotors" else 0.0
    cases = [("as designed", LoopConfig()),
             (f"+ {cutoff_hz:g} Hz filter", LoopConfig(rate_filter=filt)),
             ("+ 1-cycle delay", LoopConfig(delay_cycles=1)),
             ("+ delay + predictor", LoopConfig(delay_cycles=1, predictor_delay_s=pred)),
             ("+ filter + delay", LoopConfig(rate_filter=filt, delay_cycles=1)),
             ("+ filter + delay + predictor",
              LoopConfig(rate_filter=filt, delay_cycles=1, predictor_delay_s=pred))]
    rows = []
    for modelled in (True, False):
        design = design_lqr(params, model_actuators=modelled)
        kind = "lag in design" if modelled and design.K_act is not None else "12-state design"
        for name, cfg in cases:
            cfg = LoopConfig(cfg.rate_filter, cfg.delay_cycles, cfg.predictor_delay_s, tau)
            label = f"{kind}: {name}" + (f", motors {tau * 1e3:.0f} ms" if tau else "")
            rows.append((label, loop_margins(broken_loop(design, channel, cfg))))
        if design.K_act is None and modelled:
            break  # no actuator lag: both designs are the same
    return rows


def main(argv: list[str] | None = None) -> int:
    import argparse

    from protocol.preset import load_preset

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="kth")
    parser.add_argument("--channel", type=int, default=1, help="0 fz, 1 tau_x, 2 tau_y, 3 tau_z")
    parser.add_argument("--cutoff", type=float, nargs="+", default=[10.0, 30.0])
    args = parser.parse_args(argv)
    params = load_preset(args.preset)
    fs = params.rates.control_hz
    for fc in args.cutoff:
        print(f"rate filter {fc:g} Hz at {fs:g} Hz, loop cut at input {args.channel}")
        for label, m in margin_table(params, channel=args.channel, cutoff_hz=fc):
            lag = phase_lag_deg(*butterworth_rates(fc, fs), m.crossover_hz, fs) \
                if math.isfinite(m.crossover_hz) else math.nan
            print(f"  {label:60s} PM {m.phase_margin_deg:7.2f} deg at {m.crossover_hz:5.2f} Hz"
                  f"  GM {m.gain_margin:6.2f}  filter lag there {lag:5.1f} deg  "
                  f"{'stable' if m.closed_loop_stable else 'UNSTABLE'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
