"""Commands a link carries to a vehicle that flies itself (a typed message, like the wire's
:class:`~protocol.pwm.PwmCommand` for a vehicle whose motor pulses the laptop computes)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SetpointCommand:
    """Where the vehicle should be now, and what else it is told.

    Attributes
    ----------
    pos_ned_m : tuple of 3 float or None
        Position target in the vehicle's local NED frame; None: no set-point (motors off, or
        the vehicle holds by itself).
    vel_ned_m_s : tuple of 3 float or None
        Velocity feed-forward.
    yaw_rad : float or None
        Heading target.
    command : str
        ``none``, ``arm``, ``disarm`` or ``kill``.
    gimbal_deg : tuple of (float, float) or None
        Camera pitch (up positive) and heading relative to the vehicle, deg; None: unchanged.
    """

    pos_ned_m: tuple[float, float, float] | None
    vel_ned_m_s: tuple[float, float, float] | None
    yaw_rad: float | None
    command: str = "none"
    gimbal_deg: tuple[float, float] | None = None
