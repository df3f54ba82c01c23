"""Summary blocks against numpy, per-element blocks for list metrics, timing stripped."""

import numpy as np

from groundstation.missions.results import summary, summary_of, without_timing


def test_summary_is_numpys_and_skips_missing_values():
    values = [3.0, None, 1.0, 2.0, float("nan"), 10.0]
    block = summary(values)
    ref = np.array([3.0, 1.0, 2.0, 10.0])
    assert block == {"mean": ref.mean(), "p50": np.percentile(ref, 50),
                     "p95": np.percentile(ref, 95), "max": 10.0, "n": 4}
    assert summary([None]) is None


def test_list_metrics_get_one_block_per_element():
    trials = [{"s": [1.0, 2.0]}, {"s": [3.0]}, {"s": [5.0, 4.0]}]
    blocks = summary_of(trials, "s")
    assert blocks[0]["mean"] == 3.0 and blocks[1]["n"] == 2 and blocks[1]["max"] == 4.0


def test_without_timing_drops_timing_everywhere():
    r = {"a": 1, "timing": {"wall_s": 2}, "per_trial": [{"wall_s": 3, "b": 4,
                                                         "controller_report": {"timing": 1}}]}
    assert without_timing(r) == {"a": 1, "per_trial": [{"b": 4, "controller_report": {}}]}
