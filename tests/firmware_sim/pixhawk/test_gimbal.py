"""The FeiYu Mini 3D gimbal (Linköping Table 5.4, §5.3.1) and its MAVLink commands."""

from __future__ import annotations

import math

import pymap3d
import pytest

from firmware_sim.pixhawk.gimbal import GimbalDevice, servo_pwm_us
from protocol.frames import euler_from_quat, quat_from_euler

from .gcs import Gcs, M, hovering_vehicle

R = math.radians


def run(device: GimbalDevice, seconds: float, *, roll=0.0, yaw=0.0, dt=0.02):
    att = None
    for i in range(round(seconds / dt)):
        att = device.step(dt, roll, yaw, i)
    return att


def test_servo_pulses_are_linear_with_1500_at_neutral_and_yaw_minus_120_at_1000():
    assert servo_pwm_us(0.0, R(120)) == 1500
    assert servo_pwm_us(R(-120), R(120)) == 1000
    assert servo_pwm_us(R(60), R(120)) == 1750
    assert servo_pwm_us(R(300), R(150)) == 2000                  # clamped


def test_pitch_moves_at_25_and_yaw_at_75_degrees_per_second_at_most():
    g = GimbalDevice()
    g.point(R(-100), R(90))
    att = run(g, 1.0)
    assert math.degrees(att.pitch_rad) == pytest.approx(-25.0, abs=0.01)
    assert math.degrees(att.yaw_rad) == pytest.approx(75.0, abs=0.01)
    att = run(g, 4.0)
    assert math.degrees(att.pitch_rad) == pytest.approx(-100.0, abs=0.01)
    assert math.degrees(att.yaw_rad) == pytest.approx(90.0, abs=0.01)
    assert att.pwm_us == (servo_pwm_us(R(-100), R(150)), 1500, servo_pwm_us(R(90), R(120)))


def test_travel_is_limited_and_roll_is_held_level_within_45_degrees():
    g = GimbalDevice()
    g.point(R(170), R(-170))
    att = run(g, 10.0, roll=R(20))
    assert math.degrees(att.pitch_rad) == pytest.approx(150.0)
    assert math.degrees(att.yaw_rad) == pytest.approx(-120.0)
    assert att.roll_rad == pytest.approx(0.0)                   # camera level
    att = run(g, 0.1, roll=R(60))
    assert math.degrees(att.roll_rad) == pytest.approx(15.0)    # 60° − the 45° it reaches


def test_an_earth_frame_yaw_target_turns_against_the_vehicle():
    g = GimbalDevice()
    g.point(math.nan, R(10), yaw_earth=True)
    att = run(g, 2.0, yaw=R(40))
    assert math.degrees(att.yaw_rad) == pytest.approx(-30.0, abs=0.01)


def test_nan_leaves_an_axis_as_it_was():
    g = GimbalDevice()
    g.point(R(-20), R(30))
    run(g, 3.0)
    g.point(math.nan, R(-10))
    att = run(g, 3.0)
    assert math.degrees(att.pitch_rad) == pytest.approx(-20.0)
    assert math.degrees(att.yaw_rad) == pytest.approx(-10.0)


def gimbal_angles(gcs: Gcs):
    status = gcs.of("GIMBAL_DEVICE_ATTITUDE_STATUS")[-1]
    roll, pitch, yaw = euler_from_quat(status.q)
    return math.degrees(pitch), math.degrees(yaw)


def test_every_command_and_message_form_points_the_gimbal():
    vehicle = hovering_vehicle()
    gcs = Gcs(vehicle)
    ack = gcs.command(M.MAV_CMD_DO_MOUNT_CONTROL, -30, 0, 20, 0, 0, 0,
                      M.MAV_MOUNT_MODE_MAVLINK_TARGETING)
    assert ack.result == 0
    gcs.run(2.0)
    assert gimbal_angles(gcs) == pytest.approx((-30, 20), abs=0.5)     # degrees
    gcs.send(M.MAVLink_gimbal_manager_set_pitchyaw_message(1, 1, 0, 154, R(10), R(-45),
                                                           math.nan, math.nan))
    gcs.run(2.0)
    assert gimbal_angles(gcs) == pytest.approx((10, -45), abs=0.5)     # radians
    q = [float(c) for c in quat_from_euler(0.0, R(-60), R(5))]
    gcs.send(M.MAVLink_gimbal_device_set_attitude_message(1, 154, 0, q, math.nan, math.nan,
                                                          math.nan))
    gcs.run(3.5)
    assert gimbal_angles(gcs) == pytest.approx((-60, 5), abs=0.5)      # quaternion
    assert gcs.command(M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, math.nan, 30, math.nan,
                       math.nan, 0, 0, 154).result == 0
    gcs.run(1.0)
    assert gimbal_angles(gcs) == pytest.approx((-60, 30), abs=0.5)     # NaN: pitch unset
    servo = gcs.of("SERVO_OUTPUT_RAW")[-1]
    assert servo.servo5_raw == servo_pwm_us(R(-60), R(150))
    assert servo.servo7_raw == servo_pwm_us(R(30), R(120))
    assert gcs.command(M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, 0, 0, 0, 0, 0, 0, 77).result == 2


def test_a_region_of_interest_points_the_camera_at_it_until_set_roi_none():
    vehicle = hovering_vehicle(alt_m=20.0)
    gcs = Gcs(vehicle)
    home = (55.8712, 12.8640, 10.0)
    target = pymap3d.ned2geodetic(40.0, 30.0, 0.0, *home)         # 50 m away, on the ground
    ack = gcs.command(M.MAV_CMD_DO_SET_ROI_LOCATION, 0, 0, 0, 0, *target)
    assert ack.result == 0
    gcs.run(6.0)
    pitch, yaw = gimbal_angles(gcs)
    assert pitch == pytest.approx(-math.degrees(math.atan2(20.0, 50.0)), abs=0.5)
    assert yaw == pytest.approx(math.degrees(math.atan2(30.0, 40.0)), abs=0.5)
    assert gcs.command(M.MAV_CMD_DO_SET_ROI_NONE).result == 0
    gcs.run(3.0)
    assert gimbal_angles(gcs) == pytest.approx((0, 0), abs=0.5)


def test_only_the_controller_in_charge_may_point_it_once_someone_took_control():
    vehicle = hovering_vehicle()
    gcs = Gcs(vehicle)
    ack = gcs.command(M.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, 255, 190, -1, -1, 0, 0, 154)
    assert ack.result == 0
    status = gcs.of("GIMBAL_MANAGER_STATUS")[-1]
    assert (status.primary_control_sysid, status.primary_control_compid) == (255, 190)
    other = Gcs(vehicle, heartbeat_s=None, system_id=245, component_id=190, beside=gcs)
    assert other.command(M.MAV_CMD_DO_MOUNT_CONTROL, -10, 0, 0).result == 2       # DENIED
    assert other.command(M.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, 245, 190).result == 2
    assert gcs.command(M.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE, -3, -3, -3, -3, 0, 0,
                       154).result == 0                                           # released
    assert other.command(M.MAV_CMD_DO_MOUNT_CONTROL, -10, 0, 0).result == 0


def test_mavsdk_discovery_messages_are_answered_by_the_right_component():
    vehicle = hovering_vehicle()
    gcs = Gcs(vehicle)
    assert gcs.command(M.MAV_CMD_REQUEST_MESSAGE, 280).result == 0
    info = gcs.of("GIMBAL_MANAGER_INFORMATION")[-1]
    assert info.gimbal_device_id == 154 and info.get_srcComponent() == 1
    assert info.pitch_min == pytest.approx(R(-150)) and info.yaw_max == pytest.approx(R(120))
    # MAVSDK asks the gimbal's own component for manager information too: a clear no
    assert gcs.command(M.MAV_CMD_REQUEST_MESSAGE, 280, component=154).result == 2
