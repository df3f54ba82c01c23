"""The two position/velocity Kalman filter designs: the KTH thesis's and ours.

Both use the accelerometer as the input (``a_ned = R(euler) a_frd``, KTH eq. 11, 16-17) and GNSS
xy plus barometer z as measurements.  They differ in discretisation, states and measurements:

============================  =============================  ===================================
                              :func:`thesis_design`          :func:`zoh_design`
============================  =============================  ===================================
states                        x y z vx vy vz                 + accelerometer bias bx by bz (NED)
discretisation                backward Euler (eq. 19)        exact ZOH, Van Loan Q
process noise                 sigma_a^2 diag(k1 T^2, k2 T)   accel white noise + bias random walk
                              (eq. 27, k1 0.1, k2 0.3)
GNSS velocity (0.1 m/s)       not used                       used (speed and course)
GNSS latency                  ignored                        fix applied at its own time
outlier gate                  none                           chi-square on the innovation
============================  =============================  ===================================

The bias states matter because the BNO055's linear acceleration carries a slowly varying error
(its gravity removal along a slightly wrong attitude, ~0.05 m/s^2) that a plain integrator turns
into velocity drift; GNSS velocity makes that bias observable within seconds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .discretise import backward_euler, van_loan_q, zoh

DiscreteModel = tuple[np.ndarray, np.ndarray, np.ndarray]   # F, B_d, Q


@dataclass(frozen=True)
class KfDesign:
    """What a :class:`~.position_kf.PositionKf` runs.

    Attributes
    ----------
    name : str
    n_states : int
        6 (position, velocity) or 9 (plus accelerometer bias).
    discrete : callable
        ``discrete(dt_s) -> (F, B_d, Q)`` for one prediction step.
    gnss_pos_sigma_m, baro_sigma_m : float
        Measurement standard deviations, m.
    gnss_vel_sigma_m_s : float or None
        None: the GNSS velocity is not used.
    compensate_latency : bool
        Apply each GNSS fix at the time it describes (replaying what came after).
    gate_nis : float or None
        Reject a measurement whose normalised innovation squared exceeds this.
    p0_diag : tuple of float
        Initial covariance diagonal (variances: m^2, m^2/s^2, m^2/s^4).
    """

    name: str
    n_states: int
    discrete: Callable[[float], DiscreteModel]
    gnss_pos_sigma_m: float
    gnss_vel_sigma_m_s: float | None
    baro_sigma_m: float
    compensate_latency: bool
    gate_nis: float | None
    p0_diag: tuple[float, ...]


def double_integrator(n_axes: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Continuous ``(A, B)`` of KTH eq. 17: state [p, v], input a."""
    eye, zero = np.eye(n_axes), np.zeros((n_axes, n_axes))
    a = np.block([[zero, eye], [zero, zero]])
    b = np.vstack([zero, eye])
    return a, b


def thesis_q(dt_s: float, sigma_a: float, k1: float, k2: float) -> np.ndarray:
    """KTH eq. 27: ``Q = sigma_a^2 diag(k1 T^2 (x3), k2 T (x3))``."""
    return sigma_a ** 2 * np.diag([k1 * dt_s ** 2] * 3 + [k2 * dt_s] * 3)


def thesis_design(*, sigma_a: float = 0.03 / 1.96, k1: float = 0.1, k2: float = 0.3,
                  gnss_sigma_m: float = 3.0 / 1.96, baro_sigma_m: float = 1.8 / 1.96
                  ) -> KfDesign:
    """The KTH thesis filter (§11.2, §12.4).

    ``sigma_a^2 = 2.34e-4`` is the thesis's number for "an uncertainty of about 0.03 m/s^2" at
    95 %; R is 3/1.96 m for GNSS xy and, after its tuning, 1.8/1.96 m for the barometer (the
    datasheet value would be 1/1.96 m).
    """
    a, b = double_integrator()

    def discrete(dt_s: float) -> DiscreteModel:
        f, bd = backward_euler(a, b, dt_s)
        return f, bd, thesis_q(dt_s, sigma_a, k1, k2)

    return KfDesign("thesis", 6, discrete, gnss_sigma_m, None, baro_sigma_m,
                    compensate_latency=False, gate_nis=None,
                    p0_diag=(0.5 ** 2,) * 3 + (0.1 ** 2,) * 3)


def bias_model() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous ``(A, B, G)`` of p' = v, v' = a_meas - b + w_a, b' = w_b."""
    eye, zero = np.eye(3), np.zeros((3, 3))
    a = np.block([[zero, eye, zero], [zero, zero, -eye], [zero, zero, zero]])
    b = np.vstack([zero, eye, zero])
    g = np.block([[zero, zero], [eye, zero], [zero, eye]])
    return a, b, g


def zoh_design(*, accel_noise_m_s2: float = 0.035, accel_rate_hz: float = 100.0,
               bias_walk_h_m_s2_sqrt_s: float = 0.03, bias_walk_v_m_s2_sqrt_s: float = 0.003,
               gnss_sigma_m: float = 3.0 / 1.96,
               gnss_vel_sigma_m_s: float | None = 0.1 / 1.96, baro_sigma_m: float = 1.0 / 1.96,
               gate_nis: float | None = 25.0) -> KfDesign:
    """Our filter: exact ZOH with Van Loan Q, accelerometer-bias states, GNSS velocity.

    Parameters
    ----------
    accel_noise_m_s2 : float
        White error per accelerometer sample in NED (BNO055 noise 0.03, Euler jitter and
        quantisation together ~0.035 m/s^2); its PSD is ``accel_noise^2 / accel_rate_hz``.
    bias_walk_h_m_s2_sqrt_s : float
        Horizontal bias random walk: ~sqrt(2 sigma^2 / tau) of the BNO055 tilt-leak process
        (0.05 m/s^2, 5 s).  A tilt error leaks gravity into the horizontal axes only.
    bias_walk_v_m_s2_sqrt_s : float
        Vertical bias random walk: the accelerometer's own bias is nearly constant, and a larger
        value would let barometer noise into the vertical velocity.
    gnss_vel_sigma_m_s : float or None
        Datasheet 0.1 m/s read as 95 %; None drops the GNSS velocity (position-only GNSS).
    gate_nis : float or None
        Innovation gate; 25 is beyond the 0.9999 chi-square quantile for 1-2 dof.
    """
    a, b, g = bias_model()
    qc = np.diag([accel_noise_m_s2 ** 2 / accel_rate_hz] * 3 + [bias_walk_h_m_s2_sqrt_s ** 2] * 2
                 + [bias_walk_v_m_s2_sqrt_s ** 2])

    def discrete(dt_s: float) -> DiscreteModel:
        f, bd = zoh(a, b, dt_s)
        return f, bd, van_loan_q(a, g, qc, dt_s)

    return KfDesign("zoh", 9, discrete, gnss_sigma_m, gnss_vel_sigma_m_s, baro_sigma_m,
                    compensate_latency=True, gate_nis=gate_nis,
                    p0_diag=(0.5 ** 2,) * 3 + (0.1 ** 2,) * 3 + (0.05 ** 2,) * 3)
