"""A debug switch under a byte transport that cuts the link at the laptop, both ways.

While cut it drops every byte in either direction, as a pulled USB cable or a drone out of radio
range would.  The vehicle keeps running: the drone gets no PWM and its own failsafe cuts the
motors, the laptop gets no state and declares LINK LOST.  Restoring the link resumes at the next
frame delimiter (at once when the cut ended between frames), so the frame that was under way
when the cable went back in is not mistaken for a CRC error.
"""

from __future__ import annotations

from protocol.transport import ByteTransport


class LinkCut:
    """A :class:`~protocol.transport.ByteTransport` around another that can drop everything.

    Attributes
    ----------
    cut : bool
    bytes_dropped : int
    """

    def __init__(self, inner: ByteTransport):
        self.inner = inner
        self.cut = False
        self.bytes_dropped = 0
        self._resync = False
        self._at_boundary = True   # the last byte dropped while cut ended a frame

    def set(self, cut: bool) -> None:
        if self.cut and not cut and not self._at_boundary:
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
            if data:
                self._at_boundary = data.endswith(b"\x00")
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
