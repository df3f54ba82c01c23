"""The first flight after an install: a fresh quadsim building its plant kernels in an empty cache.

The compile belongs to start-up, however long it takes; the flight after it must be as clean as
any other.  Through the TUI (the real core and quadsim processes, driven by Pilot): take off,
hover for five seconds, stop; no LINK LOST at any moment, and quadsim ran every paced event
within 20 ms of its time.  Real time: about fifteen seconds.
"""

from __future__ import annotations

import asyncio
import importlib.util
import re
import time
from pathlib import Path

import pytest

from groundstation.cli.fly import tui_spec
from groundstation.cli.main import build_parser
from groundstation.teleop.modes import Mode
from groundstation.tui.app import GroundStationApp
from groundstation.tui.launch import start_backend

pytestmark = pytest.mark.skipif(importlib.util.find_spec("firmware_sim.cli") is None,
                                reason="the simulated vehicle is not installed")

HOVER_S = 5.0
MAX_LATE_US = 20_000


def fly_spec(log_path: Path):
    args = build_parser().parse_args(["fly", "--log", str(log_path)])
    args.key_script = None
    return tui_spec(args)


def test_a_cold_numba_cache_stalls_start_up_not_the_flight(tmp_path, monkeypatch):
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))   # the core and quadsim inherit it
    backend = start_backend(fly_spec(tmp_path / "f.tlog"))   # (its generous start-up wait)
    modes = []
    try:
        app = GroundStationApp(backend, vehicle_label=backend.label, refresh_hz=10)

        async def watch(pilot, until, timeout_s, what):
            # every look at the flight is kept: a LINK LOST between two looks is still seen
            # in the events, and a LINK_LOST mode seen here fails at once
            deadline = time.monotonic() + timeout_s
            while True:
                snap = backend.snapshot()
                modes.append(snap.mode)
                if until(snap):
                    return snap
                assert time.monotonic() < deadline, f"no {what} within {timeout_s} s"
                await pilot.pause(0.02)

        async def main():
            async with app.run_test(size=(120, 36)) as pilot:
                await watch(pilot, lambda s: s.health.peer_seen, 30, "link up")
                await pilot.press("t")
                await watch(pilot, lambda s: s.mode is Mode.HOVER, 8, "HOVER")
                t_hover = time.monotonic()
                await watch(pilot, lambda s: time.monotonic() - t_hover >= HOVER_S,
                            HOVER_S + 1, "end of the hover")
                assert backend.snapshot().mode is Mode.HOVER
                await pilot.press("ctrl+c")
                await watch(pilot, lambda s: s.done, 5, "end")
                await pilot.pause(0.1)

        asyncio.run(main())
        events = backend.snapshot().events
    finally:
        backend.close("test over")
    # the premise: quadsim built its kernels into the empty cache
    assert any(cache.glob("plant_kernels_*")), "quadsim did not build into the fresh cache"
    result = backend.result
    assert backend.error is None and result["end_reason"] == "Ctrl+C"
    assert Mode.HOVER in modes and Mode.LINK_LOST not in modes
    assert not [e for e in events if "LINK LOST" in e.text or e.text.startswith("LINK_LOST")]
    assert "LINK_LOST" not in [m["mode"] for m in result["timeline"]]
    assert result["link"]["link_lost_events"] == 0
    summary = result["vehicle_summary"]
    late = re.search(r"max late (\d+) us", summary)
    assert late is not None, summary
    assert int(late.group(1)) <= MAX_LATE_US, summary
