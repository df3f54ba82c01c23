"""The TUI against the real child process (``quadsim --pty``), in real time, driven by Pilot.

About ten seconds of wall time: take off, cut the link with the debug key (LINK LOST within
0.3 s, failsafe countdown, the drone's motors off), restore it (FAILSAFE: re-arm needed), quit;
then no child is left and the log reads back whole.
"""

from __future__ import annotations

import asyncio
import importlib.util
import os
import time

import pytest
from pymavlink import mavutil

from groundstation.cli.main import build_parser
from groundstation.teleop.modes import Mode
from groundstation.tui.app import GroundStationApp
from groundstation.tui.launch import start_flight
from groundstation.tui.panels import render_link

pytestmark = pytest.mark.skipif(importlib.util.find_spec("firmware_sim.cli") is None,
                                reason="the simulated vehicle is not installed")


def fly_args(log_path):
    args = build_parser().parse_args(["fly", "--log", str(log_path)])
    args.key_script = None
    return args


async def wait_for(predicate, timeout_s, pilot, step_s=0.02):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        await pilot.pause(step_s)


def timeline_time(session, mode):
    return next(t for t, m, _ in session.pilot.timeline if m is mode)


def test_tui_flies_the_child_cut_link_failsafe_rearm_and_quits_clean(tmp_path):
    flight = start_flight(fly_args(tmp_path / "f.tlog"))
    backend, session, child = flight.backend, flight.session, flight.child
    app = GroundStationApp(backend, vehicle_label=flight.label, refresh_hz=10)
    seen = {}

    async def main():
        async with app.run_test(size=(120, 36)) as pilot:
            await wait_for(lambda: session.link.peer_seen, 30, pilot)
            await pilot.press("t")
            await wait_for(lambda: session.pilot.mode is Mode.HOVER, 8, pilot)
            # HOVER starts when the reference has finished climbing; the vehicle follows
            await wait_for(lambda: abs(-session.autopilot.last_sample.z_m - 1.0) < 0.15, 4,
                           pilot)
            assert session.autopilot.last_sample.armed
            await pilot.press("f9")                                 # debug: cut the link
            cut_us = backend.now_us()

            def lost_and_counting():
                # look at every poll: on a loaded machine the next look may already be past
                # the drone's 0.5 s, when the countdown has run out
                if session.pilot.mode is not Mode.LINK_LOST:
                    return False
                snap = backend.snapshot()      # what the next redraw shows
                seen.setdefault("countdown_s", snap.health.failsafe_countdown_s)
                seen.setdefault("countdown_text", render_link(snap).plain)
                return True

            await wait_for(lost_and_counting, 2, pilot, step_s=0.005)
            seen["lost_after_s"] = (timeline_time(session, Mode.LINK_LOST) - cut_us) / 1e6
            await pilot.pause(0.15)
            seen["link_text"] = str(app.query_one("#link").content)
            await pilot.pause(0.6)                                  # past the drone's 0.5 s
            seen["off_text"] = str(app.query_one("#motors").content)
            await pilot.press("f9")                                 # restore
            await wait_for(lambda: session.pilot.mode is Mode.FAILSAFE, 2, pilot)
            sample = session.autopilot.last_sample
            seen["after"] = (sample.armed, sample.failsafe)
            await pilot.press("w")
            seen["refusal"] = str(app.query_one("#status").content)
            await pilot.press("escape")                             # settled: quits at once
            await wait_for(lambda: session.done, 2, pilot)
            await pilot.pause(0.2)

    backend.start()
    try:
        asyncio.run(main())
    finally:
        flight.close("test over")
    assert seen["lost_after_s"] <= 0.3
    assert 0.0 < seen["countdown_s"] < 0.3 and "failsafe in" in seen["countdown_text"]
    assert "LINK LOST" in seen["link_text"]
    assert "motors OFF" in seen["off_text"]
    assert seen["after"] == (False, True)                           # the drone cut its motors
    assert "press T to re-arm" in seen["refusal"]
    assert session.end_reason == "quit" and app.return_value == "quit"
    # no child left, and it saw the failsafe too
    assert not child.alive and child.returncode == 0
    with pytest.raises(ProcessLookupError):
        os.kill(child.proc.pid, 0)
    assert "failsafe_events 1" in child.summary()
    # the log is whole: pymavlink reads it to the end; the last record is the end of flight
    conn = mavutil.mavlink_connection(str(flight.log_path))
    texts = []
    while (msg := conn.recv_match(type="STATUSTEXT")) is not None:
        texts.append(msg.text)
    assert "LINK LOST: no state from the drone" in texts
    assert "debug: link CUT at the laptop (no bytes either way" in texts  # 50 chars
    assert texts[-1] == "end: quit, FAILSAFE"
