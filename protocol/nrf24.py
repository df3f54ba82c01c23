"""Enhanced ShockBurst packet model of the nRF24L01+ (PROTOCOL.md §1).

On air a packet is ``preamble | address | PCF (9 bits) | payload | CRC``.  Because the packet
control field is 9 bits long, nothing after the address is byte aligned, so the packet is
represented here as a bit string: one Python ``int`` holding the bits most significant first, plus
its length in bits.  An emulator corrupts a packet by XOR-ing a mask into that integer and lets the
real CRC (:func:`esb_crc`) catch it, exactly as the chip would.

The preamble is not part of the bit string; it is implied by the first address bit
(:func:`preamble_for`).
"""

from __future__ import annotations

import binascii
from dataclasses import dataclass
from functools import lru_cache

from protocol.errors import ChecksumError, ConfigError, EncodeError, FieldRangeError, TruncatedError

#: Air data rates the chip supports, in bit/s.
DATA_RATES_BPS: dict[str, int] = {"250k": 250_000, "1M": 1_000_000, "2M": 2_000_000}

MAX_PAYLOAD_LEN = 32
PCF_BITS = 9
ADDRESS_WIDTHS = (3, 4, 5)
CRC_SIZES = (1, 2)


def _crc8_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) if crc & 0x80 else (crc << 1)
        table.append(crc & 0xFF)
    return tuple(table)


_CRC8_TABLE = _crc8_table()


def _crc8_bytes(data: bytes, crc: int) -> int:
    for byte in data:
        crc = _CRC8_TABLE[crc ^ byte]
    return crc


def _crc_bits(crc: int, value: int, n_bits: int, size: int) -> int:
    """Clock ``n_bits`` of ``value`` (most significant first) into a CRC register."""
    width = 8 * size
    top = 1 << (width - 1)
    poly = 0x1021 if size == 2 else 0x07
    mask = (1 << width) - 1
    for shift in range(n_bits - 1, -1, -1):
        crc ^= ((value >> shift) & 1) << (width - 1)
        crc = ((crc << 1) ^ poly) & mask if crc & top else (crc << 1) & mask
    return crc


@lru_cache(maxsize=256)
def _crc16_head(address_on_air: bytes, pcf: int) -> int:
    """The CRC-16 register after the address and the PCF: a link has a handful of these (one
    address, 33 lengths, 4 PIDs), and every packet starts with one."""
    return _crc_bits(binascii.crc_hqx(address_on_air, 0xFFFF), pcf, PCF_BITS, 2)


def esb_crc(address_on_air: bytes, pcf: int, payload: bytes, size: int = 2) -> int:
    """CRC of an Enhanced ShockBurst packet, as the chip computes it.

    The CRC runs bit by bit, most significant bit first, over the address bytes (on-air order),
    the 9 PCF bits and the payload.  CRC-16: polynomial 0x1021, initial 0xFFFF; CRC-8:
    polynomial 0x07, initial 0xFF; no final XOR.  Whole bytes go through byte-wise tables
    (``binascii.crc_hqx`` is exactly this CRC-16 for whole bytes); the PCF is clocked bit by bit.

    Parameters
    ----------
    address_on_air : bytes
        The address in the order it is sent.
    pcf : int
        The 9-bit packet control field (length, PID, NO_ACK).
    payload : bytes
        0 to 32 payload bytes.
    size : int
        CRC length in bytes, 1 or 2.

    Returns
    -------
    int
        The CRC, ``size`` bytes wide.
    """
    if size not in CRC_SIZES:
        raise EncodeError(f"CRC size must be 1 or 2 bytes, not {size!r}")
    if not 0 <= pcf < 1 << PCF_BITS:
        raise EncodeError(f"PCF must be a 9-bit value, not {pcf!r}")
    if size == 2:
        return binascii.crc_hqx(payload, _crc16_head(bytes(address_on_air), pcf))
    crc = _crc8_bytes(address_on_air, 0xFF)
    crc = _crc_bits(crc, pcf, PCF_BITS, 1)
    return _crc8_bytes(payload, crc)


def airtime_us(payload_len: int, *, address_width: int = 5, crc_len: int = 2,
               data_rate_bps: int = 1_000_000) -> float:
    """Time on air of one packet including its preamble, in µs.

    ``(8·(1 + address_width + payload_len + crc_len) + 9) / data_rate``.
    """
    n_bits = 8 * (1 + address_width + payload_len + crc_len) + PCF_BITS
    return n_bits / data_rate_bps * 1e6


def preamble_for(address_on_air: bytes) -> int:
    """The preamble byte the chip prepends: 0xAA if the first address bit is 1, else 0x55."""
    if not address_on_air:
        raise EncodeError("an address needs at least one byte")
    return 0xAA if address_on_air[0] & 0x80 else 0x55


@dataclass(frozen=True, slots=True)
class EsbPacket:
    """One Enhanced ShockBurst packet, without preamble and CRC.

    Attributes
    ----------
    address : bytes
        3 to 5 address bytes, in on-air order.
    pid : int
        2-bit packet identity, 0 to 3; a retransmission keeps it.
    no_ack : bool
        The NO_ACK flag: the receiver must not acknowledge.
    payload : bytes
        0 to 32 bytes.
    """

    address: bytes
    pid: int
    no_ack: bool
    payload: bytes

    def __post_init__(self):
        if len(self.address) not in ADDRESS_WIDTHS:
            raise EncodeError(f"address must be 3 to 5 bytes, not {len(self.address)}")
        if not 0 <= self.pid <= 3:
            raise EncodeError(f"PID must be 0..3, not {self.pid!r}")
        if len(self.payload) > MAX_PAYLOAD_LEN:
            raise EncodeError(f"payload must be at most 32 bytes, not {len(self.payload)}")

    def pcf(self) -> int:
        """The 9-bit packet control field: 6-bit length, 2-bit PID, NO_ACK (MSB first)."""
        return (len(self.payload) << 3) | (self.pid << 1) | int(self.no_ack)


def _check_config(address_width: int, crc_size: int) -> None:
    if address_width not in ADDRESS_WIDTHS:
        raise ConfigError(f"address width must be 3, 4 or 5 bytes, not {address_width!r}")
    if crc_size not in CRC_SIZES:
        raise ConfigError(f"CRC size must be 1 or 2 bytes, not {crc_size!r}")


def encode_on_air(packet: EsbPacket, crc_size: int = 2) -> tuple[int, int]:
    """The packet as sent after the preamble, as a bit string.

    Returns
    -------
    tuple of int
        ``(bits, n_bits)``: address | PCF | payload | CRC, most significant bit first, and the
        number of bits.
    """
    _check_config(len(packet.address), crc_size)
    pcf = packet.pcf()
    crc = esb_crc(packet.address, pcf, packet.payload, crc_size)
    bits = int.from_bytes(packet.address, "big")
    bits = (bits << PCF_BITS) | pcf
    n_payload_bits = 8 * len(packet.payload)
    bits = (bits << n_payload_bits) | int.from_bytes(packet.payload, "big")
    bits = (bits << (8 * crc_size)) | crc
    n_bits = 8 * len(packet.address) + PCF_BITS + n_payload_bits + 8 * crc_size
    return bits, n_bits


@dataclass(frozen=True)
class OnAirFields:
    """A packet split into its fields without judging its CRC (for sniffers and the CLI)."""

    packet: EsbPacket
    crc_received: int
    crc_computed: int

    @property
    def crc_ok(self) -> bool:
        return self.crc_received == self.crc_computed


def split_on_air(bits: int, n_bits: int, *, address_width: int = 5,
                 crc_size: int = 2) -> OnAirFields:
    """Split a received bit string into address, PCF, payload and CRC, as the receiver does.

    The receiver reads the payload length from the PCF and stops after that many bytes and the
    CRC; bits received after that are ignored.  A length field above 32 makes the chip discard
    the packet (:class:`FieldRangeError`); fewer bits than the length field needs raise
    :class:`TruncatedError`.
    """
    _check_config(address_width, crc_size)
    header_bits = 8 * address_width + PCF_BITS
    if n_bits < 0 or bits < 0 or bits >> max(n_bits, 0):
        raise TruncatedError(f"bit string does not fit in {n_bits} bits")
    if n_bits < header_bits + 8 * crc_size:
        raise TruncatedError(f"{n_bits} bits is shorter than an empty packet "
                             f"({header_bits + 8 * crc_size} bits)")
    pcf = (bits >> (n_bits - header_bits)) & 0x1FF
    length = pcf >> 3
    if length > MAX_PAYLOAD_LEN:
        raise FieldRangeError(f"PCF length field says {length} bytes; at most 32 exist")
    needed = header_bits + 8 * length + 8 * crc_size
    if n_bits < needed:
        raise TruncatedError(f"PCF length {length} needs {needed} bits, only {n_bits} received")
    bits >>= n_bits - needed
    crc_received = bits & ((1 << (8 * crc_size)) - 1)
    payload = ((bits >> (8 * crc_size)) & ((1 << (8 * length)) - 1)).to_bytes(length, "big")
    address = (bits >> (needed - 8 * address_width)).to_bytes(address_width, "big")
    packet = EsbPacket(address=address, pid=(pcf >> 1) & 0b11, no_ack=bool(pcf & 1),
                       payload=payload)
    crc_computed = esb_crc(address, pcf, payload, crc_size)
    return OnAirFields(packet, crc_received, crc_computed)


def decode_on_air(bits: int, n_bits: int, *, address_width: int = 5,
                  crc_size: int = 2) -> EsbPacket:
    """Decode a received bit string; the inverse of :func:`encode_on_air`.

    Raises
    ------
    TruncatedError
        Fewer bits than the packet needs.
    FieldRangeError
        A payload length above 32.
    ChecksumError
        The CRC does not match (any corruption, including of the address or PCF).
    """
    fields = split_on_air(bits, n_bits, address_width=address_width, crc_size=crc_size)
    if not fields.crc_ok:
        raise ChecksumError(f"ESB CRC mismatch: received 0x{fields.crc_received:0{2 * crc_size}X},"
                            f" computed 0x{fields.crc_computed:0{2 * crc_size}X}")
    return fields.packet


def bits_to_bytes(bits: int, n_bits: int) -> bytes:
    """A bit string left-aligned in whole bytes, zero padded at the end."""
    n_bytes = (n_bits + 7) // 8
    return (bits << (8 * n_bytes - n_bits)).to_bytes(n_bytes, "big")


def on_air_bytes(packet: EsbPacket, crc_size: int = 2) -> bytes:
    """The on-air bit string (after the preamble) as bytes, for captures and logs."""
    return bits_to_bytes(*encode_on_air(packet, crc_size))


def from_on_air_bytes(data: bytes, address_width: int = 5, crc_size: int = 2) -> EsbPacket:
    """Decode a capture made by :func:`on_air_bytes`; the padding bits are ignored."""
    return decode_on_air(int.from_bytes(data, "big"), 8 * len(data),
                         address_width=address_width, crc_size=crc_size)


def split_on_air_bytes(data: bytes, address_width: int = 5, crc_size: int = 2) -> OnAirFields:
    """:func:`split_on_air` for a capture in byte form."""
    return split_on_air(int.from_bytes(data, "big"), 8 * len(data),
                        address_width=address_width, crc_size=crc_size)
