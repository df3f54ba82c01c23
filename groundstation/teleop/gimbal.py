"""The camera's aim under the keys: a gimbal pitch and heading target, stepped and limited.

Angles in degrees, as a gimbal is commanded (MAVLink's gimbal-manager commands take degrees or
radians at the edge): pitch up positive, heading relative to the vehicle, clockwise positive.
The limits default to the FeiYu Mini 3D's (PROTOCOL.md §5); the gimbal itself limits its rates.
"""

from __future__ import annotations

from dataclasses import dataclass

from .keymap import Action


@dataclass(frozen=True)
class AimLimits:
    """What the gimbal can point at, deg (pitch up positive, yaw clockwise from the nose)."""

    pitch_min_deg: float = -150.0
    pitch_max_deg: float = 150.0
    yaw_min_deg: float = -120.0
    yaw_max_deg: float = 120.0
    pitch_step_deg: float = 5.0
    yaw_step_deg: float = 10.0


class GimbalAim:
    """The pilot's gimbal target (see the module docstring).

    Attributes
    ----------
    pitch_deg, yaw_deg : float
    changes : int
        Bumped at every change (a flight computer sends the target when it moves).
    """

    def __init__(self, limits: AimLimits | None = None):
        self.limits = limits or AimLimits()
        self.pitch_deg = 0.0
        self.yaw_deg = 0.0
        self.changes = 0

    def apply(self, action: Action) -> str:
        """Step the target for a gimbal key; the status line's message."""
        lim = self.limits
        pitch, yaw = self.pitch_deg, self.yaw_deg
        if action is Action.GIMBAL_UP:
            pitch += lim.pitch_step_deg
        elif action is Action.GIMBAL_DOWN:
            pitch -= lim.pitch_step_deg
        elif action is Action.GIMBAL_RIGHT:
            yaw += lim.yaw_step_deg
        elif action is Action.GIMBAL_LEFT:
            yaw -= lim.yaw_step_deg
        else:
            pitch = yaw = 0.0
        self.aim(pitch, yaw)
        return f"gimbal: pitch {self.pitch_deg:+.0f} deg, heading {self.yaw_deg:+.0f} deg"

    def aim(self, pitch_deg: float, yaw_deg: float) -> None:
        """Point at ``pitch_deg``, ``yaw_deg`` (clipped to the limits)."""
        lim = self.limits
        pitch = min(max(pitch_deg, lim.pitch_min_deg), lim.pitch_max_deg)
        yaw = min(max(yaw_deg, lim.yaw_min_deg), lim.yaw_max_deg)
        if (pitch, yaw) != (self.pitch_deg, self.yaw_deg):
            self.pitch_deg, self.yaw_deg = pitch, yaw
            self.changes += 1
