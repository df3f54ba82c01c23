"""Fuzz harnesses of the wire codecs: the radio packet, state and PWM payloads in every format,
the serial framer and its messages, CAN frames, and the two firmware
decoders that take bytes off the air (the drone's ACK payloads, the ground MCU's L/Q stages).

Where one harness covers several configurations, the input's first byte chooses one (the
address width and CRC size of an ESB capture, the format of an ACK payload), so the fuzzer
explores them all from one corpus.  Streams are fed in uneven chunks whose sizes also come from
the input.
"""

from __future__ import annotations

import functools

import numpy as np

from protocol import nrf24, pwm, serial_frame, serial_messages, state_packets
from protocol.errors import DecodeError
from protocol.serial_frame import Frame, SerialFramer
from protocol.wire_format import PwmFormat, WireFormat
from tools import fuzz_codecs

from .harness import Harness, InvariantViolation

KEY = fuzz_codecs.KEY
#: The seed generator's seed: the corpora are the same on every machine.
SEED = 20261215
N_SEEDS = 8


def _rng(salt: int) -> np.random.Generator:
    return np.random.default_rng([SEED, salt])


def chunks(data: bytes, most: int = 8):
    """``data`` in pieces of 1..``most`` bytes, the sizes taken from the data itself."""
    pos = 0
    while pos < len(data):
        step = 1 + data[pos] % most
        yield data[pos:pos + step]
        pos += step


# ------------------------------------------------------------------ radio packet


_ESB_CONFIGS = [(width, crc) for width in nrf24.ADDRESS_WIDTHS for crc in nrf24.CRC_SIZES]


def _esb(data: bytes) -> None:
    if not data:
        return
    width, crc = _ESB_CONFIGS[data[0] % len(_ESB_CONFIGS)]
    body = data[1:]
    packet = nrf24.from_on_air_bytes(body, width, crc)
    bits, n_bits = nrf24.encode_on_air(packet, crc)
    n_bytes = (n_bits + 7) // 8
    received = int.from_bytes(body[:n_bytes], "big") >> (8 * n_bytes - n_bits)
    if received != bits:
        raise InvariantViolation("a decoded ESB packet does not re-encode to its bits")


def _esb_seeds() -> list[bytes]:
    rng = _rng(1)
    out = []
    for i, (width, crc) in enumerate(_ESB_CONFIGS):
        out.append(bytes([i]) + fuzz_codecs.random_esb(rng, width, crc))
    return out


# ------------------------------------------------------------------ state packets


def _state_pairs(fmt: WireFormat) -> list[tuple[bytes, bytes]]:
    rng = _rng(2)
    return [state_packets.encode_state(fuzz_codecs.random_sample(rng), fmt)
            for _ in range(N_SEEDS)]


def _state(fmt: WireFormat, data: bytes) -> None:
    """L alone, Q alone, and the pair (split at the format's L length), as the link does."""
    n_l = fmt.state_packet_lengths[0]
    for decode, part in ((state_packets.decode_l, data[:n_l]),
                         (state_packets.decode_q, data[n_l:])):
        try:
            decode(part, fmt)
        except DecodeError:
            pass
    sample = state_packets.decode_state(data[:n_l], data[n_l:], fmt)
    if fmt is WireFormat.BINARY:  # canonical: a decoded pair re-encodes to its bytes
        again = b"".join(state_packets.encode_state(sample, fmt))
        if again != data:
            raise InvariantViolation(f"decoded state re-encodes to {again.hex()}")


# ------------------------------------------------------------------ PWM payloads


_PWM_FORMATS = tuple(PwmFormat)


def _pwm(data: bytes) -> None:
    """The first byte picks the format; a binary payload must re-encode to its bytes."""
    if not data:
        return
    fmt, payload = _PWM_FORMATS[data[0] % len(_PWM_FORMATS)], data[1:]
    cmd = pwm.decode_pwm(payload, fmt, key=KEY)
    if fmt is PwmFormat.BINARY and pwm.encode_pwm(cmd, fmt) != payload:
        raise InvariantViolation("a decoded binary PWM payload does not re-encode to itself")


def _pwm_seeds() -> list[bytes]:
    rng = _rng(3)
    out = []
    for _ in range(N_SEEDS // 2):
        cmd = fuzz_codecs.random_pwm(rng)
        plain = fuzz_codecs.random_pwm(rng, with_command=False)
        out.append(bytes([0]) + pwm.encode_pwm(cmd, PwmFormat.BINARY))
        out.append(bytes([1]) + pwm.encode_pwm(plain, PwmFormat.ASCII))
        out.append(bytes([2]) + pwm.encode_pwm(cmd, PwmFormat.AUTH, key=KEY,
                                               counter=int(rng.integers(2**32))))
    return out


def _verifier(data: bytes) -> None:
    """A drone's verifier fed a stream of 19-byte payloads: every one accepted or counted,
    the counter never going back, a forged payload never moving it."""
    verifier = pwm.PwmVerifier(KEY)
    size = PwmFormat.AUTH.payload_length
    for start in range(0, len(data), size):
        before = verifier.last_counter
        try:
            verifier.verify(data[start:start + size])
        except DecodeError:
            if verifier.last_counter != before:
                raise InvariantViolation("a rejected payload moved the counter") from None
            continue
        if before is not None and verifier.last_counter <= before:
            raise InvariantViolation("an accepted payload did not raise the counter")
    rejected = verifier.bad_tag + verifier.replayed + verifier.malformed
    if verifier.accepted + rejected != -(-len(data) // size):
        raise InvariantViolation("the verifier's counters do not add up to the payloads")


def _verifier_seeds() -> list[bytes]:
    rng = _rng(4)
    signer = pwm.PwmSigner(KEY, last_counter=int(rng.integers(2**20)))
    stream = [signer.sign(fuzz_codecs.random_pwm(rng)) for _ in range(6)]
    return [b"".join(stream), b"".join(stream[:2] + stream[:1]), stream[0]]


# ------------------------------------------------------------------ serial link


def _serial_streams() -> list[bytes]:
    rng = _rng(5)
    states = [b"".join(p) for p in _state_pairs(WireFormat.BINARY)]
    states += [b"".join(p) for p in _state_pairs(WireFormat.ASCII)]
    pwms = [s[1:] for s in _pwm_seeds()]
    return [fuzz_codecs.random_frames(rng, states, pwms) for _ in range(N_SEEDS)]


def _framer(data: bytes) -> None:
    """Fed in uneven chunks, the framer never raises, never holds more than one maximal
    frame, and counts no more frames than there were delimiters."""
    framer = SerialFramer()
    for chunk in chunks(data):
        framer.feed(chunk)
        while framer.next_frame() is not None:
            pass
        if framer.pending_bytes > serial_frame.MAX_ENCODED_LEN:
            raise InvariantViolation(f"the framer holds {framer.pending_bytes} bytes")
    counted = sum(framer.stats.values())
    if counted > data.count(0) + 1:
        raise InvariantViolation(f"{counted} frames counted in {data.count(0)} delimiters")


def _message(data: bytes) -> None:
    """One serial frame (up to its delimiter) to a typed message, as the laptop reads it."""
    frame = serial_frame.decode_frame(data)
    serial_messages.decode_message(frame, key=KEY)


def _message_seeds() -> list[bytes]:
    return [s[:s.index(0) + 1] for s in _serial_streams()]


def _typed_message(data: bytes) -> None:
    """A frame's payload decoded as each message type (the first byte picks the type)."""
    if not data:
        return
    types = (serial_frame.FRAME_STATE, serial_frame.FRAME_PWM, serial_frame.FRAME_TELEMETRY,
             serial_frame.FRAME_HEARTBEAT, serial_frame.FRAME_ERROR, data[0])
    serial_messages.decode_message(Frame(types[data[0] % len(types)], data[1:]), key=KEY)


def _typed_message_seeds() -> list[bytes]:
    rng = _rng(6)
    telemetry = serial_messages.LinkTelemetry(*rng.integers(0, 2**32, 7).tolist())
    return [bytes([0]) + b"".join(_state_pairs(WireFormat.BINARY)[0]),
            bytes([1]) + _pwm_seeds()[0][1:],
            bytes([2]) + telemetry.encode(),
            bytes([3]) + serial_messages.Heartbeat("ground_mcu").encode(),
            bytes([4]) + serial_messages.ErrorReport(3, "TX FIFO full").encode()]


# ------------------------------------------------------------------ CAN frames


@functools.cache
def _can_codec():
    from protocol.can_dbc import CanDbcCodec

    return CanDbcCodec.load()


def _can_frame(data: bytes) -> None:
    """The first byte picks an identifier the DBCs name (or, past them, any 11-bit one from
    the next two bytes); the rest, up to 8 bytes, is the payload."""
    if not data:
        return
    codec = _can_codec()
    ids = codec.frame_ids
    pick, rest = data[0], data[1:]
    if pick < len(ids) * 16:
        arbitration_id = ids[pick % len(ids)]
    else:
        arbitration_id, rest = int.from_bytes(rest[:2], "little") & 0x7FF, rest[2:]
    codec.decode(arbitration_id, rest[:8])


def _can_frame_seeds() -> list[bytes]:
    """One frame of each identifier a short synthetic drive sends."""
    from tools.car_drive import generate_drive
    from tools.car_sensors import car_measurements
    from tools.make_car_log import measurement_frames

    codec = _can_codec()
    ids = codec.frame_ids
    out: dict[int, bytes] = {}
    for measurement in car_measurements(generate_drive(1, duration_s=2.0), 1):
        for _, frame in measurement_frames(measurement, latency_s=0.0):
            arbitration_id, payload = codec.encode(frame)
            out.setdefault(arbitration_id, bytes([ids.index(arbitration_id)]) + payload)
    return list(out.values())


# ------------------------------------------------------------------ firmware decoders


def _ack_decoder(data: bytes) -> None:
    """The drone's ACK-payload decoder (first byte: binary, ascii or authenticated): it never
    raises, and every payload is either valid or counted under one cause."""
    from firmware_sim.mcu.ack_decoder import AckPayloadDecoder

    if not data:
        return
    which = data[0] % 3
    decoder = AckPayloadDecoder(WireFormat.ASCII if which == 1 else WireFormat.BINARY,
                                auth_key=KEY if which == 2 else None)
    payloads = [data[i:i + 32] for i in range(1, len(data), 32)] or [b""]
    for payload in payloads:
        decoder.decode(payload)
    if decoder.valid + sum(decoder.rejected.values()) != len(payloads):
        raise InvariantViolation("the ACK decoder's counters do not add up to the payloads")


def _stage_machine(data: bytes) -> None:
    """The ground MCU's L/Q stage machine fed packets (a length byte, then the packet): it
    never raises and accounts for every packet (paired, dropped or still waiting)."""
    from firmware_sim.mcu.stage_machine import StageMachine

    if not data:
        return
    machine = StageMachine(WireFormat.ASCII if data[0] & 1 else WireFormat.BINARY)
    pos, packets = 1, 0
    while pos < len(data):
        size = data[pos] % 33
        pair = machine.feed(data[pos + 1:pos + 1 + size])
        if pair is not None and (pair[0][:1], pair[1][:1]) != (b"L", b"Q"):
            raise InvariantViolation(f"paired {pair!r}")
        packets += 1
        pos += 1 + size
    if 2 * machine.pairs + machine.dropped + machine.stage != packets:
        raise InvariantViolation("the stage machine lost track of a packet")


def _stage_seeds() -> list[bytes]:
    out = []
    for flag, fmt in ((0, WireFormat.BINARY), (1, WireFormat.ASCII)):
        pairs = _state_pairs(fmt)[:3]
        out.append(bytes([flag]) + b"".join(bytes([len(p)]) + p for lq in pairs for p in lq))
    return out


# ------------------------------------------------------------------ the list

_DECODE = (DecodeError,)


def harnesses() -> list[Harness]:
    return [
        Harness("esb.packet", _esb, _esb_seeds, _DECODE, max_len=64,
                what="protocol.nrf24.from_on_air_bytes, every address width and CRC size"),
        Harness("state.binary", functools.partial(_state, WireFormat.BINARY),
                lambda: [b"".join(p) for p in _state_pairs(WireFormat.BINARY)], _DECODE,
                max_len=64, what="decode_l, decode_q, decode_state (binary), re-encoded"),
        Harness("state.ascii", functools.partial(_state, WireFormat.ASCII),
                lambda: [b"".join(p) for p in _state_pairs(WireFormat.ASCII)], _DECODE,
                max_len=80, what="decode_l, decode_q, decode_state (ascii)"),
        Harness("pwm.payload", _pwm, _pwm_seeds, _DECODE, max_len=40,
                what="protocol.pwm.decode_pwm: binary (re-encoded), ascii, auth"),
        Harness("pwm.verifier", _verifier, _verifier_seeds, max_len=256,
                what="protocol.pwm.PwmVerifier over a stream of payloads: counters consistent"),
        Harness("serial.framer", _framer, _serial_streams, max_len=1024,
                what="protocol.serial_frame.SerialFramer fed in chunks: bounded, counted"),
        Harness("serial.message", _message, _message_seeds, _DECODE, max_len=128,
                what="decode_frame then decode_message, one frame"),
        Harness("serial.payload", _typed_message, _typed_message_seeds, _DECODE, max_len=96,
                what="decode_message of each frame type's payload"),
        Harness("can.frame", _can_frame, _can_frame_seeds, _DECODE, max_len=16,
                what="protocol.can_dbc.CanDbcCodec.decode over the shipped DBCs"),
        Harness("drone.ack_payload", _ack_decoder, _pwm_seeds, max_len=200,
                what="firmware_sim AckPayloadDecoder: never raises, every payload counted"),
        Harness("ground.stages", _stage_machine, _stage_seeds, max_len=512,
                what="firmware_sim StageMachine (ground MCU): every packet accounted for"),
    ]
