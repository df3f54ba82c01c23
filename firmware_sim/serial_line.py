"""An in-memory full-duplex UART line (8N1) between the ground MCU and the laptop.

Timing comes from the baud rate: 10 bit times per byte (start, 8 data, stop), bytes queue behind
earlier bytes going the same way, and a byte is readable at the far end once its stop bit is over.
Each end has a transmit buffer: a ``write`` takes only what fits and returns how many bytes it
took (the Arduino's ``HardwareSerial`` buffer is 64 bytes; the laptop's OS buffer is large), and
:meth:`SerialEndpoint.us_until_writable` says when room frees up.  The MCU's receive buffer is
64 bytes too; bytes landing while it is full are lost (counted), as in the Arduino's RX ISR.

Receivers need not poll: each endpoint fires its :attr:`SerialEndpoint.arrival` signal and its
listeners when a written chunk has completely landed.  Bytes are still delivered by time, so a
reader that looks earlier sees the part that has arrived.

With ``byte_error_rate`` each byte is replaced, with that probability, by a different random byte
(a seeded generator per direction), and counted.  In lockstep runs this line carries exactly the
bytes a real USB serial port would.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

import numpy as np

from firmware_sim.scheduler import Scheduler
from protocol.errors import ConfigError

BITS_PER_BYTE = 10               # 8N1
ARDUINO_BUFFER_BYTES = 64        # HardwareSerial SERIAL_TX_BUFFER_SIZE / SERIAL_RX_BUFFER_SIZE
HOST_BUFFER_BYTES = 4096         # a USB-serial driver's buffer, order of magnitude
NOTIFY_PRIORITY = 0


def byte_time_us(baud: int) -> float:
    """Time one 8N1 byte occupies the line, µs."""
    return BITS_PER_BYTE * 1e6 / baud


def frame_time_us(n_bytes: int, baud: int) -> float:
    """Time ``n_bytes`` back to back occupy the line, µs."""
    return n_bytes * byte_time_us(baud)


class _Direction:
    """Bytes on their way from one endpoint to the other."""

    def __init__(self, line: SerialLine, receiver: SerialEndpoint, rng: np.random.Generator):
        self._line = line
        self._receiver = receiver
        self._rng = rng
        self.free_at_us = 0.0                 # when the last queued stop bit ends
        self._chunks: deque[tuple[float, bytes]] = deque()   # (first byte lands at, bytes)
        self.bytes = 0
        self.corrupted = 0

    def occupancy(self, now_us: int) -> int:
        """Bytes queued whose start bit has not gone out yet (still in the TX buffer)."""
        left = (self.free_at_us - now_us) / self._line.byte_time_us
        return max(0, math.ceil(left - 1e-9) - 1)

    def send(self, data: bytes, now_us: int) -> None:
        line = self._line
        bt = line.byte_time_us
        if line.byte_error_rate:
            data = self._corrupt(data)
        start = max(float(now_us), self.free_at_us)
        self._chunks.append((start + bt, data))
        self.free_at_us = start + bt * len(data)
        self.bytes += len(data)
        line._sched.call_at(math.ceil(self.free_at_us - 1e-9), self._landed,
                            priority=NOTIFY_PRIORITY)

    def _corrupt(self, data: bytes) -> bytes:
        p = self._line.byte_error_rate
        if not p:
            return data
        hit = np.flatnonzero(self._rng.random(len(data)) < p)
        if not hit.size:
            return data
        out = bytearray(data)
        for i, delta in zip(hit.tolist(), self._rng.integers(1, 256, hit.size).tolist(),
                            strict=True):
            out[i] = (out[i] + delta) & 0xFF
        self.corrupted += hit.size
        return bytes(out)

    def deliver(self, now_us: int) -> None:
        """Move every byte that has landed by ``now_us`` into the receiver's buffer."""
        chunks, bt = self._chunks, self._line.byte_time_us
        while chunks:
            first_us, data = chunks[0]
            n = min(len(data), math.floor((now_us - first_us) / bt + 1e-9) + 1)
            if n <= 0:
                return
            self._receiver._land(data if n >= len(data) else data[:n])
            if n < len(data):
                chunks[0] = (first_us + n * bt, data[n:])
                return
            chunks.popleft()

    def _landed(self, now_us: int) -> None:
        self.deliver(now_us)
        self._receiver._notify()


class SerialEndpoint:
    """One end of the line: a :class:`protocol.transport.ByteTransport` with timing.

    Attributes
    ----------
    arrival : Signal
        Fires when a chunk the peer wrote has completely landed here.
    rx_overflow_bytes : int
        Bytes lost because the receive buffer was full.
    """

    def __init__(self, line: SerialLine, name: str, tx_buffer: int, rx_buffer: int | None):
        self._line = line
        self.name = name
        self.tx_buffer = tx_buffer
        self.rx_buffer = rx_buffer
        self.arrival = line._sched.signal(f"serial.{name}.arrival")
        self._listeners: list[Callable[[], object]] = []
        self._rx = bytearray()
        self.rx_overflow_bytes = 0
        self._out: _Direction | None = None   # set by the line
        self._in: _Direction | None = None

    # -- ByteTransport --------------------------------------------------------------------
    def write(self, data: bytes) -> int:
        """Queue as much of ``data`` as the transmit buffer takes; return how many bytes."""
        now = self._line._sched.now_us()
        room = self.tx_buffer - self._out.occupancy(now)
        if self._out.free_at_us <= now:
            room += 1                         # an idle line takes the first byte straight away
        n = max(0, min(len(data), room))
        if n:
            self._out.send(bytes(data[:n]), now)
        return n

    def read_available(self) -> bytes:
        """Every byte that has landed and not been read yet."""
        if self._in._chunks:
            self._in.deliver(self._line._sched.clock._now_us)
        if not self._rx:
            return b""              # the usual answer to a poll: no copy, no new buffer
        data, self._rx = bytes(self._rx), bytearray()
        return data

    # -- timing and notification ----------------------------------------------------------
    def in_waiting(self) -> int:
        self._in.deliver(self._line._sched.now_us())
        return len(self._rx)

    def tx_pending(self) -> int:
        """Bytes written and not yet fully on the line (buffer plus the one being shifted)."""
        left = self._out.free_at_us - self._line._sched.now_us()
        return max(0, math.ceil(left / self._line.byte_time_us - 1e-9))

    def us_until_writable(self) -> int:
        """µs until the transmit buffer has room for at least one byte (0: it has now)."""
        start_of_room = self._out.free_at_us - self.tx_buffer * self._line.byte_time_us
        return max(0, math.ceil(start_of_room - self._line._sched.now_us() - 1e-9))

    def add_listener(self, callback: Callable[[], object]) -> None:
        """Call ``callback()`` whenever a chunk lands here (after the bytes are readable)."""
        self._listeners.append(callback)

    def _land(self, data: bytes) -> None:
        if self.rx_buffer is not None:
            room = self.rx_buffer - len(self._rx)
            if len(data) > room:
                self.rx_overflow_bytes += len(data) - max(room, 0)
                data = data[:max(room, 0)]
        self._rx += data

    def _notify(self) -> None:
        self.arrival.fire()
        for callback in self._listeners:
            callback()


class SerialLine:
    """A full-duplex 8N1 line; ``.mcu`` is the ground MCU's end, ``.host`` the laptop's.

    Parameters
    ----------
    scheduler : Scheduler
    baud : int
        Bits per second (115 200 by default; 1 000 000 is also valid for the link).
    byte_error_rate : float
        Probability that a byte is replaced by a different random byte, 0 ≤ p ≤ 1.
    rng : numpy.random.Generator, optional
        Needed when ``byte_error_rate`` > 0; each direction spawns its own child.
    mcu_buffer_bytes : int
        The MCU's transmit and receive buffers (Arduino: 64).
    host_buffer_bytes : int
        The laptop's transmit buffer (its receive buffer is unbounded).
    """

    def __init__(self, scheduler: Scheduler, baud: int = 115_200, *,
                 byte_error_rate: float = 0.0, rng: np.random.Generator | None = None,
                 mcu_buffer_bytes: int = ARDUINO_BUFFER_BYTES,
                 host_buffer_bytes: int = HOST_BUFFER_BYTES):
        if not isinstance(baud, int) or baud <= 0:
            raise ConfigError(f"baud rate must be a positive integer, got {baud!r}",
                              source="serial", key="baud")
        if not 0.0 <= byte_error_rate <= 1.0:
            raise ConfigError(f"byte error rate must be in [0, 1], got {byte_error_rate!r}",
                              source="serial", key="byte_error_rate")
        if byte_error_rate and rng is None:
            raise ConfigError("a byte error rate needs a seeded generator", source="serial",
                              key="rng")
        self._sched = scheduler
        self.baud = baud
        self.byte_time_us = byte_time_us(baud)
        self.byte_error_rate = float(byte_error_rate)
        rngs = rng.spawn(2) if rng is not None else (None, None)
        self.mcu = SerialEndpoint(self, "mcu", mcu_buffer_bytes, mcu_buffer_bytes)
        self.host = SerialEndpoint(self, "host", host_buffer_bytes, None)
        to_host = _Direction(self, self.host, rngs[0])
        to_mcu = _Direction(self, self.mcu, rngs[1])
        self.mcu._out = self.host._in = to_host
        self.host._out = self.mcu._in = to_mcu
        self._to_host, self._to_mcu = to_host, to_mcu

    def stats(self) -> dict:
        """Bytes carried and corrupted, each direction, and receive overflows."""
        return {
            "baud": self.baud,
            "bytes_to_host": self._to_host.bytes,
            "bytes_to_mcu": self._to_mcu.bytes,
            "bytes": self._to_host.bytes + self._to_mcu.bytes,
            "corrupted_to_host": self._to_host.corrupted,
            "corrupted_to_mcu": self._to_mcu.corrupted,
            "corrupted": self._to_host.corrupted + self._to_mcu.corrupted,
            "mcu_rx_overflow_bytes": self.mcu.rx_overflow_bytes,
        }
