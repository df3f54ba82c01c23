"""MAVSDK-Python 4.x (its own native library, no server download) as the ground station of a
real-time ``quadsim --vehicle pixhawk``: telemetry, arming, and the Gimbal plugin discovering,
taking control of and pointing our gimbal (MAVLink gimbal protocol v2)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from .pixhawk_procs import REPO, free_udp_port, start_quadsim, stop

pytest.importorskip("mavsdk")
PEER = Path(__file__).with_name("mavsdk_peer.py")
TIMEOUT_S = 60.0


def test_mavsdk_reads_telemetry_arms_and_drives_the_gimbal():
    port = free_udp_port()
    vehicle = start_quadsim("--mavlink", f"udpout:127.0.0.1:{port}", "--duration", "120")
    try:
        peer = subprocess.run([sys.executable, str(PEER), str(port), "15"], cwd=REPO,
                              capture_output=True, text=True, timeout=TIMEOUT_S,
                              start_new_session=True)
    finally:
        _, err = stop(vehicle)
    result = json.loads(peer.stdout.strip().splitlines()[-1])
    assert "error" not in result, result
    assert result["steps"] == ["autopilot", "telemetry", "armed", "control", "pointed",
                               "attitude", "disarmed"]
    lat, lon, rel_alt = result["position"]
    assert lat == pytest.approx(55.8712, abs=1e-5) and lon == pytest.approx(12.864, abs=1e-5)
    assert result["armed"] is True
    assert result["gimbals"][0]["vendor"] == "FeiYu Tech"
    assert result["gimbals"][0]["manager_component"] == 1
    assert result["control"][0] == 1                        # MAVSDK is the primary controller
    roll, pitch, yaw = result["gimbal_deg"]
    assert pitch == pytest.approx(-30.0, abs=1.0) and yaw == pytest.approx(40.0, abs=1.0)
    summary = err.strip().splitlines()[-1]
    assert "rejected 0" in summary and "bad crc 0" in summary


