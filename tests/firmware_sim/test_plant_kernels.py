"""The plant's compiled kernels are all compiled at import, never lazily in flight."""

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from firmware_sim.plant import dynamics as dyn
from firmware_sim.plant import power_kernels as pk

KERNELS = {f"{mod.__name__}.{name}": obj for mod in (dyn, pk) for name, obj in vars(mod).items()
           if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__}


def test_every_kernel_of_the_module_is_found():
    # the accelerometer kernel is the one that used to compile at the first take-off
    assert {f"{dyn.__name__}.{k}" for k in ("wrench_of", "derivative", "rk4_steps",
                                            "specific_force_frd")} <= set(KERNELS)
    assert {f"{pk.__name__}.{k}" for k in ("open_circuit_v", "bus", "derivative_powered",
                                           "rk4_steps_powered")} <= set(KERNELS)


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_kernel_has_one_eager_signature_and_cannot_compile_another(name):
    kernel = KERNELS[name]
    assert len(kernel.signatures) == 1
    # a call with other argument types is refused instead of compiling a new specialisation
    # (which would take a real-time vehicle hundreds of ms at an unpredictable moment)
    n_args = len(kernel.signatures[0])
    with pytest.raises(TypeError):
        kernel(*[np.zeros(16, dtype=np.float32)] * n_args)
