"""Vectors as lists of Python floats, for the scalar arithmetic of the per-cycle paths.

Four or sixteen elements cost less as Python floats than as numpy calls; the IEEE operations
are the same, so the results are too.
"""

from __future__ import annotations

import numpy as np


def as_floats(v) -> list[float]:
    """``v`` (a list, an array or any sequence of numbers) as a list of Python floats; a
    list is returned as it is (the per-cycle paths pass lists of floats along)."""
    if type(v) is list:
        return v
    return v.tolist() if type(v) is np.ndarray else [float(a) for a in v]
