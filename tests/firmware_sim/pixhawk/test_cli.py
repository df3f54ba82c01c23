"""``quadsim --vehicle pixhawk`` in-process: lockstep JSON, arguments, and the UDP bridge on a
fake wall clock (real loopback sockets, no sleeping)."""

from __future__ import annotations

import json
import socket

import pytest

from firmware_sim import cli, udp_bridge
from firmware_sim.pixhawk import PixhawkVehicle
from firmware_sim.scheduler import Scheduler, WallPacer
from protocol.mavlink import MavlinkCodec

from .gcs import BORGWARNER, M


class FakeWall:
    def __init__(self):
        self.ns = 0

    def sleep(self, s):
        self.ns += int(s * 1e9)

    def monotonic_ns(self):
        return self.ns


def test_lockstep_runs_the_pixhawk_alone_and_prints_its_stats(capsys):
    assert cli.main(["--vehicle", "pixhawk", "--lockstep", "--duration", "2", "--seed", "3"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["vehicle"] == "pixhawk" and stats["preset"] == "borgwarner"
    assert stats["control_steps"] == 500 and stats["armed"] is False
    assert stats["mavlink"]["sent"]["ATTITUDE"] == 100
    assert stats["mavlink"]["sent"]["HEARTBEAT"] == 6          # at 0, 1, 2 s from 1 and 154


@pytest.mark.parametrize("argv, text", [
    (["--vehicle", "pixhawk", "--tcp", "0"], "speaks MAVLink over UDP"),
    (["--vehicle", "pixhawk", "--estimator", "kth-kf"], "reports its estimate"),
    (["--vehicle", "pixhawk", "--mavlink", "udpout:127.0.0.1:0"], "port out of range"),
    (["--vehicle", "pixhawk", "--lockstep", "--duration", "1", "--mavlink",
      "udpin:127.0.0.1:0"], "cannot bridge"),
    (["--vehicle", "pixhawk", "--preset", "ae353", "--lockstep", "--duration", "1"],
     "needs a rotor preset"),
    (["--vehicle", "arduino", "--signing-key", "k"], "are for --vehicle pixhawk"),
])
def test_bad_arguments_are_one_line_and_status_2(argv, text, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert text in err and err.count("\n") == 1


def test_an_unreadable_or_empty_signing_key_is_one_line(tmp_path, capsys):
    empty = tmp_path / "empty.key"
    empty.write_text("\n")
    for path in (empty, tmp_path / "missing.key"):
        assert cli.main(["--vehicle", "pixhawk", "--lockstep", "--duration", "0.1",
                         "--signing-key", str(path)]) == 2
        err = capsys.readouterr().err
        assert "signing key" in err and err.count("\n") == 1


def test_the_udp_bridge_answers_whoever_sends_and_carries_datagrams_one_for_one():
    sched = Scheduler()
    vehicle = PixhawkVehicle(sched, BORGWARNER)
    bridge = udp_bridge.UdpBridge("udpin:127.0.0.1:0")
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.setblocking(False)
    gcs = MavlinkCodec(255, 190)
    wall = FakeWall()
    try:
        udp_bridge.attach_datagram_bridge(sched, vehicle.host, bridge)
        sched.run_until(1_500_000, WallPacer(sleep=wall.sleep, monotonic_ns=wall.monotonic_ns))
        assert bridge.datagrams_out == 0 and bridge.bytes_dropped > 0   # nobody to send to
        peer.sendto(gcs.encode(M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0,
                                                              0, 0)), bridge.local_address)
        sched.run_until(2_000_000, WallPacer(sleep=wall.sleep, monotonic_ns=wall.monotonic_ns))
        got = []
        while True:
            try:
                got.append(peer.recv(65535))
            except BlockingIOError:
                break
        for datagram in got:
            gcs.feed_datagram(datagram)
        msgs = gcs.parse(b"")
        assert len(msgs) == len(got) and gcs.stats.truncated == 0     # one packet each
        acks = [m for m in msgs if m.get_type() == "COMMAND_ACK"]
        assert acks and acks[0].command == 400 and acks[0].result == 0
        assert vehicle.commander.armed and bridge.datagrams_in == 1
    finally:
        bridge.close()
        peer.close()
