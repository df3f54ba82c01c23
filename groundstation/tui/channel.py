"""Messages between the screen and the flight core: pickled values on a Unix socket pair.

Each message is a 4-byte big-endian length and a pickle.  Both ends are non-blocking: a send
that the peer is not reading fast enough is buffered (bounded) and flushed at the next call, so
the flight core never waits for the screen.  When the buffer is over ``max_buffer`` bytes, the
messages marked ``droppable`` (status updates: the next one supersedes them) are not queued.
"""

from __future__ import annotations

import pickle
import socket
import struct

_LEN = struct.Struct(">I")
READ_CHUNK = 65536
MAX_BUFFER = 1 << 20
MAX_MESSAGE = 16 << 20


class ChannelClosed(Exception):
    """The other end went away."""


class Channel:
    """One end of the socket pair (see the module docstring).

    Attributes
    ----------
    dropped : int
        Droppable messages not sent because the peer was not reading.
    """

    def __init__(self, sock: socket.socket, *, max_buffer: int = MAX_BUFFER):
        self.sock = sock
        sock.setblocking(False)
        self.max_buffer = max_buffer
        self.dropped = 0
        self.sent = 0
        self._out = bytearray()
        self._in = bytearray()
        self._unread: list = []

    def fileno(self) -> int:
        return self.sock.fileno()

    def send(self, message: object, *, droppable: bool = False) -> None:
        """Queue ``message`` and write what the socket takes now.

        Raises
        ------
        ChannelClosed
            The peer has closed its end.
        """
        if droppable and len(self._out) > self.max_buffer:
            self.dropped += 1
            return
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        self._out += _LEN.pack(len(data)) + data
        self.sent += 1
        self.flush()

    def flush(self) -> None:
        while self._out:
            try:
                n = self.sock.send(self._out)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                raise ChannelClosed(str(exc)) from None
            del self._out[:n]

    def receive(self) -> list:
        """Every whole message that has arrived (possibly none); never blocks.

        Raises
        ------
        ChannelClosed
            The peer has closed its end (after the last whole message was returned).
        """
        closed = False
        out, self._unread = self._unread, []
        while True:
            try:
                chunk = self.sock.recv(READ_CHUNK)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                closed = True
                break
            if not chunk:
                closed = True
                break
            self._in += chunk
        buf = self._in
        while len(buf) >= _LEN.size:
            (n,) = _LEN.unpack_from(buf)
            if n > MAX_MESSAGE:
                raise ChannelClosed(f"a {n}-byte message: not a flight core on the other end")
            if len(buf) < _LEN.size + n:
                break
            out.append(pickle.loads(bytes(buf[_LEN.size:_LEN.size + n])))
            del buf[:_LEN.size + n]
        if closed and not out:
            raise ChannelClosed("the other end closed")
        return out

    def unread(self, messages: list) -> None:
        """Give ``messages`` back: the next :meth:`receive` returns them first."""
        self._unread = list(messages) + self._unread

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass
