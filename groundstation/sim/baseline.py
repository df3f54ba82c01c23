"""The code before the speed work, for the bench to measure beside today's in the same run.

:data:`BASELINE_COMMIT` is the last commit before it. Its tree is exported once with ``git
archive`` into the user's cache (``$XDG_CACHE_HOME/quadstack/bench-baseline/``, by default
``~/.cache/...``; its numba kernels compile on its first run and are cached there), outside the
checkout, so that tools reading the source tree never meet a second copy of every module;
:func:`run_driver` then runs :mod:`.bench_driver` against either tree in a child process, so
both are measured the same way. Outside a git checkout (an installed package) there is no
baseline and the bench reports today's figures alone.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

#: The last commit before the speed work.
BASELINE_COMMIT = "2370856f93a8fc9ae559574b373ed9a96d573bbb"

#: This checkout's root (the directory holding protocol/, firmware_sim/, groundstation/).
ROOT = Path(__file__).resolve().parents[2]
DRIVER = Path(__file__).resolve().with_name("bench_driver.py")


def baseline_home() -> Path:
    """Where baseline trees are exported: the user's cache directory, not the checkout."""
    cache = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(cache) / "quadstack" / "bench-baseline"


def baseline_tree(commit: str = BASELINE_COMMIT) -> Path | None:
    """The baseline's source tree, exported on first use; None without git, the commit or a
    writable cache directory."""
    dest = baseline_home() / commit[:12]
    if (dest / "groundstation").is_dir():
        return dest
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        return None
    try:
        dest.parent.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    with tempfile.TemporaryDirectory(dir=dest.parent) as tmp:
        archive = Path(tmp) / "tree.tar"
        done = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o",
                               str(archive), commit, "protocol", "firmware_sim",
                               "groundstation"], capture_output=True, text=True)
        if done.returncode != 0:
            return None
        unpacked = Path(tmp) / "tree"
        with tarfile.open(archive) as tar:
            tar.extractall(unpacked, filter="data")
        try:
            unpacked.rename(dest)
        except OSError:
            # another bench exported the same tree meanwhile: theirs is the same commit's
            if not (dest / "groundstation").is_dir():
                return None
    return dest


def run_driver(tree: Path, measurement: str, timeout_s: float = 1800.0, **args) -> dict:
    """Run one :mod:`.bench_driver` measurement on ``tree`` in a child process."""
    code = ("import runpy, sys; sys.argv = sys.argv[1:]; "
            "runpy.run_path(sys.argv[0], run_name='__main__')")
    argv = [sys.executable, "-c", code, str(DRIVER), measurement,
            *(f"{k}={v}" for k, v in args.items())]
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run(argv, cwd=tree, env=env, capture_output=True, text=True,
                          timeout=timeout_s)
    if done.returncode != 0:
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"bench driver {measurement} on {tree} failed: {tail}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def startup_s(tree: Path, argv: tuple[str, ...] = ("sim", "hover", "--duration", "0.1"),
              repeats: int = 5) -> float:
    """The shortest wall time of ``quadgs ARGV`` from ``tree`` (after one warm-up run that
    fills the caches: bytecode, the plant's kernels).

    Bytecode is written even where ``PYTHONDONTWRITEBYTECODE`` is set (as on the machines these
    sessions run on): an installed or used checkout has it, and without it every run would
    compile each of the ~90 source files of ours it imports, both trees alike.
    """
    env = dict(os.environ, PYTHONPATH=str(tree))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    cmd = [sys.executable, "-m", "groundstation.cli.main", *argv]
    best = float("inf")
    for i in range(repeats + 1):
        t0 = time.perf_counter()
        done = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True,
                              timeout=600)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError(f"quadgs {' '.join(argv)} on {tree} failed: "
                               f"{(done.stderr.strip().splitlines() or ['?'])[-1]}")
        if i:
            best = min(best, wall)
    return best
