"""The bench calls two trees' flights the same when every figure the older one reports is equal."""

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
