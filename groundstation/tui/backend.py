"""The screen's handle on the flight core process (:mod:`groundstation.tui.core`).

:class:`CoreBackend` starts the core, hands it the :class:`~groundstation.flight.FlightSpec`,
and from then on only exchanges messages: key presses, the debug cut and "quit now" go out; the
core's statuses and events come in and feed a :class:`~groundstation.tui.snapshot.FlightView`,
from which :meth:`CoreBackend.snapshot` gives the panels their
:class:`~groundstation.tui.snapshot.FlightSnapshot`.  Nothing here can delay the control loop.

A backend, for the app, is anything with ``press(key)``, ``snapshot()``, ``quit_now(reason)``
and ``set_link_cut(bool)`` (a test's backend flies the embedded vehicle on the simulated clock
in the test's own process).  :meth:`CoreBackend.close` always ends the core: it asks it to stop
safely, waits for its result, then escalates to SIGTERM and SIGKILL and reaps it.
"""

from __future__ import annotations

import atexit
import os
import select
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from protocol.errors import ConfigError

from ..flight import FlightSpec
from .channel import Channel, ChannelClosed
from .messages import Finished, Press, QuitNow, SetCut, Started, Update
from .snapshot import FlightSnapshot, FlightView
from .status import FlightStatus

#: The core compiles nothing, but a cold start imports numpy, scipy and control and starts the
#: vehicle (quadsim compiles its plant on a cold numba cache).
START_TIMEOUT_S = 90.0
#: How long the core may take to stop safely (kill held 0.2 s, logs closed, vehicle reaped).
STOP_TIMEOUT_S = 8.0

_live: set[CoreBackend] = set()


class CoreBackend:
    """The flight core as a child process (see the module docstring).

    Parameters
    ----------
    spec : FlightSpec
    log_path : Path, optional
        Where the core's own stderr goes (``FLIGHT.core.log``): a crash's traceback.

    Attributes
    ----------
    label : str
        What is flown (after :meth:`start`).
    error : str or None
        Why the flight ended abnormally.
    result : dict or None
        The flight's result, once the core has finished.
    on_update : callable or None
        Called after messages with events arrived (the app redraws then).
    """

    def __init__(self, spec: FlightSpec, *, log_path: Path | None = None):
        self.spec = spec
        self.log_path = log_path
        self.view = FlightView()
        self.status: FlightStatus | None = None
        self.label = ""
        self.can_cut = False
        self.error: str | None = None
        self.result: dict | None = None
        self.finished = False
        self.on_update: Callable[[], None] | None = None
        self.proc: subprocess.Popen | None = None
        self._channel: Channel | None = None
        self._loop = None

    # ------------------------------------------------------------------ life

    def start(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Start the core and wait until it flies (its first status).

        Raises
        ------
        ConfigError
            The flight could not be built (its one-line reason) or the core did not start.
        """
        ours, theirs = socket.socketpair()
        err = open(self.log_path, "w", encoding="utf-8") if self.log_path else subprocess.DEVNULL
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "groundstation.tui.core", str(theirs.fileno())],
                pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
        except OSError as exc:
            raise ConfigError(f"cannot start the flight core: {exc.strerror or exc}") from None
        finally:
            theirs.close()
            if err is not subprocess.DEVNULL:
                err.close()
        _live.add(self)
        self._channel = Channel(ours)
        self._channel.send(self.spec)
        deadline = time.monotonic() + timeout_s
        while self.status is None and not self.finished:
            left = deadline - time.monotonic()
            if left <= 0:
                self.close()
                raise ConfigError(f"the flight core did not start within {timeout_s:g} s")
            select.select([self._channel], [], [], min(left, 0.5))
            self.pump()
        if self.finished and self.status is None:
            self.close()
            raise ConfigError(self.error or "the flight core stopped before it flew")

    def attach(self, loop, on_update: Callable[[], None]) -> None:
        """Read the core's messages on ``loop`` (an asyncio loop); ``on_update`` redraws."""
        self.on_update = on_update
        self._loop = loop
        loop.add_reader(self._channel.fileno(), self.pump)

    def pump(self) -> bool:
        """Take in what the core sent; True if an event arrived (worth a redraw)."""
        if self._channel is None or self.finished:
            return False
        try:
            messages = self._channel.receive()
        except ChannelClosed:
            self._finish(None, self.error or "the flight core stopped unexpectedly"
                         + self._log_hint())
            return True
        eventful = False
        for message in messages:
            if isinstance(message, Update):
                for event in message.events:
                    self.view(event)
                if message.status is not None:
                    self.status = message.status
                    self.view.observe(message.status)
                eventful = eventful or bool(message.events)
            elif isinstance(message, Started):
                self.label, self.can_cut = message.label, message.can_cut
            elif isinstance(message, Finished):
                self._finish(message.result, message.error)
                eventful = True
        if eventful and self.on_update is not None:
            self.on_update()
        return eventful

    def close(self, reason: str = "stopped", timeout_s: float = STOP_TIMEOUT_S) -> None:
        """Stop the core safely, collect its result, reap it (escalating if it hangs).

        The screen's last act: its app has ended, so what arrives from here on is taken in
        but not drawn (the app may be gone mid-flight, after a signal).
        """
        _live.discard(self)
        self.on_update = None
        self._detach()
        proc = self.proc
        if proc is None:
            return
        deadline = time.monotonic() + timeout_s
        if not self.finished:
            self.quit_now(reason)
            while not self.finished and time.monotonic() < deadline and proc.poll() is None:
                select.select([self._channel], [], [], 0.1)
                self.pump()
        for sig in (None, signal.SIGTERM, signal.SIGKILL):
            if sig is not None:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    break
            try:
                proc.wait(max(0.5, deadline - time.monotonic()) if sig is None else 2.0)
                break
            except subprocess.TimeoutExpired:
                continue
        proc.wait()
        if self._channel is not None:
            self._channel.close()
        if not self.finished:
            self._finish(None, "the flight core did not stop: killed")

    # ------------------------------------------------------------------ the app's side

    def press(self, key: str) -> None:
        self._send(Press(key))

    def set_link_cut(self, cut: bool) -> None:
        self._send(SetCut(cut))

    def quit_now(self, reason: str = "quit now") -> None:
        self._send(QuitNow(reason))

    def snapshot(self) -> FlightSnapshot:
        snap = self.view.snapshot(self.status)
        if self.finished and not snap.done:
            # the core is gone (crashed): what the screen shows is final
            from dataclasses import replace

            snap = replace(snap, done=True, end_reason=snap.end_reason or "core stopped")
        return snap

    @property
    def done(self) -> bool:
        return self.finished or (self.status is not None and self.status.done)

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    # ------------------------------------------------------------------ internals

    def _send(self, message) -> None:
        if self._channel is None or self.finished:
            return
        try:
            self._channel.send(message)
        except ChannelClosed:
            pass  # pump() reports the core's end

    def _finish(self, result: dict | None, error: str | None) -> None:
        self.finished = True
        self._detach()
        self.result = result
        if error is not None:
            self.error = error

    def _detach(self) -> None:
        """Stop reading on the app's event loop."""
        if self._loop is not None and not self._loop.is_closed():
            self._loop.remove_reader(self._channel.fileno())
        self._loop = None

    def _log_hint(self) -> str:
        if self.log_path is not None and self.log_path.exists() \
                and self.log_path.stat().st_size:
            return f" (see {self.log_path})"
        return ""


def stop_all() -> None:
    """Stop every core still running (atexit)."""
    for backend in list(_live):
        backend.close("the ground station exited")


atexit.register(stop_all)
