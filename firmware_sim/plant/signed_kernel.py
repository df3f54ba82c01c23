"""A plant kernel: a numba function together with the one signature it is compiled for.

Defining a kernel compiles nothing: :mod:`.kernels` compiles every kernel the plant calls, ahead
of time into one extension module or, where that cannot be built, eagerly under numba's JIT for
this signature alone.
"""

from __future__ import annotations

from numba import njit


def kernel(signature: str, **options):
    """Decorate a kernel: ``signature`` in numba's notation, ``options`` for ``njit``."""
    def wrap(py_func):
        dispatcher = njit(cache=True, **options)(py_func)
        dispatcher.kernel_signature = signature
        return dispatcher
    return wrap
