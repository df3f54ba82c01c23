"""Helpers for the real-process Pixhawk tests: free UDP ports, quadsim, and bounded reads."""

from __future__ import annotations

import os
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def tool(name: str) -> list[str]:
    script = BIN / name
    return [str(script)] if script.exists() else [sys.executable, "-m", name]


def start_quadsim(*args: str) -> subprocess.Popen:
    """A real-time Pixhawk quadsim (true-state estimate: these tests are about the link)."""
    return subprocess.Popen([*tool("quadsim"), "--vehicle", "pixhawk", "--estimator", "truth",
                             *args], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def stop(proc: subprocess.Popen, timeout_s: float = 10.0) -> tuple[str, str]:
    """SIGINT, then SIGKILL if it lingers; its remaining stdout and stderr."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
    return out or "", err or ""


def kill_group(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait()


class LineReader:
    """Everything a child writes on one pipe, read without blocking, searched with a bound."""

    def __init__(self, stream):
        self.stream = stream
        os.set_blocking(stream.fileno(), False)
        self.text = ""

    def _pump(self, timeout_s: float) -> None:
        ready, _, _ = select.select([self.stream], [], [], timeout_s)
        if ready:
            chunk = self.stream.read()
            if chunk:
                self.text += chunk

    def wait_for(self, needle: str, timeout_s: float, *, after: int = 0) -> int:
        """The position just past ``needle`` (found after ``after``); AssertionError on time."""
        deadline = time.monotonic() + timeout_s
        while True:
            pos = self.text.find(needle, after)
            if pos >= 0:
                return pos + len(needle)
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no {needle!r} within {timeout_s} s; got:\n"
                                     f"{self.text[-2000:]}")
            self._pump(min(left, 0.2))
