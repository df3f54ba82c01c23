"""The Pixhawk's MAVLink side in lockstep: commands and their ACKs, parameters, streams,
set-points, the GCS-loss failsafe and signing (PROTOCOL.md §5)."""

from __future__ import annotations

import math

import pytest

from firmware_sim.pixhawk import FlightMode, MavResult, PixhawkVehicle
from firmware_sim.scheduler import Scheduler
from protocol.mavlink import MavlinkCodec, SigningKey

from .gcs import BORGWARNER, POSITION_ONLY, VELOCITY_ONLY, Gcs, M, hovering_vehicle

ACCEPTED, DENIED = int(MavResult.ACCEPTED), int(MavResult.DENIED)
TEMP, UNSUPPORTED = int(MavResult.TEMPORARILY_REJECTED), int(MavResult.UNSUPPORTED)


def on_ground(**kw):
    vehicle = PixhawkVehicle(Scheduler(), BORGWARNER, **kw)
    gcs = Gcs(vehicle, signing=kw.get("signing"))
    gcs.run(1.2)
    return vehicle, gcs


def test_streams_run_at_their_rates_from_the_right_components():
    _, gcs = on_ground()
    t0 = gcs.sched.now_us()
    gcs.run(1.999)
    counts = {k: len(gcs.of(k, t0)) for k in ("ATTITUDE", "LOCAL_POSITION_NED", "SYS_STATUS",
                                              "GLOBAL_POSITION_INT", "SERVO_OUTPUT_RAW")}
    assert counts == {"ATTITUDE": 100, "LOCAL_POSITION_NED": 100, "SYS_STATUS": 2,
                      "GLOBAL_POSITION_INT": 20, "SERVO_OUTPUT_RAW": 20}
    gimbal = gcs.of("GIMBAL_DEVICE_ATTITUDE_STATUS", t0)
    assert len(gimbal) == 20 and {m.get_srcComponent() for m in gimbal} == {154}
    beats = gcs.of("HEARTBEAT", t0)
    assert {(m.get_srcComponent(), m.type) for m in beats} == {(1, M.MAV_TYPE_QUADROTOR),
                                                                (154, M.MAV_TYPE_GIMBAL)}
    pos = gcs.of("GLOBAL_POSITION_INT")[-1]
    assert pos.lat / 1e7 == pytest.approx(55.8712, abs=1e-4)     # the thesis's test site
    assert pos.lon / 1e7 == pytest.approx(12.8640, abs=1e-4)


def test_every_command_gets_an_ack_unknown_ones_unsupported():
    _, gcs = on_ground()
    assert gcs.command(31999).result == UNSUPPORTED
    assert gcs.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == UNSUPPORTED
    ack = gcs.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5.0)
    assert ack.result == TEMP and (ack.target_system, ack.target_component) == (255, 190)
    assert gcs.command(M.MAV_CMD_DO_SET_MODE, 1, 77).result == DENIED     # no such mode
    assert gcs.command(M.MAV_CMD_REQUEST_MESSAGE, 31000).result == DENIED
    assert gcs.command(M.MAV_CMD_REQUEST_MESSAGE, 283).result == DENIED   # that is 154's
    ack = gcs.command(M.MAV_CMD_REQUEST_MESSAGE, 283, component=154)
    assert ack.result == ACCEPTED and ack.get_srcComponent() == 154
    info = gcs.of("GIMBAL_DEVICE_INFORMATION")[-1]
    assert info.vendor_name == "FeiYu Tech" and info.model_name == "Mini 3D"
    assert info.yaw_max == pytest.approx(math.radians(120))
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, component=154).result == UNSUPPORTED


def test_command_int_reaches_the_same_handlers():
    _, gcs = on_ground()
    ack = gcs.command_int(M.MAV_CMD_DO_SET_ROI_LOCATION, M.MAV_FRAME_GLOBAL,
                          (0, 0, 0, 0), 558700000, 128650000, 0.0)
    assert ack.result == ACCEPTED
    assert gcs.vehicle.gimbal.roi == pytest.approx((55.87, 12.865, 0.0))
    assert gcs.command_int(42424, M.MAV_FRAME_GLOBAL, (0, 0, 0, 0), 0, 0, 0).result == \
        UNSUPPORTED


def test_arm_take_off_hold_and_land_with_the_acks_of_each_state():
    vehicle, gcs = on_ground()
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == ACCEPTED
    gcs.run(1.1)
    assert gcs.armed() and vehicle.esc_pwm_us[0] == 1100            # idling on the ground
    assert gcs.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 4.0).result == ACCEPTED
    gcs.run(6.0)
    assert -vehicle.plant.truth().pos_ned_m[2] == pytest.approx(4.0, abs=0.3)
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == DENIED    # in the air
    assert gcs.command(M.MAV_CMD_DO_SET_MODE, 1, FlightMode.LOITER).result == ACCEPTED
    gcs.setpoint(mask=VELOCITY_ONLY, vel=(3.0, 0, 0))                # ignored in LOITER
    gcs.run(3.0)
    assert abs(vehicle.plant.truth().pos_ned_m[0]) < 1.0             # not 9 m away
    assert vehicle.mavlink.setpoints["ignored"] == 1
    assert gcs.command(M.MAV_CMD_NAV_LAND).result == ACCEPTED
    gcs.run(9.0)
    assert vehicle.plant.on_ground and not vehicle.commander.armed and not gcs.armed()
    texts = [m.text for m in gcs.of("STATUSTEXT")]
    assert "Mode LOITER" in texts and "Mode LAND" in texts and "Landed: disarmed" in texts
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == DENIED    # still LAND


def test_heartbeat_carries_the_armed_flag_and_the_custom_mode():
    _, gcs = on_ground()
    gcs.command(M.MAV_CMD_DO_SET_MODE, 1, FlightMode.LOITER)
    gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    gcs.run(1.1)
    beat = gcs.of("HEARTBEAT", component=1)[-1]
    assert beat.custom_mode == 5 and beat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert beat.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert beat.system_status == M.MAV_STATE_ACTIVE


def test_the_parameter_list_has_its_count_and_indices_and_sets_are_typed_and_bounded():
    vehicle, gcs = on_ground()
    gcs.send(M.MAVLink_param_request_list_message(1, 1))
    gcs.run(0.1)
    values = gcs.of("PARAM_VALUE")
    n = len(vehicle.parameters)
    assert len(values) == n and {v.param_count for v in values} == {n}
    assert sorted(v.param_index for v in values) == list(range(n))
    by_name = {v.param_id: v for v in values}
    assert by_name["FS_GCS_TIMEOUT"].param_value == 5.0
    assert by_name["FS_GCS_ACTION"].param_type == M.MAV_PARAM_TYPE_INT32
    assert by_name["PSC_SLOW_P"].param_value == pytest.approx(0.12)  # Table 4.2
    assert by_name["PSC_FAST_YAW"].param_value == pytest.approx(0.3)
    gcs.send(M.MAVLink_param_set_message(1, 1, b"FS_GCS_ACTION", 2.4, 6))
    gcs.send(M.MAVLink_param_set_message(1, 1, b"MNT_YAW_RATE", 500.0, 9))   # over 75
    gcs.send(M.MAVLink_param_request_read_message(1, 1, b"", by_name["ATT_P"].param_index))
    gcs.send(M.MAVLink_param_set_message(1, 1, b"NO_SUCH_PARAM", 1.0, 9))
    gcs.run(0.1)
    echoed = {v.param_id: v.param_value for v in gcs.of("PARAM_VALUE")[n:]}
    assert echoed == {"FS_GCS_ACTION": 2.0, "MNT_YAW_RATE": 75.0, "ATT_P": 4.0}
    assert vehicle.parameters["FS_GCS_ACTION"] == 2


def test_set_message_interval_changes_a_stream_and_zero_restores_it():
    _, gcs = on_ground()
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 200_000).result == ACCEPTED
    t0 = gcs.sched.now_us()
    gcs.run(2.0)
    assert len(gcs.of("ATTITUDE", t0)) == 10
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 30, -1).result == ACCEPTED
    t1 = gcs.sched.now_us()
    gcs.run(1.0)
    assert gcs.of("ATTITUDE", t1) == []
    gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 0)
    gcs.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, 30)
    assert gcs.of("MESSAGE_INTERVAL")[-1].interval_us == 20_000
    assert gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 1000).result == DENIED  # heartbeat


def test_position_set_points_honour_the_type_mask_and_frames():
    vehicle = hovering_vehicle()
    gcs = Gcs(vehicle)
    gcs.setpoint(mask=POSITION_ONLY, pos=(6.0, -3.0, -7.0), yaw=math.radians(30))
    gcs.run(12.0)
    pos = vehicle.plant.truth().pos_ned_m
    assert pos == pytest.approx((6.0, -3.0, -7.0), abs=0.3)
    assert vehicle.plant.truth().euler_rad[2] == pytest.approx(math.radians(30), abs=0.05)
    # BODY_OFFSET_NED: 4 m forward along the 30° heading, z ignored (kept)
    gcs.setpoint(frame=M.MAV_FRAME_BODY_OFFSET_NED, mask=POSITION_ONLY | 0b100,
                 pos=(4.0, 0.0, 123.0), yaw=math.radians(30))
    gcs.run(10.0)
    pos = vehicle.plant.truth().pos_ned_m
    assert pos[0] == pytest.approx(6.0 + 4 * math.cos(math.radians(30)), abs=0.35)
    assert pos[1] == pytest.approx(-3.0 + 4 * math.sin(math.radians(30)), abs=0.35)
    assert pos[2] == pytest.approx(-7.0, abs=0.3)
    gcs.setpoint(frame=M.MAV_FRAME_GLOBAL_INT, mask=POSITION_ONLY, pos=(0, 0, 0))
    gcs.run(0.1)
    assert vehicle.mavlink.setpoints["unsupported"] == 1


def test_a_velocity_set_point_stream_that_stops_becomes_a_hold():
    vehicle = hovering_vehicle()
    gcs = Gcs(vehicle)
    for _ in range(20):
        gcs.setpoint(mask=VELOCITY_ONLY, vel=(2.0, 0, 0))
        gcs.run(0.1)
    gcs.run(3.0)                                         # 3 s timeout, then brake and hold
    assert vehicle.plant.truth().vel_ned_m_s[0] > 1.5
    furthest = 0.0
    for _ in range(30):
        gcs.run(0.5)
        furthest = max(furthest, vehicle.plant.truth().pos_ned_m[0])
    assert abs(vehicle.plant.truth().vel_ned_m_s[0]) < 0.15
    assert vehicle.plant.truth().pos_ned_m[0] > furthest - 0.5     # stopped, held, no return


@pytest.mark.parametrize("action, mode", [(1, FlightMode.LAND), (2, FlightMode.LOITER)])
def test_gcs_loss_triggers_the_failsafe_after_fs_gcs_timeout_and_it_stays(action, mode):
    vehicle = hovering_vehicle()
    gcs = Gcs(vehicle)
    gcs.send(M.MAVLink_param_set_message(1, 1, b"FS_GCS_ACTION", float(action), 6))
    gcs.send(M.MAVLink_param_set_message(1, 1, b"FS_GCS_TIMEOUT", 3.0, 9))
    gcs.run(2.0)
    gcs.stop_heartbeats()
    last_beat = 2.0
    gcs.run(2.9)
    assert vehicle.commander.mode is FlightMode.GUIDED
    gcs.run(0.3)
    assert vehicle.commander.mode is mode and vehicle.failsafe.events == 1
    at = vehicle.failsafe.events_at_us[0] / 1e6
    assert last_beat + 3.0 - 1.0 < at <= last_beat + 3.0 + 0.05
    gcs._heartbeat = gcs.sched.every(1_000_000, gcs._beat)   # the link comes back
    gcs.run(3.0)
    assert vehicle.commander.mode is mode and vehicle.failsafe.events == 1
    assert any("failsafe" in m.text for m in gcs.of("STATUSTEXT"))
    assert vehicle.commander.failsafe
    assert gcs.command(M.MAV_CMD_DO_SET_MODE, 1, FlightMode.GUIDED).result == ACCEPTED
    assert vehicle.commander.mode is FlightMode.GUIDED and not vehicle.commander.failsafe


def test_no_failsafe_before_a_gcs_is_seen_or_while_disarmed():
    vehicle = hovering_vehicle()
    vehicle.scheduler.run_for(10_000_000)                   # nobody ever called
    assert vehicle.failsafe.events == 0
    vehicle2, gcs = on_ground()
    gcs.stop_heartbeats()
    gcs.run(10.0)
    assert vehicle2.failsafe.events == 0


def test_failsafe_action_none_keeps_flying_the_mode():
    vehicle = hovering_vehicle()
    gcs = Gcs(vehicle)
    gcs.send(M.MAVLink_param_set_message(1, 1, b"FS_GCS_ACTION", 0.0, 6))
    gcs.run(1.0)
    gcs.stop_heartbeats()
    gcs.run(7.0)
    assert vehicle.commander.mode is FlightMode.GUIDED and vehicle.failsafe.events == 1


KEY = SigningKey.from_passphrase("film the car")


def test_a_signing_vehicle_rejects_unsigned_wrong_key_and_replayed_commands():
    vehicle, gcs = on_ground(signing=KEY)
    assert gcs.command(M.MAV_CMD_DO_SET_MODE, 1, FlightMode.LOITER).result == ACCEPTED
    stranger = MavlinkCodec(255, 190)
    wrong = MavlinkCodec(255, 190, signing=SigningKey(b"\x07" * 32))
    arm = M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    vehicle.host.send(stranger.encode(arm))
    vehicle.host.send(wrong.encode(arm, now_unix_us=gcs.unix_us()))
    genuine = gcs.codec.encode(arm, now_unix_us=gcs.unix_us())
    vehicle.host.send(genuine)
    gcs.run(0.1)
    vehicle.commander.disarm(vehicle.estimate.latest)
    vehicle.host.send(genuine)                              # recorded and played back
    gcs.run(0.1)
    assert not vehicle.commander.armed
    link = vehicle.stats()["mavlink"]["link"]
    assert (link["unsigned"], link["bad_signature"], link["replayed"]) == (1, 1, 1)
    assert vehicle.stats()["mavlink"]["commands"]["COMPONENT_ARM_DISARM:ACCEPTED"] == 1
    # everything the vehicle sends is signed with the key
    assert all(m.get_msgbuf()[2] & 1 for m in gcs.of("HEARTBEAT"))
    assert gcs.codec.stats.rejected == 0 and gcs.codec.stats.packets > 100


def test_a_forged_far_future_command_does_not_lock_out_the_ground_station():
    vehicle, gcs = on_ground(signing=KEY)
    arm = M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    forged = bytearray(gcs.codec.encode(arm, now_unix_us=gcs.unix_us()))
    forged[-12:-6] = (int.from_bytes(forged[-12:-6], "little") + 10 ** 13).to_bytes(6, "little")
    vehicle.host.send(bytes(forged))
    gcs.run(0.1)
    assert not vehicle.commander.armed
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == ACCEPTED
    assert vehicle.commander.armed and vehicle.stats()["mavlink"]["link"]["bad_signature"] == 1
