"""Arming, flight modes, take-off and landing as a pure class: the autopilot's commander.

What it decides each step is a :class:`Guidance`: whether the motors are off, idling on the
ground or flying, and the set-point the cascade flies.  Commands come in as method calls and are
answered with a :class:`MavResult` (the COMMAND_ACK the MAVLink side sends).

Rules (ArduPilot's where it has one):

* arm only on the ground, in GUIDED or LOITER; disarm only on the ground (or forced);
* GUIDED: on the ground the motors idle until NAV_TAKEOFF; in the air it flies the last
  SET_POSITION_TARGET_LOCAL_NED (a velocity-only set-point older than 3 s is dropped, as a
  lost stream must not fly on: the vehicle brakes to a stop and holds there), or holds where
  GUIDED began;
* LOITER holds the position and heading where it was entered; LAND descends at LAND_SPEED
  above the point where it began and disarms after 1 s on the ground;
* the GCS-loss failsafe switches to LAND or LOITER (FS_GCS_ACTION) and says so; the vehicle stays
  there after the link returns, until a mode command.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass

from .messages import NAN, FlightMode, TrajectorySetpoint, VehicleEstimate
from .params import GCS_FAILSAFE_ACTIONS, ParameterTable

#: A velocity-only GUIDED set-point is dropped after this long, µs.
GUIDED_VELOCITY_TIMEOUT_US = 3_000_000
#: Braking ends, and the position hold begins, below this speed, m/s.
BRAKE_DONE_M_S = 0.3
#: LAND disarms after this long on the ground, µs.
LANDED_DISARM_US = 1_000_000
#: MAV_CMD_COMPONENT_ARM_DISARM's param2 that forces it.
FORCE_MAGIC = 21196


class MavResult(enum.IntEnum):
    """MAV_RESULT: the answer in a COMMAND_ACK."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class Spin(enum.Enum):
    OFF = "off"           # disarmed: motors stopped
    IDLE = "idle"         # armed on the ground: motors at idle
    FLY = "fly"           # the cascade flies the set-point


@dataclass(frozen=True)
class Guidance:
    spin: Spin
    setpoint: TrajectorySetpoint | None = None


#: STATUSTEXT severities used here (MAV_SEVERITY).
SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_INFO = 2, 4, 6


class Commander:
    """The commander (module docstring).

    Parameters
    ----------
    params : ParameterTable
        TKOFF_ALT, LAND_SPEED and FS_GCS_ACTION are read when used.

    Attributes
    ----------
    texts : deque of (severity, text)
        STATUSTEXT lines waiting to be sent.
    """

    def __init__(self, params: ParameterTable):
        self.params = params
        self.armed = False
        self.mode = FlightMode.GUIDED
        self.failsafe = False
        self.texts: deque[tuple[int, str]] = deque()
        self.mode_changes = 0
        self._anchor: TrajectorySetpoint | None = None
        self._target: TrajectorySetpoint | None = None
        self._taking_off = False
        self._braking = False
        self._landed_since_us: int | None = None

    # -- commands -----------------------------------------------------------------------
    def arm(self, est: VehicleEstimate, *, force: bool = False) -> MavResult:
        if self.armed:
            return MavResult.ACCEPTED
        if not est.landed and not force:
            return MavResult.DENIED
        if self.mode is FlightMode.LAND and not force:
            self._say(SEVERITY_WARNING, "Arm: not in LAND mode")
            return MavResult.DENIED
        self.armed = True
        self._taking_off = False
        self._target = None
        self._anchor = _hold_here(est)
        self._say(SEVERITY_INFO, "Armed")
        return MavResult.ACCEPTED

    def disarm(self, est: VehicleEstimate, *, force: bool = False) -> MavResult:
        if not self.armed:
            return MavResult.ACCEPTED
        if not est.landed and not force:
            self._say(SEVERITY_WARNING, "Disarm: in the air")
            return MavResult.DENIED
        self.armed = False
        self._taking_off = False
        self._say(SEVERITY_INFO, "Disarmed")
        return MavResult.ACCEPTED

    def set_mode(self, mode: FlightMode, est: VehicleEstimate, *, reason: str = "") -> MavResult:
        """Enter ``mode`` (a mode command also ends a failsafe)."""
        if not reason:
            self.failsafe = False
        if mode is self.mode and not reason:
            return MavResult.ACCEPTED
        self.mode = mode
        self.mode_changes += 1
        self._anchor = _hold_here(est)
        self._target = None
        self._taking_off = False
        self._landed_since_us = None
        self._say(SEVERITY_CRITICAL if reason else SEVERITY_INFO,
                  f"Mode {mode.name}" + (f" ({reason})" if reason else ""))
        return MavResult.ACCEPTED

    def takeoff(self, alt_m: float, est: VehicleEstimate) -> MavResult:
        """Climb to ``alt_m`` above home (NaN or ≤ 0: TKOFF_ALT), GUIDED and armed only."""
        if not self.armed:
            return MavResult.TEMPORARILY_REJECTED
        if self.mode is not FlightMode.GUIDED:
            return MavResult.DENIED
        if math.isnan(alt_m) or alt_m <= 0:
            alt_m = float(self.params["TKOFF_ALT"])
        x, y, _ = est.pos_ned_m
        self._target = TrajectorySetpoint(est.t_us, pos_ned_m=(x, y, -alt_m),
                                          yaw_rad=est.euler_rad[2])
        self._taking_off = est.landed
        self._say(SEVERITY_INFO, f"Takeoff to {alt_m:.1f} m")
        return MavResult.ACCEPTED

    def land(self, est: VehicleEstimate) -> MavResult:
        return self.set_mode(FlightMode.LAND, est)

    def guided(self, setpoint: TrajectorySetpoint, est: VehicleEstimate) -> bool:
        """A SET_POSITION_TARGET_LOCAL_NED; False when it is ignored (not GUIDED, not
        armed, or still on the ground: take off first)."""
        if self.mode is not FlightMode.GUIDED or not self.armed:
            return False
        if est.landed and not self._taking_off:
            return False
        self._target = setpoint
        self._braking = False
        return True

    def gcs_lost(self, est: VehicleEstimate) -> None:
        """The GCS-loss failsafe tripped: act as FS_GCS_ACTION says."""
        action = GCS_FAILSAFE_ACTIONS.get(int(self.params["FS_GCS_ACTION"]), "none")
        self.failsafe = action != "none"
        if action == "land":
            self.set_mode(FlightMode.LAND, est, reason="failsafe: GCS lost")
        elif action == "hold":
            self.set_mode(FlightMode.LOITER, est, reason="failsafe: GCS lost")
        else:
            self._say(SEVERITY_WARNING, "GCS lost (failsafe action: none)")

    # -- the step -----------------------------------------------------------------------
    def step(self, now_us: int, est: VehicleEstimate) -> Guidance:
        if not self.armed:
            return Guidance(Spin.OFF)
        if self._anchor is None:
            self._anchor = _hold_here(est)
        if self.mode is FlightMode.LAND:
            return self._landing(now_us, est)
        if self.mode is FlightMode.LOITER:
            return Guidance(Spin.IDLE if est.landed else Spin.FLY, self._anchor)
        target = self._target
        if target is not None and self._taking_off and not est.landed:
            self._taking_off = False
        if est.landed and not self._taking_off:
            return Guidance(Spin.IDLE)
        if (target is not None and math.isnan(target.pos_ned_m[0])
                and now_us - target.t_us > GUIDED_VELOCITY_TIMEOUT_US):
            self._target = target = None
            self._braking = True
            self._anchor = _hold_here(est)          # the altitude and heading to brake at
        if self._braking:
            vn, ve, _ = est.vel_ned_m_s
            if math.hypot(vn, ve) > BRAKE_DONE_M_S:
                a = self._anchor
                return Guidance(Spin.FLY, TrajectorySetpoint(
                    now_us, pos_ned_m=(NAN, NAN, a.pos_ned_m[2]), vel_ned_m_s=(0.0, 0.0, NAN),
                    yaw_rad=a.yaw_rad))
            self._braking = False
            self._anchor = _hold_here(est)
        return Guidance(Spin.FLY, target if target is not None else self._anchor)


    def _landing(self, now_us: int, est: VehicleEstimate) -> Guidance:
        anchor = self._anchor
        if est.landed:
            if self._landed_since_us is None:
                self._landed_since_us = now_us
            if now_us - self._landed_since_us >= LANDED_DISARM_US:
                self.armed = False
                self._say(SEVERITY_INFO, "Landed: disarmed")
                return Guidance(Spin.OFF)
        else:
            self._landed_since_us = None
        descend = float(self.params["LAND_SPEED"])
        return Guidance(Spin.FLY, TrajectorySetpoint(
            now_us, pos_ned_m=(anchor.pos_ned_m[0], anchor.pos_ned_m[1], NAN),
            vel_ned_m_s=(NAN, NAN, descend), yaw_rad=anchor.yaw_rad))

    def _say(self, severity: int, text: str) -> None:
        self.texts.append((severity, text))


def _hold_here(est: VehicleEstimate) -> TrajectorySetpoint:
    return TrajectorySetpoint(est.t_us, pos_ned_m=est.pos_ned_m, yaw_rad=est.euler_rad[2])
