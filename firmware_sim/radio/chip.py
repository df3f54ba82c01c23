"""One emulated nRF24L01+, as firmware sees it through the RF24 Arduino library.

Method names follow RF24 in snake case.  ``write()`` is a generator that blocks the calling
process for exactly as long as ``RF24::write()`` would: use ``ok = yield from radio.write(data)``
inside a process started with :meth:`firmware_sim.scheduler.Scheduler.spawn`.

Behaviour reproduced (datasheet v1.0 §7 and RF24 ``RF24.cpp``):

* ``write()`` uploads the payload, settles 130 µs, sends; without an ACK it waits out ARD and
  retransmits with the same PID, up to ARC times, then raises MAX_RT.  RF24's ``write()`` then
  flushes the TX FIFO, so the payload is gone and the next ``write()`` is a new packet (new PID).
  An ACK that ends later than ARD after the packet is missed (the datasheet's rule "ARD must
  cover the startup time and the ACK's time on air"), so long ACK payloads at 250 kbps need a
  long ARD.  A zero-length ``write()`` sends one 0x00 byte, as RF24 does.
* the receiver checks, in order: a free RX FIFO slot (it demodulates into the slot, so with the
  FIFO full the packet is dropped and *not* ACKed), then PID + CRC against the last packet on that
  pipe: equal means a retransmission whose ACK was lost, discarded but ACKed again with the same
  ACK payload as before.
* ACK payloads: a new packet on a pipe retires the payload in flight on that pipe (it is now
  known delivered) and the ACK carries the oldest payload queued for that pipe, which stays in
  its TX FIFO slot until the next new packet.  So a reply written after packet n rides on the ACK
  of packet n + 1 at the earliest, and ``write_ack_payload`` fails once three are pending.
* ``stop_listening()`` flushes the TX FIFO when ACK payloads are enabled (RF24 does).
* an ACK payload reaching the transmitter lands in its RX FIFO (pipe 0); with that FIFO full the
  ACK is not received (assumed the same rule as on the receiver), so ``write()`` retries.
* after a power cycle the PID counter restarts: a first packet equal in PID and CRC to the last one
  the receiver took is discarded as a duplicate, yet ACKed, so ``write()`` returns True.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from firmware_sim.radio.air import Air
from firmware_sim.radio.fifo import RxFifo, TxEntry, TxFifo
from firmware_sim.radio.timing import FIFO_DEPTH, T_STBY2A_US, RadioConfig, Timing
from firmware_sim.scheduler import Scheduler
from protocol.errors import QuadstackError
from protocol.nrf24 import MAX_PAYLOAD_LEN, EsbPacket, esb_crc

#: RX_ADDR_P0..P5 reset values, in RF24 (LSByte-first) order; pipes 2–5 hold only their LSByte
_RESET_RX_ADDR = {0: b"\xe7" * 5, 1: b"\xc2" * 5, 2: b"\xc3", 3: b"\xc4", 4: b"\xc5", 5: b"\xc6"}


class RadioUsageError(QuadstackError, RuntimeError):
    """The firmware drove the chip in a way the real one cannot do (a firmware bug)."""


@dataclass
class RadioStats:
    """Counters of one chip."""

    sent: int = 0               # write() calls
    acked: int = 0              # write() returned True
    lost: int = 0               # write() returned False (MAX_RT)
    retransmits: int = 0
    received: int = 0           # new packets put in the RX FIFO
    crc_errors: int = 0         # frames that reached this chip and failed the CRC
    duplicates: int = 0         # retransmissions discarded (and ACKed again)
    rx_fifo_overflows: int = 0  # frames dropped because the RX FIFO was full
    ack_payloads_sent: int = 0  # distinct ACK payloads put on air
    tx_fifo_full: int = 0       # write_ack_payload()/write() refused by a full TX FIFO

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class Nrf24Chip:
    """An nRF24L01+ on a scheduler, attached to an :class:`~firmware_sim.radio.air.Air`.

    Parameters
    ----------
    scheduler : Scheduler
        Supplies the time and the :attr:`rx_signal`.
    air : Air
        Where frames go.
    config : RadioConfig, optional
        Channel, data rate, retries...; PROTOCOL.md §1 defaults.
    name : str
        For signals and messages.

    Attributes
    ----------
    rx_signal : Signal
        Fires whenever a payload lands in the RX FIFO; a receiving MCU process can
        ``yield chip.rx_signal`` instead of polling (or, with :meth:`add_rx_listener`, be
        called when it does: the IRQ line wired to an interrupt).
    stats : RadioStats
        Counters.
    """

    def __init__(self, scheduler: Scheduler, air: Air, config: RadioConfig | None = None,
                 *, name: str = "nrf24"):
        self.config = config if config is not None else RadioConfig()
        self.timing = Timing(self.config)
        self.name = name
        self.stats = RadioStats()
        self.rx_signal = scheduler.signal(f"{name}.rx")
        self._rx_listeners: list = []
        self._sched = scheduler
        self._air = air
        self._tx = TxFifo()
        self._rx = RxFifo()
        self._power_on_state()
        air.attach(self)

    def _power_on_state(self) -> None:
        width = self.config.address_width
        self._rx_addr = {p: a[:width] for p, a in _RESET_RX_ADDR.items()}
        self._enabled = {0, 1}           # RF24 begin(): EN_RXADDR = pipes 0 and 1
        self._p0_reading = False
        self._tx_on_air: bytes | None = None
        self._listen_map: dict[bytes, int] = {}
        self._listening = False
        self._writing = False
        self._rx_ready_us = 0.0
        self._busy_until_us = 0.0
        self._pid = 0
        self._last_rx: dict[int, tuple[int, int]] = {}
        self._tx.flush()
        self._rx.flush()

    def add_rx_listener(self, callback) -> None:
        """Call ``callback()`` whenever a payload lands in the RX FIFO (after
        :attr:`rx_signal` fires)."""
        self._rx_listeners.append(callback)

    def _rx_ready(self) -> None:
        self.rx_signal.fire()
        for callback in self._rx_listeners:
            callback()

    def power_cycle(self) -> None:
        """Lose power and come back: registers, FIFOs, PID counter and duplicate memory reset."""
        self._power_on_state()

    # -- addresses and modes ----------------------------------------------------------------
    def _check_address(self, address: bytes) -> bytes:
        address = bytes(address)
        if len(address) != self.config.address_width:
            raise RadioUsageError(f"{self.name}: address {address!r} is not "
                                  f"{self.config.address_width} bytes")
        return address

    def _check_pipe(self, pipe: int) -> int:
        if not 0 <= pipe <= 5:
            raise RadioUsageError(f"{self.name}: no pipe {pipe!r}; pipes are 0..5")
        return pipe

    def open_writing_pipe(self, address: bytes) -> None:
        """Set the address written to (bytes as given to RF24: least significant first)."""
        self._tx_on_air = self._check_address(address)[::-1]

    def open_reading_pipe(self, pipe: int, address: bytes) -> None:
        """Listen on ``address``; pipes 2–5 take only its first byte, the rest is pipe 1's."""
        address = self._check_address(address)
        self._check_pipe(pipe)
        self._rx_addr[pipe] = address if pipe < 2 else address[:1]
        self._enabled.add(pipe)
        if pipe == 0:
            self._p0_reading = True
        self._update_listen_map()

    def close_reading_pipe(self, pipe: int) -> None:
        self._enabled.discard(self._check_pipe(pipe))
        if pipe == 0:
            self._p0_reading = False
        self._update_listen_map()

    def _update_listen_map(self) -> None:
        p1_high = self._rx_addr[1][1:]
        on_air = {}
        for pipe in sorted(self._enabled):
            address = self._rx_addr[pipe] if pipe < 2 else self._rx_addr[pipe] + p1_high
            on_air.setdefault(address[::-1], pipe)
        self._listen_map = on_air

    def start_listening(self) -> None:
        """Enter RX mode; it can receive once the 130 µs settling is over."""
        if not self._p0_reading:
            self._enabled.discard(0)
        self._update_listen_map()
        self._listening = True
        self._rx_ready_us = self._sched.now_us() + T_STBY2A_US

    def stop_listening(self) -> None:
        """Leave RX mode; with ACK payloads on, flush the TX FIFO (queued ACK payloads vanish)."""
        self._listening = False
        if self.config.ack_payloads:
            self._tx.flush()
        self._enabled.add(0)             # RF24 reopens pipe 0 for the ACKs of its writes

    @property
    def listening(self) -> bool:
        return self._listening

    # -- FIFOs ------------------------------------------------------------------------------
    def available(self) -> bool:
        return bool(self._rx)

    def available_pipe(self) -> int | None:
        """The pipe of the oldest payload in the RX FIFO, None when it is empty."""
        return self._rx.head_pipe()

    def read(self) -> bytes:
        """Take the oldest payload from the RX FIFO."""
        item = self._rx.take()
        if item is None:
            raise RadioUsageError(f"{self.name}: read() with an empty RX FIFO; check available()")
        return item[1]

    def rx_fifo_full(self) -> bool:
        return len(self._rx) >= FIFO_DEPTH

    def tx_fifo_full(self) -> bool:
        return self._tx.full()

    def write_ack_payload(self, pipe: int, payload: bytes) -> bool:
        """Queue ``payload`` (up to 32 bytes) for the ACK of the next new packet on ``pipe``.

        Returns False, and queues nothing, when the TX FIFO is already full or ACK payloads are off.
        """
        self._check_pipe(pipe)
        if not self.config.ack_payloads:
            return False
        if not self._tx.push(TxEntry(pipe, bytes(payload[:MAX_PAYLOAD_LEN]))):
            self.stats.tx_fifo_full += 1
            return False
        return True

    def flush_tx(self) -> None:
        self._tx.flush()

    def flush_rx(self) -> None:
        self._rx.flush()

    # -- receiving (called by the Air at the instant a frame ends) --------------------------
    def hears(self, address_on_air: bytes, t_start_us: float) -> int | None:
        """The pipe a frame to ``address_on_air`` starting at ``t_start_us`` would land on."""
        if (not self._listening or t_start_us < self._rx_ready_us
                or t_start_us < self._busy_until_us):
            return None
        return self._listen_map.get(address_on_air)

    def accept(self, packet: EsbPacket, crc: int, pipe: int, t_end_us: float) -> bytes | None:
        """Take a packet that passed its CRC; return the ACK payload (b"" plain) or None: no ACK."""
        rx, stats = self._rx, self.stats
        if len(rx) >= FIFO_DEPTH:
            stats.rx_fifo_overflows += 1
            return None
        seen = (packet.pid, crc)
        if self._last_rx.get(pipe) == seen:
            stats.duplicates += 1
            entry = self._tx.in_flight(pipe)
        else:
            self._last_rx[pipe] = seen
            rx.push(pipe, packet.payload)
            stats.received += 1
            entry = self._tx.next_ack_payload(pipe) if self.config.ack_payloads else None
            if entry is not None:
                stats.ack_payloads_sent += 1
            self._rx_ready()
        ack_payload = entry.payload if entry is not None else b""
        # turnaround, the ACK, and the turnaround back to RX: deaf meanwhile
        self._busy_until_us = t_end_us + 2 * T_STBY2A_US + self.timing.airtime[len(ack_payload)]
        return ack_payload

    # -- transmitting -----------------------------------------------------------------------
    def write(self, payload: bytes):
        """Send ``payload`` (≤ 32 bytes) and block until ACKed or MAX_RT, like ``RF24::write()``.

        A generator: ``ok = yield from chip.write(payload)``.  Returns True when an ACK came back
        (any ACK payload is then in the RX FIFO), False after ARC retransmissions went unanswered.
        """
        if self._listening:
            raise RadioUsageError(f"{self.name}: write() while listening; stop_listening() first")
        if self._tx_on_air is None:
            raise RadioUsageError(f"{self.name}: write() before open_writing_pipe()")
        if self._writing:
            raise RadioUsageError(f"{self.name}: write() while another write() is blocking")
        self._writing = True
        # one generator, not a wrapper around another: every resumption of the MCU's loop
        # passes through each level of ``yield from``
        try:
            data = bytes(payload[:MAX_PAYLOAD_LEN]) or b"\x00"
            sched, t, stats = self._sched, self.timing, self.stats
            stats.sent += 1
            if self._tx.push(TxEntry(None, data)):
                self._pid = (self._pid + 1) & 0b11
            else:
                stats.tx_fifo_full += 1
            packet = EsbPacket(self._tx_on_air, self._pid, False, self._tx.head().payload)
            crc = esb_crc(packet.address, packet.pcf(), packet.payload, self.config.crc_bytes)
            airtime = t.airtime[len(packet.payload)]
            t_end = sched.now_us() + t.spi[1 + len(data)] + T_STBY2A_US + airtime
            for attempt in range(self.config.retry_count + 1):
                if attempt:
                    stats.retransmits += 1
                    t_end += t.retry_gap + airtime
                yield max(0, round(t_end) - sched.now_us())
                ack = self._air.transmit(self, packet, crc, t_end)
                if ack is not None and self._ack_usable(ack, t_end):
                    yield max(0, round(ack[1] + t.irq + t.spi[2]) - sched.now_us())
                    if ack[0]:
                        self._rx.push(0, ack[0])
                        self._rx_ready()
                    self._tx.pop_head()
                    stats.acked += 1
                    return True
            yield max(0, round(t_end + max(t.ard, t.ack_wait) + t.irq + t.spi[2] + t.spi[1])
                      - sched.now_us())
            self._tx.flush()
            stats.lost += 1
            return False
        finally:
            self._writing = False

    def _ack_usable(self, ack: tuple[bytes, float], t_end_us: float) -> bool:
        ack_payload, t_ack_end = ack
        if t_ack_end - t_end_us > self.timing.ard:
            return False                 # ARD elapsed before the ACK was complete
        if ack_payload and self._rx.full():
            self.stats.rx_fifo_overflows += 1
            return False
        return True
