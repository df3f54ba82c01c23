"""open_serial: pyserial URLs as non-blocking ByteTransports, one-line errors, closed peers."""

import os
import select
import socket

import pytest

from groundstation.links.transports import TransportClosedError, open_serial
from protocol.errors import ConfigError
from protocol.transport import ByteTransport


def test_loop_url_is_a_non_blocking_byte_transport():
    with open_serial("loop://") as t:
        assert isinstance(t, ByteTransport)
        assert t.read_available() == b""          # nothing there: returns at once
        assert t.write(b"\x01\x02\x00") == 3
        assert t.read_available() == b"\x01\x02\x00"
        assert t.read_available() == b""
        assert t.fileno() is None                 # nothing to wake on: the loop polls it


@pytest.mark.parametrize("url, message", [
    ("/dev/ttyUSB9", "cannot open /dev/ttyUSB9: No such file or directory"),
    ("bogus://x", "cannot open bogus://x: invalid URL, protocol 'bogus' not known"),
    ("socket://x", "cannot open socket://x: bad address"),
])
def test_open_errors_are_one_line_config_errors(url, message):
    with pytest.raises(ConfigError) as info:
        open_serial(url)
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def test_a_refused_socket_says_so():
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # nobody listens there now
    with pytest.raises(ConfigError, match=f"cannot open socket://127.0.0.1:{port}: "
                                          "Connection refused"):
        open_serial(f"socket://127.0.0.1:{port}")


def _wait_readable(fd: int) -> None:
    # an event wait, not a sleep: returns as soon as the kernel has moved the bytes
    ready, _, _ = select.select([fd], [], [], 5.0)
    assert ready, "pty never delivered"


def test_a_pty_path_works_both_ways_and_a_closed_master_is_a_closed_transport():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    t = open_serial(path)
    try:
        os.write(master, b"abc\x00")
        _wait_readable(t.fileno())                # what the real-time loop sleeps on
        assert t.read_available() == b"abc\x00"
        assert t.write(b"xyz") == 3
        _wait_readable(master)
        assert os.read(master, 10) == b"xyz"
        os.close(master)
        os.close(slave)
        with pytest.raises(TransportClosedError, match="peer closed"):
            for _ in range(3):  # the hang-up shows at the next read
                t.read_available()
    finally:
        t.close()


def test_socket_transport_reads_what_the_server_sent():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    port = server.getsockname()[1]
    t = open_serial(f"socket://127.0.0.1:{port}")
    conn, _ = server.accept()
    try:
        conn.sendall(b"\x05\x53\x00")
        _wait_readable(t.fileno())
        assert t.read_available() == b"\x05\x53\x00"
        conn.close()
        _wait_readable(t.fileno())
        with pytest.raises(TransportClosedError):
            t.read_available()
    finally:
        t.close()
        server.close()


def test_a_write_cut_short_is_closed_with_a_zero_before_the_next_frame():
    import serial

    from groundstation.links.transports import SerialTransport
    from protocol.serial_frame import SerialFramer

    class SlowPort:
        def __init__(self):
            self.wire = bytearray()
            self.limit = None

        def write(self, data):
            if self.limit is not None:
                self.wire += data[:self.limit]
                self.limit = None
                raise serial.SerialTimeoutException("write timeout")
            self.wire += data
            return len(data)

    port = SlowPort()
    link = SerialTransport(port, "test://")
    framer = SerialFramer()
    first, second = framer.encode(0x50, bytes(11)), framer.encode(0x50, bytes(range(11)))
    port.limit = 5
    assert link.write(first) == 0 and link.short_writes == 1
    assert link.write(second) == len(second)
    rx = SerialFramer()
    rx.feed(bytes(port.wire))
    frames = []
    while (f := rx.next_frame()) is not None:
        frames.append(f)
    # only the torn frame is lost: the next one arrives whole
    assert [f.payload for f in frames] == [bytes(range(11))]
