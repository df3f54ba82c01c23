"""The plant's compiled kernels: all compiled before a flight, never lazily in flight, and the
ahead-of-time build gives the JIT's results bit for bit."""

import shutil

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from firmware_sim.plant import dynamics as dyn
from firmware_sim.plant import kernels
from firmware_sim.plant import power_kernels as pk
from firmware_sim.plant.kernels import EXPORTED, KERNELS, jit_kernels

DEFINED = {f"{mod.__name__}.{name}": obj for mod in (dyn, pk) for name, obj in vars(mod).items()
           if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__}


def test_every_kernel_of_the_module_is_found():
    # the accelerometer kernel is the one that used to compile at the first take-off
    assert {f"{dyn.__name__}.{k}" for k in ("wrench_of", "derivative", "rk4_steps",
                                            "specific_force_frd")} <= set(DEFINED)
    assert {f"{pk.__name__}.{k}" for k in ("open_circuit_v", "bus", "derivative_powered",
                                           "rk4_steps_powered")} <= set(DEFINED)


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                    reason="no C compiler: the plant runs under the JIT")
def test_the_plant_runs_the_ahead_of_time_build_here():
    # with a C compiler the JIT is only the fallback
    assert KERNELS.__name__ == kernels.extension_name()
    assert all(hasattr(KERNELS, name) for names in EXPORTED.values() for name in names)


@pytest.mark.parametrize("name", sorted(DEFINED))
def test_jit_kernel_has_one_eager_signature_and_cannot_compile_another(name):
    jit_kernels()
    kernel = DEFINED[name]
    assert len(kernel.signatures) == 1
    # a call with other argument types is refused instead of compiling a new specialisation
    # (which would take a real-time vehicle hundreds of ms at an unpredictable moment)
    n_args = len(kernel.signatures[0])
    with pytest.raises(TypeError):
        kernel(*[np.zeros(16, dtype=np.float32)] * n_args)


def _random_case(rng, wrench_mode):
    x = np.concatenate([rng.normal(size=12) * 0.3, 600.0 + rng.normal(size=4) * 50.0])
    x[11] = -0.05                              # just above the ground: some steps touch down
    prm = np.abs(rng.normal(size=12)) * 0.01
    prm[[0, 1, 2, 3, 4, 9, 11]] = [1.0, 5e-3, 5e-3, 9e-3, 9.81, 0.02, wrench_mode]
    alloc = np.ascontiguousarray(rng.normal(size=(4, 4)) * 2e-5)
    cmd = (np.abs(rng.normal(size=4)) * 3.0 if wrench_mode else 600.0 + rng.normal(size=4) * 80.0)
    return x, cmd, prm, alloc, np.array([1.0, -1.0, 1.0, -1.0]), rng.normal(size=9) * 0.3


@pytest.mark.parametrize("wrench_mode", [0.0, 1.0])
def test_the_ahead_of_time_kernels_give_the_jit_bits(wrench_mode):
    jit = jit_kernels()
    rng = np.random.default_rng(7)
    for _ in range(50):
        x, cmd, prm, alloc, spin, ext = _random_case(rng, wrench_mode)
        outs = []
        for k in (KERNELS, jit):
            xs, contact = x.copy(), np.zeros(3)
            k.rk4_steps(xs, cmd, prm, alloc, spin, ext, 1e-3, 200, contact)
            dx, f, w = np.empty(16), np.empty(3), np.empty(4)
            k.derivative(x, cmd, prm, alloc, spin, ext, dx)
            k.specific_force_frd(x, prm, alloc, ext, f)
            k.wrench_of(x, alloc, prm, w)
            outs.append(b"".join(a.tobytes() for a in (xs, contact, dx, f, w)))
        assert outs[0] == outs[1]


def test_the_ahead_of_time_power_train_gives_the_jit_bits():
    from firmware_sim.plant import Plant
    from protocol.preset import load_preset

    jit = jit_kernels()
    plant = Plant(load_preset("kth", setup="1"), state12=[0.0] * 11 + [-2.0], hovering=True)
    plant.cmd[:] = plant.cmd * np.array([1.03, 0.98, 1.01, 0.97])   # it tumbles and lands
    spike = np.array([0.0, 2.5, 0.0, 0.0])
    outs = []
    for k in (KERNELS, jit):
        x, contact, pst = plant.x.copy(), plant.contact.copy(), plant._pst.copy()
        k.rk4_steps_powered(x, plant.cmd, plant.prm, plant.alloc, plant.spin, plant.ext,
                            plant._pwr, plant._soc_pts, plant._ocv_v, spike, np.ones(12),
                            1e-3, 3000, contact, pst)
        outs.append(x.tobytes() + contact.tobytes() + pst.tobytes())
    assert outs[0] == outs[1]


def test_without_the_build_the_plant_runs_the_jit(monkeypatch):
    def no_compiler():
        raise RuntimeError("no C compiler to build the plant's kernels")

    monkeypatch.setattr(kernels, "aot_kernels", no_compiler)
    fallback = kernels.load_kernels()
    assert fallback is jit_kernels()
    assert isinstance(fallback.rk4_steps, CPUDispatcher)


def test_the_build_is_named_by_its_sources(tmp_path, monkeypatch):
    name = kernels.extension_name()
    assert name.startswith("plant_kernels_") and name == kernels.extension_name()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert kernels.cache_dir() == tmp_path
    # an edited kernel source names another extension (a stale build is never loaded)
    edited = tmp_path / "plant"
    edited.mkdir()
    for source in kernels.SOURCES:
        (edited / source).write_bytes((kernels._HERE / source).read_bytes())
    (edited / "dynamics.py").write_text((edited / "dynamics.py").read_text() + "\n# edit\n")
    monkeypatch.setattr(kernels, "_HERE", edited)
    assert kernels.extension_name() != name
