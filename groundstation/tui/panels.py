"""The panels of the ground station: each draws one part of a :class:`FlightSnapshot`.

Every panel is a ``Static`` whose :meth:`Panel.show` turns a snapshot into rich ``Text`` with a
pure ``render_*`` function, so what a panel says can be tested without a screen.
"""

from __future__ import annotations

import math

from rich.text import Text
from textual.widgets import Static

from protocol.frames import rot_body_to_ned

from ..teleop.modes import AIRBORNE, Mode
from .link_panel import render_link
from .snapshot import FlightSnapshot
from .track_plot import render_track, scale_label

__all__ = ["render_link"]

MODE_STYLE = {
    Mode.DISARMED: "bold white on grey23", Mode.ARMED: "bold black on yellow",
    Mode.FLYING: "bold black on green", Mode.HOVER: "bold black on green",
    Mode.TRACK: "bold black on cyan", Mode.LANDING: "bold black on yellow",
    Mode.LANDED: "bold white on grey23", Mode.KILL: "bold white on red",
    Mode.LINK_LOST: "bold white on red", Mode.FAILSAFE: "bold white on red",
}
EVENT_STYLE = {"mode": "bold", "refused": "red", "key": "yellow", "link": "magenta",
               "failsafe": "bold red", "debug": "cyan"}
STATUS_STYLE = {"refused": "bold red", "confirm": "bold yellow", "unknown": "dim"}
KEY_HELP = ("[b]W[/]/[b]S[/] +u/-u  [b]A[/]/[b]D[/] -v/+v  [b]E[/]/[b]Q[/] yaw +/-  "
            "[b]Space[/]/[b]C[/] up/down  [b]H[/] hover  [b]L[/] land  [b]R[/] track ellipse  "
            "[b]T[/] arm+take off  [b]K[/] kill (K again)  [b]Esc[/] quit (lands first; again: "
            "now)  [b]^C[/] stop now  [b]↑↓←→[/]/[b]G[/] gimbal  "
            "[dim][b]F9[/] debug: cut/restore link[/]")


def _deg(rad: float | None) -> str:
    return "    n/a" if rad is None else f"{math.degrees(rad):+7.1f}"


def _num(value: float | None, fmt: str = "+7.2f") -> str:
    return "    n/a" if value is None or not math.isfinite(value) else format(value, fmt)


def render_header(snap: FlightSnapshot, vehicle: str, rig: str | None = None) -> Text:
    """The top line; ``rig`` names the free axis when the vehicle sits on the tuning rig."""
    text = Text(no_wrap=True, overflow="ellipsis")
    text.append(" quadgs ", "bold reverse")
    text.append(" ")
    text.append(f" {snap.mode.value} ", MODE_STYLE[snap.mode])
    if rig is not None:
        text.append("  ")
        text.append(f" RIG: {rig} free ", "bold black on yellow")
    if snap.quit_requested and not snap.done:
        text.append(" quitting ", "bold yellow")
    text.append(f"  t {snap.t_s:6.1f} s  ")
    if snap.link_cut:
        text.append(" LINK CUT (debug) ", "bold white on magenta")
        text.append("  ")
    if snap.car is not None:
        text.append(f" car {snap.car.speed_m_s:4.1f} m/s at {snap.car.distance_m:4.0f} m ",
                    "bold black on magenta")
        text.append("  ")
    text.append(vehicle, "dim")
    return text


def render_attitude(snap: FlightSnapshot) -> Text:
    s, ref = snap.sample, snap.reference
    t = Text(no_wrap=True, overflow="crop")
    if s is None:
        return t.append("waiting for the drone's state...", "dim")
    if snap.health.link_lost:
        t.append("last state received (link lost)\n", "bold red")
    rows = (("roll ", s.roll_rad, "p", s.p_rad_s), ("pitch", s.pitch_rad, "q", s.q_rad_s),
            ("yaw  ", s.yaw_rad, "r", s.r_rad_s))
    for name, angle, rate_name, rate in rows:
        t.append(f"{name} {_deg(angle)}°   {rate_name} {_deg(rate)}°/s\n")
    t.append(f"yaw ref {_deg(ref.yaw_rad)}°  target {_deg(ref.yaw_target_rad)}°\n", "cyan")
    flags = (("armed", s.armed, "green", "dim"), ("failsafe", s.failsafe, "bold red", "green"),
             ("gnss", s.gnss_fix, "green", "yellow"), ("est", s.estimator_ok, "green", "yellow"))
    for name, value, style_yes, style_no in flags:
        if value is None:
            t.append(f"{name} ?  ", "dim")
        else:
            t.append(f"{name} {'yes' if value else 'no'}  ", style_yes if value else style_no)
    if s.vbat_v is not None:
        t.append(f"{s.vbat_v:.1f} V")
    return t


def render_position(snap: FlightSnapshot) -> Text:
    s, ref, g = snap.sample, snap.reference, snap.ground_z_m
    t = Text(no_wrap=True, overflow="crop")
    t.append("            est      ref\n", "bold")
    pos = ref.pos_ned_m
    climb_est = None
    if s is not None:
        vel = rot_body_to_ned(s.roll_rad, s.pitch_rad, s.yaw_rad) @ (s.u_m_s, s.v_m_s, s.w_m_s)
        climb_est = -float(vel[2])
    rows = (
        ("N  x  ", None if s is None else s.x_m, None if pos is None else pos[0], "m"),
        ("E  y  ", None if s is None else s.y_m, None if pos is None else pos[1], "m"),
        ("alt   ", None if s is None else g - s.z_m, None if pos is None else g - pos[2], "m"),
        ("u     ", None if s is None else s.u_m_s, ref.u_target_m_s, "m/s"),
        ("v     ", None if s is None else s.v_m_s, ref.v_target_m_s, "m/s"),
        ("climb ", climb_est, None if ref.vel_ned_m_s is None else -ref.vel_ned_m_s[2], "m/s"),
    )
    for name, est, want, unit in rows:
        t.append(name)
        t.append(_num(est), "green")
        t.append("  ")
        t.append(_num(want), "cyan")
        t.append(f" {unit}\n")
    t.append(f"alt target {ref.alt_target_m:.2f} m", "dim")
    return t


def render_motors(snap: FlightSnapshot, width: int) -> Text:
    lo, hi = snap.pwm_range_us
    h = snap.health
    t = Text(no_wrap=True, overflow="crop")
    starved = h.failsafe_countdown_s == 0.0 and snap.mode in AIRBORNE | {Mode.LINK_LOST}
    off = snap.mode not in AIRBORNE or starved
    bar_w = max(width - 11, 4)
    for i, pwm in enumerate(snap.pwm_us, start=1):
        shown = lo if off else pwm
        frac = min(max((shown - lo) / max(hi - lo, 1), 0.0), 1.0)
        n = round(frac * bar_w)
        t.append(f"M{i} {shown:4d} ")
        t.append("█" * n, "green" if not off else "dim")
        t.append("░" * (bar_w - n) + "\n", "grey37")
    if starved:
        t.append("no PWM for 0.5 s: drone failsafe, motors OFF", "bold red")
    elif snap.mode is Mode.LINK_LOST:
        t.append("link lost: no PWM sent", "bold red")
    elif off:
        t.append("motors off", "dim")
    else:
        t.append(f"PWM {lo}-{hi} us", "dim")
    return t


def render_events(snap: FlightSnapshot, height: int) -> Text:
    t = Text(no_wrap=True, overflow="ellipsis")
    shown = snap.events[-max(height, 1):]
    for i, ev in enumerate(shown):
        t.append(f"{ev.t_s:7.1f} ", "dim")
        t.append(ev.text, EVENT_STYLE.get(ev.kind, ""))
        if i < len(shown) - 1:
            t.append("\n")
    return t


def render_status(snap: FlightSnapshot) -> Text:
    return status_text(snap.status, snap.status_kind)


def status_text(message: str | None, kind: str) -> Text:
    """The status bar: the last key's answer (a refusal says why) or the pilot's news."""
    t = Text(no_wrap=True, overflow="ellipsis")
    if message:
        t.append("> " + message, STATUS_STYLE.get(kind, ""))
    return t


class Panel(Static):
    """A bordered panel drawn from snapshots by ``draw(snapshot, width, height)``."""

    def __init__(self, title: str, draw, *, id: str):
        super().__init__(id=id)
        self.border_title = title
        self._draw = draw

    def show(self, snap: FlightSnapshot) -> None:
        size = self.content_size
        # fixed-size panels: no layout pass per redraw
        self.update(self._draw(snap, size.width, size.height), layout=False)


def track_panel_render(snap: FlightSnapshot, width: int, height: int) -> Text:
    text = render_track(snap.track_est, snap.track_ref, width, max(height - 1, 1),
                        car=snap.track_car)
    text.append("\n" + scale_label(list(snap.track_est) + list(snap.track_ref)
                                   + list(snap.track_car), width, max(height - 1, 1)) + "  ",
                "dim")
    text.append("est", "bold green")
    text.append(" ")
    text.append("ref", "cyan")
    if snap.track_car:
        text.append(" car", "bold magenta")
    return text
