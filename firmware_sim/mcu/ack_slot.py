"""At most one PWM payload waiting in the ground radio's TX FIFO (PROTOCOL.md §3).

RF24 offers only ``writeAckPayload`` (append to the 3-deep TX FIFO) and ``flush_tx`` (empty it);
there is no "replace the queued one".  Over-queued ACK payloads make every answer two or three
cycles stale (FIELD-NOTES: RF24's ACK payloads), so a newer payload must *replace* an older
one that has not gone out yet, and the only way to drop that older one is to flush the FIFO and
write the newer one.

The firmware cannot read the FIFO's contents, so it keeps the bookkeeping itself: a payload
written to the FIFO is *unsent* until a new packet arrives, because the chip attaches the oldest
queued payload to the ACK of the next new packet (duplicates are answered with the payload
already in flight and do not reach the RX FIFO).  For that inference to be exact the caller must
empty the RX FIFO just before :meth:`AckPayloadSlot.offer` (a packet already waiting there arrived
*before* the new payload was written, so it cannot have carried it away) and call
:meth:`AckPayloadSlot.packet_arrived` for every packet it reads.

The price of a flush: the payload in flight (already sent once, not yet confirmed by a new
packet) goes too, so if the drone missed that ACK its retransmission gets an empty ACK.  That
payload answered an older cycle than the one replacing it, so the drone loses nothing newer.
"""

from __future__ import annotations

from firmware_sim.radio import Nrf24Chip


class AckPayloadSlot:
    """Keeps one unsent ACK payload for ``pipe``, a newer one replacing an older one.

    Attributes
    ----------
    queued : int
        Payloads written to the chip.
    replaced : int
        Payloads dropped unsent because a newer one came.
    refused : int
        Payloads the chip refused (TX FIFO full; cannot happen with this policy, counted anyway).
    unsent : bool
        A payload is in the FIFO and has not yet ridden on an ACK.
    """

    def __init__(self, chip: Nrf24Chip, pipe: int = 1):
        self._chip = chip
        self._pipe = pipe
        self.unsent = False
        self.queued = self.replaced = self.refused = 0

    def packet_arrived(self) -> None:
        """A new packet was read from the RX FIFO: the unsent payload rode on its ACK."""
        self.unsent = False

    def offer(self, payload: bytes) -> bool:
        """Queue ``payload`` for the next ACK, replacing one not yet sent.

        Empty the RX FIFO (calling :meth:`packet_arrived` for each packet) just before.
        """
        if self.unsent:
            self._chip.flush_tx()
            self.replaced += 1
            self.unsent = False
        if not self._chip.write_ack_payload(self._pipe, payload):
            self.refused += 1
            return False
        self.queued += 1
        self.unsent = True
        return True
