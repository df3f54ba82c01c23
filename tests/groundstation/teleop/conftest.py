"""A fake state stream for the pilot: a kinematic vehicle that follows the setpoint with lag."""

from dataclasses import replace

import numpy as np
import pytest

from groundstation.control.reference import FlatPoint
from groundstation.teleop.modes import Mode
from groundstation.teleop.pilot import TeleopPilot
from tests.groundstation.fake_peer import state_sample

PERIOD_US = 10_000


class ShortTrack:
    """A 2 s straight line east at 1 m/s, then hold: a cheap stand-in for the ellipse."""

    relative = True

    def sample(self, t_s):
        t = min(max(t_s, 0.0), 2.0)
        vel = np.array([0.0, 1.0 if t_s < 2.0 else 0.0, 0.0])
        return FlatPoint(np.array([0.0, t, 0.0]), vel, np.zeros(3), 0.0)

    def duration_s(self):
        return 2.0


class FakeVehicle:
    """Position follows the pilot's setpoint (first order, tau 0.2 s); arms on 'arm'.

    Motors off (setpoint None) while airborne means falling at 1 m/s until the ground.
    """

    def __init__(self, pilot, *, fmt="binary", height_bias_m=0.0):
        self.pilot = pilot
        self.fmt = fmt
        self.height_bias_m = height_bias_m  # reported height = true height + bias
        self.pos = np.zeros(3)
        self.w = 0.0
        self.armed = fmt == "ascii"
        self.failsafe = False
        self.t_us = 0
        self.seq = 0
        self.commands = []
        self.setpoints = []
        self.reports = []   # (t_us, reported height m, reported w m/s)

    def sample(self):
        z_m = self.pos[2] - self.height_bias_m
        if self.fmt == "ascii":
            return replace(state_sample(z_m=z_m, w_m_s=self.w), seq=None, t_ms=None,
                           x_m=None, y_m=None, vbat_v=None, armed=None, failsafe=None,
                           gnss_fix=None, estimator_ok=None)
        return state_sample(seq=self.seq % 256, t_ms=(self.t_us // 1000) & 0xFFFF,
                            x_m=self.pos[0], y_m=self.pos[1], z_m=z_m, w_m_s=self.w,
                            armed=self.armed, failsafe=self.failsafe)

    def cycle(self):
        s = self.sample()
        self.reports.append((self.t_us, -s.z_m, s.w_m_s))
        x = np.zeros(12)
        x[9:11] = self.pos[:2]
        x[11] = s.z_m
        command = self.pilot.command(self.t_us, s) if self.fmt != "ascii" else "none"
        sp = self.pilot.setpoint(self.t_us, x, s)
        self.commands.append((self.t_us, command))
        self.setpoints.append((self.t_us, sp))
        if command == "arm":
            self.armed, self.failsafe = True, False
        elif command in ("disarm", "kill"):
            self.armed = False
        dt = PERIOD_US / 1e6
        z_old = self.pos[2]
        if sp is not None and self.armed and not self.failsafe:
            # the controller tracks the reference in its (biased) view of the height
            target = np.asarray(sp.pos_ned_m) + np.array([0.0, 0.0, self.height_bias_m])
            self.pos = self.pos + (target - self.pos) * (dt / 0.2)
        else:
            self.pos = self.pos.copy()
            self.pos[2] = min(self.pos[2] + 1.0 * dt, 0.0)
        self.pos[2] = min(self.pos[2], 0.0)  # the ground
        self.w = (self.pos[2] - z_old) / dt
        self.t_us += PERIOD_US
        self.seq += 1

    def run(self, seconds):
        for _ in range(round(seconds * 1e6 / PERIOD_US)):
            self.cycle()

    def press(self, key):
        return self.pilot.press(key, self.t_us)

    def run_until(self, mode, max_s=30.0):
        for _ in range(round(max_s * 1e6 / PERIOD_US)):
            if self.pilot.mode is mode:
                return self.t_us
            self.cycle()
        raise AssertionError(f"never reached {mode}, stuck in {self.pilot.mode}")


@pytest.fixture
def vehicle():
    return FakeVehicle(TeleopPilot(track=ShortTrack()))


def drive_to(mode: Mode, *, fmt="binary") -> FakeVehicle:
    """A pilot (and its fake vehicle) brought to ``mode`` by keys and reported state."""
    v = FakeVehicle(TeleopPilot(track=ShortTrack()), fmt=fmt)
    v.run(0.05)
    if mode is Mode.DISARMED:
        return v
    if mode is Mode.KILL:
        v.press("k")
        v.press("k")
        v.run(0.05)
        return v
    v.press("t")
    if mode is Mode.ARMED:
        return v
    v.run_until(Mode.FLYING)
    if mode is Mode.FLYING:
        return v
    v.run_until(Mode.HOVER)
    if mode is Mode.HOVER:
        return v
    if mode is Mode.TRACK:
        v.press("r")
    elif mode in (Mode.LANDING, Mode.LANDED):
        v.press("l")
        if mode is Mode.LANDED:
            v.run_until(Mode.LANDED)
    elif mode is Mode.LINK_LOST:
        v.pilot.on_link_lost(v.t_us)
        return v  # no state may arrive now: the next one is the link coming back
    elif mode is Mode.FAILSAFE:
        v.failsafe = True
        v.cycle()
    v.run(0.02)
    assert v.pilot.mode is mode, v.pilot.mode
    return v
