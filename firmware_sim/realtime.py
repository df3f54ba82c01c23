"""Running a vehicle in real time against a peer in another process: pty, TCP, serial URL or
UDP.

A *bridge* moves bytes between an OS byte stream and the vehicle's in-memory serial end
(``vehicle.host``): what the emulated ground MCU sends, after the emulated 8N1 line timing, goes
out to the peer as soon as it lands; what the peer sends is picked up by a 1 kHz poll task and
written into the line (at most 1 ms of added latency, far below one 115200-baud frame).  The
scheduler is paced by :class:`~firmware_sim.scheduler.WallPacer`; lateness is measured, not hidden.

Bytes for a peer that is not connected are dropped, as a UART's are with nobody listening.

The MAVLink vehicle's side is datagrams, not a byte stream: :mod:`firmware_sim.udp_bridge`.
"""

from __future__ import annotations

import errno
import gc
import os
import select
import signal
import socket
import tty
from dataclasses import dataclass

from firmware_sim.scheduler import LATE_BIN_LABELS_MS, Scheduler, WallPacer

POLL_PERIOD_US = 1_000
READ_CHUNK = 4096


class Bridge:
    """An OS-side byte stream; subclasses implement the three hooks."""

    #: what a peer opens (a pty path, a socket:// URL, ...), printed on stdout's first line
    endpoint = ""

    def __init__(self):
        self.closed = False            # the peer has gone: the run should end
        self.bytes_in = self.bytes_out = self.bytes_dropped = 0

    def read(self) -> bytes:
        """Whatever the peer has sent (never blocks)."""
        data = self._read()
        self.bytes_in += len(data)
        return data

    def write(self, data: bytes) -> None:
        """Send to the peer if one is connected; otherwise the bytes are lost (counted)."""
        if data:
            sent = self._write(data)
            self.bytes_out += sent
            self.bytes_dropped += len(data) - sent

    def close(self) -> None:
        self._close()

    def _read(self) -> bytes:
        raise NotImplementedError

    def _write(self, data: bytes) -> int:
        raise NotImplementedError

    def _close(self) -> None:
        raise NotImplementedError


class PtyBridge(Bridge):
    """A pseudo-terminal in raw mode; the peer opens :attr:`endpoint` (``/dev/pts/N``).

    Our copy of the serial end is closed at once, so the master sees POLLHUP exactly while no
    peer has the serial end open: a peer that opened it and then closed it ends the run.
    """

    def __init__(self):
        super().__init__()
        self._master, serial_fd = os.openpty()
        tty.setraw(serial_fd)
        self.endpoint = os.ttyname(serial_fd)
        os.close(serial_fd)
        os.set_blocking(self._master, False)
        self._poll = select.poll()
        self._poll.register(self._master, select.POLLIN)
        self.peer_seen = False

    def _peer_present(self) -> bool:
        events = dict(self._poll.poll(0)).get(self._master, 0)
        present = not events & select.POLLHUP
        if present:
            self.peer_seen = True
        elif self.peer_seen:
            self.closed = True
        return present

    def _read(self) -> bytes:
        if not self._peer_present():
            return b""
        try:
            return os.read(self._master, READ_CHUNK)
        except BlockingIOError:
            return b""
        except OSError as exc:            # EIO: the peer closed between poll and read
            if exc.errno != errno.EIO:
                raise
            return b""

    def _write(self, data: bytes) -> int:
        if not self._peer_present():
            return 0
        try:
            return os.write(self._master, data)
        except (BlockingIOError, InterruptedError):
            return 0                     # the peer is not reading: its buffer is full
        except OSError as exc:
            if exc.errno != errno.EIO:
                raise
            return 0

    def _close(self) -> None:
        os.close(self._master)


class TcpBridge(Bridge):
    """Listens on ``127.0.0.1:port`` and bridges the first client (pyserial ``socket://``)."""

    def __init__(self, port: int):
        super().__init__()
        self._listener = socket.create_server(("127.0.0.1", port))
        self._listener.setblocking(False)
        self.port = self._listener.getsockname()[1]
        self.endpoint = f"socket://127.0.0.1:{self.port}"
        self._client: socket.socket | None = None

    def _accept(self) -> socket.socket | None:
        if self._client is None and not self.closed:
            try:
                client, _ = self._listener.accept()
            except BlockingIOError:
                return None
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._client = client
            self._listener.close()       # one client only
        return self._client

    def _read(self) -> bytes:
        client = self._accept()
        if client is None:
            return b""
        try:
            data = client.recv(READ_CHUNK)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:
            self.closed = True
        return data

    def _write(self, data: bytes) -> int:
        client = self._accept()
        if client is None:
            return 0
        try:
            return client.send(data)
        except BlockingIOError:
            return 0
        except OSError:
            self.closed = True
            return 0

    def _close(self) -> None:
        for sock in (self._client, self._listener):
            if sock is not None:
                sock.close()


class SerialUrlBridge(Bridge):
    """Connects out with pyserial's ``serial_for_url`` (a real port, ``socket://``, ...)."""

    def __init__(self, url: str, baud: int):
        super().__init__()
        import serial  # only this mode needs pyserial

        self._error = serial.SerialException
        self._timeout = serial.SerialTimeoutException
        self._port = serial.serial_for_url(url, baudrate=baud, timeout=0, write_timeout=0)
        self.endpoint = url

    def _read(self) -> bytes:
        try:
            return self._port.read(max(1, self._port.in_waiting))
        except (self._error, OSError):
            self.closed = True
            return b""

    def _write(self, data: bytes) -> int:
        try:
            return self._port.write(data) or 0
        except self._timeout:
            return 0                     # the peer is not reading (non-blocking write)
        except (self._error, OSError):
            self.closed = True
            return 0

    def _close(self) -> None:
        self._port.close()


#: Collector generations run by the paced vehicle itself, at these periods of simulated time.
GC_PERIODS_US = {0: 100_000, 1: 1_000_000, 2: 30_000_000}


def pace_garbage_collector(scheduler: Scheduler) -> None:
    """Keep the garbage collector off the paced run's events.

    What exists now (numpy, scipy, numba, the vehicle) lives for the whole run: it is frozen out
    of the collector's sight, automatic collection is turned off, and each generation is
    collected by a task of its own at :data:`GC_PERIODS_US`, between the vehicle's events.  A
    collection the interpreter starts on its own can land inside a drone cycle and, for a full
    one over everything loaded, hold it for tens of milliseconds.
    """
    gc.collect()
    gc.freeze()
    gc.disable()
    for gen, period_us in GC_PERIODS_US.items():
        scheduler.every(period_us, lambda _now_us, g=gen: gc.collect(g), priority=50,
                        name=f"gc-{gen}")


@dataclass
class RunReport:
    """How a real-time run went."""

    sim_s: float
    wall_s: float
    reason: str                  # "duration", "signal SIGTERM", "peer closed"
    late_us_max: int
    late_events: int
    bridge: Bridge
    #: paced events per lateness bin (:data:`~firmware_sim.scheduler.LATE_BIN_LABELS_MS`)
    late_histogram: tuple[int, ...]
    #: simulated time of the latest event, s from the run's start
    late_max_at_s: float = 0.0

    def lateness_text(self) -> str:
        """``max late 812 us at 3.20 s (14 late events); late histogram ms <=1:9980 ...``."""
        histogram = " ".join(f"{label}:{n}" for label, n in
                             zip(LATE_BIN_LABELS_MS, self.late_histogram, strict=True))
        return (f"max late {self.late_us_max} us at {self.late_max_at_s:.2f} s "
                f"({self.late_events} late events); late histogram ms {histogram}")


def attach_bridge(scheduler: Scheduler, host, bridge: Bridge) -> None:
    """Move bytes both ways between ``host`` (the vehicle's serial end) and ``bridge``."""

    def pump(now_us: int) -> None:
        data = bridge.read()
        while data:
            n = host.write(data)
            if n == 0:
                break                  # the line's host buffer is full: drop like an OS would
            data = data[n:]
        bridge.write(host.read_available())
        if bridge.closed:
            scheduler.stop()

    host.add_listener(lambda: bridge.write(host.read_available()))
    scheduler.every(POLL_PERIOD_US, pump, priority=-20, name="bridge-poll")


def run_realtime(scheduler: Scheduler, bridge: Bridge, duration_s: float | None = None,
                 *, pacer: WallPacer | None = None) -> RunReport:
    """Run paced to the wall clock until ``duration_s``, a signal, or the peer closing.

    SIGINT, SIGTERM and SIGHUP stop the run cleanly (the handlers are restored afterwards).
    """
    pacer = pacer or WallPacer()
    reason = ["duration"]

    def on_signal(signum, _frame):
        reason[0] = f"signal {signal.Signals(signum).name}"
        scheduler.stop()

    handled = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    previous = {s: signal.signal(s, on_signal) for s in handled}
    t0_us = scheduler.now_us()
    end_us = t0_us + round(duration_s * 1e6) if duration_s is not None else 1 << 62
    try:
        scheduler.run_until(end_us, pacer)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if bridge.closed:
        reason[0] = "peer closed"
    return RunReport(sim_s=(scheduler.now_us() - t0_us) / 1e6, wall_s=pacer.wall_elapsed_s(),
                     reason=reason[0], late_us_max=scheduler.stats.late_us_max,
                     late_events=scheduler.stats.late_events, bridge=bridge,
                     late_histogram=tuple(scheduler.stats.late_histogram),
                     late_max_at_s=max(scheduler.stats.late_max_at_us - t0_us, 0) / 1e6)
