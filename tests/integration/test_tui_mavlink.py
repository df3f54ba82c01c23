"""The TUI flies the Pixhawk-class vehicle over MAVLink on UDP, in real time, driven by Pilot:
take off, fly forward (W), aim the camera (arrows), land, quit; no process left behind."""

from __future__ import annotations

import asyncio
import importlib.util

import pytest

from groundstation.cli.fly import tui_spec
from groundstation.cli.main import build_parser
from groundstation.teleop.modes import Mode
from groundstation.tui.app import GroundStationApp
from groundstation.tui.launch import start_backend
from tests.integration.test_tui_child import children_of, gone, wait_for

pytestmark = pytest.mark.skipif(importlib.util.find_spec("firmware_sim.cli") is None,
                                reason="the simulated vehicle is not installed")


def test_the_tui_flies_the_pixhawk_child_over_mavlink_and_quits_clean(tmp_path):
    args = build_parser().parse_args(["fly", "--link", "pixhawk", "--estimator", "truth",
                                      "--log", str(tmp_path / "f.tlog")])
    args.key_script = None
    backend = start_backend(tui_spec(args))
    seen = {}
    try:
        core_pid = backend.proc.pid
        (sim_pid,) = children_of(core_pid)
        app = GroundStationApp(backend, vehicle_label=backend.label, refresh_hz=10)

        async def main():
            async with app.run_test(size=(120, 36)) as pilot:
                snap = backend.snapshot
                await wait_for(lambda: snap().health.peer_seen, 30, pilot, "vehicle")
                await pilot.press("t")
                await wait_for(lambda: snap().mode is Mode.HOVER, 15, pilot, "hover")
                seen["alt_m"] = -snap().sample.z_m
                await pilot.press("w", "w", "down", "down", "right")
                await pilot.pause(3.0)
                moving = snap()
                seen["u_m_s"] = moving.sample.u_m_s
                seen["u_ref_m_s"] = moving.reference.u_target_m_s
                seen["gimbal"] = (moving.health.gimbal_pitch_deg, moving.health.gimbal_yaw_deg)
                seen["link_text"] = str(app.query_one("#link").content)
                await pilot.press("h")
                await pilot.pause(2.0)
                await pilot.press("l")
                await wait_for(lambda: snap().mode is Mode.LANDED, 20, pilot, "landed")
                await pilot.press("escape")
                await wait_for(lambda: snap().done, 10, pilot, "the end")
                await pilot.pause(0.2)

        asyncio.run(main())
    finally:
        backend.close("test over")
    assert 0.8 < seen["alt_m"] < 1.3
    # W twice: 0.5 m/s asked; the vehicle's own velocity loop overshoots on the way there
    assert seen["u_ref_m_s"] == 0.5 and 0.3 < seen["u_m_s"] < 1.0
    assert seen["gimbal"][0] == pytest.approx(-10.0, abs=1.5)      # the real gimbal moved
    assert seen["gimbal"][1] == pytest.approx(10.0, abs=1.5)
    assert "GUIDED" in seen["link_text"] and "hb age" in seen["link_text"]
    result = backend.result
    assert result["end_reason"] == "quit" and result["final_mode"] == "LANDED"
    assert result["link"]["kind"] == "mavlink" and result["link"]["link_lost_events"] == 0
    assert result["loop"]["late_cycles"] < 20                      # states come at 50 Hz
    assert backend.proc.returncode == 0 and gone(core_pid) and gone(sim_pid)
    assert (tmp_path / "f.mavlink.tlog").stat().st_size > 10_000
