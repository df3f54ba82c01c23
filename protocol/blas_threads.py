"""One OpenBLAS thread per process: what every entry point asks first (quadgs, quadsim, the
flight core, Monte Carlo workers of a pool or a Dask cluster).

Our linear algebra is on matrices of a dozen rows, where OpenBLAS's threads only cost: after a
threaded call (scipy's ``expm`` and ``eigvals`` in a controller design are such calls) each
thread spins, waiting for more work, on the core that the other Monte Carlo worker, the TUI's
other process or quadsim needs (measured: a pool worker used 1.7 cores for 1 core's work).
A library reads ``OPENBLAS_NUM_THREADS`` only when it loads; a library loaded already (numpy's,
in any process that imported it) is asked directly, by the symbol the NumPy and SciPy wheels'
OpenBLAS builds export.  Nothing here touches other BLAS implementations.
"""

from __future__ import annotations

import ctypes
import os
import re
import sys

#: The setter and getter names of the OpenBLAS builds in NumPy and SciPy wheels and of a
#: system OpenBLAS.
_PREFIXES = ("scipy_openblas", "openblas")
_SUFFIXES = ("", "64_")


def _loaded_openblas() -> list[ctypes.CDLL]:
    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            paths = sorted(set(re.findall(r"(/\S*openblas\S*\.so[.\d]*)", fh.read())))
    except OSError:
        return []
    libs = []
    for path in paths:
        try:
            libs.append(ctypes.CDLL(path))
        except OSError:
            continue
    return libs


def _entry(lib: ctypes.CDLL, what: str):
    for prefix in _PREFIXES:
        for suffix in _SUFFIXES:
            fn = getattr(lib, f"{prefix}_{what}_num_threads{suffix}", None)
            if fn is not None:
                return fn
    return None


def one_blas_thread() -> int:
    """Limit this process's OpenBLAS to one thread, now and in the libraries and child
    processes still to come; how many loaded libraries were limited."""
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    found = 0
    for lib in _loaded_openblas():
        setter = _entry(lib, "set")
        if setter is not None:
            setter(1)
            found += 1
    return found


#: The getters found by the last scan of the loaded libraries, and how many modules were
#: loaded then: a library can only have come with a module imported since.
_scanned: tuple[int, list] = (-1, [])


def _getters() -> list:
    global _scanned
    modules = len(sys.modules)
    if _scanned[0] != modules:
        getters = [g for g in (_entry(lib, "get") for lib in _loaded_openblas()) if g is not None]
        for getter in getters:
            getter.restype = ctypes.c_int
        _scanned = (modules, getters)
    return _scanned[1]


def blas_thread_counts() -> list[int]:
    """The thread count each OpenBLAS loaded in this process would use (asked each time; the
    libraries are looked for again only after an import)."""
    return [int(getter()) for getter in _getters()]
