"""The runner: trial order whatever finishes first, a trial that raises is reported and the
batch goes on, seeds are children of the batch seed, the progress bar."""

import dataclasses
import io
from concurrent.futures import ThreadPoolExecutor

from groundstation.missions import prepare_batch
from groundstation.missions.montecarlo import ProgressBar, run_batch
from groundstation.missions.results import without_timing
from groundstation.missions.trial import trial_specs
from protocol.blas_threads import one_blas_thread


def test_any_executor_gives_the_same_results_in_trial_order():
    batch = prepare_batch("checkpoints", course="leuven-group14", trials=3, seed=4)
    here = run_batch(batch.specs)
    with ThreadPoolExecutor(max_workers=3) as pool:
        threads = run_batch(list(reversed(batch.specs)), pool)
    assert [r["index"] for r in threads] == [2, 1, 0]
    assert without_timing(list(reversed(threads))) == without_timing(here)


def test_a_trial_that_raises_is_reported_and_the_batch_goes_on():
    batch = prepare_batch("checkpoints", course="leuven-group14", trials=2, seed=0)
    specs = [batch.specs[0], dataclasses.replace(batch.specs[1], mission="no-such-mission")]
    results = run_batch(specs)
    assert results[0]["finished"]
    assert results[1]["outcome"].startswith("error: ConfigError: unknown mission")


def test_seeds_are_the_batch_seeds_children():
    batch = prepare_batch("race", course="ae353-seven-gates", trials=3, seed=5)
    specs = trial_specs("race", batch.course, batch.options, 3, 5)
    assert [s.seed.spawn_key for s in specs] == [(0,), (1,), (2,)]
    assert all(s.seed.entropy == 5 for s in specs)


def test_progress_bar_draws_in_place_and_ends_the_line():
    out = io.StringIO()
    bar = ProgressBar(4, stream=out, width=8)
    for done in range(5):
        bar(done, 4)
    text = out.getvalue()
    assert text.count("\r") == 5 and text.endswith("\n") and "[########] 4/4 trials" in text


def test_one_blas_thread_finds_the_libraries_numpy_loaded():
    import numpy  # noqa: F401 - loads its OpenBLAS

    assert one_blas_thread() >= 0
