"""TeleopPilot against a fake state stream: take-off, hover, land, steps, kill, re-arm."""

import math

import numpy as np
import pytest

from groundstation.teleop.modes import Mode
from groundstation.teleop.pilot import TeleopPilot
from groundstation.teleop.reference import TeleopConfig
from tests.groundstation.teleop.conftest import PERIOD_US, FakeVehicle, ShortTrack, drive_to


def modes_of(pilot):
    return [m for _, m, _ in pilot.timeline]


def test_takeoff_hover_land_sequence(vehicle):
    v, p = vehicle, vehicle.pilot
    v.run(0.1)
    assert p.setpoint(v.t_us, np.zeros(12), v.sample()) is None and p.mode is Mode.DISARMED
    v.press("t")
    v.run_until(Mode.HOVER)
    v.run(1.0)
    assert abs(-v.pos[2] - 1.0) < 0.02                       # default take-off altitude
    v.press("l")
    t_landed = v.run_until(Mode.LANDED)
    assert modes_of(p) == [Mode.ARMED, Mode.FLYING, Mode.HOVER, Mode.LANDING, Mode.LANDED]
    refs = [(t, sp.pos_ned_m[2]) for t, sp in v.setpoints if sp is not None]
    rates = [(z1 - z0) / ((t1 - t0) / 1e6)
             for (t0, z0), (t1, z1) in zip(refs, refs[1:], strict=False)]
    assert min(rates) >= -0.5 - 1e-9                          # climb bounded at 0.5 m/s
    assert max(rates) <= 0.3 + 1e-9                           # descent bounded at 0.3 m/s
    # landed only once the reported state has been stopped, with the landing reference run
    # on 0.2 m below it (the ground holds it back), for landed_hold_s
    ref_z = {t: sp.pos_ned_m[2] for t, sp in v.setpoints if sp is not None}
    low = [t for t, height, w in v.reports
           if t in ref_z and ref_z[t] - (-height) >= 0.2 and abs(w) <= 0.25]
    first_low = max(t for t in low if t - PERIOD_US not in low and t < t_landed)
    assert 0.5e6 <= t_landed - first_low <= 0.5e6 + 2 * PERIOD_US
    assert v.pos[2] == 0.0
    # motors off, disarm until the drone reports disarmed, then nothing
    v.run(0.05)
    assert v.setpoints[-1][1] is None
    cmds = [c for t, c in v.commands if t >= t_landed - PERIOD_US]
    assert cmds[0] == "disarm" and cmds[-1] == "none" and not v.armed
    assert p.settled


@pytest.mark.parametrize("bias_m", [0.25, -0.25])
def test_a_biased_height_estimate_lands_on_the_ground_not_above_it(bias_m):
    # a barometric height 0.25 m off either way: "landed" must still mean standing on the
    # ground, or disarming drops the vehicle
    v = FakeVehicle(TeleopPilot(track=ShortTrack()), height_bias_m=bias_m)
    v.press("t")
    v.run_until(Mode.HOVER)
    v.run(1.0)
    v.press("l")
    v.run_until(Mode.LANDED)
    assert v.pos[2] == 0.0


def test_commands_while_arming_and_after_kill(vehicle):
    v, p = vehicle, vehicle.pilot
    v.armed = False
    v.press("t")
    s = v.sample()
    assert p.command(v.t_us, s) == "arm" and p.setpoint(v.t_us, np.zeros(12), s) is None
    v.run_until(Mode.HOVER)
    assert v.press("k").status == "confirm" and p.mode is Mode.HOVER
    assert v.press("k").status == "ok" and p.mode is Mode.KILL
    v.cycle()
    assert v.commands[-1][1] == "kill" and v.setpoints[-1][1] is None


def test_kill_confirmation_window_and_cancel():
    v = drive_to(Mode.HOVER)
    v.press("k")
    v.run(3.5)                                   # too late: the first K has expired
    assert v.press("k").status == "confirm" and v.pilot.mode is Mode.HOVER
    assert v.press("w").status == "ok"           # another key cancels the pending kill
    assert v.press("k").status == "confirm"
    assert v.press("y").status == "ok" and v.pilot.mode is Mode.KILL


def test_key_increments_and_held_keys_ramp():
    v = drive_to(Mode.HOVER)
    sh = v.pilot.shaper
    z0 = sh.z_target_m
    for _ in range(3):
        v.press("w")
    assert sh.u_m_s == pytest.approx(0.75) and v.pilot.mode is Mode.FLYING
    for _ in range(20):                           # autorepeat: ramps, then saturates
        v.press("w")
    assert sh.u_m_s == 2.0
    v.press("s")
    assert sh.u_m_s == 1.75
    v.press("a")
    v.press("a")
    v.press("d")
    assert sh.v_m_s == -0.25
    v.press("space")
    v.press("space")
    v.press("c")
    assert sh.z_target_m == pytest.approx(z0 - 0.25)
    v.press("e")
    v.press("e")
    v.press("q")
    assert math.degrees(sh.yaw_target_rad) == pytest.approx(10.0)
    v.press("h")
    assert sh.u_m_s == sh.v_m_s == 0.0 and v.pilot.mode is Mode.HOVER


def test_body_velocity_is_integrated_along_the_heading():
    v = drive_to(Mode.HOVER)
    sh = v.pilot.shaper
    for _ in range(9):                            # yaw to 90 degrees (east)
        v.press("e")
    v.run(2.0)
    assert sh.yaw_rad == pytest.approx(math.pi / 2)
    start = sh.pos_ned_m.copy()
    v.press("w")
    v.press("w")                                  # u = 0.5 m/s, facing east
    v.run(2.0)
    moved = sh.pos_ned_m - start
    assert moved[1] == pytest.approx(1.0, abs=0.011) and abs(moved[0]) < 1e-9
    sp = v.setpoints[-1][1]
    assert sp.vel_ned_m_s[1] == pytest.approx(0.5)


def test_altitude_limits():
    v = drive_to(Mode.HOVER)
    for _ in range(10):
        v.press("c")
    assert v.pilot.config.ground_z_m - v.pilot.shaper.z_target_m == pytest.approx(0.3)


def test_link_lost_then_failsafe_needs_rearm():
    v = drive_to(Mode.HOVER)
    v.pilot.on_link_lost(v.t_us)
    assert v.pilot.mode is Mode.LINK_LOST
    assert v.press("w").message == "link lost: waiting for the drone's state"
    v.t_us += 600_000
    v.failsafe = True                            # the drone's failsafe tripped meanwhile
    v.cycle()
    assert v.pilot.mode is Mode.FAILSAFE and v.setpoints[-1][1] is None
    r = v.press("w")
    assert r.status == "refused" and r.message == "drone in failsafe: press T to re-arm"
    v.run(1.0)
    assert v.pilot.mode is Mode.FAILSAFE         # nothing happens without T
    v.press("t")
    v.cycle()
    assert v.commands[-1][1] == "arm"
    v.run_until(Mode.HOVER)


def test_short_outage_resumes_hover_with_velocities_zeroed():
    v = drive_to(Mode.HOVER)
    v.press("w")
    v.pilot.on_link_lost(v.t_us)
    v.t_us += 300_000
    v.cycle()                                    # drone still flying: no failsafe bit
    assert v.pilot.mode is Mode.HOVER and v.pilot.shaper.u_m_s == 0.0


def test_airborne_failsafe_bit_drops_to_failsafe():
    v = drive_to(Mode.FLYING)
    v.failsafe = True
    v.cycle()
    assert v.pilot.mode is Mode.FAILSAFE


@pytest.mark.parametrize("gap_s, mode", [(0.3, Mode.HOVER), (0.6, Mode.FAILSAFE)])
def test_ascii_infers_the_failsafe_from_the_silence(gap_s, mode):
    v = drive_to(Mode.HOVER, fmt="ascii")
    v.pilot.on_link_lost(v.t_us)
    v.t_us += round(gap_s * 1e6)
    v.cycle()
    assert v.pilot.mode is mode


def test_ascii_arming_holds_motors_off_for_the_rearm_rule():
    v = FakeVehicle(TeleopPilot(), fmt="ascii")
    v.press("t")
    t0 = v.t_us
    v.run_until(Mode.FLYING)
    first_setpoint = next(t for t, sp in v.setpoints if sp is not None)
    assert first_setpoint - t0 >= 1.2e6


def test_arming_times_out_when_the_drone_never_arms():
    v = FakeVehicle(TeleopPilot())
    v.press("t")
    for _ in range(400):
        v.pilot.command(v.t_us, v.sample())      # the drone ignores the arm command
        v.t_us += PERIOD_US
        v.seq += 1
    assert v.pilot.mode is Mode.DISARMED
    assert "did not report armed" in v.pilot.last_message


def test_esc_lands_first_then_finishes():
    v = drive_to(Mode.FLYING)
    v.press("esc")
    assert v.pilot.mode is Mode.LANDING and not v.pilot.finished
    v.run_until(Mode.LANDED)
    v.run(0.05)
    assert v.pilot.finished and v.pilot.settled
    d = drive_to(Mode.DISARMED)
    d.press("esc")
    assert d.pilot.finished


def test_track_flies_from_the_hover_point_and_hands_back():
    v = drive_to(Mode.HOVER)
    origin = v.pilot.shaper.pos_ned_m.copy()
    v.press("r")
    v.run(1.0)
    ref = v.pilot.reference.pos_ned_m
    assert ref[1] - origin[1] == pytest.approx(1.0, abs=0.011) and ref[2] == origin[2]
    v.press("h")                                 # take over where the track is
    assert v.pilot.mode is Mode.HOVER
    assert v.pilot.shaper.pos_ned_m[1] == pytest.approx(ref[1], abs=0.011)
    v.press("r")
    v.run(2.5)                                   # the short track ends by itself
    assert v.pilot.mode is Mode.HOVER


def test_h_stops_a_landing_at_the_current_height():
    v = drive_to(Mode.HOVER)
    v.press("l")
    v.run(1.0)
    z = v.pilot.shaper.pos_ned_m[2]
    v.press("h")
    assert v.pilot.mode is Mode.HOVER and v.pilot.shaper.z_target_m == pytest.approx(z)


def test_an_unknown_key_is_reported_not_raised():
    p = TeleopPilot()
    r = p.press("x", 0)
    assert r.status == "unknown" and p.mode is Mode.DISARMED


def test_default_track_is_the_kth_ellipse():
    track = TeleopPilot(TeleopConfig()).track
    assert (track.length_m, track.width_m) == (20.0, 10.0)


def found(armed=True, failsafe=False, height_m=1.2, fmt="binary"):
    """A pilot whose first state is of a drone already at ``height_m`` (a restarted ground
    station's first look at the drone)."""
    v = FakeVehicle(TeleopPilot(track=ShortTrack()), fmt=fmt)
    v.pos = np.array([0.5, -0.3, -height_m])
    v.armed, v.failsafe = armed, failsafe
    return v


def test_a_drone_found_flying_is_held_where_it_is_not_disarmed():
    v = found()
    v.run(3.0)
    p = v.pilot
    assert modes_of(p) == [Mode.HOVER] and p.timeline[0][2] == "found_flying"
    assert "disarm" not in {c for _, c in v.commands} and v.armed
    # held where it was found, from the first cycle on: no climb to the take-off height
    first = next(sp for _, sp in v.setpoints if sp is not None)
    assert np.allclose(first.pos_ned_m, [0.5, -0.3, -1.2])
    assert np.allclose(v.pos, [0.5, -0.3, -1.2], atol=1e-6)
    assert p.last_message.startswith("found the drone flying")
    v.press("l")                                   # and it is flown from there as usual
    v.run_until(Mode.LANDED)


@pytest.mark.parametrize("case", [dict(armed=False), dict(failsafe=True),
                                  dict(height_m=0.1), dict(fmt="ascii")])
def test_a_drone_not_surely_flying_is_not_taken_over(case):
    # disarmed, in failsafe, armed on the ground, or a format with no status bits to tell
    v = found(**case)
    v.run(1.0)
    assert v.pilot.mode is Mode.DISARMED and v.pilot.timeline == []


def test_only_the_first_state_can_find_the_drone_flying():
    v = found(armed=False)
    v.run(0.5)
    v.armed = True                                 # armed later by someone else: not ours
    before = len(v.commands)
    v.run(0.5)
    assert v.pilot.mode is Mode.DISARMED and v.commands[before][1] == "disarm"
