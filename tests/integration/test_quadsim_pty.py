"""``quadsim --vehicle arduino`` as a real process, driven over a pty or TCP with pyserial.

Real time by nature, so every wait has a generous timeout; each test takes a second or two.
"""

from __future__ import annotations

import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from protocol.pwm import PwmCommand, encode_pwm
from protocol.serial_frame import (
    DROP_CAUSES,
    FRAME_HEARTBEAT,
    FRAME_PWM,
    FRAME_STATE,
    FRAME_TELEMETRY,
    SerialFramer,
)
from protocol.serial_messages import Heartbeat, LinkTelemetry, decode_message

REPO = Path(__file__).resolve().parents[2]
TIMEOUT_S = 15.0


def quadsim_command() -> list[str]:
    script = Path(sys.executable).with_name("quadsim")
    return [str(script)] if script.exists() else [sys.executable, "-m", "firmware_sim.cli"]


def start(*args: str) -> tuple[subprocess.Popen, str]:
    # the true state as the drone's report: these tests are about the process and its
    # transports, and the estimator's sensors would make a loaded CI core fall behind
    # (the TUI's real-child test flies the default estimator)
    proc = subprocess.Popen([*quadsim_command(), "--vehicle", "arduino", "--estimator", "truth",
                             *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    ready, _, _ = select.select([proc.stdout], [], [], TIMEOUT_S)
    if not ready:
        proc.kill()
        pytest.fail("quadsim printed no endpoint")
    return proc, proc.stdout.readline().strip()


def session_members(sid: int) -> list[int]:
    """Processes still alive in the session quadsim led."""
    members = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid:          # stat field 6: session id
                members.append(int(entry.name))
    return members


def finish(proc: subprocess.Popen) -> tuple[int, str]:
    try:
        _, err = proc.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("quadsim did not exit")
    assert session_members(proc.pid) == []      # no child left behind
    return proc.returncode, err


def drops(framer: SerialFramer) -> int:
    return sum(framer.stats[cause] for cause in DROP_CAUSES)


def exchange(port, until, deadline_s: float = 8.0):
    """Read frames, answer each 'S' with an arming 'P'; stop when ``until(seen)`` holds.

    ``seen["drops_before_first"]`` holds the frames dropped before the first good one: a port
    opened while the MCU streams may catch the end of a frame (opening flushes the input
    queue, as pyserial does, and the kernel may be moving a frame into it at that moment)."""
    framer = SerialFramer()
    seen: dict = {FRAME_STATE: [], FRAME_HEARTBEAT: [], FRAME_TELEMETRY: []}
    t_end = time.monotonic() + deadline_s
    while time.monotonic() < t_end and not until(seen):
        data = port.read(max(1, port.in_waiting))
        # a frame at a time, so the drop counts tell before from after the first good one
        for piece in re.findall(rb"[^\x00]*\x00|[^\x00]+$", data):
            framer.feed(piece)
            frame = framer.next_frame()
            if frame is None:
                continue
            seen.setdefault("drops_before_first", drops(framer))
            if frame.type in seen:
                seen[frame.type].append(decode_message(frame))
            if frame.type == FRAME_STATE:
                cmd = PwmCommand(seen[FRAME_STATE][-1].seq, (1000,) * 4, "arm")
                port.write(framer.encode(FRAME_PWM, encode_pwm(cmd)))
    return seen, framer


def test_pty_carries_state_heartbeat_telemetry_and_arming_then_sigterm_ends_it():
    proc, path = start("--pty")
    try:
        assert path.startswith("/dev/")
        with serial.Serial(path, 115200, timeout=0.05) as port:
            seen, framer = exchange(port, lambda s: len(s[FRAME_TELEMETRY]) >= 2 and any(
                st.armed for st in s[FRAME_STATE]))
            proc.send_signal(signal.SIGTERM)
            rc, err = finish(proc)                 # while the peer still holds the pty
    except BaseException:
        proc.kill()
        raise
    states = seen[FRAME_STATE]
    assert states and not states[0].armed and states[-1].armed
    assert any(st.armed for st in states)
    assert Heartbeat("ground_mcu", 1, "binary") in seen[FRAME_HEARTBEAT]
    assert isinstance(seen[FRAME_TELEMETRY][-1], LinkTelemetry)
    # at most the frame the port opened into; none once the stream was caught
    assert seen["drops_before_first"] <= 1
    assert drops(framer) == seen["drops_before_first"]
    assert rc == 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadsim: stopped (signal SIGTERM)")
    assert "max late" in lines[0] and "late histogram ms <=1:" in lines[0]


def test_closing_the_pty_peer_ends_the_run_cleanly():
    proc, path = start("--pty")
    with serial.Serial(path, 115200, timeout=0.05) as port:
        exchange(port, lambda s: len(s[FRAME_STATE]) >= 5)
    rc, err = finish(proc)
    assert rc == 0 and "peer closed" in err and err.count("\n") == 1


def test_tcp_bridge_for_a_socket_url_and_sigint():
    proc, url = start("--tcp", "0", "--format", "binary", "--seed", "3")
    try:
        assert url.startswith("socket://127.0.0.1:")
        port = serial.serial_for_url(url, timeout=0.05)
        try:
            seen, _ = exchange(port, lambda s: len(s[FRAME_STATE]) >= 20)
        finally:
            proc.send_signal(signal.SIGINT)
            port.close()
    except BaseException:
        proc.kill()
        raise
    rc, err = finish(proc)
    assert len(seen[FRAME_STATE]) >= 20 and rc == 0
    assert "stopped (signal SIGINT)" in err or "stopped (peer closed)" in err


@pytest.mark.parametrize("args, message", [
    (["--vehicle", "pixhawk", "--mavlink", "tcp:127.0.0.1:5760"], "not a UDP endpoint"),
    (["--data-rate", "5M"], "invalid choice"),
    (["--loss", "iid:p=2"], "--loss"),
    (["--lockstep"], "--lockstep needs --duration"),
])
def test_bad_arguments_are_one_line_and_exit_2(args, message):
    proc = subprocess.run([*quadsim_command(), *args], cwd=REPO, capture_output=True,
                          text=True, timeout=TIMEOUT_S)
    assert proc.returncode == 2
    assert message in proc.stderr and proc.stderr.count("\n") == 1
    assert "Traceback" not in proc.stderr and proc.stdout == ""


def test_serial_url_connects_out_and_a_closed_peer_ends_it():
    with socket.create_server(("127.0.0.1", 0)) as server:
        server.settimeout(TIMEOUT_S)
        url = f"socket://127.0.0.1:{server.getsockname()[1]}"
        proc, printed = start("--serial", url)
        try:
            conn, _ = server.accept()
        except OSError:
            proc.kill()
            raise
        framer = SerialFramer()
        states = []
        conn.settimeout(TIMEOUT_S)
        t_end = time.monotonic() + 8.0
        while len(states) < 10 and time.monotonic() < t_end:
            framer.feed(conn.recv(4096))
            while (frame := framer.next_frame()) is not None:
                if frame.type == FRAME_STATE:
                    states.append(decode_message(frame))
        conn.close()
    rc, err = finish(proc)
    assert printed == url and len(states) >= 10
    assert rc == 0 and "peer closed" in err
