"""Real byte streams as :class:`~protocol.transport.ByteTransport`: pyserial's ``serial_for_url``.

One opener covers every way a ground MCU can be reached: a real port (``/dev/ttyUSB0``), the
serial end of a pty that ``quadsim --pty`` prints, ``socket://HOST:PORT`` (``quadsim --tcp``, or
ser2net) and ``loop://`` (pyserial's loopback, handy to see one's own frames).  The port is opened
non-blocking: :meth:`SerialTransport.read_available` returns what has arrived and never waits,
and a write takes what the OS buffer has room for at once (a device or pty) or within
``write_timeout_s`` (a URL handler), instead of hanging the control loop behind a peer that does
not drain.
"""

from __future__ import annotations

import os

import serial

from protocol.errors import ConfigError, QuadstackError

#: How long one write to a pyserial URL handler (``socket://``, ``rfc2217://``) may wait for a
#: full output buffer before its bytes are dropped, s: half a control period.  A device or pty
#: is written directly and never waits (see :meth:`SerialTransport.write`).
DEFAULT_WRITE_TIMEOUT_S = 0.005

#: Bytes asked for per read; anything larger than what arrives between two polls will do.
READ_CHUNK = 4096


try:  # pyserial's port class for devices and ptys (none on Windows: its own write is used)
    from serial.serialposix import Serial as _PosixSerial
    _POSIX_PORTS: tuple[type, ...] = (_PosixSerial,)
except ImportError:  # pragma: no cover - not a posix system
    _POSIX_PORTS = ()


class TransportClosedError(QuadstackError, OSError):
    """The peer went away (pty master closed, socket disconnected, USB unplugged)."""


class SerialTransport:
    """A pyserial port as a :class:`~protocol.transport.ByteTransport`.

    Parameters
    ----------
    port : serial.SerialBase
        An open port, configured with ``timeout=0`` (non-blocking reads).
    url : str
        What it was opened from, for messages.

    Attributes
    ----------
    short_writes : int
        Writes whose bytes (or part of them) the port did not take in time.
    """

    def __init__(self, port: serial.SerialBase, url: str):
        self._port = port
        self.url = url
        self.short_writes = 0
        self._torn = False
        # a device or pty (pyserial's posix port, opened O_NONBLOCK): written with one
        # os.write that takes what fits; pyserial's own write spins on a full buffer until its
        # timeout, which would stall the control loop
        self._fd = port.fileno() if isinstance(port, _POSIX_PORTS) else None

    def write(self, data: bytes) -> int:
        """Queue ``data`` for the peer; returns how many of its bytes the port took."""
        # the last write was cut short and left a frame without its 0x00: close it first, or
        # the receiver would run it into this one and lose both (an empty frame is ignored)
        prefix = b"\x00" if self._torn else b""
        if self._fd is not None:
            return self._write_fd(prefix, bytes(data))
        try:
            written = self._port.write(prefix + bytes(data))
        except serial.SerialTimeoutException:
            self.short_writes += 1
            self._torn = True  # pyserial does not say how much went out: assume some did
            return 0
        except (serial.SerialException, OSError) as exc:
            raise TransportClosedError(f"{self.url}: write failed ({_reason(exc)})") from None
        total = len(prefix) + len(data)
        written = total if written is None else int(written)
        self._torn = written < total
        if self._torn:
            self.short_writes += 1
        return max(0, written - len(prefix))

    def _write_fd(self, prefix: bytes, data: bytes) -> int:
        total = len(prefix) + len(data)
        try:
            written = os.write(self._fd, prefix + data)
        except (BlockingIOError, InterruptedError):
            written = 0
        except OSError as exc:
            raise TransportClosedError(f"{self.url}: write failed ({_reason(exc)})") from None
        # nothing written leaves no torn frame; a part of one must be closed by the next write
        self._torn = 0 < written < total
        if written < total:
            self.short_writes += 1
        return max(0, written - len(prefix))

    def read_available(self) -> bytes:
        """Every byte that has arrived, possibly none; never blocks."""
        try:
            return self._port.read(READ_CHUNK)
        except (serial.SerialException, OSError) as exc:
            raise TransportClosedError(f"{self.url}: peer closed the port "
                                       f"({_reason(exc)})") from None

    def fileno(self) -> int | None:
        """A descriptor that is readable when bytes arrive (None for ``loop://`` and other
        ports without one): the real-time loop sleeps on it instead of polling blind."""
        try:
            fd = self._port.fileno()
        except (AttributeError, OSError, ValueError, serial.SerialException):
            return None
        return fd if isinstance(fd, int) and fd >= 0 else None

    def close(self) -> None:
        try:
            self._port.close()
        except (serial.SerialException, OSError):
            pass  # closing a port whose peer is gone: nothing left to release

    def __enter__(self) -> SerialTransport:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


def open_serial(url: str, baud: int = 115200, *,
                write_timeout_s: float = DEFAULT_WRITE_TIMEOUT_S) -> SerialTransport:
    """Open a port, pty, ``socket://HOST:PORT`` or ``loop://`` as a non-blocking transport.

    Parameters
    ----------
    url : str
        A device path or a pyserial URL.
    baud : int
        Line rate, bit/s (115200 by default; 1 000 000 is also valid for the ground MCU).
    write_timeout_s : float
        See :data:`DEFAULT_WRITE_TIMEOUT_S`.

    Raises
    ------
    ConfigError
        One line saying why the port cannot be opened, e.g.
        ``cannot open /dev/ttyUSB9: No such file or directory``.
    """
    try:
        port = serial.serial_for_url(url, baudrate=int(baud), timeout=0,
                                     write_timeout=write_timeout_s)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise ConfigError(f"cannot open {url}: {_reason(exc)}") from None
    try:
        port.reset_input_buffer()  # states queued before we came are stale: not worth answering
    except (serial.SerialException, OSError):
        pass
    return SerialTransport(port, url)


def _reason(exc: BaseException) -> str:
    """The short human reason behind a pyserial error (it wraps the OSError that says it)."""
    seen: BaseException | None = exc
    while seen is not None:
        errno = getattr(seen, "errno", None)
        if isinstance(seen, OSError) and isinstance(errno, int) and errno > 0:
            return os.strerror(errno)
        if isinstance(seen, OSError) and getattr(seen, "strerror", None) \
                and not isinstance(seen, serial.SerialException):
            return str(seen.strerror)  # socket.gaierror: "Name or service not known"
        args = getattr(seen, "args", ())
        if len(args) == 2 and isinstance(args[0], int) and isinstance(args[1], str):
            return args[1]  # termios.error (25, 'Inappropriate ioctl for device'): not a tty
        seen = seen.__cause__ or seen.__context__
    text = str(exc)
    if exc.__context__ is not None and not isinstance(exc.__context__, OSError):
        return "bad address (a device path, socket://HOST:PORT or loop://)"
    if ": " in text and text.lower().startswith("could not"):
        text = text.split(": ", 1)[1]
    return text.strip() or type(exc).__name__
