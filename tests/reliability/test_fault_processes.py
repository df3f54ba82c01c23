"""The fault cells that need real processes, kept short: ``quadsim`` killed in mid-flight and
started again (the ground station ends with one line; a new flight on the restarted drone
takes off, its signed commands going on above the old counter), and a silent MAVLink peer."""

from __future__ import annotations

import json
import os
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from .rig import write_key

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
TIMEOUT_S = 60.0


def start_quadsim(key: Path) -> tuple[subprocess.Popen, str]:
    sim = subprocess.Popen([str(BIN / "quadsim"), "--vehicle", "arduino", "--pty",
                            "--estimator", "truth", "--duration", "40", "--pwm-key", str(key)],
                           cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           start_new_session=True)
    ready, _, _ = select.select([sim.stdout], [], [], TIMEOUT_S)
    assert ready, "quadsim printed no pty path"
    return sim, sim.stdout.readline().strip()


def quadgs(*args: str) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / "quadgs"), "fly", "--headless", *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_quadsim_killed_mid_flight_then_restarted(tmp_path):
    key = write_key(tmp_path / "pwm.key")
    sim, pty = start_quadsim(key)
    try:
        gs = quadgs("--serial", pty, "--pwm-key", str(key), "--keys", "t,wait:30",
                    "--json", "-")
        time.sleep(3.0)                       # taken off and climbing
        os.killpg(sim.pid, signal.SIGKILL)
        killed_at = time.monotonic()
        out, err = gs.communicate(timeout=TIMEOUT_S)
        ended_after_s = time.monotonic() - killed_at
    finally:
        sim.kill()
        sim.wait()
    # a clear error, at once: one line, exit status 2, the result still written
    assert gs.returncode == 2 and err.count("\n") == 1 and "Traceback" not in err
    first = json.loads(out)
    assert first["link"]["pwm_auth"] is True and first["link"]["sent"] > 0  # it was flying
    assert ended_after_s < 5.0
    counter_after_first = int((tmp_path / "pwm.key.counter").read_text())
    # the killed drone's EEPROM: a counter it accepted, below the ground station's reserve
    accepted_after_first = int((tmp_path / "pwm.key.accepted").read_text().split()[1])
    assert 0 < accepted_after_first <= counter_after_first
    sim, pty = start_quadsim(key)
    try:
        gs = quadgs("--serial", pty, "--pwm-key", str(key), "--keys", "t,wait:1,h,l",
                    "--key-interval", "0.5", "--duration", "25", "--json", "-")
        out, err = gs.communicate(timeout=TIMEOUT_S)
    finally:
        sim.terminate()
        _, summary = sim.communicate(timeout=TIMEOUT_S)
    assert gs.returncode == 0, err
    second = json.loads(out)
    assert second["max_alt_m"] > 0.8 and second["final_mode"] == "LANDED"
    assert int((tmp_path / "pwm.key.counter").read_text()) > counter_after_first
    # the rebooted drone started above its remembered counter, and the restarted ground
    # station's counters were above that: none of its commands was taken for a replay
    assert "replay" not in summary.split("pwm_rejected", 1)[1].split(";", 1)[0]
    assert int((tmp_path / "pwm.key.accepted").read_text().split()[1]) > counter_after_first
    print(f"\nquadsim killed: quadgs ended in {ended_after_s:.2f} s: {first['end_reason']}, "
          f"{first['error']!r}, stderr {err!r}; "
          f"restarted drone flown to {second['max_alt_m']:.2f} m; {summary.strip()}")


def test_a_silent_mavlink_peer_is_a_one_line_error_after_the_peer_timeout():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.monotonic()
    gs = quadgs("--mavlink", f"udpin:127.0.0.1:{port}", "--keys", "t", "--peer-timeout", "1",
                "--json", "-")
    out, err = gs.communicate(timeout=TIMEOUT_S)
    took_s = time.monotonic() - start
    assert gs.returncode == 2 and err.count("\n") == 1 and "Traceback" not in err
    result = json.loads(out)
    assert result["link"]["sent"] == 0 or result["final_mode"] == "DISARMED"
    assert took_s < 15.0
    print(f"\nsilent MAVLink peer: exit 2 after {took_s:.1f} s: {err.strip()}")


def test_the_tuis_quadsim_child_gets_the_key_and_flies_on_signed_commands(tmp_path):
    """The TUI flies its embedded drone as a quadsim child on a pty (``pty:``); with
    ``--pwm-key`` the child is given the same key file."""
    from groundstation.flight import FlightSpec, build_flight
    from groundstation.links.registry import SimVehicle
    from groundstation.teleop.script import parse_key_script

    key = write_key(tmp_path / "pwm.key")
    flight = build_flight(FlightSpec(url="pty:", sim=SimVehicle(estimator="truth"),
                                     script=parse_key_script("t,wait:1,l", 0.5),
                                     duration_s=25.0, pwm_key=key,
                                     log_path=tmp_path / "f.tlog"))
    try:
        flight.run(limit_s=26.0)
    finally:
        flight.close("end")
    result = flight.result()
    assert result["error"] is None and result["max_alt_m"] > 0.8
    assert result["link"]["pwm_auth"] is True
    assert "--pwm-key" in flight.opened.vehicle_process.proc.args
    assert "pwm_valid" in result["vehicle_summary"]
