"""The link registry: URLs to link kinds, and a new kind flown with nothing else changed."""

import json

import pytest

from groundstation.events import FlightEnded, ModeChanged, PeerSeen
from groundstation.flight import FlightSpec, build_flight
from groundstation.links import registry
from groundstation.telemetry.tlog import read_tlog
from groundstation.teleop.script import parse_key_script
from groundstation.tui.snapshot import FlightView
from groundstation.tui.status import take_status
from protocol.errors import ConfigError
from tests.groundstation.links import double_link


@pytest.mark.parametrize("url, kind, target", [
    ("/dev/ttyUSB0", "serial", "/dev/ttyUSB0"),
    ("serial:/dev/ttyACM1", "serial", "serial:/dev/ttyACM1"),
    ("socket://127.0.0.1:5760", "serial", "socket://127.0.0.1:5760"),
    ("loop://", "serial", "loop://"),
    ("pty:", "pty", ""),
    ("embedded:ideal", "embedded", "ideal"),
    ("embedded:", "embedded", ""),
    ("udpin:127.0.0.1:14550", "mavlink", "udpin:127.0.0.1:14550"),
    ("mavlink:udpout:10.0.0.2:14550", "mavlink", "mavlink:udpout:10.0.0.2:14550"),
])
def test_urls_resolve_to_their_kind_and_target(url, kind, target):
    found, rest = registry.resolve(url)
    assert found.name == kind and rest == target


def test_an_unknown_scheme_is_one_line_naming_the_known_ones():
    with pytest.raises(ConfigError) as err:
        registry.resolve("tcp:127.0.0.1:5760")
    text = str(err.value)
    assert "no vehicle link for tcp:" in text and "udpin:" in text and "embedded:" in text
    assert "\n" not in text


def test_a_scheme_cannot_be_taken_twice():
    with pytest.raises(ValueError):
        registry.register(registry.LinkKind("again", ("pty",), "x:y", "a clash"))


@pytest.fixture
def double_kind():
    registry.register(double_link.KIND)
    yield
    registry.unregister("double")


def test_a_new_link_kind_flies_with_session_recorder_screen_and_json_unchanged(
        double_kind, tmp_path):
    log = tmp_path / "d.tlog"
    flight = build_flight(FlightSpec(url="double:one", script=parse_key_script("t,wait:1,k,k"),
                                     log_path=log, peer_timeout_s=1.0))
    view, events = FlightView(), []
    flight.session.subscribe(view)
    flight.session.subscribe(events.append)
    try:
        flight.run(limit_s=30.0)
    finally:
        flight.close()
    link = flight.opened.link
    result = flight.result()
    json.dumps(result, allow_nan=False)
    # the pilot's mode machine ran on the double's states: armed, flew, was killed
    modes = [e.mode.value for e in events if isinstance(e, ModeChanged)]
    assert modes[:2] == ["ARMED", "FLYING"] and modes[-1] == "KILL"
    assert [c.command for c in link.commands if c.command != "none"][0] == "arm"
    assert link.closed and not link.armed
    assert isinstance(events[0], PeerSeen) and isinstance(events[-1], FlightEnded)
    # the JSON names the new kind with the same counters as any link
    assert result["link"]["kind"] == "double" and result["end_reason"] == "script done"
    assert result["link"]["sent"] == len(link.commands) == link.states
    # the recorder wrote one ATTITUDE per answered state, readable by our parser
    attitudes = [m for _, m in read_tlog(log) if m.get_type() == "ATTITUDE"]
    assert len(attitudes) == link.states
    # the screen's view and status work on it too
    snap = view.snapshot(take_status(flight.session, flight.session.now_us))
    assert snap.health.kind == "double" and snap.mode.value == "KILL"
    assert any(line.text == "link up: the double answers" for line in snap.events)
