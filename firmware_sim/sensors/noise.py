"""Error processes shared by the sensor models: first-order Gauss-Markov drift and quantisation."""

from __future__ import annotations

import math

import numpy as np


class GaussMarkov:
    """First-order Gauss-Markov process, discretised exactly for any step.

    ``e[k+1] = phi e[k] + sigma sqrt(1 - phi^2) n[k]`` with ``phi = exp(-dt / tau)``, so the
    process stays stationary with standard deviation ``sigma`` whatever the step sizes are.

    Parameters
    ----------
    sigma : float
        Stationary standard deviation (unit of the quantity).
    tau_s : float
        Correlation time, s.  Must be positive.
    rng : numpy.random.Generator
        The owning sensor's generator.
    size : int
        Number of independent channels.
    stationary_start : bool
        Draw the initial value from the stationary distribution (a sensor switched on long
        ago); ``False`` starts at zero (an error that was just calibrated out).
    """

    def __init__(self, sigma: float, tau_s: float, rng: np.random.Generator, size: int = 1,
                 *, stationary_start: bool = True):
        if tau_s <= 0.0:
            raise ValueError("tau_s must be positive")
        self._sigma = float(sigma)
        self._tau_s = float(tau_s)
        self._rng = rng
        self.value = (rng.normal(0.0, self._sigma, size) if stationary_start
                      else np.zeros(size))

    def step(self, dt_s: float) -> np.ndarray:
        """Advance by ``dt_s`` seconds and return the new value (a fresh array)."""
        if dt_s > 0.0 and self._sigma > 0.0:
            phi = math.exp(-dt_s / self._tau_s)
            drive = self._sigma * math.sqrt(1.0 - phi * phi)
            self.value = phi * self.value + self._rng.normal(0.0, drive, self.value.shape)
        return self.value.copy()


def quantise(value, lsb: float):
    """Round ``value`` to the nearest multiple of ``lsb`` (no-op for ``lsb <= 0``)."""
    if lsb <= 0.0:
        return value
    return np.round(np.asarray(value) / lsb) * lsb


def dt_since(last_t_us: int | None, t_us: int) -> float:
    """Seconds from the previous sample (0 for the first one)."""
    return 0.0 if last_t_us is None else (t_us - last_t_us) * 1e-6
