"""Step responses of the onboard cascade, flown in lockstep over MAVLink set-points, against
closed-form models of the loops with Linköping Table 4.2's gains (python-control).

Velocity, small-angle: tilt θ = P e + I ∫e − D a and a = g θ give
v/v_ref = g (P s + I) / ((1 + g D) s² + g P s + g I); the inner attitude loop is fast enough to
leave out.  Heading: a P of Table 4.2's "Yaw" on the yaw error, first order with τ = 1/Yaw.
Altitude (small steps, no limit reached): (1 + Kd) s² + (Kp_v + Kd Kp_z) s + Kp_v Kp_z.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from firmware_sim.pixhawk import FAST, SLOW, CascadeGains

from .gcs import POSITION_ONLY, VELOCITY_ONLY, Gcs, hovering_vehicle, step_metrics

G = 9.81
T = np.linspace(0.0, 20.0, 4001)


def model_metrics(num, den) -> dict:
    r = control.step_response(control.tf(num, den), T)
    return step_metrics(r.time, np.asarray(r.outputs).ravel(), 0.0, 1.0)


def fly_step(mode: int, send, column: int, seconds: float, *, start=0.0):
    """Hover, set the speed mode, then send ``send(gcs)`` every 0.1 s; the LOCAL_POSITION_NED
    (or ATTITUDE) column over time from the first set-point."""
    vehicle = hovering_vehicle()
    gcs = Gcs(vehicle)
    gcs.send(gcs.codec.mav.param_set_encode(1, 1, b"PSC_FAST_MODE", float(mode), 6))
    gcs.run(1.0)
    t0 = vehicle.scheduler.now_us()
    for _ in range(round(seconds * 10)):
        send(gcs)
        gcs.run(0.1)
    kind = "ATTITUDE" if column == "yaw" else "LOCAL_POSITION_NED"
    msgs = gcs.of(kind, t0)
    t = np.array([(m.time_boot_ms * 1000 - t0) / 1e6 for m in msgs])
    y = np.array([getattr(m, column) for m in msgs])
    return t, y, vehicle


@pytest.mark.parametrize("mode, gains", [(0, SLOW), (1, FAST)], ids=["slow", "fast"])
def test_a_velocity_step_follows_the_closed_form_model_of_its_table_4_2_gains(mode, gains):
    t, vx, _ = fly_step(mode, lambda g: g.setpoint(mask=VELOCITY_ONLY, vel=(1.0, 0, 0)),
                        "vx", 14.0)
    sim = step_metrics(t, vx, 0.0, 1.0)
    p, i, d = gains.p, gains.i, gains.d
    ref = model_metrics([G * p, G * i], [1 + G * d, G * p, G * i])
    assert sim["rise_s"] == pytest.approx(ref["rise_s"], rel=0.2)
    assert sim["overshoot_pct"] == pytest.approx(ref["overshoot_pct"], abs=6.0)
    assert sim["settle_s"] == pytest.approx(ref["settle_s"], rel=0.25)


def test_fast_mode_settles_velocity_sooner_and_turns_slower_than_slow_mode():
    out = {}
    for mode in (0, 1):
        t, vx, _ = fly_step(mode, lambda g: g.setpoint(mask=VELOCITY_ONLY, vel=(1.0, 0, 0)),
                            "vx", 12.0)
        v = step_metrics(t, vx, 0.0, 1.0)
        t, yaw, _ = fly_step(mode, lambda g: g.setpoint(
            mask=POSITION_ONLY, pos=(0, 0, -5.0), yaw=math.radians(45)), "yaw", 12.0)
        out[mode] = (v, step_metrics(t, yaw, 0.0, math.radians(45)))
    (slow_v, slow_yaw), (fast_v, fast_yaw) = out[0], out[1]
    assert fast_v["overshoot_pct"] < slow_v["overshoot_pct"] - 10
    assert fast_v["settle_s"] < 0.5 * slow_v["settle_s"]
    # heading: first order with tau = 1/Yaw (1 s slow, 3.3 s fast): rise 2.2 tau
    assert slow_yaw["rise_s"] == pytest.approx(2.2 / SLOW.yaw, rel=0.2)
    assert fast_yaw["rise_s"] == pytest.approx(2.2 / FAST.yaw, rel=0.2)


def test_a_small_altitude_step_follows_the_closed_form_model():
    g = CascadeGains()
    t, z, _ = fly_step(0, lambda s: s.setpoint(mask=POSITION_ONLY, pos=(0, 0, -5.3)), "z", 8.0)
    sim = step_metrics(t, -z, 5.0, 5.3)
    kz, kv, kd = g.alt_p, g.alt_vel_p, g.alt_vel_d
    ref = model_metrics([kv * kz], [1 + kd, kv + kd * kz, kv * kz])
    assert sim["rise_s"] == pytest.approx(ref["rise_s"], rel=0.3)
    assert sim["overshoot_pct"] < ref["overshoot_pct"] + 5
    assert abs(sim["final"] - 1.0) < 0.05


def test_a_big_climb_keeps_the_thesis_limits_on_rate_and_acceleration():
    t, vz, vehicle = fly_step(0, lambda s: s.setpoint(mask=POSITION_ONLY, pos=(0, 0, -15.0)),
                              "vz", 10.0)
    climb = -vz
    assert climb.max() == pytest.approx(2.5, abs=0.15)          # §4.3.1: 2.5 m/s
    accel = np.diff(climb) / np.diff(t)
    assert accel.max() < 1.5 + 0.4                               # §4.3.1: 1.5 m/s² (+ lag)
    assert vehicle.estimate.latest.pos_ned_m[2] == pytest.approx(-15.0, abs=0.3)


def test_the_tilt_stays_within_40_degrees_on_a_large_velocity_step():
    vehicle = hovering_vehicle()
    gcs = Gcs(vehicle)
    peak = 0.0
    for _ in range(60):
        gcs.setpoint(mask=VELOCITY_ONLY, vel=(15.0, 10.0, 0))
        gcs.run(0.1)
        roll, pitch, _ = vehicle.plant.truth().euler_rad
        peak = max(peak, math.degrees(math.acos(math.cos(roll) * math.cos(pitch))))
    assert 30.0 < peak <= 40.0 + 2.0
