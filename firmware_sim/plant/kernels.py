"""The plant's compiled kernels, loaded once per process without importing numba.

Importing numba and loading its cache costs a process about 0.7 s of CPU (numba's own modules,
its compiler's type registries, and the scipy.linalg they pull in), more than everything else a
short ``quadgs sim`` does.  The kernels the plant calls (:data:`EXPORTED`, from :mod:`.dynamics`
and :mod:`.power_kernels`) are therefore compiled ahead of time into one extension module
(:mod:`.kernel_build`), which loads in a millisecond and needs numpy alone.

The extension lives in the kernel cache (:func:`protocol.cache_dir.cache_dir`):
``NUMBA_CACHE_DIR`` when it is set, else ``__pycache__`` beside this file.  Its name carries a
digest of the kernels' sources, the numpy and the Python it is built for, so an edit or an
upgrade builds a new one instead of loading a stale one.  It is built at the first import that
finds none, under a lock (concurrent processes wait for one build); the build costs what numba's
JIT compile on a cold cache did (about 15 s of CPU, once per checkout) and, like it, happens
before any flight: a vehicle never compiles mid-flight.  Where it cannot be built (no C
compiler, a numba without ``pycc``, a read-only cache), the same kernels run under numba's JIT,
each compiled eagerly for its one signature and locked against any other (:func:`jit_kernels`).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

from protocol.cache_dir import cache_dir as shared_cache_dir

#: The kernels the plant calls, by the module that defines them.
EXPORTED = {
    "dynamics": ("rk4_steps", "wrench_of", "derivative", "specific_force_frd"),
    "power_kernels": ("rk4_steps_powered", "derivative_powered", "open_circuit_v"),
}

_HERE = Path(__file__).resolve().parent
#: The files the extension is built from: a change to any of them names a new extension.
SOURCES = ("layout.py", "signed_kernel.py", "dynamics.py", "power_kernels.py", "kernels.py",
           "kernel_build.py")


def cache_dir() -> Path:
    """Where the extension is built and found (see the module docstring)."""
    return shared_cache_dir(__file__)


def extension_name() -> str:
    """The extension's module name: ``plant_kernels_`` and the digest of what it is built from."""
    digest = hashlib.sha256()
    for name in SOURCES:
        digest.update((_HERE / name).read_bytes())
    digest.update(f"numpy {np.__version__} python {sys.version}".encode())
    return f"plant_kernels_{digest.hexdigest()[:16]}"


def _load_extension(path: Path, name: str) -> ModuleType:
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def aot_kernels(directory: Path | None = None) -> ModuleType:
    """The ahead-of-time extension: loaded, or built first under the cache's lock.

    Raises
    ------
    OSError, ImportError, RuntimeError
        It cannot be built or loaded here (the caller falls back to :func:`jit_kernels`).
    """
    directory = cache_dir() if directory is None else directory
    name = extension_name()
    path = directory / (name + importlib.machinery.EXTENSION_SUFFIXES[0])
    if not path.exists():
        from .kernel_build import build_locked

        build_locked(directory, name, path)
    return _load_extension(path, name)


@functools.cache
def jit_kernels() -> ModuleType:
    """The same kernels under numba's JIT, each compiled (once) for its one signature only."""
    from . import dynamics, power_kernels

    modules = {"dynamics": dynamics, "power_kernels": power_kernels}
    for module in modules.values():
        for obj in vars(module).values():
            signature = getattr(obj, "kernel_signature", None)
            if signature is not None and obj.py_func.__module__ == module.__name__:
                obj.compile(signature)
    for module in modules.values():   # only once every caller has typed its callees
        for obj in vars(module).values():
            if getattr(obj, "kernel_signature", None) is not None:
                obj.disable_compile()
    jit = ModuleType("plant_kernels_jit")
    for module_name, names in EXPORTED.items():
        for name in names:
            setattr(jit, name, getattr(modules[module_name], name))
    return jit


def load_kernels() -> ModuleType:
    """The kernels for this process: the extension, else the JIT (see the module docstring)."""
    with contextlib.suppress(OSError, ImportError, RuntimeError):
        return aot_kernels()
    return jit_kernels()


#: The kernels the plant runs, loaded when this module is first imported.
KERNELS = load_kernels()
