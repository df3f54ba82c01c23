"""Datagram transports for MAVLink: UDP sockets in real time (``udpin:`` / ``udpout:``).

A datagram transport sends one packet at a time and returns what arrived as whole datagrams,
never blocking: ``send(data) -> bool``, ``receive() -> list[bytes]``, ``fileno()``, ``close()``.
The embedded vehicle's in-memory datagram endpoint has the same shape, so a lockstep flight
carries exactly the datagrams UDP would.

``udpin:HOST:PORT`` listens on HOST:PORT and answers whoever sent the last datagram (a GCS
cannot send before the vehicle has sent to it — FIELD-NOTES); ``udpout:HOST:PORT`` sends to
HOST:PORT from an ephemeral port and hears the answers there.
"""

from __future__ import annotations

import socket

from protocol.errors import ConfigError
from protocol.udp_url import parse_udp_url

#: Datagrams read per call at most (a 50 Hz stream of several messages, with room to spare).
MAX_DATAGRAMS = 256
#: The largest MAVLink 2 packet is 280 bytes; several may share a datagram.
MAX_DATAGRAM_BYTES = 65535


class UdpTransport:
    """A non-blocking UDP socket as a datagram transport (see the module docstring).

    Attributes
    ----------
    peer : tuple or None
        Where datagrams go (udpin: the last sender).
    datagrams_in, datagrams_out, send_failures : int
    """

    def __init__(self, url: str):
        mode, host, port = parse_udp_url(url, key="--mavlink")
        self.url = url
        self.mode = mode
        self.datagrams_in = self.datagrams_out = self.send_failures = 0
        try:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            if mode == "udpin":
                self._sock.bind((host, port))
                self.peer = None
            else:
                self._sock.bind(("0.0.0.0" if host not in ("127.0.0.1", "localhost")
                                 else "127.0.0.1", 0))
                self.peer = (socket.gethostbyname(host), port)
        except OSError as exc:
            raise ConfigError(f"cannot open {url}: {exc.strerror or exc}",
                              key="--mavlink") from None
        self._sock.setblocking(False)

    def fileno(self) -> int:
        return self._sock.fileno()

    @property
    def port(self) -> int:
        """The local port (the one the system chose for ``udpin:HOST:0``)."""
        return self._sock.getsockname()[1]

    def send(self, data: bytes) -> bool:
        """Send one datagram to the peer; False if there is none yet or the OS refused."""
        if self.peer is None:
            return False
        try:
            self._sock.sendto(data, self.peer)
        except (BlockingIOError, InterruptedError, ConnectionRefusedError):
            self.send_failures += 1  # a full buffer, or no one listening (ICMP): a lost packet
            return False
        except OSError:
            self.send_failures += 1
            return False
        self.datagrams_out += 1
        return True

    def receive(self) -> list[bytes]:
        """Every datagram that has arrived (possibly none); never blocks."""
        out = []
        for _ in range(MAX_DATAGRAMS):
            try:
                data, sender = self._sock.recvfrom(MAX_DATAGRAM_BYTES)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                continue  # the peer's port was closed when we last sent: keep listening
            except OSError:
                break
            if self.mode == "udpin":
                self.peer = sender
            out.append(data)
        self.datagrams_in += len(out)
        return out

    def close(self) -> None:
        self._sock.close()
