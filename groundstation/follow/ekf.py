"""An extended Kalman filter for the car, beside the complementary filter, for comparison.

Same inputs and outputs, same timing (:mod:`.fusion`: 100 Hz dead reckoning, fixes applied at the
instant they describe and the steps since replayed).  The state is ``[north_m, east_m,
heading_rad, yaw_rate_bias_rad_s, wheel_scale]``; the yaw rate and wheel speed are inputs::

    heading' = r_meas - b,   (north, east)' = s v_wheel (cos heading, sin heading),   b' = s' = 0

propagated by the same trapezoid step as the complementary filter (so the two differ only in how
they weigh fixes), linearised for the covariance, with process noise as spectral densities.
A fix measures north, east and, when the car moves fast enough, the course (its variance grows
as the speed falls: ``(sigma_v / v)**2``) and the speed (``s v_wheel``).  While the wheels stand
still the yaw-rate reading is a measurement of the bias.

filterpy's :class:`~filterpy.kalman.ExtendedKalmanFilter` does the covariance algebra (its update
is in Joseph form); its state is a column vector, so every vector given to it is (n, 1)
(FIELD-NOTES: a 1-D ``u`` silently turns the state into a matrix).

The fixes' errors are time-correlated (FIELD-NOTES), which a Kalman filter with white
measurement noise does not model; the default measurement variance is the receiver's total
(white plus slow), which keeps its gain near the complementary filter's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from .fusion import DelayedFixFilter, FusionStep, GnssObservation, dead_reckon, wrap_pi
from .geodesy import GeodeticOrigin

N_STATES = 5
NORTH, EAST, HEADING, BIAS, SCALE = range(N_STATES)


@dataclass(frozen=True)
class EkfTuning:
    """Noise levels of the car EKF (1-sigma, or spectral densities where the unit has a /s).

    Attributes
    ----------
    position_psd_m2_s : float
        Unmodelled motion (side slip, model error) per axis, m^2/s.  Small, as the simulated
        car does not slip: 1e-4 gives a 1.2 cm jitter p99 and the lowest error of 5e-5..1e-2
        (``tools/tune_car_filter.py``); a real car on ice slips and wants more.
    heading_psd_rad2_s : float
        The yaw-rate sensor's white noise, integrated into heading, rad^2/s.
    bias_psd : float
        Random walk of the yaw-rate bias, (rad/s)^2/s.
    scale_psd : float
        Random walk of the wheel-speed scale, 1/s.
    gnss_position_m : float
        A fix's position error per axis (the VBOX 3i's 1.2 m horizontal RMS / sqrt 2).
    gnss_velocity_m_s : float
        A fix's velocity error per axis; the course's error is this over the speed.
    gnss_heading_floor_rad : float
        The course's error at speed (the data sheet's 0.1 deg).
    yaw_rate_noise_rad_s : float
        Per-sample yaw-rate noise (for the bias measurement while standing still).
    initial_bias_sigma_rad_s : float
        Prior of the bias (FIELD-NOTES' 3.75 deg/s at worst).
    initial_scale_sigma : float
        Prior of the wheel-speed scale (3 %).
    """

    position_psd_m2_s: float = 1e-4
    heading_psd_rad2_s: float = 1e-6
    bias_psd: float = 1e-9
    scale_psd: float = 1e-7
    gnss_position_m: float = 0.85
    gnss_velocity_m_s: float = 0.03
    gnss_heading_floor_rad: float = math.radians(0.1)
    yaw_rate_noise_rad_s: float = math.radians(0.1)
    initial_bias_sigma_rad_s: float = math.radians(3.75)
    initial_scale_sigma: float = 0.03


class _EkfState(NamedTuple):
    x: np.ndarray            # (5, 1)
    P: np.ndarray            # (5, 5)
    heading_known: bool


class _CarEkfCore(ExtendedKalmanFilter):
    """filterpy's EKF with the car's nonlinear propagation in :meth:`predict_x`."""

    def __init__(self):
        super().__init__(dim_x=N_STATES, dim_z=2, dim_u=2)
        self.step_inputs = (0.0, 0.0, 0.0, 0.0)          # r_mean, v0, v1, dt_s

    def predict_x(self, u=0):
        r_mean, v0, v1, dt_s = self.step_inputs
        x = self.x
        s, b = float(x[SCALE, 0]), float(x[BIAS, 0])
        north, east, heading = dead_reckon(float(x[NORTH, 0]), float(x[EAST, 0]),
                                           float(x[HEADING, 0]), r_mean - b, s * v0, s * v1,
                                           dt_s)
        self.x = np.array([[north], [east], [heading], [b], [s]])


def _residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    y = a - b
    if y.shape[0] > 2:                                   # the course is row 2 when present
        y[2, 0] = wrap_pi(float(y[2, 0]))
    return y


class CarEkf(DelayedFixFilter):
    """The car's state from its CAN measurements by an EKF (module docstring).

    Parameters
    ----------
    tuning : EkfTuning
    gnss_latency_s : float
    origin : GeodeticOrigin, optional
    **kwargs
        The rest of :class:`~.fusion.DelayedFixFilter`'s parameters.
    """

    def __init__(self, tuning: EkfTuning = EkfTuning(), *, gnss_latency_s: float = 0.02,
                 origin: GeodeticOrigin | None = None, **kwargs):
        super().__init__(gnss_latency_s=gnss_latency_s, origin=origin, **kwargs)
        self.tuning = tuning
        self._core = _CarEkfCore()
        self._psd = np.diag([tuning.position_psd_m2_s, tuning.position_psd_m2_s,
                             tuning.heading_psd_rad2_s, tuning.bias_psd, tuning.scale_psd])

    def _load(self, state: _EkfState) -> _CarEkfCore:
        core = self._core
        core.x, core.P = state.x.copy(), state.P.copy()
        return core

    def _initial_state(self, obs: GnssObservation) -> _EkfState:
        t = self.tuning
        known = obs.heading_rad is not None
        x = np.array([[obs.north_m], [obs.east_m], [obs.heading_rad if known else 0.0], [0.0],
                      [1.0]])
        heading_var = self._heading_var(obs) if known else math.pi ** 2
        P = np.diag([t.gnss_position_m ** 2, t.gnss_position_m ** 2, heading_var,
                     t.initial_bias_sigma_rad_s ** 2, t.initial_scale_sigma ** 2])
        return _EkfState(x, P, known)

    def _heading_var(self, obs: GnssObservation) -> float:
        t = self.tuning
        return t.gnss_heading_floor_rad ** 2 + (t.gnss_velocity_m_s / obs.speed_m_s) ** 2

    def _propagate(self, state: _EkfState, step0: FusionStep, step1: FusionStep,
                   dt_s: float) -> _EkfState:
        core = self._load(state)
        r_mean = 0.5 * (step0.yaw_rate_rad_s + step1.yaw_rate_rad_s)
        still = self.standstill_speed_m_s
        if step0.speed_m_s <= still and step1.speed_m_s <= still:
            # standing still: no motion, and the reading is the bias
            core.F = np.eye(N_STATES)
            core.Q = self._psd * dt_s
            core.P = core.P + core.Q
            r_var = self.tuning.yaw_rate_noise_rad_s ** 2
            core.update(np.array([[r_mean]]), lambda x: _H_BIAS, lambda x: x[[BIAS]],
                        R=np.array([[r_var]]))
            return _EkfState(core.x.copy(), core.P.copy(), state.heading_known)
        x = state.x
        heading, s = float(x[HEADING, 0]), float(x[SCALE, 0])
        v0, v1 = step0.speed_m_s, step1.speed_m_s
        heading1 = heading + (r_mean - float(x[BIAS, 0])) * dt_s
        c0, s0, c1, s1 = math.cos(heading), math.sin(heading), math.cos(heading1), \
            math.sin(heading1)
        half = 0.5 * dt_s
        F = np.eye(N_STATES)
        F[NORTH, HEADING] = -half * s * (v0 * s0 + v1 * s1)
        F[EAST, HEADING] = half * s * (v0 * c0 + v1 * c1)
        F[NORTH, BIAS] = half * s * v1 * s1 * dt_s
        F[EAST, BIAS] = -half * s * v1 * c1 * dt_s
        F[NORTH, SCALE] = half * (v0 * c0 + v1 * c1)
        F[EAST, SCALE] = half * (v0 * s0 + v1 * s1)
        F[HEADING, BIAS] = -dt_s
        core.F = F
        core.Q = self._psd * dt_s
        core.step_inputs = (r_mean, v0, v1, dt_s)
        core.predict(u=np.zeros((2, 1)))
        return _EkfState(core.x.copy(), core.P.copy(), state.heading_known)

    def _correct(self, state: _EkfState, obs: GnssObservation) -> _EkfState:
        t = self.tuning
        core = self._load(state)
        known = state.heading_known
        if obs.heading_rad is not None and not known:
            # first usable course: take it outright, and the fix (the dead reckoning so far ran
            # on a guessed heading)
            core.x[[NORTH, EAST, HEADING], 0] = obs.north_m, obs.east_m, obs.heading_rad
            for i, var in ((NORTH, t.gnss_position_m ** 2), (EAST, t.gnss_position_m ** 2),
                           (HEADING, self._heading_var(obs))):
                core.P[i, :] = core.P[:, i] = 0.0
                core.P[i, i] = var
            return _EkfState(core.x.copy(), core.P.copy(), True)
        rows, z, var = [NORTH, EAST], [obs.north_m, obs.east_m], [t.gnss_position_m ** 2] * 2
        if obs.heading_rad is not None:
            rows.append(HEADING)
            z.append(float(core.x[HEADING, 0]) + wrap_pi(obs.heading_rad
                                                         - float(core.x[HEADING, 0])))
            var.append(self._heading_var(obs))
        use_speed = obs.speed_m_s is not None and obs.wheel_speed_m_s > self.standstill_speed_m_s
        H = np.zeros((len(rows) + use_speed, N_STATES))
        for i, r in enumerate(rows):
            H[i, r] = 1.0
        if use_speed:
            H[-1, SCALE] = obs.wheel_speed_m_s
            z.append(obs.speed_m_s)
            var.append(t.gnss_velocity_m_s ** 2)

        def hx(x: np.ndarray) -> np.ndarray:
            return H @ x                  # linear: position, course, s * v_wheel

        core.update(np.array(z).reshape(-1, 1), lambda x: H, hx, R=np.diag(var),
                    residual=_residual)
        return _EkfState(core.x.copy(), core.P.copy(), known)

    def _local(self, state: _EkfState, yaw_rate_rad_s: float, speed_m_s: float):
        x = state.x
        bias = float(x[BIAS, 0])
        return (float(x[NORTH, 0]), float(x[EAST, 0]), float(x[HEADING, 0]),
                float(x[SCALE, 0]) * speed_m_s, yaw_rate_rad_s - bias, bias)


_H_BIAS = np.eye(N_STATES)[[BIAS]]
