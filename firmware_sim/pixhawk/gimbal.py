"""The FeiYu Tech Mini 3D gimbal (Linköping §5.3, Table 5.4) and the autopilot's gimbal manager.

:class:`GimbalDevice` is the gimbal itself: it holds the camera's roll level by itself (±45°),
moves pitch (±150°, at most 25°/s, referenced to the horizon: a brushless gimbal stabilises it)
and yaw (±120° relative to the vehicle, at most 75°/s) towards the targets it is given, and turns
the angles into servo pulses, linear with 1500 µs at 0° and 1000/2000 µs at the limits (yaw
−120° ↔ 1000 µs, §5.3.1).  Angles follow MAVLink's gimbal convention: pitch positive up, yaw
positive to the right.

:class:`GimbalManager` is the autopilot's side of MAVLink's gimbal protocol v2: who is in
control (DO_GIMBAL_MANAGER_CONFIGURE), angle and rate commands from any of the protocol's
messages, and a region of interest that it keeps the camera pointed at (pitch = −atan2(Δdown,
horizontal distance), heading = bearing − vehicle heading; pymap3d's ``geodetic2aer``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymap3d

from protocol.frames import wrap_pi

from .messages import GimbalAttitude, VehicleEstimate

_D = math.radians


@dataclass(frozen=True)
class GimbalLimits:
    """Travel and rate limits, rad and rad/s (defaults: Table 5.4)."""

    pitch_min_rad: float = _D(-150.0)
    pitch_max_rad: float = _D(150.0)
    yaw_min_rad: float = _D(-120.0)
    yaw_max_rad: float = _D(120.0)
    roll_max_rad: float = _D(45.0)
    pitch_rate_rad_s: float = _D(25.0)
    yaw_rate_rad_s: float = _D(75.0)
    #: the servo's full travel: the angle at 1000/2000 µs (the FeiYu's own range)
    pitch_span_rad: float = _D(150.0)
    yaw_span_rad: float = _D(120.0)
    roll_span_rad: float = _D(45.0)

    @classmethod
    def from_params(cls, params) -> GimbalLimits:
        """From the MNT_* parameters (degrees)."""
        return cls(pitch_min_rad=_D(params["MNT_PITCH_MIN"]),
                   pitch_max_rad=_D(params["MNT_PITCH_MAX"]),
                   yaw_min_rad=_D(params["MNT_YAW_MIN"]), yaw_max_rad=_D(params["MNT_YAW_MAX"]),
                   roll_max_rad=_D(params["MNT_ROLL_MAX"]),
                   pitch_rate_rad_s=_D(params["MNT_PITCH_RATE"]),
                   yaw_rate_rad_s=_D(params["MNT_YAW_RATE"]))


def servo_pwm_us(angle_rad: float, span_rad: float) -> int:
    """The servo pulse for an angle: 1500 µs at 0, ±500 µs at ±span, linear, clamped."""
    return int(round(1500 + 500 * min(max(angle_rad / span_rad, -1.0), 1.0)))


def _clamp(value: float, lo: float, hi: float) -> float:
    return min(max(value, lo), hi)


class GimbalDevice:
    """The gimbal's motion (module docstring).

    A target is an angle or a rate per axis (a rate target moves until the next command or a
    limit); yaw targets are relative to the vehicle, or to north when ``yaw_earth`` is set, in
    which case the gimbal turns against the vehicle's own turns while it can.
    """

    def __init__(self, limits: GimbalLimits = GimbalLimits()):
        self.limits = limits
        self.pitch_rad = self.yaw_rad = self.roll_rad = 0.0
        self.pitch_rate_rad_s = self.yaw_rate_rad_s = 0.0
        self._pitch_target = 0.0
        self._yaw_target = 0.0
        self._yaw_earth = False
        self._pitch_rate_cmd = math.nan
        self._yaw_rate_cmd = math.nan

    def point(self, pitch_rad: float = math.nan, yaw_rad: float = math.nan, *,
              yaw_earth: bool = False) -> None:
        """Angle targets; NaN leaves that axis's target as it is."""
        if not math.isnan(pitch_rad):
            self._pitch_target, self._pitch_rate_cmd = float(pitch_rad), math.nan
        if not math.isnan(yaw_rad):
            self._yaw_target, self._yaw_rate_cmd = float(yaw_rad), math.nan
            self._yaw_earth = yaw_earth

    def turn(self, pitch_rate_rad_s: float = math.nan, yaw_rate_rad_s: float = math.nan) -> None:
        """Rate targets (an angle target on the same axis is dropped); NaN leaves the axis."""
        if not math.isnan(pitch_rate_rad_s):
            self._pitch_rate_cmd = float(pitch_rate_rad_s)
        if not math.isnan(yaw_rate_rad_s):
            self._yaw_rate_cmd = float(yaw_rate_rad_s)

    def neutral(self) -> None:
        self.point(0.0, 0.0)

    def step(self, dt_s: float, vehicle_roll_rad: float, vehicle_yaw_rad: float,
             t_us: int) -> GimbalAttitude:
        """Move for ``dt_s`` seconds; the new attitude and servo pulses."""
        lim = self.limits
        self.pitch_rate_rad_s = self._axis_rate(self.pitch_rad, self._pitch_target,
                                                self._pitch_rate_cmd, lim.pitch_rate_rad_s, dt_s)
        yaw_target = self._yaw_target
        if self._yaw_earth:
            yaw_target = wrap_pi(yaw_target - vehicle_yaw_rad)
        self.yaw_rate_rad_s = self._axis_rate(self.yaw_rad, yaw_target, self._yaw_rate_cmd,
                                              lim.yaw_rate_rad_s, dt_s)
        new_pitch = _clamp(self.pitch_rad + self.pitch_rate_rad_s * dt_s, lim.pitch_min_rad,
                           lim.pitch_max_rad)
        new_yaw = _clamp(self.yaw_rad + self.yaw_rate_rad_s * dt_s, lim.yaw_min_rad,
                         lim.yaw_max_rad)
        if dt_s > 0:
            self.pitch_rate_rad_s = (new_pitch - self.pitch_rad) / dt_s
            self.yaw_rate_rad_s = (new_yaw - self.yaw_rad) / dt_s
        self.pitch_rad, self.yaw_rad = new_pitch, new_yaw
        # the roll motor cancels the vehicle's roll, as far as it reaches
        self.roll_rad = _clamp(-vehicle_roll_rad, -lim.roll_max_rad, lim.roll_max_rad)
        return GimbalAttitude(
            t_us=t_us, roll_rad=self.roll_rad + vehicle_roll_rad, pitch_rad=self.pitch_rad,
            yaw_rad=self.yaw_rad, pitch_rate_rad_s=self.pitch_rate_rad_s,
            yaw_rate_rad_s=self.yaw_rate_rad_s,
            pwm_us=(servo_pwm_us(self.pitch_rad, lim.pitch_span_rad),
                    servo_pwm_us(self.roll_rad, lim.roll_span_rad),
                    servo_pwm_us(self.yaw_rad, lim.yaw_span_rad)))

    @staticmethod
    def _axis_rate(angle: float, target: float, rate_cmd: float, rate_max: float,
                   dt_s: float) -> float:
        if not math.isnan(rate_cmd):
            return _clamp(rate_cmd, -rate_max, rate_max)
        if dt_s <= 0:
            return 0.0
        return _clamp((target - angle) / dt_s, -rate_max, rate_max)


@dataclass(frozen=True)
class MavlinkComponent:
    """A MAVLink (system, component) pair; (0, 0) is nobody."""

    system_id: int = 0
    component_id: int = 0


NOBODY = MavlinkComponent()


class GimbalManager:
    """Who may command the gimbal, and what it points at (module docstring).

    Parameters
    ----------
    device : GimbalDevice
    home_lat_deg, home_lon_deg, home_alt_m : float
        The geodetic origin of the vehicle's NED frame (for a region of interest).
    """

    def __init__(self, device: GimbalDevice, home_lat_deg: float, home_lon_deg: float,
                 home_alt_m: float):
        self.device = device
        self.home = (home_lat_deg, home_lon_deg, home_alt_m)
        self.primary = NOBODY
        self.secondary = NOBODY
        self.roi: tuple[float, float, float] | None = None

    # -- control ------------------------------------------------------------------------
    def may_command(self, sender: MavlinkComponent) -> bool:
        """Anyone may while nobody has taken control; then only the primary or secondary."""
        return self.primary == NOBODY or sender in (self.primary, self.secondary)

    def configure(self, sender: MavlinkComponent, sysid_primary: float, compid_primary: float,
                  sysid_secondary: float, compid_secondary: float) -> bool:
        """DO_GIMBAL_MANAGER_CONFIGURE's four parameters: an id, 0 (nobody), −1 (unchanged),
        −2 (the sender itself) or −3 (release, if the sender holds it).  False: refused
        (someone else holds primary control)."""
        if self.primary not in (NOBODY, sender) and sysid_primary not in (-1, -3):
            return False
        self.primary = self._resolve(self.primary, sender, sysid_primary, compid_primary)
        self.secondary = self._resolve(self.secondary, sender, sysid_secondary,
                                       compid_secondary)
        return True

    @staticmethod
    def _resolve(current: MavlinkComponent, sender: MavlinkComponent, sysid: float,
                 compid: float) -> MavlinkComponent:
        if math.isnan(sysid) or sysid == -1:
            return current
        if sysid == -2:
            return sender
        if sysid == -3:
            return NOBODY if current == sender else current
        if sysid <= 0:
            return NOBODY
        return MavlinkComponent(int(sysid), 0 if math.isnan(compid) else max(0, int(compid)))

    # -- targets ------------------------------------------------------------------------
    def set_angles(self, pitch_rad: float, yaw_rad: float, *, yaw_earth: bool = False) -> None:
        """Angle targets (NaN: unchanged); this ends any region of interest."""
        self.roi = None
        self.device.point(pitch_rad, yaw_rad, yaw_earth=yaw_earth)

    def set_rates(self, pitch_rate_rad_s: float, yaw_rate_rad_s: float) -> None:
        self.roi = None
        self.device.turn(pitch_rate_rad_s, yaw_rate_rad_s)

    def set_roi(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        """Point at a location from now on (altitude AMSL, m)."""
        self.roi = (float(lat_deg), float(lon_deg), float(alt_m))

    def clear_roi(self) -> None:
        """DO_SET_ROI_NONE: stop pointing at the location and look ahead again."""
        if self.roi is not None:
            self.roi = None
            self.device.neutral()

    def step(self, dt_s: float, est: VehicleEstimate) -> GimbalAttitude:
        """Update a region of interest's angles from where the vehicle is, then move."""
        if self.roi is not None:
            lat, lon, alt = pymap3d.ned2geodetic(*est.pos_ned_m, *self.home)
            az_deg, el_deg, _ = pymap3d.geodetic2aer(*self.roi, lat, lon, alt)
            self.device.point(math.radians(el_deg), math.radians(az_deg), yaw_earth=True)
        roll, _, yaw = est.euler_rad
        return self.device.step(dt_s, roll, yaw, est.t_us)
