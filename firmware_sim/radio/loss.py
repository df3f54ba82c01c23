"""Loss on the air: a Gilbert–Elliott channel in continuous simulated time, plus bit errors.

The channel is a two-state Markov process in continuous time: it stays *good* for an
exponentially distributed time (mean ``good_ms``), then *bad* (mean ``bad_ms``), and so on; the
trajectory is drawn from its own generator, so it does not depend on how much traffic samples
it.  Each frame (data packet or ACK alike: one channel) is lost with the loss probability of the
state it starts in.  Independently, every on-air bit of a frame that is not lost flips with the
bit-error rate ``ber``; the caller applies those flips to the real bit string and lets the CRC
judge (:mod:`firmware_sim.radio.air`).

String form (the ``--loss`` option)::

    none
    iid:p=0.1[,ber=1e-5]
    ber:1e-4
    ge:p_good=0.01,p_bad=0.95,good_ms=450,bad_ms=50[,ber=1e-5]
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from protocol.errors import ConfigError

_SOURCE = "--loss"
_GE_KEYS = ("p_good", "p_bad", "good_ms", "bad_ms")


@dataclass(frozen=True)
class LossSpec:
    """A loss model's parameters (no state, no randomness).

    Attributes
    ----------
    kind : str
        ``"none"``, ``"iid"``, ``"ber"`` or ``"ge"``; only used to print the spec back.
    p_good, p_bad : float
        Per-frame loss probability in the good and the bad state.
    good_ms, bad_ms : float
        Mean dwell time of each state, ms (``inf``/0 for the one-state kinds).
    ber : float
        Bit-error rate of the on-air bits, 0 ≤ ber ≤ 0.5.
    """

    kind: str = "none"
    p_good: float = 0.0
    p_bad: float = 0.0
    good_ms: float = math.inf
    bad_ms: float = 0.0
    ber: float = 0.0

    @property
    def bad_fraction(self) -> float:
        """Long-run share of time in the bad state."""
        if self.kind != "ge":
            return 0.0
        return self.bad_ms / (self.good_ms + self.bad_ms)

    @property
    def mean_loss(self) -> float:
        """Long-run per-frame loss probability (before bit errors)."""
        return self.p_good + (self.p_bad - self.p_good) * self.bad_fraction

    def __str__(self) -> str:
        extra = f",ber={self.ber:g}" if self.ber else ""
        if self.kind == "iid":
            return f"iid:p={self.p_good:g}{extra}"
        if self.kind == "ber":
            return f"ber:{self.ber:g}"
        if self.kind == "ge":
            return (f"ge:p_good={self.p_good:g},p_bad={self.p_bad:g},good_ms={self.good_ms:g},"
                    f"bad_ms={self.bad_ms:g}{extra}")
        return "none"


def _number(key: str, text: str, lo: float, hi: float, *, open_lo: bool = False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"not a number: {text!r}", source=_SOURCE, key=key) from None
    if not (lo < value if open_lo else lo <= value) or not value <= hi:
        bound = "(" if open_lo else "["
        raise ConfigError(f"{value:g} is outside {bound}{lo:g}, {hi:g}]", source=_SOURCE, key=key)
    return value


def _pairs(kind: str, body: str, allowed: tuple[str, ...]) -> dict[str, str]:
    pairs: dict[str, str] = {}
    for item in filter(None, body.split(",")):
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep:
            raise ConfigError(f"expected key=value in {kind!r}, got {item!r}",
                              source=_SOURCE, key=key)
        if key not in allowed:
            raise ConfigError(f"unknown key for {kind!r} (expected {', '.join(allowed)})",
                              source=_SOURCE, key=key)
        if key in pairs:
            raise ConfigError("given twice", source=_SOURCE, key=key)
        pairs[key] = value.strip()
    return pairs


def parse_loss(text: str) -> LossSpec:
    """Parse the ``--loss`` string form; bad input raises :class:`ConfigError` naming the key."""
    kind, _, body = text.strip().partition(":")
    kind = kind.strip().lower()
    if kind == "none" and not body:
        return LossSpec()
    if kind == "ber":
        if "=" in body:
            pairs = _pairs(kind, body, ("ber",))
            body = pairs.get("ber", "")
        return LossSpec(kind="ber", ber=_number("ber", body, 0.0, 0.5))
    if kind == "iid":
        pairs = _pairs(kind, body, ("p", "ber"))
        if "p" not in pairs:
            raise ConfigError("missing (iid needs p=)", source=_SOURCE, key="p")
        p = _number("p", pairs["p"], 0.0, 1.0)
        return LossSpec(kind="iid", p_good=p, p_bad=p,
                        ber=_number("ber", pairs.get("ber", "0"), 0.0, 0.5))
    if kind == "ge":
        pairs = _pairs(kind, body, _GE_KEYS + ("ber",))
        for key in _GE_KEYS:
            if key not in pairs:
                raise ConfigError(f"missing (ge needs {', '.join(_GE_KEYS)})",
                                  source=_SOURCE, key=key)
        return LossSpec(
            kind="ge",
            p_good=_number("p_good", pairs["p_good"], 0.0, 1.0),
            p_bad=_number("p_bad", pairs["p_bad"], 0.0, 1.0),
            good_ms=_number("good_ms", pairs["good_ms"], 0.0, math.inf, open_lo=True),
            bad_ms=_number("bad_ms", pairs["bad_ms"], 0.0, math.inf, open_lo=True),
            ber=_number("ber", pairs.get("ber", "0"), 0.0, 0.5))
    raise ConfigError(f"unknown loss model {text!r} (expected none, iid:, ber: or ge:)",
                      source=_SOURCE, key="model")


class GilbertElliott:
    """The channel state over continuous time (µs), drawn lazily and remembered briefly.

    Queries may go slightly back in time (two transmitters interleave): the last
    ``history`` switches are kept.
    """

    def __init__(self, good_ms: float, bad_ms: float, rng: np.random.Generator,
                 *, history: int = 64):
        self._mean_us = (good_ms * 1e3, bad_ms * 1e3)     # index 0 good, 1 bad
        self._rng = rng
        bad0 = bool(rng.random() < bad_ms / (good_ms + bad_ms))   # start in the stationary law
        self._times = [-math.inf]                          # switch instants, ascending
        self._states = [bad0]                              # state after each switch
        self._history = history
        self._next_us = rng.exponential(self._mean_us[bad0])

    def is_bad(self, t_us: float) -> bool:
        while t_us >= self._next_us:
            bad = not self._states[-1]
            self._times.append(self._next_us)
            self._states.append(bad)
            self._next_us += self._rng.exponential(self._mean_us[bad])
            if len(self._times) > 2 * self._history:
                del self._times[:self._history], self._states[:self._history]
        if t_us >= self._times[-1]:
            return self._states[-1]
        i = bisect.bisect_right(self._times, t_us) - 1
        return self._states[i] if i >= 0 else not self._states[0]   # older than the history


class LossProcess:
    """A :class:`LossSpec` brought to life with a seeded generator.

    Parameters
    ----------
    spec : LossSpec
        The parameters.
    rng : numpy.random.Generator
        Spawns three children: the channel state, the per-frame draws, the bit errors.
    """

    _BATCH = 4096

    def __init__(self, spec: LossSpec, rng: np.random.Generator):
        self.spec = spec
        state_rng, self._frame_rng, self._bit_rng = rng.spawn(3)
        two_state = spec.kind == "ge" and spec.p_good != spec.p_bad
        self._channel = GilbertElliott(spec.good_ms, spec.bad_ms, state_rng) if two_state else None
        self._p_flat = spec.p_good
        self._uniform = np.empty(0)
        self._next = 0
        self.ber = spec.ber

    def is_bad(self, t_us: float) -> bool:
        """The channel state at ``t_us`` (always good for the one-state models)."""
        return self._channel is not None and self._channel.is_bad(t_us)

    def frame_lost(self, t_us: float) -> bool:
        """Draw whether a frame starting at ``t_us`` is lost."""
        if self._channel is None:
            p = self._p_flat
            if p == 0.0:
                return False
        else:
            p = self.spec.p_bad if self._channel.is_bad(t_us) else self.spec.p_good
        if self._next == len(self._uniform):
            self._uniform = self._frame_rng.random(self._BATCH)
            self._next = 0
        u = self._uniform[self._next]
        self._next += 1
        return u < p

    def error_mask(self, n_bits: int) -> int:
        """Bit flips for one frame of ``n_bits`` (bit i on air is ``1 << (n_bits - 1 - i)``)."""
        rng = self._bit_rng
        k = int(rng.binomial(n_bits, self.ber))
        if k == 0:
            return 0
        mask = 0
        for pos in rng.choice(n_bits, size=k, replace=False):
            mask |= 1 << int(pos)
        return mask
