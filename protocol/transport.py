"""The one interface every byte link offers: write bytes, read what has arrived.

Serial ports (pyserial, ptys, ``socket://``), the in-memory lines of the lockstep simulation and
UDP sockets all look like this to the code above them, so the very same bytes flow whether the
peer is a real Arduino or the embedded emulation.  No I/O here: only the shape.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable


@runtime_checkable
class ByteTransport(Protocol):
    """A full-duplex byte stream.

    ``write`` queues bytes for the peer and returns how many it took; ``read_available`` returns
    every byte that has arrived so far (possibly none) without blocking.
    """

    def write(self, data: bytes) -> int: ...

    def read_available(self) -> bytes: ...
