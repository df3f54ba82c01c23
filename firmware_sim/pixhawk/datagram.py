"""An in-memory datagram link on the simulation clock: what UDP would carry, in lockstep.

The Pixhawk's MAVLink side talks through a :class:`DatagramPipe`: the vehicle holds one end,
the ground station (in the same process) the other, :attr:`PixhawkVehicle.host`.  Each
``send(datagram)`` arrives whole at the far end after ``latency_us`` (loopback UDP: next to
nothing), in order, never merged with another; the far end's ``arrival`` signal fires and its
listeners are called once it has landed, so a lockstep flight is woken exactly when UDP would
wake it and carries exactly the datagrams UDP would.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from firmware_sim.scheduler import Scheduler

#: Datagrams land ahead of loop code due at the same microsecond (like an interrupt).
ARRIVAL_PRIORITY = -2
#: The largest UDP payload a datagram may have (IPv4), bytes.
MAX_DATAGRAM_BYTES = 65_507


class DatagramEndpoint:
    """One end of a :class:`DatagramPipe`.

    Attributes
    ----------
    arrival : Signal
        Fires when a datagram has landed here.
    sent, received, bytes_sent, bytes_received, dropped : int
    """

    def __init__(self, pipe: DatagramPipe, name: str):
        self._pipe = pipe
        self.name = name
        self.arrival = pipe._sched.signal(f"datagram.{name}.arrival")
        self._inbox: deque[bytes] = deque()
        self._listeners: list[Callable[[], object]] = []
        self.peer: DatagramEndpoint | None = None
        self.sent = self.received = self.bytes_sent = self.bytes_received = self.dropped = 0

    def send(self, datagram: bytes) -> bool:
        """Send one datagram; False (and dropped, counted) if it is empty or too large."""
        if not datagram or len(datagram) > MAX_DATAGRAM_BYTES:
            self.dropped += 1
            return False
        self.sent += 1
        self.bytes_sent += len(datagram)
        self._pipe._carry(self.peer, bytes(datagram))
        return True

    def receive(self) -> list[bytes]:
        """Every datagram that has landed and not been read, oldest first."""
        out = list(self._inbox)
        self._inbox.clear()
        return out

    def pending(self) -> int:
        return len(self._inbox)

    def add_listener(self, callback: Callable[[], object]) -> None:
        """Call ``callback()`` whenever a datagram lands here (after it is readable)."""
        self._listeners.append(callback)

    def close(self) -> None:
        """Nothing to release: the pipe is memory (a datagram transport's last call)."""

    def _land(self, datagram: bytes) -> None:
        self._inbox.append(datagram)
        self.received += 1
        self.bytes_received += len(datagram)
        self.arrival.fire()
        for callback in self._listeners:
            callback()


class DatagramPipe:
    """Two connected endpoints, ``a`` and ``b``.

    Parameters
    ----------
    scheduler : Scheduler
    latency_us : int
        One-way delay of every datagram (0: it lands in the same microsecond, after the
        event that sent it).
    """

    def __init__(self, scheduler: Scheduler, latency_us: int = 0, names=("a", "b")):
        if latency_us < 0:
            raise ValueError("latency cannot be negative")
        self._sched = scheduler
        self.latency_us = int(latency_us)
        self.a = DatagramEndpoint(self, names[0])
        self.b = DatagramEndpoint(self, names[1])
        self.a.peer, self.b.peer = self.b, self.a

    def _carry(self, receiver: DatagramEndpoint, datagram: bytes) -> None:
        self._sched.after(self.latency_us, lambda _now: receiver._land(datagram),
                          priority=ARRIVAL_PRIORITY, name="datagram-arrival")
