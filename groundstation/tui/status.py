"""The flight's state now, as one small immutable value the screen can draw from.

:func:`take_status` reads a running flight (where its session lives: the flight core process, or
a test's in-process simulation) into a :class:`FlightStatus`: the vehicle's last report, the
pilot's reference, the pulses sent, the link's health.  Every field is a plain value, so a
status crosses the process boundary pickled and the screen reads it at leisure.  History (the
event log, the track) is built on the screen's side from events (:mod:`.snapshot`).
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.state_packets import StateSample

from ..links.base import LinkHealth
from ..teleop.modes import Mode


@dataclass(frozen=True)
class ReferenceView:
    """The pilot's reference now: position (NED, m), velocity (NED, m/s), yaw (rad), and the
    stepped targets (body u, v in m/s, height above ground and heading)."""

    pos_ned_m: tuple[float, float, float] | None
    vel_ned_m_s: tuple[float, float, float] | None
    yaw_rad: float | None
    u_target_m_s: float
    v_target_m_s: float
    alt_target_m: float
    yaw_target_rad: float


@dataclass(frozen=True)
class FlightStatus:
    """What the panels draw of the flight now, at ``t_s`` seconds into the session."""

    t_s: float
    start_us: int
    mode: Mode
    quit_requested: bool
    done: bool
    end_reason: str | None
    sample: StateSample | None
    reference: ReferenceView
    ground_z_m: float
    pwm_us: tuple[int, ...]
    pwm_range_us: tuple[int, int]
    health: LinkHealth
    link_cut: bool


def take_status(session, now_us: int, *, link_cut: bool = False) -> FlightStatus:
    """The status of ``session`` (a teleop flight) at ``now_us``."""
    pilot = session.pilot
    start_us = session.start_us if session.start_us is not None else now_us
    sh, cfg = pilot.shaper, pilot.config
    ref = pilot.reference
    reference = ReferenceView(
        pos_ned_m=None if ref is None else tuple(float(v) for v in ref.pos_ned_m),
        vel_ned_m_s=None if ref is None else tuple(float(v) for v in ref.vel_ned_m_s),
        yaw_rad=None if ref is None else float(ref.yaw_rad),
        u_target_m_s=sh.u_m_s, v_target_m_s=sh.v_m_s,
        alt_target_m=cfg.ground_z_m - sh.z_target_m, yaw_target_rad=sh.yaw_target_rad)
    return FlightStatus(
        t_s=(now_us - start_us) / 1e6, start_us=start_us, mode=pilot.mode,
        quit_requested=pilot.quit_requested, done=session.done, end_reason=session.end_reason,
        sample=session.last_sample, reference=reference, ground_z_m=cfg.ground_z_m,
        pwm_us=tuple(int(p) for p in session.motor_pwm_us),
        pwm_range_us=session.autopilot.pwm_range_us,
        health=session.health(now_us), link_cut=link_cut)
