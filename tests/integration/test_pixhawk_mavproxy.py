"""MAVProxy, headless, against a real-time ``quadsim --vehicle pixhawk`` over UDP: it fetches
the parameters, sets one, changes mode, arms, points the gimbal and gets every ACK.

Each step waits for the line MAVProxy prints for it (bounded); the processes are always killed.
"""

from __future__ import annotations

import subprocess

import pytest

from .pixhawk_procs import LineReader, free_udp_port, kill_group, start_quadsim, stop, tool

pytest.importorskip("MAVProxy")
STEP_S = 25.0                       # generous: a loaded 2-core machine starts MAVProxy slowly


def test_mavproxy_fetches_parameters_arms_changes_mode_and_gets_acks(tmp_path):
    port = free_udp_port()
    vehicle = start_quadsim("--mavlink", f"udpout:127.0.0.1:{port}", "--duration", "120")
    proxy = subprocess.Popen(
        [*tool("mavproxy.py"), f"--master=udpin:127.0.0.1:{port}",
         f"--state-basedir={tmp_path}", "--nowait"],
        cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, start_new_session=True)
    out = LineReader(proxy.stdout)

    def say(line: str) -> None:
        proxy.stdin.write(line + "\n")
        proxy.stdin.flush()

    try:
        pos = out.wait_for("Detected vehicle 1:1", STEP_S)
        say("set param_ftp 0")
        say("param fetch")
        pos = out.wait_for("Received 43 parameters", STEP_S, after=pos)
        say("param set FS_GCS_TIMEOUT 7")
        for _ in range(round(STEP_S / 0.5)):       # until the vehicle's PARAM_VALUE is in
            say("param show FS_GCS_TIMEOUT")
            try:
                pos = out.wait_for("FS_GCS_TIMEOUT   7.0", 0.5, after=pos)
                break
            except AssertionError:
                continue
        else:
            raise AssertionError("FS_GCS_TIMEOUT never became 7")
        say("mode LOITER")
        pos = out.wait_for("Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", STEP_S, after=pos)
        pos = out.wait_for("Mode LOITER", STEP_S, after=pos)
        say("arm throttle")
        pos = out.wait_for("Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", STEP_S, after=pos)
        pos = out.wait_for("ARMED", STEP_S, after=pos)
        say("long DO_GIMBAL_MANAGER_PITCHYAW -20 30 nan nan 0 0 154")
        pos = out.wait_for("DO_GIMBAL_MANAGER_PITCHYAW: ACCEPTED", STEP_S, after=pos)
        say("long 31999 0 0 0 0 0 0 0")                     # nobody knows this one
        pos = out.wait_for("command : 31999, result : 3", STEP_S, after=pos)
        say("disarm")
        out.wait_for("DISARMED", STEP_S, after=pos)
    finally:
        kill_group(proxy)
        _, err = stop(vehicle)
    summary = err.strip().splitlines()[-1]
    assert "stopped (signal SIGINT)" in summary and "mode LOITER" in summary
    assert "armed False" in summary and "rejected 0" in summary
    assert (tmp_path / "mav.parm").read_text().count("\n") == 43
