"""The flight behind the screen: a :class:`~groundstation.session.FlightSession` in its own thread.

The TUI must never set the pace of the control loop: textual renders on its asyncio loop, whose
wake-ups jitter by tens of milliseconds.  :class:`RealtimeBackend` therefore polls the session
from a thread of its own on the wall clock (every ``poll_period_s``, like ``quadgs fly
--headless --serial``), and the UI talks to it through three thread-safe calls: :meth:`press`
(a key, applied at once under the lock), :meth:`snapshot` (an immutable
:class:`~groundstation.tui.snapshot.FlightSnapshot`) and :meth:`quit_now`.

:class:`LinkCut` is the debug switch of the TUI (F9): it sits between the session and its
transport and, while cut, drops every byte both ways at the laptop, as a pulled USB cable or a
drone out of radio range would.  The vehicle keeps running: the drone gets no PWM and its own
failsafe cuts the motors, the laptop gets no state and declares LINK LOST.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from ..links.transports import TransportClosedError
from ..teleop.pilot import SETTLED, KeyResult
from .snapshot import FlightSnapshot, FlightWatch, take_snapshot

POLL_PERIOD_S = 0.001
DEFAULT_PEER_TIMEOUT_S = 3.0
#: After a quit-now kill, keep answering this long so the kill command reaches the drone.
KILL_HOLD_US = 200_000
#: Loop timing shown on screen is recomputed at most this often (it sorts ~1000 numbers).
TIMING_PERIOD_US = 1_000_000


class LinkCut:
    """A transport wrapper that can drop everything, both ways (see the module docstring).

    Restoring the link resumes at the next frame delimiter, so the frame that was under way
    when the cable went back in is not mistaken for a CRC error.
    """

    def __init__(self, inner):
        self.inner = inner
        self.cut = False
        self.bytes_dropped = 0
        self._resync = False

    def set(self, cut: bool) -> None:
        if self.cut and not cut:
            self._resync = True
        self.cut = cut

    def write(self, data: bytes) -> int:
        if self.cut:
            self.bytes_dropped += len(data)
            return len(data)  # gone into a pulled cable
        return self.inner.write(data)

    def read_available(self) -> bytes:
        data = self.inner.read_available()
        if self.cut:
            self.bytes_dropped += len(data)
            return b""
        if self._resync and data:
            idx = data.find(b"\x00")
            if idx < 0:
                self.bytes_dropped += len(data)
                return b""
            self._resync = False
            self.bytes_dropped += idx
            data = data[idx:]       # keep the delimiter: the framer starts clean after it
        return data

    def close(self) -> None:
        close = getattr(self.inner, "close", None)
        if close is not None:
            close()


class SessionDriver:
    """What every backend does with a session, whoever provides the clock.

    Keeps the :class:`FlightWatch`, the status line and the quit-now sequence, so a real-time
    backend and a simulated-clock test backend behave identically.  Not thread-safe by itself.
    """

    def __init__(self, session, *, cut: LinkCut | None = None, timer=None):
        self.session = session
        self.cut = cut
        self.timer = timer
        self.watch = FlightWatch()
        self.quit_deadline_us: int | None = None
        self._timing: dict | None = None
        self._timing_due_us = 0

    def poll(self, now_us: int) -> None:
        self.session.poll(now_us)
        self.observe(now_us)

    def observe(self, now_us: int) -> None:
        """After the session was polled up to ``now_us`` (by us, or by a simulation)."""
        self.watch.update(self.session, now_us)

    def finished(self, now_us: int) -> bool:
        """The session is done and a quit-now kill has had its time to reach the drone."""
        return self.session.done and (self.quit_deadline_us is None
                                      or now_us >= self.quit_deadline_us)

    def press(self, key: str, now_us: int) -> KeyResult:
        result = self.session.press(key, now_us)
        self.watch.on_key(result, self.session.pilot)
        self.watch.update(self.session, now_us)
        return result

    def quit_now(self, now_us: int, reason: str) -> None:
        """Cut safely, then end: kill the motors if they may be running, and keep answering
        for :data:`KILL_HOLD_US` so the kill reaches the drone; settled or no link: end now."""
        if self.session.done or self.quit_deadline_us is not None:
            return
        pilot = self.session.pilot
        link = self.session.link
        if pilot.mode not in SETTLED and link.peer_seen and not link.lost:
            self.press("k", now_us)
            self.press("k", now_us)
            self.watch.add(self._t_s(now_us), "key", f"{reason}: motors killed, stopping")
            self.quit_deadline_us = now_us + KILL_HOLD_US
        self.session.stop(reason)

    def set_link_cut(self, cut: bool, now_us: int) -> None:
        if self.cut is None or self.cut.cut == cut:
            return
        self.cut.set(cut)
        text = ("debug: link CUT at the laptop (no bytes either way)" if cut
                else "debug: link restored")
        self.watch.add(self._t_s(now_us), "debug", text)
        if self.session.recorder is not None:
            self.session.recorder.note(now_us, text)

    def snapshot(self, now_us: int) -> FlightSnapshot:
        if self.timer is not None and now_us >= self._timing_due_us:
            self._timing_due_us = now_us + TIMING_PERIOD_US
            self._timing = self.timer.summary(last=1000)
        return take_snapshot(self.session, self.watch, now_us,
                             link_cut=self.cut is not None and self.cut.cut,
                             status=self.watch.status, timing=self._timing)

    def _t_s(self, now_us: int) -> float:
        start = self.session.start_us if self.session.start_us is not None else now_us
        return (now_us - start) / 1e6


class RealtimeBackend:
    """A session polled on the wall clock in its own thread (see the module docstring).

    Parameters
    ----------
    session : FlightSession
    url : str
        What the transport was opened from (for the "nobody answers" message).
    cut : LinkCut, optional
        The debug link switch under the session's transport.
    timer : LoopTimer, optional
        The loop timer wired into the session (its figures appear on screen).
    peer_timeout_s : float
        Nobody answering this long ends the session with an error.
    poll_period_s : float
    clock_ns, sleep : callable
        The wall clock (tests may pass fakes).

    Attributes
    ----------
    error : str or None
        Why the flight ended abnormally (peer closed, nobody answered, a crash in the thread).
    exception : BaseException or None
        An unexpected exception from the control thread (re-raised by the caller after
        :meth:`close`).
    """

    def __init__(self, session, *, url: str, cut: LinkCut | None = None, timer=None,
                 peer_timeout_s: float = DEFAULT_PEER_TIMEOUT_S,
                 poll_period_s: float = POLL_PERIOD_S,
                 clock_ns: Callable[[], int] = time.monotonic_ns,
                 sleep: Callable[[float], None] = time.sleep):
        self.driver = SessionDriver(session, cut=cut, timer=timer)
        self.session = session
        self.url = url
        self.peer_timeout_us = round(peer_timeout_s * 1e6)
        self.poll_period_s = poll_period_s
        self._clock_ns = clock_ns
        self._sleep = sleep
        self._t0_ns = clock_ns()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: str | None = None
        self.exception: BaseException | None = None

    # ------------------------------------------------------------------ the UI's side

    def now_us(self) -> int:
        return (self._clock_ns() - self._t0_ns) // 1000

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="quadgs-control", daemon=True)
        self._thread.start()

    def press(self, key: str) -> KeyResult:
        with self._lock:
            return self.driver.press(key, self.now_us())

    def snapshot(self) -> FlightSnapshot:
        with self._lock:
            return self.driver.snapshot(self.now_us())

    def set_link_cut(self, cut: bool) -> None:
        with self._lock:
            self.driver.set_link_cut(cut, self.now_us())

    def quit_now(self, reason: str = "quit now") -> None:
        with self._lock:
            self.driver.quit_now(self.now_us(), reason)

    @property
    def done(self) -> bool:
        return self.session.done

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def close(self, reason: str = "stopped", timeout_s: float = 2.0) -> None:
        """Cut safely (see :meth:`quit_now`), wait for the thread, end the session."""
        if self.running:
            self.quit_now(reason)
            self._thread.join(timeout_s)
            self._stop.set()
            self._thread.join(timeout_s)
        self.session.stop(reason)

    # ------------------------------------------------------------------ the control thread

    def _run(self) -> None:
        session = self.session
        try:
            while not self._stop.is_set() and not self.driver.finished(self.now_us()):
                with self._lock:
                    now_us = self.now_us()
                    self.driver.poll(now_us)
                    if not session.link.peer_seen and now_us >= self.peer_timeout_us:
                        self.error = (f"no answer from {self.url} within "
                                      f"{self.peer_timeout_us / 1e6:g} s (no state frame or "
                                      f"ground-MCU heartbeat)")
                        session.stop("no answer")
                self._sleep(self.poll_period_s)
        except TransportClosedError as exc:
            self.error = str(exc)
            session.stop("peer closed")
        except BaseException as exc:  # noqa: BLE001 - reported by the caller after close()
            self.exception = exc
            self.error = f"control thread stopped: {exc!r}"
            session.stop("error")
