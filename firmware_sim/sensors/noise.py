"""Error processes shared by the sensor models: first-order Gauss-Markov drift and quantisation.

The per-sample paths run on Python floats: at 100 Hz a sensor's three-element arrays cost more
in numpy's call overhead than in arithmetic.  The float forms do the same IEEE operations in the
same order as the array forms they replace, so every output bit is unchanged.
"""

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
        start = rng.normal(0.0, self._sigma, size) if stationary_start else np.zeros(size)
        self._values: list[float] = start.tolist()

    @property
    def value(self) -> np.ndarray:
        """The current value of each channel (a fresh array)."""
        return np.array(self._values)

    def draws(self, dt_s: float) -> int:
        """How many standard normal draws a step of ``dt_s`` takes: one per channel, or none
        when nothing moves (a zero step or a zero sigma)."""
        return len(self._values) if dt_s > 0.0 and self._sigma > 0.0 else 0

    def advance(self, dt_s: float, normals) -> list[float]:
        """Advance by ``dt_s`` seconds on standard normal draws the caller took from the owning
        generator (:meth:`draws` of them, channel order) and return the new values (a fresh
        list).  This lets a sensor take all of one sample's draws in one call."""
        if normals:
            phi = math.exp(-dt_s / self._tau_s)
            drive = self._sigma * math.sqrt(1.0 - phi * phi)
            # ``0.0 + drive * n`` is what Generator.normal(0.0, drive) computes from its draw
            self._values = [phi * v + (0.0 + drive * n) for v, n in zip(self._values, normals,
                                                                        strict=True)]
        return list(self._values)

    def step(self, dt_s: float) -> np.ndarray:
        """Advance by ``dt_s`` seconds on this process's own draws and return the new value (a
        fresh array)."""
        n = self.draws(dt_s)
        return np.array(self.advance(dt_s, self._rng.standard_normal(n).tolist() if n else ()))


def quantise(value, lsb: float):
    """Round ``value`` to the nearest multiple of ``lsb`` (no-op for ``lsb <= 0``)."""
    if lsb <= 0.0:
        return value
    return np.round(np.asarray(value) / lsb) * lsb


def quantise_float(value: float, lsb: float) -> float:
    """:func:`quantise` of one float, bit for bit: half to even, and a zero keeps the sign of
    ``value / lsb`` as ``np.round`` keeps it."""
    if lsb <= 0.0:
        return value
    steps = value / lsb
    if not math.isfinite(steps):
        return steps * lsb
    n = round(steps)
    return n * lsb if n else math.copysign(0.0, steps) * lsb


def dt_since(last_t_us: int | None, t_us: int) -> float:
    """Seconds from the previous sample (0 for the first one)."""
    return 0.0 if last_t_us is None else (t_us - last_t_us) * 1e-6
