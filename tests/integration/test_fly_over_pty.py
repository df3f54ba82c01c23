"""Two real processes: ``quadsim --vehicle arduino --pty`` and ``quadgs fly --headless`` on it.

Real time by nature (a few seconds each): take-off, hover, land over a pty, link statistics and
the loop's timing in the JSON; a peer speaking ascii followed, or refused when the format is
pinned.  Skipped when the simulated vehicle's command line is not installed.
"""

from __future__ import annotations

import contextlib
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


@contextlib.contextmanager
def quadsim_pty(*args: str):
    """A ``quadsim --pty`` process reporting the true state (these tests are about the
    transport; the estimate's metres of error belong to the estimator's tests); yields the pty
    path it printed."""
    sim = subprocess.Popen([str(BIN / "quadsim"), "--vehicle", "arduino", "--pty",
                            "--estimator", "truth", "--duration", "50", *args], cwd=REPO,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           start_new_session=True)
    try:
        ready, _, _ = select.select([sim.stdout], [], [], TIMEOUT_S)
        assert ready, "quadsim printed no pty path"
        yield sim.stdout.readline().strip()
    finally:
        sim.terminate()
        sim.communicate(timeout=TIMEOUT_S)


def fly(pty_path: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "quadgs"), "fly", "--headless", "--serial", pty_path,
                           *args], cwd=REPO, capture_output=True, text=True, timeout=TIMEOUT_S)


def test_takeoff_hover_land_over_a_pty_between_two_processes():
    with quadsim_pty() as pty_path:
        run = fly(pty_path, "--keys", "t,wait:1,h,l", "--key-interval", "0.5",
                  "--duration", "30", "--json", "-")
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert result["final_mode"] == "LANDED" and result["end_reason"] == "script done"
    modes = [e["mode"] for e in result["timeline"]]
    assert modes[0] == "ARMED" and modes[-2:] == ["LANDING", "LANDED"] and "HOVER" in modes
    assert 0.8 < result["max_alt_m"] < 1.3, (result["timeline"], result["keys"], result["loop"])
    link = result["link"]
    assert link["states_received"] > 300 and link["sent"] == link["states_received"]
    assert link["crc_errors"] == 0 and link["failsafe_events"] == 0
    assert link["acked"] is not None and link["rtt_ms"] is not None
    # the real-time loop's timing: the drone's 10 ms cycle, answered well within it
    loop = result["loop"]
    for key in ("interval_ms", "latency_ms"):
        stats = loop[key]
        assert 0 <= stats["p50"] <= stats["p99"] <= stats["max"]
    assert 8.0 < loop["interval_ms"]["p50"] < 12.0
    assert loop["latency_ms"]["p50"] < 5.0
    assert isinstance(loop["late_cycles"], int) and isinstance(loop["outages"], int)
    assert loop["answers"] == link["sent"]


def test_an_ascii_drone_is_followed_armed_and_landed():
    with quadsim_pty("--format", "ascii") as pty_path:
        # ascii carries no armed bit: the pilot waits its arming time before the take-off
        run = fly(pty_path, "--keys", "t,wait:3,l", "--key-interval", "0.5",
                  "--duration", "30", "--json", "-")
    assert run.returncode == 0, run.stderr
    assert "the ground MCU speaks ascii" in run.stderr and "following it" in run.stderr
    result = json.loads(run.stdout)
    assert result["final_mode"] == "LANDED" and result["end_reason"] == "script done"
    modes = [e["mode"] for e in result["timeline"]]
    assert modes[:3] == ["ARMED", "FLYING", "HOVER"] and modes[-1] == "LANDED"
    assert result["max_alt_m"] > 0.8 and result["link"]["format"] == "ascii"
    assert result["link"]["drops"]["bad_state"] == 0


def test_a_format_pinned_against_the_drones_is_refused_in_one_line_at_once():
    with quadsim_pty("--format", "ascii") as pty_path:
        run = fly(pty_path, "--format", "binary", "--keys", "t,wait:3,l", "--json", "-")
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in run.stderr
    assert "speaks ascii" in lines[0] and "asked for binary" in lines[0]
    result = json.loads(run.stdout)
    assert result["end_reason"] == "link refused" and result["link"]["sent"] == 0
    # at the ground MCU's first heartbeat (1 Hz), well within the 3 s peer timeout
    assert result["duration_s"] < 2.0
