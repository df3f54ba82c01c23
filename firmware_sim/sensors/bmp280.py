"""Bosch BMP280 barometer (KTH thesis §10.5): pressure, and altitude relative to a reference.

The chip reports pressure; relative altitude is the MCU's job (:func:`altitude_m`, the barometric
formula, with the pressure averaged just before arming as the reference).  Error model, in
altitude terms: white noise (prop wash, turbulence) plus a slow drift (temperature coefficient,
weather), together about the datasheet's "relative accuracy +-0.12 hPa, equivalent to +-1 m" at
95 % (with a 2 s averaged reference).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .noise import GaussMarkov, dt_since, quantise_float

if TYPE_CHECKING:  # the truth record is only a type here; no plant import at run time
    from firmware_sim.plant.truth import RigidBodyTruth

SEA_LEVEL_PA = 101325.0
_ISA_EXPONENT = 5.255          # the Adafruit/Bosch formula's 1/0.1903
_ISA_SCALE_M = 44330.0


def isa_pressure_pa(alt_m: float, sea_level_pa: float = SEA_LEVEL_PA) -> float:
    """Standard-atmosphere pressure at ``alt_m`` metres above the reference level, Pa."""
    return sea_level_pa * (1.0 - alt_m / _ISA_SCALE_M) ** _ISA_EXPONENT


def isa_altitude_m(pressure_pa: float, sea_level_pa: float = SEA_LEVEL_PA) -> float:
    """Inverse of :func:`isa_pressure_pa`: standard-atmosphere altitude of ``pressure_pa``, m."""
    return _ISA_SCALE_M * (1.0 - (pressure_pa / sea_level_pa) ** (1.0 / _ISA_EXPONENT))


def altitude_m(pressure_pa: float, ref_pressure_pa: float) -> float:
    """Altitude above the level where the pressure is ``ref_pressure_pa``, m.

    A difference of standard-atmosphere altitudes, so it is exact for the ISA at any reference
    height; the Adafruit ``readAltitude(ref)`` shortcut (the sea-level formula with ``ref`` as
    sea level) is 0.07 % off at 30 m, which does not matter but need not be copied.
    """
    return isa_altitude_m(pressure_pa) - isa_altitude_m(ref_pressure_pa)


@dataclass(frozen=True)
class Bmp280Config:
    """BMP280 model parameters (datasheet BST-BMP280-DS001 unless noted)."""

    rate_hz: float = 25.0           # ~26 Hz ODR, "indoor navigation" setting (datasheet Table 15)
    origin_alt_m: float = 30.0      # height of the plant's NED origin above sea level, m
    noise_m: float = 0.45           # white, in flight (datasheet RMS noise is 1.7 cm at rest;
    #                                 prop wash dominates; chosen so white + drift ~ 1 m at 95 %)
    drift_m: float = 0.2            # ~1.5 K warm-up x 12.6 cm/K offset temperature coefficient
    drift_tau_s: float = 120.0
    pressure_lsb_pa: float = 0.16   # 20-bit ultra-high-resolution output (datasheet Table 7)


@dataclass(frozen=True)
class Bmp280Reading:
    """One pressure sample.

    Attributes
    ----------
    t_us : int
    pressure_pa : float
        Compensated pressure, Pa.
    """

    t_us: int
    pressure_pa: float


class Bmp280:
    """Seeded BMP280 model; call :meth:`sample` every ``period_us``."""

    def __init__(self, config: Bmp280Config, rng: np.random.Generator):
        self.config = config
        self.period_us = round(1e6 / config.rate_hz)
        self._rng = rng
        self._drift = GaussMarkov(config.drift_m, config.drift_tau_s, rng, 1)
        self._last_t_us: int | None = None

    def sample(self, truth: RigidBodyTruth) -> Bmp280Reading:
        cfg = self.config
        dt_s = dt_since(self._last_t_us, truth.t_us)
        self._last_t_us = truth.t_us
        # one call takes the drift's draw (if it moves) and the white noise's, in that order
        n_drift = self._drift.draws(dt_s)
        z = self._rng.standard_normal(n_drift + 1).tolist()
        drift = self._drift.advance(dt_s, z[:n_drift])[0]
        alt = (cfg.origin_alt_m - float(truth.pos_ned_m[2]) + drift
               + (0.0 + cfg.noise_m * z[n_drift]))
        return Bmp280Reading(truth.t_us, quantise_float(isa_pressure_pa(alt),
                                                        cfg.pressure_lsb_pa))
