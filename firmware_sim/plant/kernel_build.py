"""Build the plant's kernels ahead of time into one extension module, with ``numba.pycc``.

numba compiles the very functions its JIT would (the same LLVM pipeline, no fast-math), so the
extension's results are bit for bit the JIT's (a test holds them side by side).  ``pycc`` has
been "pending deprecation" since numba 0.57 with no replacement yet; a numba without it makes
:func:`build_locked` raise ImportError and the plant run under the JIT instead.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import tempfile
import warnings
from pathlib import Path

from .kernels import EXPORTED


def build_locked(directory: Path, name: str, path: Path) -> None:
    """Build extension ``name`` at ``path`` unless another process did while this one waited;
    older builds beside it are removed."""
    import fcntl

    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / "plant_kernels.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.exists():
            return
        with tempfile.TemporaryDirectory(dir=directory, prefix=".build-") as tmp:
            built = build(name, Path(tmp))
            os.replace(built, path)
        for old in directory.glob("plant_kernels_*"):
            if old != path:
                with contextlib.suppress(OSError):
                    old.unlink()


def build(name: str, out_dir: Path) -> Path:
    """Compile every kernel of :data:`~.kernels.EXPORTED` into ``out_dir``; the file's path."""
    from . import dynamics, power_kernels

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")      # pycc's pending deprecation, said once above
        from numba.pycc import CC
    if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
        raise RuntimeError("no C compiler to build the plant's kernels")
    modules = {"dynamics": dynamics, "power_kernels": power_kernels}
    cc = CC(name)
    cc.output_dir = str(out_dir)
    cc.verbose = False
    for module_name, names in EXPORTED.items():
        for kernel_name in names:
            kernel = getattr(modules[module_name], kernel_name)
            cc.export(kernel_name, kernel.kernel_signature)(kernel.py_func)
    with _stdout_to_stderr():
        cc.compile()
    built = [p for p in out_dir.iterdir() if p.name.startswith(name + ".")]
    if len(built) != 1:
        raise RuntimeError(f"numba.pycc left {len(built)} files for {name}")
    return built[0]


@contextlib.contextmanager
def _stdout_to_stderr():
    # a quadsim child's first line on stdout is its endpoint: the compiler may print nothing there
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
