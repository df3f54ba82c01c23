"""The TUI's flight core: the flight session in a process of its own, where rendering cannot
starve it.

The screen (textual) and the control loop used to share one interpreter: a redraw holding the
GIL delayed answers by up to 84 ms (132 ms with a core busy), measured on a two-core machine.
Here the session runs on the one wall-clock loop (:mod:`groundstation.realtime`) in a child
process, ``python -m groundstation.tui.core FD``, which talks to the screen over a Unix socket
pair (:mod:`.channel`):

* screen → core: :class:`Press`, :class:`SetCut`, :class:`QuitNow`;
* core → screen: :class:`Started`, then :class:`Update` (the newest
  :class:`~groundstation.tui.status.FlightStatus` at :data:`STATUS_HZ`, and every session event
  but the per-cycle ones, at once after a key), and :class:`Finished` with the result.

The core never waits for the screen (a screen that stops reading loses status updates, not
cycles).  It is started in a session of its own, so a terminal's Ctrl+C or hang-up reaches only
the screen, which relays them; if the screen dies, the socket closes and the core stops safely
(kills the motors if they may be running, then ends).  SIGTERM does the same.
"""

from __future__ import annotations

import os
import signal
import socket
import sys

from protocol.blas_threads import one_blas_thread
from protocol.errors import QuadstackError

from ..events import CycleAnswered, FlightEvent
from ..flight import FlightSpec
from .channel import Channel, ChannelClosed
from .messages import Finished, Press, QuitNow, SetCut, Started, Update
from .status import take_status

#: Status updates per second to the screen.
STATUS_HZ = 20


class CoreService:
    """What the core does between polls: the screen's requests and the updates it gets."""

    def __init__(self, flight, channel: Channel):
        self.flight = flight
        self.session = flight.session
        self.channel = channel
        self.outbox: list[FlightEvent] = []
        self._status_period_us = round(1e6 / STATUS_HZ)
        self._status_due_us = 0
        self._urgent = False
        self.quit_reason: str | None = None
        self.session.subscribe(self._queue)

    def _queue(self, event: FlightEvent) -> None:
        if type(event) is not CycleAnswered:
            self.outbox.append(event)

    def __call__(self, now_us: int) -> None:
        session = self.session
        try:
            for message in self.channel.receive():
                self._handle(message, now_us)
        except ChannelClosed:
            self.quit_reason = self.quit_reason or "the screen went away"
        if self.quit_reason is not None:
            session.quit_now(now_us, self.quit_reason)
        if now_us >= self._status_due_us or self._urgent:
            self._status_due_us = now_us + self._status_period_us
            self._urgent = False
            self.send_update(now_us)

    def send_update(self, now_us: int) -> None:
        cut = self.flight.opened.cut
        status = take_status(self.session, now_us, link_cut=cut is not None and cut.cut)
        events, self.outbox = tuple(self.outbox), []
        try:
            # events are never dropped; a status that cannot go now is superseded by the next
            self.channel.send(Update(status, events), droppable=not events)
        except ChannelClosed:
            self.quit_reason = self.quit_reason or "the screen went away"

    def _handle(self, message, now_us: int) -> None:
        session = self.session
        if isinstance(message, Press):
            session.press(message.key, now_us)
            self._urgent = True
        elif isinstance(message, SetCut):
            set_link_cut(self.flight, message.cut, now_us)
            self._urgent = True
        elif isinstance(message, QuitNow):
            self.quit_reason = message.reason


def set_link_cut(flight, cut: bool, now_us: int) -> None:
    """The debug switch (F9): cut or restore the link at the laptop, and say so in the log."""
    switch = flight.opened.cut
    if switch is None or switch.cut == cut:
        return
    switch.set(cut)
    flight.session.note("debug: link CUT at the laptop (no bytes either way)" if cut
                        else "debug: link restored", now_us)


def serve(spec: FlightSpec, channel: Channel) -> int:
    """Build and fly ``spec`` (a FlightSpec, or any plan whose ``build()`` gives a flight: a
    follow flight), serving the screen on ``channel``; the exit status."""
    try:
        flight = spec.build()
    except QuadstackError as exc:
        channel.send(Finished(None, str(exc)))
        return 2
    service = CoreService(flight, channel)

    def on_term(_signum, _frame):
        service.quit_reason = service.quit_reason or "SIGTERM"

    signal.signal(signal.SIGTERM, on_term)
    result, error = None, None
    try:
        channel.send(Started(flight.opened.label, flight.opened.cut is not None))
        flight.run(service=service, wake_fds=(channel.fileno(),))
    except BaseException as exc:  # noqa: BLE001 - reported to the screen, then re-raised
        error = f"flight core stopped: {exc!r}"
        raise
    finally:
        flight.close("stopped")
        service.send_update(flight.session.now_us or 0)
        try:
            result = flight.result()
        except BaseException:  # noqa: BLE001 - the screen still hears that it ended
            result = None
        try:
            channel.send(Finished(result, error or flight.session.error))
            channel.flush()
        except ChannelClosed:
            pass
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m groundstation.tui.core FD``: the screen passes its socket's fd; the first
    message on it is the :class:`~groundstation.flight.FlightSpec`."""
    argv = sys.argv[1:] if argv is None else argv
    one_blas_thread()     # the screen's process and quadsim need the other core
    # the terminal's signals are the screen's to relay
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    channel = Channel(socket.socket(fileno=int(argv[0])))
    spec = _first_message(channel)
    if spec is None:
        return 2
    try:
        return serve(spec, channel)
    finally:
        channel.close()


def _first_message(channel: Channel) -> FlightSpec | None:
    import select

    while True:
        select.select([channel], [], [])
        try:
            messages = channel.receive()
        except ChannelClosed:
            return None
        if messages:
            channel.unread(messages[1:])
            return messages[0]


if __name__ == "__main__":  # pragma: no cover
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
