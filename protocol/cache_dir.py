"""Where a process of ours keeps what it computes once and reuses: one rule for every cache.

``NUMBA_CACHE_DIR`` when it is set (the variable numba's own cache reads, so one setting moves
the plant's kernels and the ground station's designs together), else ``__pycache__`` beside
the module that owns the cache (where Python keeps its bytecode, and what ``git`` ignores).
Only the path is decided here; the owners read and write it.
"""

from __future__ import annotations

import os
from pathlib import Path

#: The variable that moves every cache (numba's own).
CACHE_DIR_ENV = "NUMBA_CACHE_DIR"


def cache_dir(owner_file: str | Path) -> Path:
    """The cache directory of the module at ``owner_file`` (its ``__file__``).

    Parameters
    ----------
    owner_file : str or Path
        The owning module's file; its folder's ``__pycache__`` is the default.

    Returns
    -------
    Path
        ``$NUMBA_CACHE_DIR`` when set and not empty, else ``<owner's folder>/__pycache__``.
    """
    env = os.environ.get(CACHE_DIR_ENV)
    return Path(env) if env else Path(owner_file).resolve().parent / "__pycache__"
