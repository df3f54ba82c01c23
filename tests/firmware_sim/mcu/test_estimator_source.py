"""The estimator as the drone's state source: sensor rates, GNSS latency, the pre-arm check,
arming freezing the origin, failsafe dropping it, and the air start's warm-up."""

import numpy as np
import pytest

from firmware_sim.mcu.failsafe import LinkFailsafe
from firmware_sim.scheduler import Scheduler
from firmware_sim.vehicle import ArduinoVehicle
from protocol.errors import ConfigError
from protocol.pwm import PwmCommand

from ..laptop import FakeLaptop
from .conftest import KTH, hover_pwm

START = [0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0, -3.0, -2.0]


def _vehicle(**kwargs):
    sched = Scheduler()
    kwargs.setdefault("estimator", "kf")
    return sched, ArduinoVehicle(sched, KTH, **kwargs)


def test_sensors_run_at_their_rates_and_fixes_arrive_one_latency_late():
    sched, v = _vehicle(airborne=True, state12=START)
    src = v.state_source
    ages = []
    src.fix_listener = lambda t_fix_us, fix, truth: ages.append(sched.now_us() - t_fix_us)
    FakeLaptop(sched, v.host, pwm_us=hover_pwm(v))
    before = dict(src.counts)
    sched.run_until(1_000_000)
    n = {k: src.counts[k] - before[k] for k in ("imu", "baro", "gnss")}
    assert n == {"imu": 101, "baro": 26, "gnss": 11}        # 100, 25, 10 Hz, t = 0 included
    assert ages and set(ages) == {100_000}


def test_on_the_ground_it_refuses_to_arm_until_the_first_fix_then_freezes_the_origin_there():
    sched, v = _vehicle()
    lap = FakeLaptop(sched, v.host, pwm_us=(1000,) * 4, arm="always")
    sched.run_until(2_000_000)
    stats = v.drone.stats()
    # hot start: first fix at 1.0 s, on the MCU 0.1 s later; every earlier 'arm' refused
    assert stats["arm_refused"] > 50
    assert 1.1 <= stats["armed_at_s"][0] < 1.15
    first_armed = next(s for _, s in lap.states if s.armed)
    early = [s for t_us, s in lap.states if t_us < 1_100_000]
    assert early and not any(s.armed or s.gnss_fix or s.estimator_ok for s in early)
    assert first_armed.gnss_fix and abs(first_armed.x_m) < 0.05 and abs(first_armed.y_m) < 0.05
    nav = v.state_source.nav
    assert nav.armed and nav.origin is not None


def test_a_failsafe_disarms_the_navigator_and_rearming_needs_a_new_origin():
    sched, v = _vehicle()
    lap = FakeLaptop(sched, v.host, arm="always")
    sched.run_until(1_500_000)
    assert v.state_source.nav.armed
    lap.enabled = False                                     # the laptop goes quiet
    sched.run_until(2_500_000)
    assert v.drone.stats()["failsafe_events"] == 1
    assert not v.state_source.nav.armed
    lap.enabled = True
    sched.run_until(3_000_000)
    assert v.drone.failsafe.armed and v.state_source.nav.armed


def test_an_air_start_carries_the_ground_filter_error_to_the_start_state():
    sched, v = _vehicle(airborne=True, state12=START, seed=5)
    sched.run_until(0)                                      # the first IMU sample in the air
    r = v.state_source.read(0)
    assert v.state_source.nav.armed and r.estimator_ok and r.gnss_fix
    err = np.array([r.x_m, r.y_m, r.z_m]) - np.array(START[9:12])
    assert 0.0 < np.linalg.norm(err[:2]) < 3.0              # a converged filter's error, not 0
    assert abs(err[2]) < 1.0
    assert max(abs(r.u_m_s), abs(r.v_m_s), abs(r.w_m_s)) < 0.1
    assert r.roll_rad == pytest.approx(0.3, abs=0.03)       # BNO055 fused roll, small error
    assert v.state_source.counts["fixes_dropped_at_start"] == 1   # it described the ground


def test_sensor_streams_are_their_own_same_seed_same_estimate_whatever_the_air_does():
    a = _vehicle(airborne=True, state12=START, seed=9)[1].state_source.read(0)
    b = _vehicle(airborne=True, state12=START, seed=9, loss="iid:p=0.3")[1].state_source.read(0)
    c = _vehicle(airborne=True, state12=START, seed=10)[1].state_source.read(0)
    assert a == b
    assert a != c


def test_the_thesis_filter_is_selectable_and_a_bad_name_is_a_config_error():
    _, v = _vehicle(estimator="kth-kf")
    assert v.state_source.nav.config.design.name == "thesis"
    with pytest.raises(ConfigError):
        _vehicle(estimator="ekf")


def test_a_failed_pre_arm_check_refuses_arm_in_both_formats_and_counts_it():
    fs = LinkFailsafe(500_000)
    assert not fs.accept(PwmCommand(0, (1500,) * 4, "arm"), 10, arm_allowed=False)
    assert not fs.armed and fs.record.arm_refused == 1
    assert fs.accept(PwmCommand(0, (1500,) * 4, "arm"), 20, arm_allowed=True)
    ascii_fs = LinkFailsafe(500_000, fmt="ascii")
    for t_us in range(0, 1_100_000, 100_000):
        ascii_fs.accept(PwmCommand(None, (1000,) * 4), t_us)
    assert not ascii_fs.accept(PwmCommand(None, (1200,) * 4), 1_100_000, arm_allowed=False)
    assert ascii_fs.record.arm_refused == 1 and not ascii_fs.armed
