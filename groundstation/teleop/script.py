"""Key scripts for headless flights: ``"t,space*5,w*3,h,l,wait:2.5"`` (DESIGN.md §5).

A script is a comma-separated list of tokens: a key name (see
:data:`~groundstation.teleop.keymap.KEYMAP`: ``t w a s d e q space c h l r k y esc``), optionally
``*N`` to press it N times, or ``wait:S`` to wait S seconds.  Every key press is followed by
``key_interval_s`` (``--key-interval``, default 1 s).  The presses are then exactly what a person
at the TUI would type, so a script and the keyboard share the same semantics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from protocol.errors import ConfigError

from .keymap import KEYMAP, canonical_key

MAX_REPEAT = 1000
_KEY_LIST = " ".join(KEYMAP)


@dataclass(frozen=True)
class KeyScript:
    """A parsed script.

    Attributes
    ----------
    presses : tuple of (int, str)
        When each key is pressed, µs after the script starts, and its canonical name.
    duration_us : int
        When the script is over: after the last press's interval (or the last wait).
    text : str
        The script as given.
    """

    presses: tuple[tuple[int, str], ...]
    duration_us: int
    text: str = ""

    def due(self, start: int, elapsed_us: int) -> tuple[int, list[str]]:
        """Presses from index ``start`` that are due at ``elapsed_us``: (next index, keys)."""
        keys = []
        end = start
        while end < len(self.presses) and self.presses[end][0] <= elapsed_us:
            keys.append(self.presses[end][1])
            end += 1
        return end, keys


def parse_key_script(text: str, key_interval_s: float = 1.0) -> KeyScript:
    """Parse a key script.

    Raises
    ------
    ConfigError
        One line naming the first bad token and what is wrong with it.
    """
    if not math.isfinite(key_interval_s) or key_interval_s < 0:
        raise ConfigError(f"key interval must be a number of seconds >= 0, "
                          f"not {key_interval_s!r}")
    interval_us = round(key_interval_s * 1e6)
    presses: list[tuple[int, str]] = []
    t_us = 0
    tokens = text.split(",") if text.strip() else []
    for position, raw in enumerate(tokens, start=1):
        token = raw.strip()
        if token.lower().startswith("wait:"):
            t_us += _wait_us(token, position)
            continue
        key, count = _key_and_count(token, position)
        for _ in range(count):
            presses.append((t_us, key))
            t_us += interval_us
    return KeyScript(tuple(presses), t_us, text)


def _bad(token: str, position: int, why: str) -> ConfigError:
    return ConfigError(f"bad key script token {token!r} (#{position}): {why}")


def _wait_us(token: str, position: int) -> int:
    try:
        seconds = float(token[len("wait:"):])
    except ValueError:
        raise _bad(token, position, "wait needs seconds, e.g. wait:2.5") from None
    if not math.isfinite(seconds) or seconds < 0:
        raise _bad(token, position, "wait needs a number of seconds >= 0")
    return round(seconds * 1e6)


def _key_and_count(token: str, position: int) -> tuple[str, int]:
    if not token:
        raise _bad(token, position, "empty token (two commas in a row?)")
    name, star, count_text = token.partition("*")
    key = canonical_key(name.strip())
    if key is None:
        raise _bad(token, position, f"unknown key {name.strip()!r} (keys: {_KEY_LIST})")
    if not star:
        return key, 1
    count_text = count_text.strip()
    if not (count_text.isascii() and count_text.isdigit()) \
            or not 1 <= int(count_text) <= MAX_REPEAT:
        raise _bad(token, position, f"repeat count must be a whole number 1..{MAX_REPEAT}")
    return key, int(count_text)
