"""Two real processes: ``quadsim --vehicle arduino --pty`` and ``quadgs fly --headless`` on it.

Real time by nature (about ten seconds): take-off, hover, land over a pty, link statistics in the
JSON.  Skipped when the simulated vehicle's command line is not installed.
"""

from __future__ import annotations

import importlib.util
import json
import select
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
TIMEOUT_S = 60.0

pytestmark = pytest.mark.skipif(
    not (BIN / "quadsim").exists() or not (BIN / "quadgs").exists()
    or importlib.util.find_spec("firmware_sim.cli") is None,
    reason="quadsim / quadgs not installed")


def test_takeoff_hover_land_over_a_pty_between_two_processes():
    sim = subprocess.Popen([str(BIN / "quadsim"), "--vehicle", "arduino", "--pty",
                            "--duration", "50"], cwd=REPO, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        ready, _, _ = select.select([sim.stdout], [], [], TIMEOUT_S)
        assert ready, "quadsim printed no pty path"
        pty_path = sim.stdout.readline().strip()
        fly = subprocess.run([str(BIN / "quadgs"), "fly", "--headless", "--serial", pty_path,
                              "--keys", "t,wait:1,h,l", "--key-interval", "0.5",
                              "--duration", "30", "--json", "-"],
                             cwd=REPO, capture_output=True, text=True, timeout=TIMEOUT_S)
    finally:
        sim.terminate()
        sim.communicate(timeout=TIMEOUT_S)
    assert fly.returncode == 0, fly.stderr
    result = json.loads(fly.stdout)
    assert result["final_mode"] == "LANDED" and result["end_reason"] == "script done"
    modes = [e["mode"] for e in result["timeline"]]
    assert modes[0] == "ARMED" and modes[-2:] == ["LANDING", "LANDED"] and "HOVER" in modes
    assert 0.8 < result["max_alt_m"] < 1.3
    link = result["link"]
    assert link["states_received"] > 300 and link["sent"] == link["states_received"]
    assert link["crc_errors"] == 0 and link["failsafe_events"] == 0
    assert link["acked"] is not None and link["rtt_ms"] is not None
