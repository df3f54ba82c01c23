"""Second-order Butterworth low-pass on the body rates p, q, r (KTH thesis §12.2, eq. 26).

Designed once with ``scipy.signal.butter(2, 10, fs=100)``; run per sample as a hand-written
direct-form-II-transposed biquad on plain floats, because per-sample ``lfilter`` calls cost about
14x more (FIELD-NOTES: 0.32 µs vs 4.6 µs).
"""

from __future__ import annotations

import math

import numpy as np

from protocol.design_cache import cached_arrays


class RateFilter:
    """Three identical biquads, one per body axis.

    Parameters
    ----------
    cutoff_hz : float
        -3 dB frequency, Hz (thesis: 10 Hz).
    fs_hz : float
        Sample rate, Hz (the IMU's 100 Hz).

    Attributes
    ----------
    b, a : ndarray (3,)
        The scipy design, ``a[0] == 1``.
    """

    def __init__(self, cutoff_hz: float = 10.0, fs_hz: float = 100.0):
        if not 0.0 < cutoff_hz < fs_hz / 2.0:
            raise ValueError("cutoff must lie between 0 and the Nyquist frequency")
        self.cutoff_hz = float(cutoff_hz)
        self.fs_hz = float(fs_hz)
        self.b, self.a, self._zi = _design(self.cutoff_hz, self.fs_hz)
        self._b0, self._b1, self._b2 = (float(c) for c in self.b)
        self._a1, self._a2 = float(self.a[1]), float(self.a[2])
        self._s1 = [0.0, 0.0, 0.0]
        self._s2 = [0.0, 0.0, 0.0]

    def reset(self, rates=(0.0, 0.0, 0.0)) -> None:
        """Start in steady state at ``rates`` (no start-up transient), as ``lfilter_zi`` does."""
        for i, x in enumerate(rates):
            self._s1[i] = float(self._zi[0]) * float(x)
            self._s2[i] = float(self._zi[1]) * float(x)

    def step(self, p: float, q: float, r: float) -> tuple[float, float, float]:
        """Filter one sample of each rate, rad/s in, rad/s out."""
        b0, b1, b2, a1, a2 = self._b0, self._b1, self._b2, self._a1, self._a2
        s1, s2 = self._s1, self._s2
        out = []
        for i, x in enumerate((p, q, r)):
            y = b0 * x + s1[i]
            s1[i] = b1 * x - a1 * y + s2[i]
            s2[i] = b2 * x - a2 * y
            out.append(y)
        return out[0], out[1], out[2]

    def response(self, f_hz: float) -> complex:
        """Frequency response H(e^{j 2 pi f / fs}) at ``f_hz``."""
        from scipy import signal

        _, h = signal.freqz(self.b, self.a, worN=[f_hz], fs=self.fs_hz)
        return complex(h[0])

    def gain_db(self, f_hz: float) -> float:
        """Magnitude at ``f_hz``, dB."""
        return 20.0 * math.log10(abs(self.response(f_hz)))

    def phase_lag_deg(self, f_hz: float) -> float:
        """Phase lag (positive = output behind input) at ``f_hz``, deg.

        Unwrapped from 0 Hz, so it is continuous: exactly 90 deg at the cut-off (the bilinear
        design prewarps there), 180 deg at Nyquist.
        """
        from scipy import signal

        freqs = np.linspace(0.0, f_hz, 64)
        _, h = signal.freqz(self.b, self.a, worN=freqs, fs=self.fs_hz)
        return float(-np.degrees(np.unwrap(np.angle(h)))[-1])

    def delay_s(self, f_hz: float) -> float:
        """The phase lag at ``f_hz`` as a time delay, s (what a loop-shaping check uses)."""
        return self.phase_lag_deg(f_hz) / (360.0 * f_hz)


def _design(cutoff_hz: float, fs_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``butter(2, cutoff_hz, fs=fs_hz)`` and its ``lfilter_zi``: scipy's bits, from the design
    cache when this filter was designed before (scipy.signal costs a start about a second)."""
    def compute():
        from scipy import signal

        b, a = signal.butter(2, cutoff_hz, fs=fs_hz)
        return [b, a, signal.lfilter_zi(b, a)]

    b, a, zi = cached_arrays("butter2", [np.float64(cutoff_hz), np.float64(fs_hz)], compute)
    return b, a, zi
