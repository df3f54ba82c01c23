"""A small MAVLink vehicle written from PROTOCOL.md §5 alone, for the ground station's link tests.

It is not the Pixhawk simulation (``firmware_sim.pixhawk``): a point that moves towards the last
position set-point, a HEARTBEAT at 1 Hz, ATTITUDE and LOCAL_POSITION_NED at 50 Hz, COMMAND_ACK
for every command (arming only in GUIDED), and what it was sent, for the tests to read.  Only
datagrams cross, through an in-memory pair.
"""

from __future__ import annotations

from collections import deque

from protocol.mavlink import MavlinkCodec, SigningKey, mavlink_messages

m = mavlink_messages()


class DatagramPipe:
    """One end of an in-memory datagram pair."""

    def __init__(self):
        self.inbox: deque[bytes] = deque()
        self.peer: DatagramPipe | None = None
        self.sent = 0
        self.closed = False

    def send(self, data: bytes) -> bool:
        self.peer.inbox.append(bytes(data))
        self.sent += 1
        return True

    def receive(self) -> list[bytes]:
        out = list(self.inbox)
        self.inbox.clear()
        return out

    def close(self) -> None:
        self.closed = True


def pipe_pair() -> tuple[DatagramPipe, DatagramPipe]:
    a, b = DatagramPipe(), DatagramPipe()
    a.peer, b.peer = b, a
    return a, b


class FakeMavlinkVehicle:
    """See the module docstring; :meth:`step_to` runs it to a time (µs)."""

    def __init__(self, end: DatagramPipe, *, signing: SigningKey | None = None,
                 epoch_us: int = 1_700_000_000_000_000):
        self.end = end
        self.codec = MavlinkCodec(1, 1, signing=signing)
        self.epoch_us = epoch_us
        self.mode = 0                  # STABILIZE until told
        self.armed = False
        self.system_status = m.MAV_STATE_STANDBY
        self.pos = [0.0, 0.0, 0.0]
        self.target = None
        self.received: list = []
        self.commands: list = []
        self.answer_commands = True
        self.silent = False
        self._t_us = 0
        self._next_hb_us = 0
        self._next_state_us = 0

    def step_to(self, t_us: int) -> None:
        for datagram in self.end.receive():
            self.codec.feed_datagram(datagram, now_unix_us=self.epoch_us + t_us)
            while (msg := self.codec.next_message()) is not None:
                self._on(msg, t_us)
        dt_s = (t_us - self._t_us) / 1e6
        self._t_us = t_us
        if self.target is not None and self.armed:
            for i in range(3):   # first order towards the target, 0.2 s
                self.pos[i] += (self.target[i] - self.pos[i]) * min(1.0, dt_s / 0.2)
        if self.silent:
            return
        if t_us >= self._next_hb_us:
            self._next_hb_us = t_us + 1_000_000
            base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                m.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
            self._put(self.codec.mav.heartbeat_encode(
                m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_GENERIC, base, self.mode,
                self.system_status), t_us)
        if t_us >= self._next_state_us:
            self._next_state_us = t_us + 20_000
            ms = t_us // 1000
            self._put(self.codec.mav.attitude_encode(ms, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0), t_us)
            self._put(self.codec.mav.local_position_ned_encode(
                ms, *self.pos, 1.0, 0.0, 0.0), t_us)

    def _put(self, message, t_us: int) -> None:
        self.end.send(self.codec.encode(message, now_unix_us=self.epoch_us + t_us))

    def _on(self, msg, t_us: int) -> None:
        self.received.append(msg)
        kind = msg.get_type()
        if kind == "SET_POSITION_TARGET_LOCAL_NED":
            self.target = [msg.x, msg.y, msg.z]
        elif kind == "COMMAND_LONG":
            self.commands.append(msg)
            if not self.answer_commands:
                return
            result = m.MAV_RESULT_ACCEPTED
            if msg.command == m.MAV_CMD_COMPONENT_ARM_DISARM:
                if msg.param1 == 1 and self.mode != 4:
                    result = m.MAV_RESULT_DENIED
                else:
                    self.armed = msg.param1 == 1
            elif msg.command == m.MAV_CMD_DO_SET_MODE:
                self.mode = int(msg.param2)
            self._put(self.codec.mav.command_ack_encode(msg.command, result), t_us)
