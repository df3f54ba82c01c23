"""Impulsive motor-current spikes: the faulty ESC of the KTH thesis (Fig. 27, §12.6).

The thesis saw the motors twitch at random, more violently at higher current, leaving Dirac-like
spikes in the pitch rate.  Modelled as a Poisson train of rectangular current pulses, each in one
motor drawn at random: ``amplitude_a`` for ``duration_us``, at ``rate_hz`` on average over the
four motors.  The extra current is torque (``Kt`` times it) on that rotor, so it needs a
power-train setup.  Onsets fall on the plant's step grid; a pulse never overlaps the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.errors import ConfigError


@dataclass(frozen=True)
class SpikeSpec:
    """How often, how strong and how long the spikes are.

    Attributes
    ----------
    rate_hz : float
        Mean spikes per second over all four motors.
    amplitude_a : float
        Extra winding current during a spike, A.
    duration_us : int
        Length of each spike, µs.
    """

    rate_hz: float
    amplitude_a: float
    duration_us: int

    @classmethod
    def parse(cls, text: str) -> SpikeSpec:
        """``rate_hz=R,amp_a=A,dur_ms=D`` (the ``--spikes`` syntax).

        Raises
        ------
        ConfigError
            A missing, unknown or non-positive field.
        """
        fields = {}
        for part in text.split(","):
            name, sep, value = part.partition("=")
            name = name.strip()
            try:
                number = float(value) if sep else math.nan
            except ValueError:
                number = math.nan
            if name not in ("rate_hz", "amp_a", "dur_ms") or not (number > 0 and
                                                                 math.isfinite(number)):
                raise ConfigError(f"bad spike field {part!r} (want rate_hz=R,amp_a=A,dur_ms=D, "
                                  "each positive)", key="--spikes")
            fields[name] = number
        missing = {"rate_hz", "amp_a", "dur_ms"} - set(fields)
        if missing:
            raise ConfigError(f"--spikes lacks {', '.join(sorted(missing))}", key="--spikes")
        return cls(rate_hz=fields["rate_hz"], amplitude_a=fields["amp_a"],
                   duration_us=max(1, round(fields["dur_ms"] * 1000)))


class MotorSpikes:
    """The spike train of one run, drawn as it goes from its own generator.

    Parameters
    ----------
    spec : SpikeSpec
    rng : numpy.random.Generator
    step_us : int
        The plant's step: onsets and ends fall on its grid.
    t0_us : int
        When the train starts.
    """

    def __init__(self, spec: SpikeSpec, rng: np.random.Generator, step_us: int, t0_us: int = 0):
        self.spec = spec
        self._rng = rng
        self._step_us = int(step_us)
        self._duration_us = -(-spec.duration_us // self._step_us) * self._step_us
        self.count = 0
        self.motor: int | None = None
        self.next_change_us = self._draw_onset(int(t0_us))

    def _draw_onset(self, after_us: int) -> int:
        gap_us = self._rng.exponential(1e6 / self.spec.rate_hz)
        t = after_us + max(int(gap_us), 1)
        return -(-t // self._step_us) * self._step_us

    def change(self, current_a: np.ndarray) -> None:
        """At :attr:`next_change_us`: start the next spike or end the running one, writing the
        extra current of each motor into ``current_a`` (4)."""
        t = self.next_change_us
        if self.motor is None:
            self.motor = int(self._rng.integers(4))
            current_a[:] = 0.0
            current_a[self.motor] = self.spec.amplitude_a
            self.count += 1
            self.next_change_us = t + self._duration_us
        else:
            self.motor = None
            current_a[:] = 0.0
            self.next_change_us = self._draw_onset(t)
