"""The bench's baseline: exported outside the checkout, and its flights called the same as
today's when every figure the older one reports is equal."""

import subprocess

import pytest

from groundstation.sim.bench import same_figures


def test_a_field_gained_at_any_depth_keeps_the_flight_the_same():
    baseline = {"rmse_m": 0.01, "link": {"sent": 100, "lost": 2}}
    assert same_figures({"rmse_m": 0.01, "link": {"sent": 100, "lost": 2, "pwm_auth": False},
                         "new": 1}, baseline)


def test_a_changed_or_lost_figure_is_another_flight():
    baseline = {"rmse_m": 0.01, "link": {"sent": 100, "lost": 2}}
    assert not same_figures({"rmse_m": 0.02, "link": {"sent": 100, "lost": 2}}, baseline)
    assert not same_figures({"rmse_m": 0.01, "link": {"sent": 101, "lost": 2}}, baseline)
    assert not same_figures({"rmse_m": 0.01, "link": {"sent": 100}}, baseline)
    assert not same_figures({"link": {"sent": 100, "lost": 2}}, baseline)


def test_the_baseline_tree_is_exported_outside_the_checkout(tmp_path, monkeypatch):
    from groundstation.sim import baseline

    known = subprocess.run(["git", "-C", str(baseline.ROOT), "cat-file", "-e",
                            baseline.BASELINE_COMMIT], capture_output=True)
    if known.returncode != 0:
        pytest.skip("no baseline commit here (not a git checkout, or a shallow one)")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    tree = baseline.baseline_tree()
    assert tree == tmp_path / "quadstack" / "bench-baseline" / baseline.BASELINE_COMMIT[:12]
    assert (tree / "groundstation" / "sim").is_dir()
    assert baseline.ROOT not in tree.parents          # no second copy of the modules in the tree
    assert baseline.baseline_tree() == tree           # exported once, then found
