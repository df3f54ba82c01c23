"""The ground station's MAVLink link against a small MAVLink vehicle, datagrams in memory."""

import math

import numpy as np
import pytest
from pymavlink import mavutil

from groundstation.autopilot import TrajectoryPilot
from groundstation.commands import SetpointCommand
from groundstation.events import FailsafeReported, LinkBack, LinkLost, PeerSeen
from groundstation.links.mavlink_link import FORCE_DISARM, MavlinkLink
from groundstation.offboard import OffboardAutopilot
from groundstation.session import FlightSession
from groundstation.telemetry.tlog import TlogWriter
from groundstation.teleop.gimbal import GimbalAim
from groundstation.teleop.pilot import TeleopPilot
from groundstation.teleop.script import parse_key_script
from protocol.frames import rot_body_to_ned
from protocol.mavlink import SigningKey
from protocol.preset import load_preset
from tests.groundstation.links.fake_mavlink import FakeMavlinkVehicle, m, pipe_pair

PARAMS = load_preset("borgwarner")
EPOCH_US = 1_700_000_000_000_000


class Recorder:
    def __init__(self):
        self.states, self.events = [], []

    def on_state(self, sample, now_us):
        self.states.append((now_us, sample))

    def on_link_event(self, event):
        self.events.append(event)


def rig(*, link_key=None, vehicle_key=None, traffic=None):
    gs_end, vehicle_end = pipe_pair()
    link = MavlinkLink(gs_end, signing=link_key, epoch_us=EPOCH_US, traffic=traffic)
    vehicle = FakeMavlinkVehicle(vehicle_end, signing=vehicle_key, epoch_us=EPOCH_US)
    return link, vehicle


def run(link, vehicle, until_s, *, step_us=5_000, start_us=0):
    t = start_us
    while t <= until_s * 1e6:
        vehicle.step_to(t)
        link.poll(t)
        t += step_us
    return t


def test_the_vehicle_is_seen_its_streams_requested_and_states_assembled():
    link, vehicle = rig()
    rec = Recorder()
    link.listener = rec
    run(link, vehicle, 1.0)
    assert isinstance(rec.events[0], PeerSeen) and "mode STABILIZE" in rec.events[0].text
    intervals = {int(c.param1): c.param2 for c in vehicle.commands
                 if c.command == m.MAV_CMD_SET_MESSAGE_INTERVAL}
    assert intervals[m.MAVLINK_MSG_ID_ATTITUDE] == pytest.approx(20_000)
    assert intervals[m.MAVLINK_MSG_ID_LOCAL_POSITION_NED] == pytest.approx(20_000)
    # 50 Hz states; the body velocity is the NED one turned into the heading's frame
    assert 45 <= len(rec.states) <= 51
    sample = rec.states[-1][1]
    u, v, w = rot_body_to_ned(0.0, 0.0, 0.5).T @ np.array([1.0, 0.0, 0.0])
    assert (sample.u_m_s, sample.v_m_s) == pytest.approx((u, v)) and sample.yaw_rad == 0.5
    assert sample.armed is False and sample.failsafe is False
    h = link.health(1_000_000)
    assert h.status == "up" and h.heartbeat_age_s < 1.0 and h.loss_pct == 0.0
    assert h.sent == 5 and h.acked == 5 and h.lost == 0 and h.mode == "STABILIZE"


def test_a_teleop_flight_sets_guided_arms_climbs_on_setpoints_and_the_kill_forces_a_disarm():
    link, vehicle = rig()
    aim = GimbalAim()
    pilot = TeleopPilot(gimbal=aim)
    session = FlightSession(link, OffboardAutopilot(PARAMS, pilot, gimbal=aim), pilot,
                            parse_key_script("t,wait:3,up,k,k", 0.5), duration_s=20)
    t = 0
    while not session.done and t < 20_000_000:
        vehicle.step_to(t)
        session.poll(t)
        t += 5_000
    kinds = [(c.command, c.param1) for c in vehicle.commands
             if c.command in (m.MAV_CMD_DO_SET_MODE, m.MAV_CMD_COMPONENT_ARM_DISARM)]
    assert kinds[0] == (m.MAV_CMD_DO_SET_MODE, float(m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED))
    assert kinds[1] == (m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
    kill = [c for c in vehicle.commands if c.command == m.MAV_CMD_COMPONENT_ARM_DISARM][-1]
    assert kill.param1 == 0 and kill.param2 == FORCE_DISARM and not vehicle.armed
    setpoints = [r for r in vehicle.received if r.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert min(s.z for s in setpoints) < -0.9              # the take-off reference climbed
    assert [(s.target_system, s.target_component) for s in setpoints[:1]] == [(1, 1)]
    aims = [r for r in vehicle.received if r.get_type() == "GIMBAL_MANAGER_SET_PITCHYAW"]
    assert math.degrees(aims[-1].pitch) == pytest.approx(5.0)      # "up": pitch +5 deg
    assert aims[-1].yaw == 0.0 and (aims[-1].target_system, aims[-1].target_component) == (1, 1)
    assert pilot.mode.value == "KILL" and session.end_reason == "script done"


def test_commands_are_repeated_until_answered_and_counted_lost_without_an_answer():
    link, vehicle = rig()
    vehicle.answer_commands = False
    run(link, vehicle, 4.0)
    intervals = [c for c in vehicle.commands if c.command == m.MAV_CMD_SET_MESSAGE_INTERVAL]
    # five streams asked for, each three times (the confirmation field counts the tries)
    assert len(intervals) == 15 and sorted({int(c.confirmation) for c in intervals}) == [0, 1, 2]
    h = link.health(4_000_000)
    assert h.lost == 5 and h.acked == 0 and h.sent == 15


class StateTally:
    def __init__(self):
        self.states = 0

    def on_state(self, sample, now_us):
        self.states += 1

    def on_link_event(self, event):
        pass


def test_a_long_flight_never_asked_for_its_health_holds_no_more_memory():
    """A headless flight reads no health: the state stamps kept for the rate must still be
    let go (they piled up, ≈ 40 bytes a state: 2 MB in a 20-minute Pixhawk soak)."""
    import tracemalloc

    link, vehicle = rig()
    counter = StateTally()
    link.listener = counter
    tracemalloc.start()
    try:
        t = run(link, vehicle, 2.0)
        before = tracemalloc.get_traced_memory()[0]
        run(link, vehicle, 22.0, start_us=t)
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert counter.states > 900                         # 20 s of 50 Hz states
    assert grown < 16 * 1024, f"{grown} bytes for {counter.states} states"
    assert link.health(22_000_000).state_rate_hz == pytest.approx(50, abs=1)


def test_link_lost_and_back_and_the_vehicles_failsafe():
    link, vehicle = rig()
    rec = Recorder()
    link.listener = rec
    t = run(link, vehicle, 1.0)
    vehicle.silent = True
    t = run(link, vehicle, 1.7, start_us=t)
    vehicle.silent = False
    vehicle.system_status = m.MAV_STATE_CRITICAL
    vehicle._next_hb_us = 0
    run(link, vehicle, 2.5, start_us=t)
    kinds = [type(e) for e in rec.events]
    lost = next(e for e in rec.events if isinstance(e, LinkLost))
    assert 1.49 <= lost.t_us / 1e6 <= 1.52                    # 0.5 s after the last state
    # back with the heartbeat that reports the failsafe, then the first state
    assert kinds.index(LinkLost) < kinds.index(FailsafeReported) < kinds.index(LinkBack)
    assert rec.states[-1][1].failsafe is True
    h = link.health(2_500_000)
    assert h.failsafe_events == 1 and h.lost_events == 1 and h.recoveries == 1


@pytest.mark.parametrize("vehicle_key, rejected", [(None, "unsigned_rejected"),
                                                    ("wrong", "bad_signature")])
def test_a_signed_link_hears_nothing_unsigned_or_wrongly_signed(vehicle_key, rejected):
    key = SigningKey.from_passphrase("lake")
    other = SigningKey.from_passphrase("not it") if vehicle_key else None
    link, vehicle = rig(link_key=key, vehicle_key=other)
    rec = Recorder()
    link.listener = rec
    run(link, vehicle, 1.0)
    h = link.health(1_000_000)
    assert rec.states == [] and not link.peer_seen and getattr(h, rejected) > 40
    assert h.signing_rejections == getattr(h, rejected)


def test_with_the_same_key_both_ways_the_link_flies_and_everything_sent_is_signed():
    key = SigningKey.from_passphrase("lake")
    link, vehicle = rig(link_key=key, vehicle_key=key)
    rec = Recorder()
    link.listener = rec
    run(link, vehicle, 1.0)
    assert link.peer_seen and len(rec.states) > 40 and link.health(1_000_000).signed
    assert vehicle.codec.stats.unsigned == 0 and vehicle.codec.stats.packets > 5


def test_every_packet_both_ways_is_in_the_tlog_and_pymavlink_reads_it(tmp_path):
    path = tmp_path / "f.mavlink.tlog"
    link, vehicle = rig(traffic=TlogWriter(path))
    session = FlightSession(link, OffboardAutopilot(PARAMS, TrajectoryPilot(_Hover())),
                            TrajectoryPilot(_Hover()), duration_s=2.0)
    t = 0
    while not session.done:
        vehicle.step_to(t)
        session.poll(t)
        t += 5_000
    link.close()
    log = mavutil.mavlink_connection(str(path))
    counts = {}
    while (msg := log.recv_match()) is not None:
        key = (msg.get_srcSystem(), msg.get_type())
        counts[key] = counts.get(key, 0) + 1
    sent_by_vehicle = sum(v for (sysid, _), v in counts.items() if sysid == 1)
    sent_by_gcs = sum(v for (sysid, _), v in counts.items() if sysid == 255)
    assert sent_by_vehicle == vehicle.end.sent * 1 and sent_by_gcs == link.transport.sent
    assert counts[(255, "HEARTBEAT")] == 3 and counts[(1, "ATTITUDE")] > 90   # 0, 1, 2 s


class _Hover:
    def sample(self, t_s):
        from groundstation.control.reference import FlatPoint
        return FlatPoint(np.array([0.0, 0.0, -2.0]), np.zeros(3), np.zeros(3), 0.0)


def test_the_gimbal_quaternion_reads_back_as_pitch_and_yaw():
    from groundstation.links.mavlink_link import _pitch_yaw_deg
    pitch, yaw = math.radians(-30.0), math.radians(40.0)
    cy, sy, cp, sp = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    q = (cy * cp, -sy * sp, cy * sp, sy * cp)
    assert _pitch_yaw_deg(q) == pytest.approx((-30.0, 40.0))


def test_the_camera_aim_goes_out_at_most_at_20_hz_newest_first_and_again_every_second():
    link, vehicle = rig()
    run(link, vehicle, 0.1)
    for k in range(20):                       # the pilot moves the aim every 5 ms for 0.1 s
        link.send(SetpointCommand(None, None, None, "none", (-float(k), 0.0)), 105_000 + 5_000 * k)
        link.poll(105_000 + 5_000 * k)
    vehicle.step_to(210_000)
    run(link, vehicle, 2.5, start_us=215_000)
    aims = [math.degrees(r.pitch) for r in vehicle.received
            if r.get_type() == "GIMBAL_MANAGER_SET_PITCHYAW"]
    assert aims[0] == pytest.approx(0.0) and len(aims) <= 6
    assert aims[-1] == pytest.approx(-19.0) and aims.count(aims[-1]) >= 2   # repeated
