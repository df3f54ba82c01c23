"""The Monte Carlo runner on a Dask cluster (a LocalCluster of three worker processes on
127.0.0.1): the same results as in this process and on the local pool, through ``--scheduler
tcp://...`` as well."""

import json
import subprocess
import sys

import pytest

from groundstation.missions import prepare_batch
from groundstation.missions.montecarlo import open_executor, process_pool, run_batch
from groundstation.missions.results import without_timing

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=3, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=40) as c:
        yield c


def test_dask_results_equal_in_process_results(cluster):
    batch = prepare_batch("race", course="ae353-seven-gates", trials=3, seed=11)
    local = run_batch(batch.specs)
    with open_executor(scheduler=cluster.scheduler_address) as executor:
        remote = run_batch(batch.specs, executor)
    assert without_timing(remote) == without_timing(local)


def test_dask_results_equal_the_local_pool_on_the_full_link(cluster):
    batch = prepare_batch("race", course="ae353-seven-gates", trials=4, seed=5, link="nrf24")
    pool = process_pool(2)
    try:
        local = run_batch(batch.specs, pool)
    finally:
        pool.shutdown(wait=True)
    with open_executor(scheduler=cluster.scheduler_address) as executor:
        remote = run_batch(batch.specs, executor)
    assert [r["index"] for r in remote] == [0, 1, 2, 3]
    assert without_timing(remote) == without_timing(local)
    assert len({r["seed"] for r in remote}) == 4            # four different trials


def test_the_command_line_runs_on_the_cluster(cluster, tmp_path):
    out = tmp_path / "r.json"
    p = subprocess.run([sys.executable, "-m", "groundstation.cli.main", "mission", "race",
                        "--trials", "2", "--seed", "11", "--scheduler",
                        cluster.scheduler_address, "--json", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=240)
    assert p.returncode == 0, p.stderr
    r = json.loads(out.read_text())
    assert r["timing"]["executor"] == "dask" and r["finished"] == 2
