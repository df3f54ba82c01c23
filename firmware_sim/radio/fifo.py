"""The chip's two 3-level FIFOs.

The TX FIFO holds what the chip will send: payloads to transmit in PTX mode, ACK payloads (each
tagged with its pipe) in PRX mode.  It is one physical FIFO, which is why RF24's
``stopListening()`` flushes it when ACK payloads are on: left-over ACK payloads would otherwise
go out as packets.  An ACK payload that has been sent once stays in its slot, *in flight*, until
the next new packet on its pipe shows that the transmitter got it (datasheet §7.9.4: "the TX_DS
IRQ for the ACK packet payload is asserted after a new packet from PTX is received").

The RX FIFO holds received payloads with the pipe they came in on.
"""

from __future__ import annotations

from collections import deque

from firmware_sim.radio.timing import FIFO_DEPTH


class TxEntry:
    """One TX FIFO slot: a payload and, for an ACK payload, its pipe (None in PTX use)."""

    __slots__ = ("pipe", "payload")

    def __init__(self, pipe: int | None, payload: bytes):
        self.pipe = pipe
        self.payload = payload


class TxFifo:
    """Three slots, oldest first; ACK payloads in flight keep their slot."""

    __slots__ = ("_slots", "_in_flight")

    def __init__(self):
        self._slots: list[TxEntry] = []
        self._in_flight: dict[int, TxEntry] = {}

    def __len__(self) -> int:
        return len(self._slots)

    def full(self) -> bool:
        return len(self._slots) >= FIFO_DEPTH

    def push(self, entry: TxEntry) -> bool:
        """Add ``entry``; a write to a full FIFO is ignored by the chip (returns False)."""
        if len(self._slots) >= FIFO_DEPTH:
            return False
        self._slots.append(entry)
        return True

    def head(self) -> TxEntry | None:
        return self._slots[0] if self._slots else None

    def pop_head(self) -> None:
        if self._slots:
            self._slots.pop(0)

    def flush(self) -> None:
        self._slots.clear()
        self._in_flight.clear()

    def in_flight(self, pipe: int) -> TxEntry | None:
        """The ACK payload last sent on ``pipe`` and not yet confirmed, if any."""
        return self._in_flight.get(pipe)

    def next_ack_payload(self, pipe: int) -> TxEntry | None:
        """A new packet arrived on ``pipe``: retire the payload in flight, send the next one.

        Returns the oldest payload queued for ``pipe`` (now in flight), or None for an empty ACK.
        """
        done = self._in_flight.pop(pipe, None)
        if done is not None:
            self._slots.remove(done)
        for entry in self._slots:
            if entry.pipe == pipe:
                self._in_flight[pipe] = entry
                return entry
        return None


class RxFifo(deque):
    """Three slots of ``(pipe, payload)``, oldest first.

    A deque itself, so that ``len()`` and truth, which the firmware asks several times a
    loop, cost no Python call.
    """

    __slots__ = ()

    def full(self) -> bool:
        return len(self) >= FIFO_DEPTH

    def push(self, pipe: int, payload: bytes) -> None:
        self.append((pipe, payload))

    def head_pipe(self) -> int | None:
        return self[0][0] if self else None

    def take(self) -> tuple[int, bytes] | None:
        """Remove and return the oldest slot, None when empty."""
        return self.popleft() if self else None

    def flush(self) -> None:
        self.clear()
