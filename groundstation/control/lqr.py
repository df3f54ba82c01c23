"""LQR design: continuous, discrete at the loop rate, with integral action.

Design offline, run ``u = u_ref - K (x - x_ref)`` in plain numpy in the loop (python-control's
own advice).  The discrete gain every flight needs is python-control's ``dlqr`` without
python-control: the same scipy Riccati solver on the same arguments (:func:`dlqr`, held equal to
``control.dlqr`` bit for bit by the tests), because importing python-control (scipy.signal,
matplotlib) took most of a flight's start-up; the continuous design still uses it.

The reference-input matrices Nx, Nu follow the Leuven case study §4.1; integral action on x, y,
z augments the state with the integrated position error (forward Euler at the loop rate, as
Leuven does).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocol.design_cache import cached_arrays
from protocol.errors import ConfigError
from protocol.preset import VehicleParams
from protocol.state_vector import N_STATES, X, Y, Z

from .discretise import zoh
from .linearise import LinearModel, actuated_model, controllability_rank, hover_model, output_matrix

#: Outputs the reference input tracks (Nx/Nu): position and heading.
TRACKED_OUTPUTS = ("x", "y", "z", "yaw")


@dataclass(frozen=True)
class LqrDesign:
    """A designed gain and what it was designed from.

    Attributes
    ----------
    K : ndarray (4, n)
        State feedback on [the 12 states, the applied wrench (4, when the preset has actuator
        lag), the integrated x, y, z errors (3, with integral action)].
    Q, R : ndarray
        The weights used.
    poles : ndarray
        Closed-loop eigenvalues (s-plane when continuous, z-plane when discrete).
    discrete : bool
    dt_s : float or None
        Sample time of a discrete design.
    integral : bool
    model : LinearModel
        The continuous hover model designed on (with actuator states when the preset has an
        actuator lag).
    Nx, Nu : ndarray
        Reference-input matrices for ``TRACKED_OUTPUTS`` (12 x 4 and 4 x 4).
    """

    K: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    poles: np.ndarray
    discrete: bool
    dt_s: float | None
    integral: bool
    model: LinearModel
    Nx: np.ndarray
    Nu: np.ndarray

    @property
    def K_state(self) -> np.ndarray:
        """The gain on the 12 plant states."""
        return self.K[:, :N_STATES]

    @property
    def K_act(self) -> np.ndarray | None:
        """The gain on the applied wrench (actuator states), or None."""
        n_act = self.model.n_actuator_states
        return self.K[:, N_STATES:N_STATES + n_act] if n_act else None

    @property
    def K_int(self) -> np.ndarray | None:
        """The gain on the integrated position error, or None."""
        return self.K[:, self.model.n_states:] if self.integral else None

    def continuous_poles(self) -> np.ndarray:
        """Closed-loop poles in the s-plane (mapped back from z for a discrete design)."""
        if not self.discrete:
            return self.poles
        return np.log(self.poles.astype(complex)) / self.dt_s


def design_lqr(params: VehicleParams, *, q_diag=None, r_diag=None, q_int_diag=None,
               integral: bool = False, discrete: bool = True,
               rate_hz: float | None = None, model_actuators: bool = True) -> LqrDesign:
    """Design an LQR for ``params`` about hover.

    Parameters
    ----------
    params : VehicleParams
    q_diag, r_diag, q_int_diag : sequence of float, optional
        Weight diagonals; the preset's ``[control]`` table by default.
    integral : bool
        Augment with the integrated x, y, z error (LQR-I).
    discrete : bool
        Discretise (zero-order hold) at ``rate_hz`` and use ``dlqr``; otherwise ``lqr``.
    rate_hz : float, optional
        Loop rate; the preset's ``rates.control_hz`` by default.
    model_actuators : bool
        Design on the model with the preset's actuator lag (default); False designs on the
        12-state model alone, as the source reports do (kept for comparison: on the flown kth
        loop it leaves a fraction of the phase margin, see ``loop_margins``).
    """
    model = actuated_model(params) if model_actuators else hover_model(params)
    if controllability_rank(model) < model.n_states:
        raise ConfigError("hover model is not controllable", source=params.source)
    q = np.diag(np.asarray(q_diag if q_diag is not None else params.control.q_diag, float))
    r = np.diag(np.asarray(r_diag if r_diag is not None else params.control.r_diag, float))
    q_int = np.diag(np.asarray(q_int_diag if q_int_diag is not None
                               else params.control.q_int_diag, float))
    _check_weights(q, r, q_int, params)
    # the actuator states carry no cost of their own: the inputs' cost is R
    q = np.pad(q, (0, model.n_actuator_states))
    dt_s = 1.0 / (rate_hz or params.rates.control_hz) if discrete else None
    a, b = model.A, model.B
    if discrete:
        a, b = zoh(a, b, dt_s)
    if integral:
        a, b, q = _augment(a, b, q, q_int, dt_s)
    if discrete:
        k, _s, poles = dlqr(a, b, q, r)
    else:
        import control  # the continuous design only (lqr-c, the loop-margin analysis)

        k, _s, poles = control.lqr(a, b, q, r)
    base = hover_model(params)
    a12, b12 = zoh(base.A, base.B, dt_s) if discrete else (base.A, base.B)
    nx, nu = reference_input(a12, b12, discrete)
    return LqrDesign(K=np.asarray(k), Q=q, R=r, poles=np.asarray(poles), discrete=discrete,
                     dt_s=dt_s, integral=integral, model=model, Nx=nx, Nu=nu)


def dlqr(a, b, q, r) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(K, S, E)``: the discrete LQR gain, the Riccati solution and the closed-loop poles.

    What ``control.dlqr(a, b, q, r)`` returns without slycot (as installed here): scipy's
    ``solve_discrete_are`` with a zero cross-weight ``s``, the gain solved from
    ``(B' S B + R) K = B' S A + s'`` and the eigenvalues of ``A - B K``, in the same order of
    operations.  The three come from the design cache when these arguments were solved before
    (:mod:`protocol.design_cache`).
    """
    a = np.array(a, ndmin=2, dtype=float)
    b = np.array(b, ndmin=2, dtype=float)
    q = np.array(q, ndmin=2, dtype=float)
    r = np.array(r, ndmin=2, dtype=float)
    k, s, e = cached_arrays("dlqr", [a, b, q, r], lambda: _dlqr_scipy(a, b, q, r))
    return k, s, e


def _dlqr_scipy(a, b, q, r):
    from scipy.linalg import eigvals, solve, solve_discrete_are

    cross = np.zeros((q.shape[0], r.shape[1]))
    s = solve_discrete_are(a, b, q, r, e=None, s=cross)
    k = solve(b.T @ s @ b + r, b.T @ s @ a + cross.T)
    return k, s, eigvals(a - b @ k)


def _augment(a, b, q, q_int, dt_s):
    """Append the integrated x, y, z error to the state (continuous or forward Euler)."""
    n = a.shape[0]
    c_pos = np.zeros((3, n))
    c_pos[0, X] = c_pos[1, Y] = c_pos[2, Z] = 1.0
    a_aug = np.zeros((n + 3, n + 3))
    a_aug[:n, :n] = a
    if dt_s is None:
        a_aug[n:, :n] = c_pos
    else:
        a_aug[n:, :n] = dt_s * c_pos
        a_aug[n:, n:] = np.eye(3)
    b_aug = np.vstack([b, np.zeros((3, b.shape[1]))])
    q_aug = np.zeros_like(a_aug)
    q_aug[:n, :n] = q
    q_aug[n:, n:] = q_int
    return a_aug, b_aug, q_aug


def reference_input(a, b, discrete: bool):
    """Nx, Nu such that x_ss = Nx r, u_ss = Nu r for a constant output reference r.

    Solves [[A - I, B], [C, 0]] [Nx; Nu] = [0; I] (discrete) or [[A, B], [C, 0]] ... (continuous),
    Leuven §4.1, with C picking :data:`TRACKED_OUTPUTS`.
    """
    c = output_matrix(TRACKED_OUTPUTS)
    n, m = a.shape[0], b.shape[1]
    top = a - np.eye(n) if discrete else a
    big = np.block([[top, b], [c, np.zeros((c.shape[0], m))]])
    rhs = np.vstack([np.zeros((n, c.shape[0])), np.eye(c.shape[0])])
    sol = np.linalg.solve(big, rhs)
    return sol[:n], sol[n:]


def _check_weights(q, r, q_int, params):
    if np.any(np.diag(q) < 0) or np.any(np.diag(q_int) < 0):
        raise ConfigError("Q weights must not be negative", source=params.source,
                          key="control.q_diag")
    if np.any(np.diag(r) <= 0):
        raise ConfigError("R weights must be positive", source=params.source,
                          key="control.r_diag")


#: The controllers ``--controller`` names: the LQR each flies (discrete at the loop rate, with
#: integral action on x, y, z, or the continuous design run at the loop rate for comparison).
CONTROLLER_DESIGNS = {
    "lqr": lambda params: design_lqr(params),
    "lqr-i": lambda params: design_lqr(params, integral=True),
    "lqr-c": lambda params: design_lqr(params, discrete=False),
}


def design_for_controller(params: VehicleParams, name: str) -> LqrDesign:
    """The design of the controller ``name`` (:data:`CONTROLLER_DESIGNS`).

    Raises
    ------
    ConfigError
        An unknown name.
    """
    try:
        make = CONTROLLER_DESIGNS[name]
    except KeyError:
        raise ConfigError(f"unknown controller {name!r} (choose from "
                          f"{', '.join(CONTROLLER_DESIGNS)})", key="--controller") from None
    return make(params)
