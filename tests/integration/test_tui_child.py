"""The TUI against the real processes, in real time, driven by Pilot.

Three processes, as ``quadgs fly`` runs them: this one draws (the app), the flight core flies
(``python -m groundstation.tui.core``) and the vehicle is a ``quadsim --pty`` child of the core.
About ten seconds of wall time: take off, cut the link with the debug key (LINK LOST within
0.3 s, failsafe countdown, the drone's motors off), restore it (FAILSAFE: re-arm needed), quit;
then neither the core nor quadsim is left and the log reads back whole.  Everything is read
through the backend's snapshots, as the screen reads it.
"""

from __future__ import annotations

import asyncio
import importlib.util
import os
import time
from pathlib import Path

import pytest

from groundstation.cli.fly import tui_spec
from groundstation.cli.main import build_parser
from groundstation.telemetry.tlog import read_tlog
from groundstation.teleop.modes import Mode
from groundstation.tui.app import GroundStationApp
from groundstation.tui.launch import start_backend
from groundstation.tui.panels import render_link

pytestmark = pytest.mark.skipif(importlib.util.find_spec("firmware_sim.cli") is None,
                                reason="the simulated vehicle is not installed")

CUT_TEXT = "debug: link CUT at the laptop (no bytes either way)"


def fly_spec(log_path: Path):
    args = build_parser().parse_args(["fly", "--log", str(log_path)])
    args.key_script = None
    return tui_spec(args)


def children_of(pid: int) -> set[int]:
    out = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out |= {int(p) for p in (task / "children").read_text().split()}
        except OSError:
            pass
    return out


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


async def wait_for(predicate, timeout_s, pilot, what, step_s=0.02):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"no {what} within {timeout_s} s"
        await pilot.pause(step_s)


def line_after(snap, after, kind, prefix):
    """The first log line of ``kind`` starting with ``prefix`` after line ``after`` (an index;
    0: from the start), or None."""
    return next((e for e in snap.events
                 if e.index > after and e.kind == kind and e.text.startswith(prefix)), None)


def test_tui_flies_the_child_cut_link_failsafe_rearm_and_quits_clean(tmp_path):
    tlog = tmp_path / "f.tlog"
    backend = start_backend(fly_spec(tlog))
    seen = {}
    try:
        core_pid = backend.proc.pid
        (sim_pid,) = children_of(core_pid)                    # the quadsim child of the core
        app = GroundStationApp(backend, vehicle_label=backend.label, refresh_hz=10)
        observe = backend.view.observe

        def observe_each(status):
            # every status the core sent, not only the newest when this process gets to read:
            # on a loaded machine several arrive at once, and the newest may already be past
            # the drone's 0.5 s, when the countdown has run out
            observe(status)
            snap = backend.view.snapshot(status)               # what a redraw of it shows
            if snap.link_cut and snap.mode is Mode.LINK_LOST and "countdown_s" not in seen:
                seen["countdown_s"] = snap.health.failsafe_countdown_s
                seen["countdown_text"] = render_link(snap).plain

        backend.view.observe = observe_each

        async def main():
            async with app.run_test(size=(120, 36)) as pilot:
                await wait_for(lambda: backend.snapshot().health.peer_seen, 30, pilot,
                               "link up")
                await pilot.press("t")
                await wait_for(lambda: backend.snapshot().mode is Mode.HOVER, 8, pilot,
                               "HOVER")
                # HOVER starts when the reference has finished climbing; the vehicle follows
                await wait_for(lambda: abs(-backend.snapshot().sample.z_m - 1.0) < 0.15, 4,
                               pilot, "1 m")
                assert backend.snapshot().sample.armed
                await pilot.press("f9")                             # debug: cut the link
                await wait_for(lambda: "countdown_s" in seen, 2, pilot, "LINK LOST")
                snap = backend.snapshot()
                cut = line_after(snap, 0, "debug", CUT_TEXT)
                # the LINK LOST of this cut: the first after it, not any earlier one
                seen["lost_after_s"] = line_after(snap, cut.index, "mode", "LINK_LOST").t_s \
                    - cut.t_s
                seen["link_lost_line"] = line_after(snap, cut.index, "link", "LINK LOST")
                await pilot.pause(0.15)
                seen["link_text"] = str(app.query_one("#link").content)
                await pilot.pause(0.6)                              # past the drone's 0.5 s
                seen["off_text"] = str(app.query_one("#motors").content)
                await pilot.press("f9")                             # restore
                await wait_for(lambda: backend.snapshot().mode is Mode.FAILSAFE, 2, pilot,
                               "FAILSAFE")
                sample = backend.snapshot().sample
                seen["after"] = (sample.armed, sample.failsafe)
                before = backend.snapshot().events[-1].index
                await pilot.press("w")
                # the answer comes back with the core's next update
                await wait_for(lambda: line_after(backend.snapshot(), before, "refused", "w:"),
                               2, pilot, "refusal of W")
                await pilot.pause(0.05)
                seen["refusal"] = str(app.query_one("#status").content)
                await pilot.press("escape")                         # settled: quits at once
                await wait_for(lambda: backend.done, 2, pilot, "end")
                await pilot.pause(0.2)

        asyncio.run(main())
    finally:
        backend.close("test over")
    assert seen["lost_after_s"] <= 0.3
    assert seen["link_lost_line"] is not None
    assert 0.0 < seen["countdown_s"] < 0.3 and "failsafe in" in seen["countdown_text"]
    assert "LINK LOST" in seen["link_text"]
    assert "motors OFF" in seen["off_text"]
    assert seen["after"] == (False, True)                           # the drone cut its motors
    assert "press T to re-arm" in seen["refusal"]
    result = backend.result
    assert backend.error is None and result["end_reason"] == "quit"
    assert app.return_value == "quit"
    # no process left: the core exited cleanly and reaped quadsim, which saw the failsafe too
    assert backend.proc.returncode == 0 and gone(core_pid) and gone(sim_pid)
    assert "failsafe_events 1" in result["vehicle_summary"]
    # the log is whole: it reads to its last record, which is the end of the flight
    records = read_tlog(tlog)
    assert sum(len(m.get_msgbuf()) + 8 for _, m in records) == tlog.stat().st_size
    texts = [m.text for _, m in records if m.get_type() == "STATUSTEXT"]
    assert "LINK LOST: no state from the drone" in texts
    assert CUT_TEXT[:50] in texts                                    # STATUSTEXT: 50 chars
    last = records[-1][1]
    assert last.get_type() == "STATUSTEXT" and last.text == "end: quit, FAILSAFE"
