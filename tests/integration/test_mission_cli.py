"""``quadgs mission`` as a user runs it: JSON, plots, the same results for any worker count,
the nRF24 link, and one-line errors with exit status 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from groundstation.missions.results import without_timing

QUADGS = [sys.executable, "-m", "groundstation.cli.main"]
CONTROLLERS = Path(__file__).parents[1] / "groundstation/missions/controllers"


def _run(*args, timeout=240):
    return subprocess.run([*QUADGS, "mission", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_same_seed_same_json_for_one_and_two_workers(tmp_path):
    out = {}
    for w in (1, 2):
        p = _run("race", "--trials", "4", "--seed", "7", "--workers", str(w), "--json",
                 str(tmp_path / f"w{w}.json"))
        assert p.returncode == 0, p.stderr
        assert "4/4 trials" in p.stderr          # the progress bar
        out[w] = json.loads((tmp_path / f"w{w}.json").read_text())
    assert out[2]["timing"]["executor"] == "process-pool"
    assert without_timing(out[1]) == without_timing(out[2])
    assert out[1]["finished"] == 4


def test_plots_are_written(tmp_path):
    p = _run("checkpoints", "--trials", "2", "--controller", "lqg", "--payload-kg", "0.1",
             "--plot", str(tmp_path / "plots"), "--json", "-", "--quiet")
    assert p.returncode == 0, p.stderr
    result = json.loads(p.stdout)
    names = {Path(f).name for f in result["plots"]}
    assert {"checkpoints_trajectory.png", "checkpoints_table.png",
            "checkpoints_inputs.png", "checkpoints_rmse.png"} <= names
    for f in result["plots"]:
        assert Path(f).read_bytes()[:4] == b"\x89PNG"


def test_race_over_the_emulated_radio():
    p = _run("race", "--link", "nrf24", "--trials", "1", "--json", "-", "--quiet")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["link"] == "nrf24" and r["finished"] == 1
    assert r["per_trial"][0]["rmse_est_m"] < 0.1


@pytest.mark.parametrize("args, needle", [
    (["race", "--course", "{bad}"], "not valid TOML"),
    (["race", "--scheduler", "tcp://127.0.0.1:9"], "no Dask scheduler answers"),
    (["race", "--controller-module", str(CONTROLLERS / "broken.py")], "does not import"),
    (["race", "--trials", "0"], "--trials"),
    (["checkpoints", "--course", "ae353-seven-gates"], "kind 'checkpoints'"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, needle):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nkind = ')
    args = [str(bad) if a == "{bad}" else a for a in args]
    p = _run(*args, "--quiet", timeout=60)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in p.stderr
