"""Quitting the TUI as a person would, in a real terminal (a pty): Esc, Ctrl+C, a closed terminal.

``quadgs fly`` runs as the session leader of a pseudo-terminal, exactly as in a terminal
window; keys are bytes written to the terminal, and closing it sends SIGHUP.  quadgs draws; its
child, the flight core, flies; the core's child is quadsim.  Each way out must leave neither the
core nor quadsim behind, and a complete log.  Real time: about ten seconds each.
"""

from __future__ import annotations

import fcntl
import importlib.util
import os
import pty
import signal
import struct
import subprocess
import sys
import termios
import threading
import time
from pathlib import Path

import pytest

from groundstation.telemetry.tlog import read_tlog

REPO = Path(__file__).resolve().parents[2]
QUADGS = Path(sys.executable).parent / "quadgs"

pytestmark = pytest.mark.skipif(
    not QUADGS.exists() or importlib.util.find_spec("firmware_sim.cli") is None,
    reason="quadgs / the simulated vehicle not installed")


def python_stacks(pid: int) -> str:
    """What a process and its children are doing (py-spy's dump), for a failure's message."""
    py_spy = Path(sys.executable).parent / "py-spy"
    if not py_spy.exists():
        return "(py-spy not installed)"
    try:
        return subprocess.run([str(py_spy), "dump", "--subprocesses", "--pid", str(pid)],
                              capture_output=True, text=True, timeout=20).stdout
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"(py-spy dump failed: {exc})"


class Terminal:
    """``quadgs fly`` in a 120x36 pty; the screen's bytes are drained by a thread."""

    def __init__(self, argv):
        self.pid, self.fd = pty.fork()
        if self.pid == 0:  # the child: becomes quadgs, the pty its controlling terminal
            os.chdir(REPO)
            os.execv(argv[0], argv)
        fcntl.ioctl(self.fd, termios.TIOCSWINSZ, struct.pack("HHHH", 36, 120, 0, 0))
        self.output = bytearray()
        self.closed = False
        self._reader = threading.Thread(target=self._drain, daemon=True)
        self._reader.start()

    def _drain(self):
        while True:
            try:
                data = os.read(self.fd, 65536)
            except OSError:
                return
            if not data:
                return
            self.output += data

    def send(self, data: bytes):
        os.write(self.fd, data)

    def hang_up(self):
        self.closed = True
        os.close(self.fd)

    def wait(self, timeout_s: float) -> int:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                return os.waitstatus_to_exitcode(status)
            time.sleep(0.05)
        stacks = python_stacks(self.pid)
        os.kill(self.pid, signal.SIGKILL)
        os.waitpid(self.pid, 0)
        raise AssertionError(f"quadgs did not exit within {timeout_s} s; where it was:\n{stacks}")

    def close(self):
        if not self.closed:
            self.hang_up()


def children_of(pid: int) -> set[int]:
    out = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out |= {int(p) for p in (task / "children").read_text().split()}
        except OSError:
            pass
    return out


def texts(tlog: Path) -> list[str]:
    if not tlog.exists():
        return []
    return [m.text for _, m in read_tlog(tlog) if m.get_type() == "STATUSTEXT"]


def wait_until(predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"no {what} within {timeout_s} s"
        time.sleep(0.05)


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.parametrize("how", ["esc", "ctrl_c", "hangup"])
def test_quitting_leaves_no_process_and_a_complete_log(tmp_path, how):
    tlog = tmp_path / "f.tlog"
    term = Terminal([str(QUADGS), "fly", "--log", str(tlog)])
    try:
        wait_until(lambda: children_of(term.pid), 60, "flight core")
        (core_pid,) = children_of(term.pid)
        wait_until(lambda: children_of(core_pid), 60, "quadsim child of the core")
        (sim_pid,) = children_of(core_pid)
        # (generous: a cold numba cache compiles the plant first)
        wait_until(lambda: tlog.exists() and tlog.stat().st_size > 2000, 60, "telemetry")
        term.send(b"t")
        wait_until(lambda: "mode HOVER (takeoff_done)" in texts(tlog), 15, "hover")
        if how == "esc":
            term.send(b"\x1b")
            code = term.wait(20)                  # lands first, then quits
        elif how == "ctrl_c":
            term.send(b"\x03")
            code = term.wait(5)
        else:
            term.hang_up()                        # the terminal window closed: SIGHUP
            code = term.wait(5)
    finally:
        term.close()
    assert code == 0
    assert not alive(core_pid), "the flight core outlived quadgs"
    assert not alive(sim_pid), "the quadsim child outlived quadgs"
    log = texts(tlog)                             # whole records to the last one
    assert log[-1] == {"esc": "end: quit, LANDED", "ctrl_c": "end: Ctrl+C, KILL",
                       "hangup": "end: signal SIGHUP, KILL"}[how]
    if how == "esc":
        assert log.index("mode LANDING (esc)") < log.index("mode LANDED (landed)")
    else:
        assert "mode KILL (k)" in log             # cut safely: the motors were killed
    data = tlog.read_bytes()
    assert sum(len(m.get_msgbuf()) + 8 for _, m in read_tlog(tlog)) == len(data)
    summary = (tmp_path / "f.quadsim.log").read_text()
    assert "armed False" in summary
    assert (tmp_path / "f.core.log").read_text() == ""     # the core ended without a traceback
