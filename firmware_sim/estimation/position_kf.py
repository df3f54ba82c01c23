"""The drone's position/velocity Kalman filter, multi-rate, with delayed GNSS fixes.

Call order for the MCU loop (all times integer µs on the simulation clock):

1. :meth:`PositionKf.start` at arming (state = the arming point, at rest).
2. Every IMU sample: :meth:`predict` with ``a_ned = R(euler) a_frd`` and the sample's ``t_us``.
3. When a barometer sample arrives: :meth:`update_baro` (after the predict of the same tick).
4. When a GNSS fix arrives (at its ``t_us``, i.e. after its latency): :meth:`update_gnss` with
   its position converted to NED from the arming origin, its velocity, and its ``t_fix_us``.

With ``design.compensate_latency`` the fix is applied to the state as it was at ``t_fix_us`` and
the predictions and baro updates since then are replayed from a short log: for a linear filter
this gives exactly the estimate an undelayed fix would have given.

The steps are filterpy's :class:`~filterpy.kalman.KalmanFilter` arithmetic
(:mod:`.kalman_step`, held bit-identical to filterpy by the tests) without its copies: the
states a delayed fix may return to are kept by reference, since no step modifies an array in
place.  As in filterpy, ``x`` is an (n, 1) column and every vector is shaped (k, 1): a 1-D ``u``
would silently turn ``x`` into an (n, n) matrix (FIELD-NOTES).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .innovation_gate import exceeds_gate
from .kalman_step import kf_predict, kf_update
from .kf_designs import DiscreteModel, KfDesign

_H_POS_XY = np.zeros((2, 9))
_H_POS_XY[0, 0] = _H_POS_XY[1, 1] = 1.0
_H_VEL_XY = np.zeros((2, 9))
_H_VEL_XY[0, 3] = _H_VEL_XY[1, 4] = 1.0
_H_Z = np.zeros((1, 9))
_H_Z[0, 2] = 1.0
#: The state each row of those models picks (what the innovation gate reads).
_PICKS = {"gnss_pos": (0, 1), "gnss_vel": (3, 4), "baro": (2,)}


@dataclass(frozen=True)
class PositionEstimate:
    """The filter's output at ``t_us`` (NED from the arming point).

    Attributes
    ----------
    t_us : int
    pos_ned_m, vel_ned_m_s, accel_bias_ned_m_s2 : ndarray (3,)
        The bias is zero for a design without bias states.
    pos_sigma_m, vel_sigma_m_s : ndarray (3,)
        Square roots of the covariance diagonal.
    """

    t_us: int
    pos_ned_m: np.ndarray
    vel_ned_m_s: np.ndarray
    accel_bias_ned_m_s2: np.ndarray
    pos_sigma_m: np.ndarray
    vel_sigma_m_s: np.ndarray


class _Event:
    """One filter input in the replay log, with the state it was applied to."""

    __slots__ = ("t_us", "kind", "data", "x_before", "p_before", "t_before_us")

    def __init__(self, t_us: int, kind: str, data: tuple):
        self.t_us = t_us
        self.kind = kind            # "predict", "baro", "gnss"
        self.data = data
        self.x_before: np.ndarray | None = None
        self.p_before: np.ndarray | None = None
        self.t_before_us = 0


class PositionKf:
    """Multi-rate position/velocity filter running a :class:`~.kf_designs.KfDesign`.

    Parameters
    ----------
    design : KfDesign
    history_s : float
        How far back a delayed GNSS fix may reach; older fixes are applied late and counted in
        ``stale_fixes``.
    nominal_dt_us : int, optional
        The IMU period: its discrete model is computed at once (others when first needed).

    Attributes
    ----------
    rejected : dict
        Measurements refused by the innovation gate, per kind.
    stale_fixes : int
    """

    def __init__(self, design: KfDesign, history_s: float = 0.5,
                 nominal_dt_us: int | None = None):
        self.design = design
        n = design.n_states
        self._x = np.zeros((n, 1))
        self._p = np.eye(n)
        self._eye = np.eye(n)
        self._h_pos, self._h_vel, self._h_z = _H_POS_XY[:, :n], _H_VEL_XY[:, :n], _H_Z[:, :n]
        self._r_pos = np.eye(2) * design.gnss_pos_sigma_m ** 2
        self._r_vel = (None if design.gnss_vel_sigma_m_s is None
                       else np.eye(2) * design.gnss_vel_sigma_m_s ** 2)
        self._r_z = np.array([[design.baro_sigma_m ** 2]])
        self._models: dict[int, DiscreteModel] = {}
        self._log: deque[_Event] = deque()
        self._history_us = round(history_s * 1e6)
        self._t_us: int | None = None
        self.last_gnss_t_us: int | None = None
        self.rejected = {"gnss_pos": 0, "gnss_vel": 0, "baro": 0}
        self.stale_fixes = 0
        if nominal_dt_us is not None:
            # discretised now, not at the first prediction: two matrix exponentials take
            # milliseconds, a real-time vehicle's first cycle after arming
            self._model(int(nominal_dt_us))

    # -- lifecycle -----------------------------------------------------------------------
    def start(self, t_us: int, pos_ned_m=(0.0, 0.0, 0.0), vel_ned_m_s=(0.0, 0.0, 0.0)) -> None:
        """(Re)initialise at ``t_us``: position and velocity given, bias zero, P = P0."""
        n = self.design.n_states
        x = np.zeros((n, 1))
        x[0:3, 0] = pos_ned_m
        x[3:6, 0] = vel_ned_m_s
        self._x = x
        self._p = np.diag(self.design.p0_diag).astype(float)
        self._t_us = int(t_us)
        self._log.clear()
        self.last_gnss_t_us = None

    def translate(self, delta_pos_ned_m, delta_vel_ned_m_s=(0.0, 0.0, 0.0)) -> None:
        """Move the estimate by a known displacement and velocity change, keeping its error and
        covariance.

        The replay log moves along the same straight path (an entry ``dt`` ago by
        ``delta_pos - delta_vel * dt``), a solution of the filter's dynamics with no input, so a
        delayed fix replayed afterwards gives what a filter started moved would give.  Only for
        starting a simulation in the air: the filter converged on the ground, and the vehicle
        is put where the scenario begins as if it had flown there with the filter's error
        unchanged.  A real filter never needs this.
        """
        self._require_started()
        dp = _finite(delta_pos_ned_m, 3, "displacement")
        dv = _finite(delta_vel_ned_m_s, 3, "velocity change")
        states = {id(e.x_before): (e.x_before, e.t_before_us) for e in self._log
                  if e.x_before is not None}
        states[id(self._x)] = (self._x, self._t_us)   # by identity: shift each array once
        for x, t_us in states.values():
            x[0:3] += dp - dv * ((self._t_us - t_us) * 1e-6)
            x[3:6] += dv

    @property
    def started(self) -> bool:
        return self._t_us is not None

    @property
    def t_us(self) -> int:
        """Time of the current estimate, µs."""
        self._require_started()
        return self._t_us

    # -- the three inputs ----------------------------------------------------------------
    def predict(self, accel_ned_m_s2, t_us: int) -> None:
        """Propagate to ``t_us`` with ``accel_ned_m_s2`` (m/s^2, NED, gravity removed) held
        over the step since the previous call."""
        self._require_started()
        dt_us = int(t_us) - self._t_us
        if dt_us <= 0:
            raise ValueError(f"predict to t_us={t_us} is not after the estimate ({self._t_us})")
        u = _finite_column3(accel_ned_m_s2, "acceleration")
        self._apply(_Event(int(t_us), "predict", (u, dt_us)))
        self._prune()

    def update_baro(self, z_m: float) -> bool:
        """Barometer altitude as NED z (``-altitude above the arming point``), m.  Returns
        False if the innovation gate rejected it."""
        self._require_started()
        z = float(z_m)
        if not math.isfinite(z):
            raise ValueError(f"barometer z is not finite: {[z]}")
        return self._apply(_Event(self._t_us, "baro", (z,)))

    def update_gnss(self, pos_ne_m, vel_ne_m_s, t_fix_us: int) -> bool:
        """A GNSS fix: north/east position from the arming origin (m), horizontal velocity
        (m/s, or None), describing the instant ``t_fix_us``.  Returns False if the position was
        rejected by the gate."""
        self._require_started()
        pos = _finite(np.asarray(pos_ne_m, dtype=float)[:2], 2, "GNSS position")
        vel = None if vel_ne_m_s is None else _finite(vel_ne_m_s, 2, "GNSS velocity")
        t_fix = int(t_fix_us)
        if not self.design.compensate_latency or t_fix >= self._t_us:
            ok = self._apply(_Event(self._t_us, "gnss", (pos, vel)))
        else:
            ok = self._insert_delayed(_Event(t_fix, "gnss", (pos, vel)))
        if ok:
            self.last_gnss_t_us = t_fix
        return ok

    # -- outputs -------------------------------------------------------------------------
    def estimate(self) -> PositionEstimate:
        self._require_started()
        x = self._x[:, 0]
        sig = np.sqrt(np.diag(self._p))
        bias = x[6:9].copy() if self.design.n_states == 9 else np.zeros(3)
        return PositionEstimate(self._t_us, x[0:3].copy(), x[3:6].copy(), bias,
                                sig[0:3].copy(), sig[3:6].copy())

    def position_velocity(self) -> tuple[list[float], list[float]]:
        """The estimate's NED position (m) and velocity (m/s) as floats (the per-cycle path of
        :meth:`estimate`)."""
        self._require_started()
        x = self._x[0:6, 0].tolist()
        return x[0:3], x[3:6]

    def healthy(self, now_us: int, gnss_timeout_s: float = 1.0, max_pos_sigma_m: float = 5.0
                ) -> bool:
        """Started, an accepted GNSS fix within ``gnss_timeout_s``, horizontal sigma bounded
        (the status bit "estimator healthy" of PROTOCOL.md)."""
        if self._t_us is None or self.last_gnss_t_us is None:
            return False
        if now_us - self.last_gnss_t_us > gnss_timeout_s * 1e6:
            return False
        var_x, var_y = float(self._p[0, 0]), float(self._p[1, 1])
        return (var_x >= 0.0 and var_y >= 0.0 and math.sqrt(var_x) < max_pos_sigma_m
                and math.sqrt(var_y) < max_pos_sigma_m)

    # -- internals -----------------------------------------------------------------------
    def _require_started(self) -> None:
        if self._t_us is None:
            raise RuntimeError("PositionKf.start() has not been called")

    def _model(self, dt_us: int) -> DiscreteModel:
        model = self._models.get(dt_us)
        if model is None:
            model = self.design.discrete(dt_us * 1e-6)
            if len(self._models) < 64:      # IMU jitter must not grow the cache without bound
                self._models[dt_us] = model
        return model

    def _apply(self, event: _Event) -> bool:
        """Run one event on the filter, logging the state it started from (by reference: the
        steps make new arrays)."""
        event.x_before, event.p_before = self._x, self._p
        event.t_before_us = self._t_us
        ok = True
        if event.kind == "predict":
            u, dt_us = event.data
            f, bd, q = self._model(dt_us)
            self._x, self._p = kf_predict(self._x, self._p, f, bd, u, q)
            self._t_us = event.t_us
        elif event.kind == "baro":
            ok = self._gated_update(np.array([[event.data[0]]]), self._r_z, self._h_z, "baro")
        else:
            pos, vel = event.data
            ok = self._gated_update(pos, self._r_pos, self._h_pos, "gnss_pos")
            if vel is not None and self._r_vel is not None:
                self._gated_update(vel, self._r_vel, self._h_vel, "gnss_vel")
        self._log.append(event)
        return ok

    def _gated_update(self, z: np.ndarray, r: np.ndarray, h: np.ndarray, kind: str) -> bool:
        x, p = self._x, self._p
        gate = self.design.gate_nis
        if gate is not None and exceeds_gate(z, x, p, r, h, _PICKS[kind], gate):
            self.rejected[kind] += 1
            return False
        self._x, self._p = kf_update(x, p, z, r, h, self._eye)
        return True

    def _insert_delayed(self, event: _Event) -> bool:
        """Apply ``event`` where it belongs in time, then replay everything after it."""
        log = self._log
        idx = len(log)          # the first entry after the fix; the log is in time order and
        while idx > 0 and log[idx - 1].t_us > event.t_us:     # a fix is late by a few entries
            idx -= 1
        if not log or (idx == 0 and event.t_us < log[0].t_before_us):   # beyond the history
            self.stale_fixes += 1
            event.t_us = self._t_us
            return self._apply(event)
        later = [log.pop() for _ in range(len(log) - idx)][::-1]
        first = later[0]
        self._x, self._p, self._t_us = first.x_before, first.p_before, first.t_before_us
        ok = self._apply(event)
        for e in later:
            self._apply(e)
        return ok

    def _prune(self) -> None:
        horizon = self._t_us - self._history_us
        while len(self._log) > 1 and self._log[1].t_us < horizon:
            self._log.popleft()


def _finite(values, n: int, what: str) -> np.ndarray:
    """``values`` as an (n, 1) column; NaN/inf (a reading without a fix) must not reach P."""
    col = np.asarray(values, dtype=float).reshape(n, 1)
    if not np.all(np.isfinite(col)):
        raise ValueError(f"{what} is not finite: {col.ravel().tolist()}")
    return col


def _finite_column3(values, what: str) -> np.ndarray:
    """Three values as a (3, 1) column, refusing NaN/inf (the per-IMU-sample path of
    :func:`_finite`); any shape holding three values, as there."""
    a, b, c = np.asarray(values, dtype=float).ravel().tolist()
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        raise ValueError(f"{what} is not finite: {[a, b, c]}")
    return np.array([[a], [b], [c]])


def body_velocity_frd(euler_rad, vel_ned_m_s) -> np.ndarray:
    """Body velocity u, v, w (m/s) from a NED velocity and the attitude: ``R^T v``."""
    return np.array(body_from_ned([float(a) for a in euler_rad],
                                  [float(v) for v in vel_ned_m_s]))


def body_from_ned(euler_rad, vec_ned) -> tuple[float, float, float]:
    """``R(euler)^T v`` on floats (rad in; the unit of ``v`` out), bit for bit numpy's
    ``rot_body_to_ned(*euler).T @ v``: the same entries, each sum run left to right from 0.0 as
    that product runs it, zero signs included."""
    roll, pitch, yaw = euler_rad
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    a, b, c = vec_ned
    return (0.0 + cp * cy * a + cp * sy * b + -sp * c,
            0.0 + (sr * sp * cy - cr * sy) * a + (sr * sp * sy + cr * cy) * b + sr * cp * c,
            0.0 + (cr * sp * cy + sr * sy) * a + (cr * sp * sy - sr * cy) * b + cr * cp * c)
