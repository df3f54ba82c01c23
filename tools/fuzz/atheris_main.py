"""One harness under atheris: ``python -m tools.fuzz.atheris_main NAME [libFuzzer flags] DIRS``.

Started by :func:`tools.fuzz.engines.run_atheris` (libFuzzer takes over the process and exits
it when done).  The code under test is instrumented for coverage as it is imported: our three
packages, the tools the harnesses use, and the libraries that do the parsing (pymavlink,
python-can, cantools, cobs, tomllib, gzip).  Running the seed corpus once inside the
instrumentation block imports whatever a harness imports lazily, so that is instrumented too.
A broken invariant is raised as :class:`InvariantViolation`: libFuzzer prints it, keeps the
input as ``crash-*`` and exits non-zero.
"""

from __future__ import annotations

import sys

import atheris

INSTRUMENTED = ("protocol", "firmware_sim", "groundstation", "tools", "pymavlink", "can",
                "cantools", "cobs", "tomllib", "gzip")


def main() -> None:
    name, flags = sys.argv[1], sys.argv[2:]
    with atheris.instrument_imports(include=list(INSTRUMENTED)):
        from tools.fuzz import harness_named
        from tools.fuzz.harness import InvariantViolation, check

        harness = harness_named(name)
        for seed in harness.corpus():
            check(harness, seed)

    def test_one_input(data: bytes) -> None:
        problem = check(harness, data)
        if problem is not None:
            raise InvariantViolation(problem)

    atheris.Setup([sys.argv[0], *flags], test_one_input)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
