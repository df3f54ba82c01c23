"""Configuration and datasheet timing of one nRF24L01+ driven by the RF24 Arduino library.

Every duration here is in microseconds (float; the chip converts to the scheduler's integer µs
once per blocking call).  The numbers come from the nRF24L01+ Product Specification v1.0:

* ``Tstby2a`` = 130 µs: standby → TX/RX PLL settling, and the TX ↔ RX turnaround (§6.1.7).
* time on air ``(8·(1 + aw + n + crc) + 9) / rate`` (Table 18, :func:`protocol.nrf24.airtime_us`).
* ``T_IRQ`` = 8.2 µs at 1 Mbps and 6.0 µs at 2 Mbps (Table 18).  The table gives no 250 kbps value;
  we extrapolate the two given points as ``a + b/rate`` (3.8 µs + 4.4 µs·Mbps / rate → 21.4 µs).
* ARD, "time from the end of a transmitted packet to when a retransmit starts", in 250 µs steps;
  the retransmit then spends ``Tstby2a`` settling (flowchart, Figure 8).
* the transmitter gives up listening when no ACK address is seen within 250 µs of the end of its
  packet (500 µs at 250 kbps, where preamble + address alone take 192 µs after the turnaround).

The RF24 library adds SPI work on the MCU: each SPI transaction toggles CSN twice with
``csDelay`` = 5 µs after each toggle, and clocks its bytes at the SPI rate (8 MHz on a 16 MHz AVR).
``write()`` uploads the payload (one transaction of ``1 + n`` bytes) and clears STATUS afterwards
(2 bytes); on MAX_RT it also flushes the TX FIFO (1 byte).  MCU instruction time (``digitalWrite``,
the polling loop) belongs to the MCU model, not here.
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.errors import ConfigError
from protocol.nrf24 import ADDRESS_WIDTHS, CRC_SIZES, DATA_RATES_BPS, MAX_PAYLOAD_LEN, airtime_us

T_STBY2A_US = 130.0          # settling standby → TX/RX, and TX ↔ RX turnaround
ARD_STEP_US = 250
FIFO_DEPTH = 3


def irq_delay_us(data_rate_bps: int) -> float:
    """``T_IRQ``: end of the ACK to IRQ asserted (datasheet Table 18; 250 kbps extrapolated)."""
    return 3.8 + 4.4e6 / data_rate_bps


def ack_wait_us(data_rate_bps: int) -> float:
    """How long after its packet the transmitter waits for an ACK address before giving up."""
    return 500.0 if data_rate_bps == DATA_RATES_BPS["250k"] else 250.0


@dataclass(frozen=True)
class RadioConfig:
    """How one chip is set up (PROTOCOL.md §1; RF24 ``begin()`` plus this link's choices).

    Auto-ACK and dynamic payload length are always on (ACK payloads need both).

    Attributes
    ----------
    channel : int
        RF channel 0–125 (2400 + channel MHz).
    data_rate_bps : int
        250 000, 1 000 000 or 2 000 000.
    address_width : int
        3, 4 or 5 bytes.
    crc_bytes : int
        1 (CRC-8) or 2 (CRC-16).
    retry_delay : int
        ``setRetries(delay, count)``'s delay, 0–15: ARD = (delay + 1)·250 µs.
    retry_count : int
        ARC, 0–15 retransmissions before MAX_RT.
    ack_payloads : bool
        ``enableAckPayload()``; also makes ``stopListening()`` flush the TX FIFO.
    spi_hz : float
        SPI clock (RF24 asks for 10 MHz; a 16 MHz AVR gives 8 MHz).
    cs_delay_us : float
        RF24's ``csDelay`` after each CSN edge (5 µs on Arduino).
    """

    channel: int = 76
    data_rate_bps: int = DATA_RATES_BPS["1M"]
    address_width: int = 5
    crc_bytes: int = 2
    retry_delay: int = 5
    retry_count: int = 15
    ack_payloads: bool = True
    spi_hz: float = 8e6
    cs_delay_us: float = 5.0

    def __post_init__(self):
        checks = (
            ("channel", 0 <= self.channel <= 125, "0..125"),
            ("data_rate_bps", self.data_rate_bps in DATA_RATES_BPS.values(),
             "250000, 1000000 or 2000000"),
            ("address_width", self.address_width in ADDRESS_WIDTHS, "3, 4 or 5"),
            ("crc_bytes", self.crc_bytes in CRC_SIZES, "1 or 2"),
            ("retry_delay", 0 <= self.retry_delay <= 15, "0..15"),
            ("retry_count", 0 <= self.retry_count <= 15, "0..15"),
            ("spi_hz", self.spi_hz > 0, "positive"),
            ("cs_delay_us", self.cs_delay_us >= 0, "non-negative"),
        )
        for key, ok, expected in checks:
            if not ok:
                raise ConfigError(f"must be {expected}, got {getattr(self, key)!r}",
                                  source="radio", key=key)

    @classmethod
    def for_rate(cls, rate: str, **overrides) -> RadioConfig:
        """A config for ``"250k"``, ``"1M"`` or ``"2M"``."""
        if rate not in DATA_RATES_BPS:
            raise ConfigError(f"unknown data rate {rate!r}; expected 250k, 1M or 2M",
                              source="radio", key="data_rate")
        return cls(data_rate_bps=DATA_RATES_BPS[rate], **overrides)

    @property
    def ard_us(self) -> int:
        return (self.retry_delay + 1) * ARD_STEP_US


class Timing:
    """The durations one :class:`RadioConfig` implies, precomputed for the hot path."""

    __slots__ = ("airtime", "spi", "irq", "ard", "ack_wait", "retry_gap")

    def __init__(self, config: RadioConfig):
        rate = config.data_rate_bps
        #: time on air by payload length 0..32
        self.airtime = tuple(airtime_us(n, address_width=config.address_width,
                                        crc_len=config.crc_bytes, data_rate_bps=rate)
                             for n in range(MAX_PAYLOAD_LEN + 1))
        #: one SPI transaction by byte count 0..33
        self.spi = tuple(2 * config.cs_delay_us + 8e6 * n / config.spi_hz
                         for n in range(MAX_PAYLOAD_LEN + 2))
        self.irq = irq_delay_us(rate)
        self.ard = float(config.ard_us)
        self.ack_wait = ack_wait_us(rate)
        # end of one unacknowledged packet → end of settling before the retransmission
        self.retry_gap = max(self.ard, self.ack_wait) + T_STBY2A_US


def write_time_us(payload_len: int, ack_payload_len: int, config: RadioConfig) -> float:
    """How long a first-attempt-successful ``write()`` blocks (the datasheet's ``T_ESB``).

    ``T_UL + Tstby2a + ToA(data) + Tstby2a + ToA(ACK) + T_IRQ + T_status``: SPI upload, PLL
    settling, the packet, the receiver's turnaround, the ACK (with its payload), the IRQ, and
    RF24's STATUS write.
    """
    t = Timing(config)
    return (t.spi[1 + payload_len] + 2 * T_STBY2A_US + t.airtime[payload_len]
            + t.airtime[ack_payload_len] + t.irq + t.spi[2])


def dead_link_write_time_us(payload_len: int, config: RadioConfig) -> float:
    """How long ``write()`` blocks when no ACK ever comes: ARC + 1 attempts, then MAX_RT.

    ``T_UL + (ARC + 1)·(Tstby2a + ToA + max(ARD, ACK wait)) + T_IRQ + T_status + T_flush``.
    """
    t = Timing(config)
    attempt = T_STBY2A_US + t.airtime[payload_len] + max(t.ard, t.ack_wait)
    return (t.spi[1 + payload_len] + (config.retry_count + 1) * attempt + t.irq
            + t.spi[2] + t.spi[1])
