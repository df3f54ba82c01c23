"""The link panel shows what each kind of link can tell."""

from dataclasses import replace

from groundstation.links.base import LinkStatus
from groundstation.links.mavlink_health import MavlinkLinkHealth
from groundstation.tui.link_panel import render_link
from tests.groundstation.tui.sim_backend import SimBackend


def snapshot():
    """A real flight's snapshot (the serial link's) to swap other links' health into."""
    backend = SimBackend()
    backend.advance(0.3)
    return backend.snapshot()


def mavlink_health(**kw):
    base = dict(t_us=0, status=LinkStatus.UP, peer_seen=True, peer_format="mavlink2",
                states_received=500, states_missed=3, duplicates=0, state_rate_hz=50.0,
                loss_pct=0.6, rtt_ms=None, sent=7, acked=6, lost=1, crc_errors=0, resyncs=0,
                drops={}, failsafe=False, failsafe_events=0, failsafe_countdown_s=None,
                armed=True, lost_events=0, recoveries=0, last_error=None,
                heartbeat_age_s=0.4, mode="GUIDED", system_status="ACTIVE", denied=1,
                setpoints_sent=480, signed=True, bad_signature=2, gimbal_pitch_deg=-30.0,
                gimbal_yaw_deg=15.0)
    base.update(kw)
    return MavlinkLinkHealth(**base)


def test_a_mavlink_link_shows_mode_heartbeat_loss_commands_signing_and_gimbal():
    text = render_link(replace(snapshot(), health=mavlink_health())).plain
    assert "link up" in text and "GUIDED" in text and "hb age" in text and "0.4 s" in text
    assert "0.6 %" in text and "cmds 7 ack 6 den 1 lost 1" in text
    assert "signed" in text and "rej 2" in text and "-30" in text and "+15" in text
    assert "no PWM yet" not in text          # the serial link's countdown is not its business


def test_the_vehicles_failsafe_and_a_lost_link_show_on_top():
    snap = replace(snapshot(), health=mavlink_health(failsafe=True, status=LinkStatus.LOST))
    lines = render_link(snap).plain.splitlines()
    assert "LINK LOST" in lines[0] and "DRONE IN FAILSAFE" in lines[1]
