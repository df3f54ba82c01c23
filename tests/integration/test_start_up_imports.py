"""What a process of ours loads at start-up: a short flight needs neither the compiler nor the
libraries of the other commands, and every entry point runs on one BLAS thread.

Each check runs an entry point's ``main`` in a fresh child process (nothing imported before it)
and reports what that process ended up holding, so a regression that pulls numba (0.7 s of a
0.5 s start-up budget) or scipy.signal back onto the path fails here whatever the machine's
speed.
"""

from __future__ import annotations

import importlib.machinery
import json
import os
import shutil
import subprocess
import sys

import pytest

from firmware_sim.plant import kernels

#: Packages a lockstep ``quadgs sim`` or ``quadsim`` flight must not import: the plant's
#: compiler (its kernels come prebuilt) and what other commands use (CAN, MAVLink, TUI, plots,
#: python-control, filterpy, Dask, scipy beyond scipy.linalg).
HEAVY = ("numba", "llvmlite", "cantools", "can", "pymavlink", "textual", "matplotlib", "control",
         "filterpy", "distributed", "dask", "scipy.signal", "scipy.optimize", "scipy.sparse")

PROBE = """
import json, sys
from {module} import main
rc = main({argv!r})
from protocol.blas_threads import blas_thread_counts
heavy = sorted(name for name in {heavy!r}
               if name in sys.modules or any(m.startswith(name + ".") for m in sys.modules))
print(json.dumps({{"rc": rc, "heavy": heavy, "blas": blas_thread_counts()}}))
"""


def _probe(module: str, argv: list[str], heavy=HEAVY, env_extra=None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    env.update(env_extra or {})
    code = PROBE.format(module=module, argv=argv, heavy=heavy)
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=600, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("argv", [["sim", "hover", "--duration", "0.1"],
                                  ["sim", "hover", "--duration", "0.1", "--link", "nrf24"]])
def test_a_short_quadgs_sim_loads_nothing_heavy_and_one_blas_thread(argv):
    got = _probe("groundstation.cli.main", argv)
    assert got["rc"] == 0
    assert got["heavy"] == []
    # numpy's and scipy's OpenBLAS, each held to one thread (two cores would make it two)
    assert got["blas"] and set(got["blas"]) == {1}


def test_a_lockstep_quadsim_loads_nothing_heavy_and_one_blas_thread():
    # (on a cold design cache the vehicle's filters are designed with scipy: only the rest is
    # checked here; the warm start is the next test's)
    got = _probe("firmware_sim.cli", ["--vehicle", "arduino", "--lockstep", "--duration", "0.1"],
                 heavy=tuple(h for h in HEAVY if not h.startswith("scipy.")))
    assert got["rc"] == 0
    assert got["heavy"] == []
    assert got["blas"] and set(got["blas"]) == {1}


@pytest.mark.parametrize("flight", [[], ["--link", "nrf24", "--estimator", "kf"]],
                         ids=["ideal", "real-stack"])
def test_a_second_quadgs_sim_designs_from_the_cache_without_scipy(tmp_path, flight):
    # a cache of its own, holding only the plant's prebuilt kernels: the designs start cold;
    # the real stack adds the drone's Kalman filter (two exponentials) and rate filter
    kernels.aot_kernels()
    extension = kernels.extension_name() + importlib.machinery.EXTENSION_SUFFIXES[0]
    shutil.copy2(kernels.cache_dir() / extension, tmp_path / extension)
    env = {"NUMBA_CACHE_DIR": str(tmp_path)}
    argv = ["sim", "hover", "--duration", "0.1", *flight]
    first = _probe("groundstation.cli.main", argv, heavy=("scipy",), env_extra=env)
    assert first["rc"] == 0
    assert first["heavy"] == ["scipy"]           # a miss designs with scipy, and stores
    assert list(tmp_path.glob("design_*.npz"))
    second = _probe("groundstation.cli.main", argv, heavy=("scipy",), env_extra=env)
    assert second["rc"] == 0
    assert second["heavy"] == []
