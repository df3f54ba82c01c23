"""``quadgs decode``: captured bytes (sniffer, logic analyser, serial log) to JSON.

``quadgs decode state|pwm|frame|esb [--format ...] HEX...`` prints one JSON object on stdout.
HEX may be one string or several tokens, with or without spaces or colons.  Bytes that do not
decode end as one line on stderr and exit status 2 (the :mod:`protocol` error, reported by main).
A bad ESB CRC or PWM tag is not an error here: the object reports ``crc_ok`` / ``tag_ok`` false,
because looking at damaged packets is what a sniffer is for.
"""

from __future__ import annotations

import dataclasses
import json
import re

from protocol import nrf24, pwm, serial_messages, state_packets
from protocol.errors import ChecksumError, DecodeError, TruncatedError
from protocol.pwm_key import read_pwm_key
from protocol.serial_frame import FRAME_PWM, FRAME_STATE, decode_frame
from protocol.wire_format import PwmFormat, WireFormat

KINDS = ("state", "pwm", "frame", "esb")
_SEPARATORS = re.compile(r"[\s:]+")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "decode", help="decode captured bytes to JSON",
        description="Decode a state packet pair, a PWM ACK payload, a serial frame or an "
                    "on-air nRF24 packet (PROTOCOL.md) and print it as JSON.")
    parser.add_argument("kind", choices=KINDS, help="what the bytes are")
    parser.add_argument("hex", nargs="+", metavar="HEX",
                        help="the bytes in hexadecimal (spaces and colons are ignored)")
    parser.add_argument("--format", choices=[fmt.value for fmt in PwmFormat], default=None,
                        help="state/PWM format (default: binary; for frames, from the length); "
                             "'auth' is the authenticated PWM format")
    parser.add_argument("--key-file", default=None,
                        help="the PWM key file (64 hex characters, readable by its owner "
                             "only, as quadgs fly --pwm-key takes it), to check 'auth' tags")
    parser.add_argument("--address-width", type=int, choices=(3, 4, 5), default=5,
                        help="esb: address width in bytes (default 5)")
    parser.add_argument("--crc-size", type=int, choices=(1, 2), default=2,
                        help="esb: CRC length in bytes (default 2)")
    parser.set_defaults(func=run)


def parse_hex(tokens: list[str]) -> bytes:
    """Bytes from hex tokens; separators (spaces, colons) and a ``0x`` prefix are ignored."""
    text = "".join(_SEPARATORS.sub("", t.removeprefix("0x").removeprefix("0X")) for t in tokens)
    try:
        return bytes.fromhex(text)
    except ValueError:
        raise DecodeError(f"not hexadecimal bytes: {text!r}") from None


def run(args) -> int:
    data = parse_hex(args.hex)
    key = read_pwm_key(args.key_file) if args.key_file else None
    if args.kind == "state":
        result = decode_state_bytes(data, args.format or WireFormat.BINARY)
    elif args.kind == "pwm":
        result = decode_pwm_bytes(data, args.format or PwmFormat.BINARY, key)
    elif args.kind == "frame":
        result = decode_frame_bytes(data, args.format, key)
    else:
        result = decode_esb_bytes(data, args.address_width, args.crc_size)
    print(json.dumps(result))  # one object on one line: easy to collect from many captures
    return 0


def decode_state_bytes(data: bytes, fmt: WireFormat | str) -> dict:
    """An L+Q pair as a full sample, or a single L or Q packet as the fields it carries."""
    fmt = WireFormat.parse(fmt, error=DecodeError)
    len_l, len_q = fmt.state_packet_lengths
    if len(data) not in (len_l, len_q, len_l + len_q):
        raise TruncatedError(f"{fmt} state bytes are L ({len_l}), Q ({len_q}) or L+Q "
                             f"({len_l + len_q}) bytes, not {len(data)}")
    if len(data) == len_l + len_q:
        packet_l, packet_q = serial_messages.split_state_payload(data, fmt)
        sample = state_packets.decode_state(packet_l, packet_q, fmt)
        return {"format": fmt, "packet": "LQ", **dataclasses.asdict(sample)}
    if data[:1] == state_packets.KEY_Q:
        return {"format": fmt, "packet": "Q", **state_packets.decode_q(data, fmt)}
    return {"format": fmt, "packet": "L", **state_packets.decode_l(data, fmt)}


def _pwm_json(cmd: pwm.PwmCommand, fmt: PwmFormat) -> dict:
    return {"format": fmt, "seq": cmd.seq, "pwm_us": list(cmd.pwm_us), "command": cmd.command}


def decode_pwm_bytes(data: bytes, fmt: PwmFormat | str, key: bytes | None) -> dict:
    """A PWM ACK payload; an 'auth' payload's tag is checked when a key is given."""
    fmt = PwmFormat.parse(fmt, error=DecodeError)
    if not fmt.authenticated:
        return _pwm_json(pwm.decode_pwm(data, fmt), fmt)
    signed = pwm.unpack_pwm_auth(data)
    tag_ok = None
    if key is not None:
        try:
            pwm.decode_pwm_auth(data, key)
            tag_ok = True
        except ChecksumError:
            tag_ok = False
    return {**_pwm_json(signed.command, fmt), "counter": signed.counter,
            "tag": signed.tag.hex(), "tag_ok": tag_ok}


def decode_frame_bytes(data: bytes, fmt: PwmFormat | str | None, key: bytes | None) -> dict:
    """One serial frame (trailing 0x00 optional): its type and its decoded payload."""
    frame = decode_frame(data)
    if frame.type == FRAME_STATE:
        fmt = fmt or serial_messages.state_payload_format(frame.payload)
        message = decode_state_bytes(frame.payload, fmt)
    elif frame.type == FRAME_PWM:
        message = decode_pwm_bytes(frame.payload,
                                   fmt or serial_messages.pwm_payload_format(frame.payload), key)
    else:
        message = dataclasses.asdict(serial_messages.decode_message(frame))
    return {"type": chr(frame.type), "type_byte": frame.type,
            "payload": frame.payload.hex(), "message": message}


def decode_esb_bytes(data: bytes, address_width: int, crc_size: int) -> dict:
    """An on-air packet in the byte form of :func:`protocol.nrf24.on_air_bytes`."""
    fields = nrf24.split_on_air_bytes(data, address_width, crc_size)
    packet = fields.packet
    return {"address": packet.address.hex(), "pid": packet.pid, "no_ack": packet.no_ack,
            "length": len(packet.payload), "payload": packet.payload.hex(),
            "crc": f"{fields.crc_received:0{2 * crc_size}x}", "crc_ok": fields.crc_ok}
