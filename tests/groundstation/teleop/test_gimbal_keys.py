"""The camera's keys aim the gimbal in any mode, within its limits, or say there is none."""

import pytest

from groundstation.teleop.gimbal import AimLimits, GimbalAim
from groundstation.teleop.modes import Mode
from groundstation.teleop.pilot import TeleopPilot


def test_without_a_gimbal_its_keys_are_refused_and_the_mode_is_kept():
    pilot = TeleopPilot()
    result = pilot.press("up", 0)
    assert result.status == "refused" and "no gimbal" in result.message
    assert pilot.mode is Mode.DISARMED


def test_arrows_step_the_aim_and_g_centres_it_without_touching_the_mode():
    aim = GimbalAim()
    pilot = TeleopPilot(gimbal=aim)
    for key in ("down", "down", "right", "right", "right", "left"):
        assert pilot.press(key, 0).ok
    assert (aim.pitch_deg, aim.yaw_deg) == (-10.0, 20.0) and pilot.mode is Mode.DISARMED
    assert "pitch -10 deg, heading +20 deg" in pilot.last_message
    assert pilot.press("g", 0).ok and (aim.pitch_deg, aim.yaw_deg) == (0.0, 0.0)
    assert aim.changes == 7


@pytest.mark.parametrize("key, n, attr, limit", [("up", 40, "pitch_deg", 150.0),
                                                 ("down", 40, "pitch_deg", -150.0),
                                                 ("right", 20, "yaw_deg", 120.0),
                                                 ("left", 20, "yaw_deg", -120.0)])
def test_the_aim_stops_at_the_gimbal_limits(key, n, attr, limit):
    aim = GimbalAim(AimLimits())
    pilot = TeleopPilot(gimbal=aim)
    for _ in range(n):
        pilot.press(key, 0)
    assert getattr(aim, attr) == limit
    changes = aim.changes
    pilot.press(key, 0)
    assert aim.changes == changes           # at the limit a press changes nothing
