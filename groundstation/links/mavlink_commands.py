"""The MAVLink link's commands in flight: each COMMAND_LONG waits for its COMMAND_ACK, is sent
again every :data:`RETRY_US` and given up after
:data:`~groundstation.links.mavlink_health.ACK_TIMEOUT_US`; sans-IO (the link sends what this
says to send).  Counts: ``sent`` (every transmission), ``acked``, ``denied`` (acked but not
accepted), ``lost`` (given up)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as _m

from .mavlink_health import ACK_TIMEOUT_US

#: A command not acknowledged within this is sent again (and the pilot's repeats held back).
RETRY_US = 500_000


class PendingCommand:
    """A command waiting for its COMMAND_ACK (or for the vehicle to show it was done)."""

    __slots__ = ("command", "params", "target", "sent_us", "tries")

    def __init__(self, command: int, params: tuple, target: int, now_us: int):
        self.command, self.params, self.target = command, params, target
        self.sent_us, self.tries = now_us, 0


class CommandLedger:
    """See the module docstring."""

    def __init__(self):
        self._pending: dict[int, PendingCommand] = {}
        self._last_sent_us: dict[int, int] = {}
        self.sent = self.acked = self.lost = self.denied = 0

    def want(self, command: int, params: tuple, target: int, now_us: int, *,
             key: int | None = None) -> PendingCommand | None:
        """The command to send now, or None while the same one is waiting for its answer or
        went out less than :data:`RETRY_US` ago (the pilot asks every cycle until it is done)."""
        key = command if key is None else (command << 16) | key
        last = self._last_sent_us.get(key)
        if key in self._pending or last is not None and now_us - last < RETRY_US:
            return None
        self._last_sent_us[key] = now_us
        pending = PendingCommand(command, params, target, now_us)
        self._pending[key] = pending
        return pending

    def sending(self, pending: PendingCommand, now_us: int) -> int:
        """``pending`` goes out now; its try number (the COMMAND_LONG's confirmation)."""
        tries = pending.tries
        pending.sent_us = now_us
        pending.tries += 1
        self.sent += 1
        return tries

    def due(self, now_us: int) -> list[PendingCommand]:
        """The commands to send again now; those out of tries are given up (``lost``)."""
        out = []
        for key, pending in list(self._pending.items()):
            if now_us - pending.sent_us < RETRY_US:
                continue
            if pending.tries * RETRY_US >= ACK_TIMEOUT_US:
                del self._pending[key]
                self.lost += 1
            else:
                out.append(pending)
        return out

    def on_ack(self, ack) -> None:
        """A COMMAND_ACK: the oldest command it answers is done (IN_PROGRESS is not an end)."""
        pending = [key for key, p in self._pending.items() if p.command == ack.command]
        if ack.result == _m.MAV_RESULT_IN_PROGRESS or not pending:
            return
        del self._pending[pending[0]]
        self.acked += 1
        if ack.result != _m.MAV_RESULT_ACCEPTED:
            self.denied += 1
