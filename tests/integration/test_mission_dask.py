"""The Monte Carlo runner on a Dask cluster (a LocalCluster on 127.0.0.1): the same results as
in this process, through ``--scheduler tcp://...`` as well."""

import json
import subprocess
import sys

import pytest

from groundstation.missions import prepare_batch
from groundstation.missions.montecarlo import open_executor, run_batch
from groundstation.missions.results import without_timing

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=40) as c:
        yield c


def test_dask_results_equal_in_process_results(cluster):
    batch = prepare_batch("race", course="ae353-seven-gates", trials=3, seed=11)
    local = run_batch(batch.specs)
    with open_executor(scheduler=cluster.scheduler_address) as executor:
        remote = run_batch(batch.specs, executor)
    assert without_timing(remote) == without_timing(local)


def test_the_command_line_runs_on_the_cluster(cluster, tmp_path):
    out = tmp_path / "r.json"
    p = subprocess.run([sys.executable, "-m", "groundstation.cli.main", "mission", "race",
                        "--trials", "2", "--seed", "11", "--scheduler",
                        cluster.scheduler_address, "--json", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=240)
    assert p.returncode == 0, p.stderr
    r = json.loads(out.read_text())
    assert r["timing"]["executor"] == "dask" and r["finished"] == 2
