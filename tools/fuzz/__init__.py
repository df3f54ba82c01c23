"""Coverage-guided fuzzing of every decoder and file reader (``make fuzz``).

* :mod:`.harness`: what a harness is and the invariant it checks (parse, or raise our error,
  or count a drop; never another exception, never unbounded time or memory per input);
* :mod:`.codec_targets`, :mod:`.mavlink_targets` and :mod:`.file_targets`: the harnesses, one
  per decoder or reader;
* :mod:`.engines`: the two ways to run them, atheris (libFuzzer, coverage-guided; each harness
  in a child process of its own) and the seeded random mutator of ``tools/fuzz_codecs.py``,
  the fallback where atheris is not installed and the engine of the test suite's short pass;
* ``corpus/NAME/``: the small seed corpus of each harness (``python -m tools.fuzz
  --write-seeds`` writes it again from the harness's seed generator);
* ``python -m tools.fuzz``: the command line (see :mod:`.__main__`).
"""

from __future__ import annotations

from .harness import Harness


def all_harnesses() -> list[Harness]:
    """Every harness, codecs first, in a fixed order."""
    from . import codec_targets, file_targets, mavlink_targets

    return [*codec_targets.harnesses(), *mavlink_targets.harnesses(), *file_targets.harnesses()]


def harness_named(name: str) -> Harness:
    """The harness called ``name``.

    Raises
    ------
    KeyError
        No harness has that name (the message lists them).
    """
    found = {h.name: h for h in all_harnesses()}
    if name not in found:
        raise KeyError(f"no fuzz target {name!r} (targets: {', '.join(found)})")
    return found[name]
