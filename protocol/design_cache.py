"""Scipy's design results kept on disk, so a warm start of a flight imports no scipy.

The ZOH exponentials and the discrete Riccati solution every flight designs from (the ground
station's LQR and the drone's Kalman filter), and the drone's Butterworth rate filter, cost a
start-up about 0.2 s of importing ``scipy.linalg`` (``scipy.signal``: more) for a few
milliseconds of arithmetic on the same inputs each time. :func:`cached_arrays` files each result
under a digest of what it was computed from (the kind of result, every input array's dtype,
shape and bytes, the numpy and scipy versions and the BLAS thread count), so a changed weight,
preset or rate, or an upgrade, computes afresh.

An entry is scipy's own output arrays saved with ``np.save`` (float64 and complex128 round-trip
bit for bit, with their memory order), so what is derived from a warm entry is what a cold
design derives.  An entry that cannot be read or does not hold what was saved is a miss and is
written again; one that cannot be written (a read-only cache) only costs the next start its
scipy.  The directory is :func:`protocol.cache_dir.cache_dir`'s, shared with the plant's kernels.
Both sides of the link use it (it is here, in the shared layer, for that): an entry is named by
its inputs alone, so the two never disagree on one.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from protocol.blas_threads import blas_thread_counts
from protocol.cache_dir import cache_dir

#: Entries are ``design_<kind>_<digest>.npz`` files.
_PREFIX = "design_"


def design_cache_dir() -> Path:
    """Where the entries live: the shared cache directory of this package."""
    return cache_dir(__file__)


@functools.cache
def _library_versions() -> bytes:
    # scipy's version module holds its version and git revision; reading it costs nothing,
    # where importing scipy (or importlib.metadata, 15 ms) to ask would cost what the cache saves
    spec = importlib.util.find_spec("scipy")
    scipy_version = (Path(spec.origin).parent / "version.py").read_bytes()
    return f"numpy {np.__version__} scipy ".encode() + scipy_version


def _blas_threads() -> bytes:
    # OpenBLAS's products round differently on one thread and on several (measured: scipy's
    # expm of a 20 x 20 design block), so an entry holds for the thread count it was made with
    counts = sorted(set(blas_thread_counts()))
    return f" blas threads {counts} env {os.environ.get('OPENBLAS_NUM_THREADS')}".encode()


def entry_digest(kind: str, inputs: Sequence[np.ndarray]) -> str:
    """The hex digest naming the entry of ``kind`` computed from ``inputs``.

    Parameters
    ----------
    kind : str
        What is computed (one name per function whose results are cached).
    inputs : sequence of ndarray
        Every array the result depends on (scalars as 0-d arrays).
    """
    digest = hashlib.sha256(_library_versions())
    digest.update(_blas_threads())
    digest.update(kind.encode())
    for array in inputs:
        array = np.asarray(array)
        digest.update(f"|{array.dtype.str}{array.shape}|".encode())
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()[:32]


def cached_arrays(kind: str, inputs: Sequence[np.ndarray],
                  compute: Callable[[], Sequence[np.ndarray]], *,
                  directory: Path | None = None) -> tuple[np.ndarray, ...]:
    """``compute()``'s arrays, from the cache when an entry for ``inputs`` is there.

    Parameters
    ----------
    kind : str
        What is computed (see :func:`entry_digest`).
    inputs : sequence of ndarray
        Everything ``compute`` reads.
    compute : callable
        Returns the arrays (a miss calls it and stores them).
    directory : Path, optional
        The cache directory; :func:`design_cache_dir` by default.

    Returns
    -------
    tuple of ndarray
        Bit for bit what ``compute()`` returns, in the same memory order.
    """
    directory = design_cache_dir() if directory is None else directory
    path = directory / f"{_PREFIX}{kind}_{entry_digest(kind, inputs)}.npz"
    stored = _read(path)
    if stored is not None:
        return stored
    arrays = tuple(np.asarray(a) for a in compute())
    with contextlib.suppress(OSError):
        _write(path, arrays)
    return arrays


def _read(path: Path) -> tuple[np.ndarray, ...] | None:
    """The arrays of the entry at ``path``, or None (absent, unreadable or not one of ours)."""
    try:
        with np.load(path, allow_pickle=False) as entry:
            count = int(entry["count"])
            return tuple(entry[f"a{i}"] for i in range(count))
    except Exception:  # noqa: BLE001 -- whatever a damaged file raises, it is only a miss
        return None


def _write(path: Path, arrays: tuple[np.ndarray, ...]) -> None:
    """Store ``arrays`` at ``path`` whole or not at all (temp file, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".design-", suffix=".npz")
    try:
        with os.fdopen(fd, "wb") as out:
            np.savez(out, count=np.int64(len(arrays)),
                     **{f"a{i}": a for i, a in enumerate(arrays)})
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
