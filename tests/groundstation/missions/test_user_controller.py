"""Your own controller: the shipped example races; one that raises, one that is too slow and
one that answers NaN are each reported per trial and the batch finishes; a module that does not
import is a one-line error."""

from pathlib import Path

import pytest

from groundstation.missions import prepare_batch, user_controller
from groundstation.missions.montecarlo import run_batch
from groundstation.missions.user_controller import load_user_controller
from protocol.errors import ConfigError

HERE = Path(__file__).parent / "controllers"
EXAMPLE = Path(__file__).parents[3] / "groundstation/missions/examples/ae353_lqr_controller.py"


def _race(module, trials=1):
    batch = prepare_batch("race", course="ae353-seven-gates", trials=trials, seed=0,
                          controller_module=str(module))
    return run_batch(batch.specs)


def test_the_example_races(monkeypatch):
    # the course's 5 ms per call is wall time, which a loaded machine's scheduler can take from
    # any call; the limit's own behaviour is the slow module's test below
    monkeypatch.setattr(user_controller, "CALL_LIMIT_S", 1.0)
    r = _race(EXAMPLE)[0]
    assert r["finished"] and r["gates_passed"] == 7, r["outcome"]
    assert r["controller_report"]["failed"] is None
    assert r["rmse_est_m"] is not None and r["rmse_est_m"] < 0.1


@pytest.mark.parametrize("module, outcome", [
    ("raising.py", "controller raised RuntimeError: the controller gave up"),
    ("slow.py", "controller too slow (10 calls over 5 ms)"),
    ("nan.py", "controller answered a non-finite number"),
])
def test_failing_controllers_are_reported_and_the_batch_finishes(module, outcome):
    results = _race(HERE / module, trials=2)
    assert len(results) == 2
    for r in results:
        assert r["outcome"] == outcome and not r["finished"]
        assert r["controller_report"]["failed"] == outcome.removeprefix("controller ")
        assert r["sim_s"] < 2.0                       # the trial ended at the failure


def test_a_module_that_does_not_import_is_one_line():
    with pytest.raises(ConfigError, match="does not import .ModuleNotFoundError") as err:
        load_user_controller(str(HERE / "broken.py"))
    assert "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="cannot read"):
        load_user_controller(str(HERE / "missing.py"))
