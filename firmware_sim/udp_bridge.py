"""The MAVLink vehicle's real-time side: whole datagrams between a UDP socket and the vehicle's
in-memory datagram link (``vehicle.host``), one for one (the byte-stream bridges are in
:mod:`firmware_sim.realtime`)."""

from __future__ import annotations

import socket

from firmware_sim.realtime import POLL_PERIOD_US
from firmware_sim.scheduler import Scheduler
from protocol.udp_url import parse_udp_url


class UdpBridge:
    """A UDP socket standing in for the ground station's end of a vehicle's datagram link.

    ``udpout:HOST:PORT`` sends to HOST:PORT from an ephemeral port (the peer listens there,
    e.g. ``udpin:`` in MAVProxy or the ground station); ``udpin:HOST:PORT`` binds HOST:PORT and
    waits to be sent to.  Either way every address that sends to it is answered too: each
    outgoing datagram goes to the ``udpout`` target and to every peer heard from within
    :data:`PEER_TIMEOUT_US` (at most :data:`MAX_PEERS` of them, the most recent).

    Parameters
    ----------
    url : str
        ``udpout:HOST:PORT`` or ``udpin:HOST:PORT`` (``udp:`` is ``udpin:``).
    """

    #: A peer silent this long (simulated = wall µs in real time) is no longer sent to.
    PEER_TIMEOUT_US = 10_000_000
    MAX_PEERS = 8

    def __init__(self, url: str):
        scheme, host, port_no = parse_udp_url(url)
        self.closed = False
        self.endpoint = url
        self.bytes_in = self.bytes_out = self.bytes_dropped = 0
        self.datagrams_in = self.datagrams_out = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self.target: tuple[str, int] | None = None
        if scheme == "udpout":
            self._sock.bind(("127.0.0.1" if host.startswith("127.") else "0.0.0.0", 0))
            self.target = (host, port_no)
        else:
            self._sock.bind((host, port_no))
        self.local_address = self._sock.getsockname()
        self._peers: dict[tuple[str, int], int] = {}

    def read(self, now_us: int) -> list[bytes]:
        """Every datagram waiting on the socket (never blocks); remembers who sent it."""
        out = []
        while True:
            try:
                data, addr = self._sock.recvfrom(65_535)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:                  # ICMP port unreachable from an earlier send
                continue
            self._peers.pop(addr, None)
            self._peers[addr] = now_us
            while len(self._peers) > self.MAX_PEERS:
                self._peers.pop(next(iter(self._peers)))
            self.datagrams_in += 1
            self.bytes_in += len(data)
            out.append(data)

    def peers(self, now_us: int) -> list[tuple[str, int]]:
        """Where a datagram goes now: the target, then the peers heard from lately."""
        live = [a for a, t in self._peers.items() if now_us - t <= self.PEER_TIMEOUT_US]
        return ([self.target] if self.target is not None else []) + \
            [a for a in live if a != self.target]

    def send(self, datagram: bytes, now_us: int) -> None:
        """Send to every peer (lost, and counted, while there is none or a send fails)."""
        peers = self.peers(now_us)
        if not peers:
            self.bytes_dropped += len(datagram)
            return
        for addr in peers:
            try:
                self._sock.sendto(datagram, addr)
            except OSError:                  # nobody listening yet, or a full buffer
                self.bytes_dropped += len(datagram)
                continue
            self.datagrams_out += 1
            self.bytes_out += len(datagram)

    def close(self) -> None:
        self._sock.close()


def attach_datagram_bridge(scheduler: Scheduler, host, bridge: UdpBridge) -> None:
    """Move datagrams both ways between ``host`` (the vehicle's datagram link, the ground
    station's end) and ``bridge``: what the vehicle sends goes out as it lands; the socket is
    read by a 1 kHz task."""

    def out() -> None:
        now = scheduler.now_us()
        for datagram in host.receive():
            bridge.send(datagram, now)

    def pump(now_us: int) -> None:
        for datagram in bridge.read(now_us):
            host.send(datagram)

    host.add_listener(out)
    scheduler.every(POLL_PERIOD_US, pump, priority=-20, name="udp-bridge-poll")
