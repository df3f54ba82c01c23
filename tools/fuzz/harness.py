"""What a fuzz harness is, and the one invariant every harness checks.

A :class:`Harness` feeds one input (bytes) to one decoder or file reader.  The invariant
(DESIGN.md §8, h11's "parse it or raise our error, never anything else"):

* the code under test returns (it parsed the input, or counted and dropped what it could not
  use), or raises one of the harness's ``expected`` errors, all from :mod:`protocol.errors`;
* any other exception is a *foreign* exception: a bug (an ``IndexError``, ``struct.error``,
  ``UnicodeDecodeError`` or ``KeyError`` that leaked out of a decoder);
* a harness may assert more (a buffer that stays bounded, a value that re-encodes to the very
  bytes it came from); a failed check is a bug too;
* one input never takes more than :attr:`Harness.budget_s` of CPU time (checked by the engines,
  libFuzzer's ``-timeout`` under atheris) and never grows a buffer without bound (the harness's
  own checks, and libFuzzer's ``-rss_limit_mb``).

:func:`check` applies the invariant to one input and returns None or the violation as text,
so both engines (atheris and the random fallback) and the tests judge an input the same way.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

#: Where the seed corpora live: one folder per harness, one file per seed.
CORPUS_DIR = Path(__file__).resolve().parent / "corpus"
#: The names of the seeds a harness generates (other files in its folder are kept by hand).
GENERATED_PREFIX = "seed-"


class InvariantViolation(AssertionError):
    """A harness's own check failed (an unbounded buffer, a value that does not round-trip)."""


@dataclass(frozen=True)
class Harness:
    """One fuzz target.

    Attributes
    ----------
    name : str
        ``area.what``, e.g. ``pwm.auth``; also the corpus folder's name.
    run : callable
        ``run(data)``: feed ``data`` to the code under test; raise :class:`InvariantViolation`
        on a broken check of its own.
    seeds : callable
        ``seeds() -> list of bytes``: valid (and interesting) inputs to start from; written to
        the corpus folder by ``python -m tools.fuzz --write-seeds``.
    expected : tuple of exception types
        The errors the code under test may raise on bad input (our hierarchy only).
    max_len : int
        The longest input worth trying, bytes.
    budget_s : float
        The most CPU time one input may take.
    what : str
        One line: the code under test, for ``--list``.
    """

    name: str
    run: Callable[[bytes], object]
    seeds: Callable[[], Sequence[bytes]]
    expected: tuple[type[BaseException], ...] = ()
    max_len: int = 512
    budget_s: float = 1.0
    what: str = ""

    @property
    def corpus_dir(self) -> Path:
        return CORPUS_DIR / self.name

    def corpus(self) -> list[bytes]:
        """The seed corpus in the repository (the generated seeds when it is missing)."""
        folder = self.corpus_dir
        files = sorted(folder.iterdir()) if folder.is_dir() else []
        found = [p.read_bytes() for p in files if p.is_file()]
        return found or list(self.seeds())


def check(harness: Harness, data: bytes) -> str | None:
    """None when ``data`` keeps the invariant, else what went wrong (with the traceback)."""
    try:
        harness.run(data)
    except harness.expected:
        return None
    except Exception:  # noqa: BLE001 - a foreign exception is exactly what is hunted
        return traceback.format_exc()
    return None


def write_seeds(harness: Harness) -> int:
    """Write ``harness.seeds()`` to its corpus folder as ``seed-NNN`` files, replacing the
    generated seeds there before and keeping every other file (inputs kept by hand, such as a
    fuzzer's findings); how many were written."""
    folder = harness.corpus_dir
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob(f"{GENERATED_PREFIX}*"):
        old.unlink()
    seeds = list(dict.fromkeys(bytes(s) for s in harness.seeds()))
    for i, seed in enumerate(seeds):
        (folder / f"{GENERATED_PREFIX}{i:03d}").write_bytes(seed)
    return len(seeds)
