"""The link panel: whether the link is up, then what this kind of link can tell.

The first two lines are the same for every link (LINK LOST / up / waiting; the failsafe); the
rest is chosen by the type of the link's health snapshot (:func:`link_details`, one
registration per link kind), so a new link kind adds its lines without touching the others'.
"""

from __future__ import annotations

from functools import singledispatch

from rich.text import Text

from ..links.base import LinkHealth, LinkStatus
from ..links.mavlink_health import MavlinkLinkHealth
from ..links.serial_health import SerialLinkHealth
from .snapshot import FlightSnapshot


def render_link(snap: FlightSnapshot) -> Text:
    h = snap.health
    t = Text(no_wrap=True, overflow="crop")
    if h.link_lost or snap.link_cut and h.status is not LinkStatus.UP:
        t.append(" LINK LOST " + (" (cut) " if snap.link_cut else " "), "bold white on red")
    elif h.status is LinkStatus.UP:
        t.append(" link up ", "bold black on green")
    else:
        t.append(" waiting for the drone ", "bold black on yellow")
    t.append("\n")
    t.append_text(failsafe_line(h))  # second: still visible on a small screen
    t.append("\n")
    t.append_text(link_details(h))
    if snap.timing and snap.timing.get("interval_ms"):
        iv, cp = snap.timing["interval_ms"], snap.timing["compute_ms"]
        t.append(f"\nloop {iv['p50']:.1f} ms p99 {iv['p99']:.1f} max {iv['max']:.0f}; "
                 f"ctrl {cp['p50']:.2f} ms", "dim")
    return t


@singledispatch
def failsafe_line(h: LinkHealth) -> Text:
    if h.failsafe:
        return Text("failsafe DRONE IN FAILSAFE", "bold white on red")
    return Text("failsafe  the vehicle's own", "dim")


@failsafe_line.register
def _(h: SerialLinkHealth) -> Text:
    if h.failsafe:
        return Text("failsafe DRONE IN FAILSAFE", "bold white on red")
    left = h.failsafe_countdown_s
    if left is None:
        return Text("failsafe  no PWM yet", "dim")
    if left == 0.0:
        return Text("failsafe  0.00 s: motors OFF", "bold red")
    if left < 0.45:  # answers have stalled: the drone's timer is running down
        return Text(f"failsafe in {left:4.2f} s", "bold yellow")
    return Text(f"failsafe  ok ({left:.2f} s)", "green")


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1f} %"


@singledispatch
def link_details(h: LinkHealth) -> Text:
    t = Text()
    t.append(f"state    {h.state_rate_hz:6.1f} /s\n")
    t.append(f"loss     {_pct(h.loss_pct):>8}\n", "red" if h.loss_pct and h.loss_pct >= 5 else "")
    acked = "n/a" if h.acked is None else str(h.acked)
    t.append(f"sent {h.sent} acked {acked}", "dim")
    return t


@link_details.register
def _(h: SerialLinkHealth) -> Text:
    t = Text()
    rtt = "n/a" if h.rtt_ms is None else f"{h.rtt_ms:.0f} ms"
    age = "n/a" if h.ack_age_ms is None else f"{h.ack_age_ms:.0f} ms"
    t.append(f"state    {h.state_rate_hz:6.1f} /s\n")
    t.append(f"loss     {_pct(h.loss_pct):>8}\n", "red" if h.loss_pct and h.loss_pct >= 5 else "")
    t.append(f"rtt      {rtt:>8}\n")
    t.append(f"ack age  {age:>8}\n")
    t.append(f"crc err  {h.crc_errors:>8}\n", "red" if h.crc_errors else "")
    t.append(f"resyncs  {h.serial_resyncs:>4} ser {h.mcu_resyncs or 0:>3} mcu\n")
    acked = "n/a" if h.acked is None else str(h.acked)
    t.append(f"sent {h.sent} acked {acked}", "dim")
    return t


@link_details.register
def _(h: MavlinkLinkHealth) -> Text:
    t = Text()
    age = "n/a" if h.heartbeat_age_s is None else f"{h.heartbeat_age_s:.1f} s"
    t.append(f"mode     {h.mode or 'n/a':>8} {h.system_status or ''}\n")
    t.append(f"hb age   {age:>8}\n", "red" if h.heartbeat_age_s and h.heartbeat_age_s > 2 else "")
    t.append(f"state    {h.state_rate_hz:6.1f} /s\n")
    t.append(f"loss     {_pct(h.loss_pct):>8}\n", "red" if h.loss_pct and h.loss_pct >= 5 else "")
    t.append(f"cmds {h.sent} ack {h.acked} den {h.denied} lost {h.lost}\n")
    if h.signed or h.signing_rejections:
        t.append(f"signed   {'yes' if h.signed else 'no':>8} rej {h.signing_rejections}\n",
                 "red" if h.signing_rejections else "green")
    if h.gimbal_pitch_deg is not None:
        t.append(f"gimbal   p {h.gimbal_pitch_deg:+5.0f}° y {h.gimbal_yaw_deg:+5.0f}°\n")
    t.append(f"setpoints {h.setpoints_sent}", "dim")
    return t
