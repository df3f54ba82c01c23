"""The two engines that run a harness: atheris (coverage-guided) and the seeded random mutator.

Both judge an input with :func:`tools.fuzz.harness.check` and return a :class:`FuzzReport`.

* :func:`run_atheris` runs one harness in a child process (``python -m tools.fuzz.atheris_main``:
  libFuzzer owns the process it runs in and exits it at the end), its working corpus and any
  crashing input under ``fuzz-out/NAME/``, and reads libFuzzer's closing statistics: executions,
  edges covered (``cov``), features (``ft``), corpus size.
* :func:`run_random` mutates the seed corpus with ``tools/fuzz_codecs.mutate`` (bit flips,
  truncation, insertion, edge bytes, splicing), deterministic for a seed, in this process: the
  fallback without atheris, and the test suite's short pass.  It checks each input's CPU time
  against the harness's budget itself.
"""

from __future__ import annotations

import importlib.util
import os
import re
import resource
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tools import fuzz_codecs

from .harness import Harness, check

REPO = Path(__file__).resolve().parents[2]
#: Working corpora, crashes and logs of atheris runs (not part of the repository).
OUT_DIR = REPO / "fuzz-out"
#: libFuzzer's memory ceiling per child (the harness's own checks bound its buffers).
RSS_LIMIT_MB = 2048


@dataclass
class FuzzReport:
    """What one run of one harness found.

    Attributes
    ----------
    name, engine : str
    execs : int
        Inputs tried.
    seconds : float
        Wall time of the run.
    cpu_s : float
        CPU time of the run (the atheris child's user + system time; this process's for the
        random engine): on a shared, niced machine the steadier rate.
    violation : str or None
        The first broken invariant: the input (hex) and the traceback or check message.
    coverage : dict
        atheris only: libFuzzer's ``cov`` (edges), ``ft`` (features), ``corpus`` (inputs kept).
    slowest_s : float
        The longest CPU time one input took (random engine).
    """

    name: str
    engine: str
    execs: int = 0
    seconds: float = 0.0
    cpu_s: float = 0.0
    violation: str | None = None
    coverage: dict = field(default_factory=dict)
    slowest_s: float = 0.0

    @property
    def rate(self) -> float:
        return self.execs / self.seconds if self.seconds > 0 else 0.0

    @property
    def cpu_rate(self) -> float:
        """Inputs per CPU second."""
        return self.execs / self.cpu_s if self.cpu_s > 0 else 0.0

    def line(self) -> str:
        cov = " ".join(f"{k} {v}" for k, v in self.coverage.items())
        verdict = "VIOLATION" if self.violation else "ok"
        return (f"{self.name:22s} {self.engine:7s} {self.execs:10d} execs {self.rate:9,.0f}/s"
                f" {self.seconds:7.0f} s wall {self.cpu_rate:9,.0f}/s {self.cpu_s:7.0f} s CPU"
                f"  {cov or f'slowest {self.slowest_s * 1e3:.1f} ms'}  {verdict}")


def atheris_available() -> bool:
    return importlib.util.find_spec("atheris") is not None


# ------------------------------------------------------------------ random


def run_random(harness: Harness, *, cases: int | None = None, seconds: float | None = None,
               seed: int = 0) -> FuzzReport:
    """Mutate ``harness``'s corpus ``cases`` times (or for ``seconds``), seeded; stop at the
    first violation.  The corpus itself is tried first, unmutated."""
    rng = np.random.default_rng([seed, _stable_hash(harness.name)])
    corpus = [s[:harness.max_len] for s in harness.corpus()]
    report = FuzzReport(harness.name, "random")
    start, cpu0 = time.monotonic(), time.process_time()
    deadline = None if seconds is None else start + seconds

    def inputs():
        yield from corpus
        made = 0
        while (cases is not None or deadline is not None) \
                and (cases is None or made < cases) \
                and (deadline is None or time.monotonic() < deadline):
            pick = corpus[int(rng.integers(len(corpus)))]
            yield fuzz_codecs.mutate(rng, pick, corpus)[:harness.max_len]
            made += 1

    if corpus:
        check(harness, corpus[0])  # warm-up, untimed: the first call pays for lazy imports
    for data in inputs():
        t0 = time.process_time()
        problem = check(harness, data)
        spent = time.process_time() - t0
        report.execs += 1
        report.slowest_s = max(report.slowest_s, spent)
        if problem is None and spent > harness.budget_s:
            problem = f"one input took {spent:.2f} s of CPU (budget {harness.budget_s:g} s)"
        if problem is not None:
            report.violation = f"input {data.hex()}\n{problem}"
            break
    report.seconds = time.monotonic() - start
    report.cpu_s = time.process_time() - cpu0
    return report


def _stable_hash(text: str) -> int:
    """A per-harness stream number that does not change between runs (unlike hash())."""
    return int.from_bytes(text.encode("utf-8")[:16].ljust(16, b"\0"), "little") % (2**63)


# ------------------------------------------------------------------ atheris


_FINAL = re.compile(r"#(\d+)\s+DONE\s+cov: (\d+) ft: (\d+) corp: (\d+)/")
_PROGRESS = re.compile(r"#(\d+)\s+\w+\s+cov: (\d+) ft: (\d+) corp: (\d+)/")
_EXECUTED = re.compile(r"stat::number_of_executed_units:\s*(\d+)")


def run_atheris(harness: Harness, *, runs: int | None = None, seconds: float | None = None,
                seed: int = 0, out_dir: Path = OUT_DIR, nice: int = 0) -> FuzzReport:
    """Run ``harness`` under atheris in a child process until ``runs`` inputs or ``seconds``.

    The working corpus grows in ``out_dir/NAME/corpus`` (seeded from the repository's corpus),
    a crashing input lands in ``out_dir/NAME/`` and libFuzzer's output in
    ``out_dir/NAME/fuzz.log``.
    """
    work = out_dir / harness.name
    corpus = work / "corpus"
    corpus.mkdir(parents=True, exist_ok=True)
    log_path = work / "fuzz.log"
    flags = [f"-seed={seed + 1}", f"-max_len={harness.max_len}",
             f"-timeout={max(1, round(harness.budget_s * 5))}", f"-rss_limit_mb={RSS_LIMIT_MB}",
             "-print_final_stats=1", f"-artifact_prefix={work}/", "-close_fd_mask=1"]
    if runs is not None:
        flags.append(f"-runs={runs}")
    if seconds is not None:
        flags.append(f"-max_total_time={max(1, round(seconds))}")
    argv = [sys.executable, "-m", "tools.fuzz.atheris_main", harness.name, *flags, str(corpus)]
    if harness.corpus_dir.is_dir():
        argv.append(str(harness.corpus_dir))
    if nice:
        argv = ["nice", "-n", str(nice), *argv]
    start, cpu0 = time.monotonic(), _children_cpu_s()
    with open(log_path, "w", encoding="utf-8") as log:
        code = subprocess.call(argv, cwd=REPO, stdout=log, stderr=subprocess.STDOUT,
                               env={**os.environ, "PYTHONPATH": str(REPO)})
    report = FuzzReport(harness.name, "atheris", seconds=time.monotonic() - start,
                        cpu_s=_children_cpu_s() - cpu0)
    text = log_path.read_text(encoding="utf-8", errors="replace")
    _read_libfuzzer_stats(text, report)
    if code != 0:
        crashes = sorted(p.name for p in work.iterdir()
                         if p.name.startswith(("crash-", "timeout-", "oom-", "leak-")))
        tail = "\n".join(text.strip().splitlines()[-25:])
        report.violation = (f"libFuzzer exit status {code}; inputs kept: "
                            f"{', '.join(crashes) or 'none'} in {work}\n{tail}")
    return report


def _children_cpu_s() -> float:
    """User + system CPU time of this process's waited-for children so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _read_libfuzzer_stats(text: str, report: FuzzReport) -> None:
    done = _FINAL.findall(text) or _PROGRESS.findall(text)
    if done:
        execs, cov, ft, corp = (int(v) for v in done[-1])
        report.execs = execs
        report.coverage = {"cov": cov, "ft": ft, "corpus": corp}
    executed = _EXECUTED.findall(text)
    if executed:
        report.execs = int(executed[-1])
