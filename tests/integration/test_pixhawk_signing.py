"""Signing on a real-time ``quadsim --vehicle pixhawk --signing-key FILE`` over UDP, with
pymavlink's own signing as the ground station: unsigned, wrong-key and replayed commands are
rejected and counted; one forged far-future packet does not lock the real ground station out.
"""

from __future__ import annotations

import hashlib
import select
import socket
import time

from pymavlink.dialects.v20 import common as mav

from .pixhawk_procs import start_quadsim, stop

PASSPHRASE = "film the car"
WAIT_S = 15.0


class Peer:
    """A pymavlink ground station on a UDP socket; signs with ``key`` (None: unsigned)."""

    def __init__(self, address, key: bytes | None, sock: socket.socket):
        self.address, self.sock = address, sock
        self.mav = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        self.mav.robust_parsing = True
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 1e5)

    def pack(self, message) -> bytes:
        data = message.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return data

    def send(self, message) -> bytes:
        data = self.pack(message)
        self.sock.sendto(data, self.address)
        return data


def arm(value: int):
    return mav.MAVLink_command_long_message(1, 1, 400, 0, value, 0, 0, 0, 0, 0, 0)


def acks(sock, parser, seconds: float, enough: int | None = None) -> list:
    """COMMAND_ACKs for arming that arrive within ``seconds`` (or until ``enough`` came)."""
    out, deadline = [], time.monotonic() + seconds
    while (left := deadline - time.monotonic()) > 0 and (enough is None or len(out) < enough):
        if select.select([sock], [], [], left)[0]:
            for m in parser.parse_buffer(sock.recv(65535)) or []:
                if m.get_type() == "COMMAND_ACK" and m.command == 400:
                    out.append(m)
    return out


def test_signing_rejects_unsigned_wrong_key_replayed_and_forged_packets(tmp_path):
    key_file = tmp_path / "signing.key"
    key_file.write_text(PASSPHRASE + "\n")
    key = hashlib.sha256(PASSPHRASE.encode()).digest()
    vehicle = start_quadsim("--mavlink", "udpin:127.0.0.1:0", "--signing-key", str(key_file),
                            "--duration", "120")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    listener = mav.MAVLink(None)
    listener.robust_parsing = True
    listener.signing.secret_key = key                      # verifies what the vehicle signs
    try:
        ready = select.select([vehicle.stdout], [], [], WAIT_S)[0]
        assert ready, "quadsim printed no endpoint"
        host, port = vehicle.stdout.readline().strip().removeprefix("udp:").rsplit(":", 1)
        address = (host, int(port))
        good = Peer(address, key, sock)
        good.send(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
        Peer(address, None, sock).send(arm(1))                      # unsigned
        Peer(address, b"\x07" * 32, sock).send(arm(1))              # the wrong key
        assert acks(sock, listener, 1.0) == []
        genuine = good.send(arm(1))
        got = acks(sock, listener, WAIT_S / 3, enough=1)
        assert [a.result for a in got] == [0] and got[0]._signed    # signed by the vehicle
        sock.sendto(genuine, address)                               # a replay
        forged = bytearray(good.pack(arm(0)))                       # never sent as is
        stamp = int.from_bytes(forged[-12:-6], "little") + 10 * 365 * 86400 * 100_000
        forged[-12:-6] = stamp.to_bytes(6, "little")                # far future, no key
        sock.sendto(bytes(forged), address)
        assert acks(sock, listener, 1.0) == []
        good.send(arm(0))                                           # still let in
        assert [a.result for a in acks(sock, listener, WAIT_S / 3, enough=1)] == [0]
    finally:
        sock.close()
        _, err = stop(vehicle)
    summary = err.strip().splitlines()[-1]
    assert "rejected 4 (unsigned 1, bad signature 2, replayed 1)" in summary, summary
    assert "armed False" in summary
