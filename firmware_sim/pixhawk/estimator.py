"""The autopilot's state estimate: the plant's truth plus plausible estimation error.

A Pixhawk's EKF fuses IMU, GNSS, barometer and magnetometer; modelling it is out of scope here.
What the controller and the ground station see instead is the true state with the errors such
an estimate has (chosen, order of magnitude of a PX4 EKF2 with a u-blox NEO-7 GNSS as on the
thesis's prototype, §5.3.2): a slow, correlated position error (first-order Gauss-Markov, the
GNSS's multipath and atmosphere after fusion), small white noise on velocity, acceleration,
attitude and rates.  Every draw comes from the estimator's own seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_sim.plant.truth import RigidBodyTruth
from firmware_sim.sensors.noise import GaussMarkov

from .messages import VehicleEstimate


@dataclass(frozen=True)
class EstimateNoise:
    """Standard deviations of the estimate's errors (SI units; 0 turns a term off)."""

    pos_drift_m: tuple[float, float, float] = (0.3, 0.3, 0.2)    # fused GNSS + baro
    pos_drift_tau_s: float = 20.0
    pos_white_m: float = 0.02
    vel_white_m_s: float = 0.03
    accel_white_m_s2: float = 0.1
    angle_white_rad: float = 0.003       # ≈ 0.2°
    rate_white_rad_s: float = 0.005      # ≈ 0.3°/s, a filtered gyro

    @classmethod
    def none(cls) -> EstimateNoise:
        """An estimate equal to the truth (tests of the control loops alone)."""
        return cls((0.0, 0.0, 0.0), 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)


DEFAULT_NOISE = EstimateNoise()


class NoisyTruthEstimator:
    """Turns the plant's truth into a :class:`VehicleEstimate` (module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
        This estimator's own generator.
    noise : EstimateNoise
    """

    def __init__(self, rng: np.random.Generator, noise: EstimateNoise = DEFAULT_NOISE):
        self.noise = noise
        self._rng = rng
        self._drift = [GaussMarkov(s, noise.pos_drift_tau_s, rng) for s in noise.pos_drift_m]
        self._white = np.repeat([noise.pos_white_m, noise.vel_white_m_s, noise.accel_white_m_s2,
                                 noise.angle_white_rad, noise.rate_white_rad_s], 3)
        self._last_t_us: int | None = None

    def estimate(self, truth: RigidBodyTruth) -> VehicleEstimate:
        dt_s = 0.0 if self._last_t_us is None else (truth.t_us - self._last_t_us) * 1e-6
        self._last_t_us = truth.t_us
        drift = [float(d.step(dt_s)[0]) for d in self._drift]
        e = (self._rng.standard_normal(15) * self._white).tolist()
        p, v, a = truth.pos_ned_m.tolist(), truth.vel_ned_m_s.tolist(), \
            truth.accel_ned_m_s2.tolist()
        ang, w = truth.euler_rad.tolist(), truth.rates_frd_rad_s.tolist()
        return VehicleEstimate(
            t_us=truth.t_us,
            pos_ned_m=(p[0] + drift[0] + e[0], p[1] + drift[1] + e[1], p[2] + drift[2] + e[2]),
            vel_ned_m_s=(v[0] + e[3], v[1] + e[4], v[2] + e[5]),
            accel_ned_m_s2=(a[0] + e[6], a[1] + e[7], a[2] + e[8]),
            euler_rad=(ang[0] + e[9], ang[1] + e[10], ang[2] + e[11]),
            rates_frd_rad_s=(w[0] + e[12], w[1] + e[13], w[2] + e[14]),
            landed=truth.on_ground)
