"""The air between emulated nRF24L01+ chips: who hears a frame, and what arrives.

A transmitting chip calls :meth:`Air.transmit` at the instant its packet ends on air.  The Air
finds the chip listening on that channel, data rate and address, passes the packet through the
loss model, lets the receiver decide (new, duplicate, FIFO full), and passes the receiver's ACK
back through the loss model at the ACK's own time.  Outcomes are computed at that one instant, in
the transmitter's process: no events are scheduled per frame.

Corruption is real: with a bit-error rate, the flips drawn for a frame are XOR-ed into its on-air
bit string (:func:`protocol.nrf24.encode_on_air`) and the receiver decodes it with the real CRC
(:func:`protocol.nrf24.decode_on_air`).  A flip inside the address means the receiver never
matched the address (the frame is simply not heard); elsewhere the CRC rejects the frame and the
receiver counts a CRC error, unless the CRC happens to pass, in which case the corrupted packet is
delivered exactly as a real chip would deliver it.

Not modelled: two transmitters colliding on air; several receivers on one address (the first
one attached answers); bit errors in the preamble.
"""

from __future__ import annotations

import bisect
from typing import TYPE_CHECKING

import numpy as np

from firmware_sim.radio.loss import LossProcess, LossSpec, parse_loss
from firmware_sim.radio.timing import T_STBY2A_US
from protocol.errors import ConfigError, DecodeError
from protocol.nrf24 import PCF_BITS, EsbPacket, decode_on_air, encode_on_air, esb_crc

if TYPE_CHECKING:
    from firmware_sim.radio.chip import Nrf24Chip

#: :meth:`Air.deliver_frame` result for a frame that reached a receiver but failed its CRC
CORRUPT = object()


class Air:
    """Radio propagation between chips, with loss, bit errors and a cuttable link.

    Parameters
    ----------
    rng : numpy.random.Generator
        The Air's one generator (the loss process spawns its children from it).
    loss : LossSpec or str
        The loss model, or its ``--loss`` string form.
    """

    def __init__(self, rng: np.random.Generator, loss: LossSpec | str = "none"):
        spec = parse_loss(loss) if isinstance(loss, str) else loss
        self.loss = LossProcess(spec, rng)
        self._chips: list[Nrf24Chip] = []
        #: per sender, the chips on its channel, data rate and address width (configs are frozen)
        self._peers: dict[Nrf24Chip, list[Nrf24Chip]] = {}
        self._edges: list[float] = []       # sorted cut/restore instants; odd count inside = cut
        #: A radio that may answer before the addressed receiver (firmware_sim.radio.attacker)
        self.intruder = None

    # -- wiring and link control ------------------------------------------------------------
    def attach(self, chip: Nrf24Chip) -> None:
        self._chips.append(chip)
        self._peers.clear()

    def cut(self, t_us: float) -> None:
        """From ``t_us`` on, every frame overlapping the cut is lost.

        Cuts and restores may be scheduled ahead of time, in time order.
        """
        self._set_edge(t_us, cut=True)

    def restore(self, t_us: float) -> None:
        """From ``t_us`` on, frames go through the loss model again."""
        self._set_edge(t_us, cut=False)

    def _set_edge(self, t_us: float, *, cut: bool) -> None:
        if self._edges and t_us < self._edges[-1]:
            raise ConfigError(f"link {'cut' if cut else 'restore'} at {t_us:g} µs is before the "
                              f"last change at {self._edges[-1]:g} µs", source="air", key="cut")
        if self._cut_at(t_us) != cut:
            self._edges.append(float(t_us))

    def _cut_at(self, t_us: float) -> bool:
        return bisect.bisect_right(self._edges, t_us) % 2 == 1

    def link_up(self, t_start_us: float, t_end_us: float) -> bool:
        """True when no cut overlaps ``[t_start_us, t_end_us]``."""
        edges = self._edges
        if not edges:
            return True
        i = bisect.bisect_right(edges, t_start_us)
        return i % 2 == 0 and (i == len(edges) or edges[i] > t_end_us)

    # -- frames -----------------------------------------------------------------------------
    def deliver_frame(self, packet: EsbPacket, t_start_us: float, t_end_us: float,
                      tx_crc_bytes: int, rx_crc_bytes: int, address_width: int):
        """What one frame turns into at its receiver.

        Returns
        -------
        EsbPacket, None or CORRUPT
            The packet as decoded (normally ``packet`` itself), None when it was not heard at all,
            :data:`CORRUPT` when the receiver saw it and its CRC failed.
        """
        if not self.link_up(t_start_us, t_end_us) or self.loss.frame_lost(t_start_us):
            return None
        mask = 0
        if self.loss.ber:
            n_bits = 8 * (address_width + len(packet.payload) + tx_crc_bytes) + PCF_BITS
            mask = self.loss.error_mask(n_bits)
            if mask >> (n_bits - 8 * address_width):
                return None                   # address not matched: never heard
        if mask == 0 and tx_crc_bytes == rx_crc_bytes:
            return packet
        bits, n_bits = encode_on_air(packet, tx_crc_bytes)
        try:
            return decode_on_air(bits ^ mask, n_bits, address_width=address_width,
                                 crc_size=rx_crc_bytes)
        except DecodeError:
            return CORRUPT

    def transmit(self, sender: Nrf24Chip, packet: EsbPacket, crc: int, t_end_us: float):
        """The packet ``sender`` just finished sending: reach a receiver, bring back its ACK.

        Parameters
        ----------
        sender : Nrf24Chip
            The transmitting chip (counts CRC errors on the ACK).
        packet : EsbPacket
            The packet as sent.
        crc : int
            Its CRC (the receiver's duplicate check compares it).
        t_end_us : float
            When the packet ends on air.

        Returns
        -------
        tuple of (bytes, float) or None
            ``(ack_payload, t_ack_end_us)`` when the ACK reached the sender intact (payload
            empty for a plain ACK), else None.
        """
        cfg = sender.config
        t_start = t_end_us - sender.timing.airtime[len(packet.payload)]
        receiver, pipe = self._receiver_for(sender, packet.address, t_start)
        if receiver is None:
            return None
        rx_crc_bytes = receiver.config.crc_bytes
        # no bit can flip: a frame arrives as sent or not at all, so the bits need not be
        # built (the draws are deliver_frame's, in its order)
        exact = not self.loss.ber and rx_crc_bytes == cfg.crc_bytes
        if exact:
            if not self.link_up(t_start, t_end_us) or self.loss.frame_lost(t_start):
                return None
            heard = packet
        else:
            heard = self.deliver_frame(packet, t_start, t_end_us, cfg.crc_bytes, rx_crc_bytes,
                                       cfg.address_width)
            if heard is None:
                return None
            if heard is CORRUPT:
                receiver.stats.crc_errors += 1
                return None
            if heard is not packet:              # corrupted, yet the CRC passed
                crc = esb_crc(heard.address, heard.pcf(), heard.payload, rx_crc_bytes)
        ack_payload = receiver.accept(heard, crc, pipe, t_end_us)
        if self.intruder is not None:
            ack_payload = self.intruder.answer(heard, ack_payload, t_end_us)
        if ack_payload is None:
            return None
        return self._ack_back(sender, receiver, packet, ack_payload, t_end_us, exact)

    def _ack_back(self, sender: Nrf24Chip, receiver: Nrf24Chip, packet: EsbPacket,
                  ack_payload: bytes, t_end_us: float, exact: bool):
        """The receiver's ACK on its way to ``sender``: see :meth:`transmit`'s return."""
        t_ack_start = t_end_us + T_STBY2A_US
        t_ack_end = t_ack_start + receiver.timing.airtime[len(ack_payload)]
        if exact:
            if not self.link_up(t_ack_start, t_ack_end) or self.loss.frame_lost(t_ack_start):
                return None
            return ack_payload, t_ack_end
        cfg = sender.config
        ack = EsbPacket(address=packet.address, pid=packet.pid, no_ack=False,
                        payload=ack_payload)
        back = self.deliver_frame(ack, t_ack_start, t_ack_end, receiver.config.crc_bytes,
                                  cfg.crc_bytes, cfg.address_width)
        if back is None:
            return None
        if back is CORRUPT:
            sender.stats.crc_errors += 1
            return None
        return back.payload, t_ack_end

    def _receiver_for(self, sender: Nrf24Chip, address: bytes, t_start_us: float):
        peers = self._peers.get(sender)
        if peers is None:
            peers = self._peers[sender] = self._same_air(sender)
        for chip in peers:
            pipe = chip.hears(address, t_start_us)
            if pipe is not None:
                return chip, pipe
        return None, None

    def _same_air(self, sender: Nrf24Chip) -> list[Nrf24Chip]:
        cfg = sender.config
        return [chip for chip in self._chips if chip is not sender
                and chip.config.channel == cfg.channel
                and chip.config.data_rate_bps == cfg.data_rate_bps
                and chip.config.address_width == cfg.address_width]
