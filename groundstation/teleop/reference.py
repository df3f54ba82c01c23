"""The teleop reference: what key presses do to the setpoint, and how it moves between them.

Each press steps a target; the reference then moves toward it at a bounded rate, so a press is a
small, smooth step and a held key (repeated presses) ramps it:

* u, v (body velocities, W/S/A/D) are integrated into the NED position reference along the
  reference heading;
* altitude (Space/C, and take-off and landing) is a position target that the reference follows
  at ``climb_rate_m_s`` / ``descent_rate_m_s`` (``land_rate_m_s`` when landing);
* yaw (E/Q) is a heading target followed at ``yaw_rate_deg_s`` the short way round.

Clock-agnostic: :meth:`Shaper.advance` takes ``now_us`` from whoever calls it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from protocol.frames import wrap_pi

from ..control.reference import FlatPoint

#: The longest step the reference integrates at once: after a gap in the state stream (a lost
#: link) the reference must not jump by seconds of commanded velocity.
MAX_STEP_S = 0.1


@dataclass(frozen=True)
class TeleopConfig:
    """Increments, limits and timings of the teleop (defaults shown in the keymap table).

    Altitudes are heights above the ground, m (the ground is ``ground_z_m`` in NED, 0 for the
    drone's arming point).
    """

    speed_step_m_s: float = 0.25
    max_speed_m_s: float = 2.0
    alt_step_m: float = 0.25
    yaw_step_deg: float = 10.0
    takeoff_alt_m: float = 1.0
    min_alt_m: float = 0.3
    max_alt_m: float = 20.0
    climb_rate_m_s: float = 0.5
    descent_rate_m_s: float = 0.5
    land_rate_m_s: float = 0.3
    yaw_rate_deg_s: float = 60.0
    #: the landing reference ends this far below the ground, so the vehicle settles with
    #: reduced thrust instead of hovering on the spot where the ground is, and so the
    #: land detector (a reference run on ahead) works with a height estimate that far off
    land_push_m: float = 1.0
    #: landed: stopped this far above a landing reference still descending (the ground holds it)
    landed_gap_m: float = 0.2
    landed_speed_m_s: float = 0.25
    landed_hold_s: float = 0.5
    kill_confirm_s: float = 3.0
    arm_timeout_s: float = 3.0
    #: ascii has no arm command: the drone re-arms after 1 s of all-000 and a rise (§3)
    ascii_arm_s: float = 1.2
    failsafe_timeout_s: float = 0.5
    ground_z_m: float = 0.0


def _toward(value: float, target: float, max_step: float) -> float:
    if abs(target - value) <= max_step:
        return target
    return value + math.copysign(max_step, target - value)


class Shaper:
    """Position/yaw reference driven by stepped targets (see the module docstring)."""

    def __init__(self, config: TeleopConfig):
        self.config = config
        self.pos_ned_m = np.zeros(3)
        self.z_target_m = 0.0
        self.yaw_rad = 0.0
        self.yaw_target_rad = 0.0
        self.u_m_s = 0.0
        self.v_m_s = 0.0
        self.landing = False
        self._z_rate_m_s = 0.0
        self._t_us: int | None = None
        self._point: FlatPoint | None = None

    # ------------------------------------------------------------------ starting points

    def start(self, pos_ned_m, yaw_rad: float, now_us: int) -> None:
        """Take off from ``pos_ned_m``: climb to the take-off altitude."""
        c = self.config
        self.pos_ned_m = np.array(pos_ned_m, float)
        self.yaw_rad = self.yaw_target_rad = float(yaw_rad)
        self.u_m_s = self.v_m_s = 0.0
        self.landing = False
        self.z_target_m = c.ground_z_m - c.takeoff_alt_m
        self._t_us = now_us
        self._point = None

    def take_over(self, pos_ned_m, yaw_rad: float, now_us: int) -> None:
        """Hold a vehicle found flying where it is, heading as it heads."""
        self.start(pos_ned_m, yaw_rad, now_us)
        self.z_target_m = self._clamp_z(self.pos_ned_m[2])

    def hold(self) -> None:
        """H: velocities to zero, hold the reference position (and stop a landing)."""
        self.u_m_s = self.v_m_s = 0.0
        self._point = None
        if self.landing:
            self.landing = False
            self.z_target_m = self._clamp_z(self.pos_ned_m[2])

    def hold_at(self, pos_ned_m) -> None:
        """Hold at a given point (taking over from a track)."""
        self.pos_ned_m = np.array(pos_ned_m, float)
        self.z_target_m = self._clamp_z(self.pos_ned_m[2])
        self.hold()

    def land(self) -> None:
        """Descend at the landing rate to just below the ground."""
        self.u_m_s = self.v_m_s = 0.0
        self._point = None
        self.landing = True
        self.z_target_m = self.config.ground_z_m + self.config.land_push_m

    # ------------------------------------------------------------------ key steps

    def step_velocity(self, du_m_s: float, dv_m_s: float) -> None:
        lim = self.config.max_speed_m_s
        self.u_m_s = min(max(self.u_m_s + du_m_s, -lim), lim)
        self.v_m_s = min(max(self.v_m_s + dv_m_s, -lim), lim)
        self._point = None

    def step_altitude(self, up_m: float) -> None:
        self.z_target_m = self._clamp_z(self.z_target_m - up_m)

    def step_yaw(self, dyaw_rad: float) -> None:
        self.yaw_target_rad = wrap_pi(self.yaw_target_rad + dyaw_rad)

    # ------------------------------------------------------------------ motion

    @property
    def climbing_done(self) -> bool:
        return self.pos_ned_m[2] == self.z_target_m

    @property
    def height_m(self) -> float:
        """Height of the reference above the ground, m."""
        return self.config.ground_z_m - float(self.pos_ned_m[2])

    def advance(self, now_us: int) -> None:
        """Move the reference to ``now_us``."""
        if self._t_us is None:
            self._t_us = now_us
        dt_s = min(max((now_us - self._t_us) / 1e6, 0.0), MAX_STEP_S)
        self._t_us = now_us
        if dt_s == 0.0:
            return
        c = self.config
        if self.u_m_s or self.v_m_s:
            cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
            self.pos_ned_m = self.pos_ned_m + dt_s * np.array(
                [cy * self.u_m_s - sy * self.v_m_s, sy * self.u_m_s + cy * self.v_m_s, 0.0])
            self._point = None
        z = float(self.pos_ned_m[2])
        if z != self.z_target_m:
            rate = c.land_rate_m_s if self.landing else (
                c.climb_rate_m_s if self.z_target_m < z else c.descent_rate_m_s)
            new_z = _toward(z, self.z_target_m, rate * dt_s)
            self._z_rate_m_s = (new_z - z) / dt_s
            self.pos_ned_m = self.pos_ned_m.copy()
            self.pos_ned_m[2] = new_z
            self._point = None
        elif self._z_rate_m_s:
            self._z_rate_m_s = 0.0
            self._point = None
        if self.yaw_rad != self.yaw_target_rad:
            err = wrap_pi(self.yaw_target_rad - self.yaw_rad)
            step = math.radians(c.yaw_rate_deg_s) * dt_s
            self.yaw_rad = self.yaw_target_rad if abs(err) <= step \
                else wrap_pi(self.yaw_rad + math.copysign(step, err))
            self._point = None

    def point(self) -> FlatPoint:
        """The current setpoint; the same object while the reference stands still."""
        if self._point is None:
            cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
            vel = np.array([cy * self.u_m_s - sy * self.v_m_s, sy * self.u_m_s + cy * self.v_m_s,
                            self._z_rate_m_s])
            self._point = FlatPoint(self.pos_ned_m.copy(), vel, np.zeros(3), self.yaw_rad)
        return self._point

    def _clamp_z(self, z_m: float) -> float:
        c = self.config
        return min(max(float(z_m), c.ground_z_m - c.max_alt_m), c.ground_z_m - c.min_alt_m)
