"""Mutational fuzzing of every protocol decoder and the serial framer (``make fuzz``).

Valid encodings of random messages are mutated (bit flips, truncation, insertion, byte
replacement with edge values, splicing) or replaced by random bytes, and fed to the decoders.
The one invariant: a decoder either returns or raises a :class:`protocol.errors.DecodeError`;
the framer never raises at all and never buffers more than one maximal frame.  Where a binary
format is canonical, a decoded value must also re-encode to the very same bytes.

Usage: ``python tools/fuzz_codecs.py [--seconds 60] [--cases N] [--seed 0]``.  Prints cases per
second per target; exits 1 on the first violation, printing the input that caused it.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from protocol import nrf24, pwm, serial_frame, serial_messages, state_packets  # noqa: E402
from protocol.errors import DecodeError  # noqa: E402
from protocol.serial_frame import Frame, SerialFramer  # noqa: E402

KEY = bytes(range(32))
EDGE_BYTES = np.frombuffer(b"\x00\xff\x7f\x80\x01 -.,0159LQPp", dtype=np.uint8)


@dataclass
class Target:
    name: str
    decode: Callable[[bytes], object]
    seeds: list[bytes]
    reencode: Callable[[object], bytes] | None = None
    cases: int = 0
    accepted: int = 0


# ------------------------------------------------------------------ valid inputs

def random_sample(rng: np.random.Generator) -> state_packets.StateSample:
    def value(scale, extremes=(0.0, 1e9, -1e9, math.inf, -math.inf)):
        return float(rng.normal(0.0, scale)) if rng.random() < 0.9 else float(
            rng.choice(extremes))

    def angle():
        return value(1.0, (0.0, 1e9, -1e9))  # an infinite angle cannot be wrapped
    return state_packets.StateSample(
        seq=int(rng.integers(0, 256)), t_ms=int(rng.integers(0, 65536)),
        roll_rad=angle(), pitch_rad=angle(), yaw_rad=float(rng.uniform(-4, 4)),
        p_rad_s=value(3.0), q_rad_s=value(3.0), r_rad_s=value(3.0),
        u_m_s=value(5.0), v_m_s=value(5.0), w_m_s=value(5.0),
        x_m=value(100.0), y_m=value(100.0), z_m=value(10.0), vbat_v=float(rng.uniform(0, 20)),
        armed=bool(rng.integers(2)), failsafe=bool(rng.integers(2)),
        gnss_fix=bool(rng.integers(2)), estimator_ok=bool(rng.integers(2)))


def random_pwm(rng: np.random.Generator, with_command: bool = True) -> pwm.PwmCommand:
    command = pwm.COMMANDS[int(rng.integers(4))] if with_command else "none"
    return pwm.PwmCommand(seq=int(rng.integers(0, 256)),
                          pwm_us=tuple(int(p) for p in rng.integers(900, 2100, 4)),
                          command=command)


def random_esb(rng: np.random.Generator, width: int, crc_size: int) -> bytes:
    packet = nrf24.EsbPacket(address=rng.bytes(width), pid=int(rng.integers(4)),
                             no_ack=bool(rng.integers(2)),
                             payload=rng.bytes(int(rng.integers(0, 33))))
    return nrf24.on_air_bytes(packet, crc_size=crc_size)


def random_frames(rng: np.random.Generator, states, pwms) -> bytes:
    framer = SerialFramer()
    payloads = [(0x53, states[int(rng.integers(len(states)))]),
                (0x50, pwms[int(rng.integers(len(pwms)))]),
                (0x54, serial_messages.LinkTelemetry(*rng.integers(0, 2**32, 7).tolist()).encode()),
                (0x48, serial_messages.Heartbeat("ground_mcu").encode()),
                (0x45, serial_messages.ErrorReport(3, "x" * int(rng.integers(33))).encode())]
    picks = rng.integers(len(payloads), size=int(rng.integers(1, 6)))
    return b"".join(framer.encode(*payloads[i]) for i in picks)


# ------------------------------------------------------------------ targets

def _verify(data: bytes):
    return pwm.PwmVerifier(KEY).verify(data)


def _stream(data: bytes) -> None:
    """The framer must never raise, nor buffer more than a frame, fed in uneven chunks."""
    framer = SerialFramer()
    step = 1 + len(data) % 7
    for start in range(0, len(data), step):
        framer.feed(data[start:start + step])
        while framer.next_frame() is not None:
            pass
        if framer.pending_bytes > serial_frame.MAX_ENCODED_LEN:
            raise AssertionError(f"framer buffers {framer.pending_bytes} bytes")
    total = sum(framer.stats.values())
    if total > len(data):
        raise AssertionError(f"framer counted {total} frames in {len(data)} bytes")


def build_targets(rng: np.random.Generator, n_seeds: int = 64) -> list[Target]:
    samples = [random_sample(rng) for _ in range(n_seeds)]
    binary = [state_packets.encode_state(s, "binary") for s in samples]
    ascii_ = [state_packets.encode_state(s, "ascii") for s in samples]
    pwms = [random_pwm(rng) for _ in range(n_seeds)]
    pwm_bin = [pwm.encode_pwm(c) for c in pwms]
    pwm_ascii = [pwm.encode_pwm(random_pwm(rng, False), "ascii") for _ in range(n_seeds)]
    pwm_auth = [pwm.encode_pwm(c, "auth", key=KEY, counter=int(rng.integers(2**32)))
                for c in pwms]
    states = [lq[0] + lq[1] for lq in binary + ascii_]
    frames = [random_frames(rng, states, pwm_bin + pwm_ascii + pwm_auth) for _ in range(n_seeds)]
    return [
        Target("state.l.binary", lambda d: state_packets.decode_l(d, "binary"),
               [lq[0] for lq in binary]),
        Target("state.q.binary", lambda d: state_packets.decode_q(d, "binary"),
               [lq[1] for lq in binary]),
        Target("state.l.ascii", lambda d: state_packets.decode_l(d, "ascii"),
               [lq[0] for lq in ascii_]),
        Target("state.q.ascii", lambda d: state_packets.decode_q(d, "ascii"),
               [lq[1] for lq in ascii_]),
        Target("state.pair", lambda d: serial_messages.decode_message(Frame(0x53, d)), states),
        Target("state.pair.binary",
               lambda d: state_packets.decode_state(*serial_messages.split_state_payload(
                   d, "binary")), [lq[0] + lq[1] for lq in binary],
               reencode=lambda s: b"".join(state_packets.encode_state(s, "binary"))),
        Target("pwm.binary", lambda d: pwm.decode_pwm(d, "binary"), pwm_bin,
               reencode=lambda c: pwm.encode_pwm(c, "binary")),
        Target("pwm.ascii", lambda d: pwm.decode_pwm(d, "ascii"), pwm_ascii),
        Target("pwm.auth", lambda d: pwm.decode_pwm(d, "auth", key=KEY), pwm_auth),
        Target("pwm.verifier", _verify, pwm_auth),
        Target("esb.5B.crc16", lambda d: nrf24.from_on_air_bytes(d, 5, 2),
               [random_esb(rng, 5, 2) for _ in range(n_seeds)]),
        Target("esb.3B.crc8", lambda d: nrf24.from_on_air_bytes(d, 3, 1),
               [random_esb(rng, 3, 1) for _ in range(n_seeds)]),
        Target("serial.decode_frame", serial_frame.decode_frame,
               [f[:f.index(0) + 1] for f in frames]),
        Target("serial.message",
               lambda d: serial_messages.decode_message(serial_frame.decode_frame(d), key=KEY),
               [f[:f.index(0) + 1] for f in frames]),
        Target("serial.telemetry", serial_messages.LinkTelemetry.decode,
               [serial_messages.LinkTelemetry(*rng.integers(0, 2**32, 7).tolist()).encode()
                for _ in range(8)]),
        Target("serial.heartbeat", serial_messages.Heartbeat.decode, [b"\x00\x01\x01"]),
        Target("serial.error", serial_messages.ErrorReport.decode, [b"\x03boot", b"\x00"]),
        Target("serial.stream", _stream, frames),
    ]


# ------------------------------------------------------------------ mutation

def mutate(rng: np.random.Generator, data: bytes, seeds: list[bytes]) -> bytes:
    """One to four random edits of ``data`` (or, rarely, pure random bytes)."""
    if rng.random() < 0.05:
        return rng.bytes(int(rng.integers(0, 80)))
    buf = bytearray(data)
    for _ in range(int(rng.integers(1, 5))):
        op = int(rng.integers(6))
        pos = int(rng.integers(0, len(buf) + 1))
        if op == 0 and buf:                                   # bit flip
            i = min(pos, len(buf) - 1)
            buf[i] ^= 1 << int(rng.integers(8))
        elif op == 1:                                         # truncation
            buf = buf[:pos]
        elif op == 2:                                         # insertion
            buf[pos:pos] = rng.bytes(int(rng.integers(1, 6)))
        elif op == 3 and buf:                                 # edge value
            buf[min(pos, len(buf) - 1)] = int(rng.choice(EDGE_BYTES))
        elif op == 4 and buf:                                 # deletion
            del buf[pos:pos + int(rng.integers(1, 4))]
        else:                                                 # splice another seed
            other = seeds[int(rng.integers(len(seeds)))]
            cut = int(rng.integers(0, len(other) + 1))
            buf = buf[:pos] + bytearray(other[cut:])
    return bytes(buf)


def run_case(target: Target, data: bytes) -> str | None:
    """None if the invariant holds, else a description of the violation."""
    try:
        value = target.decode(data)
    except DecodeError:
        return None
    except Exception:  # noqa: BLE001 - anything else is exactly what we hunt for
        return traceback.format_exc()
    target.accepted += 1
    if target.reencode is not None and value is not None:
        again = target.reencode(value)
        if again != data:
            return f"decoded value re-encodes to {again.hex()} instead of the input"
    return None


def fuzz(seconds: float, cases: int | None, seed: int, out=sys.stdout) -> int:
    rng = np.random.default_rng(seed)
    targets = build_targets(rng)
    start = time.monotonic()
    deadline = start + seconds
    total = 0
    while (cases is None or total < cases) and (cases is not None or time.monotonic() < deadline):
        for target in targets:
            data = mutate(rng, target.seeds[int(rng.integers(len(target.seeds)))], target.seeds)
            target.cases += 1
            total += 1
            problem = run_case(target, data)
            if problem is not None:
                print(f"VIOLATION in {target.name} (seed {seed}, case {total}): "
                      f"input {data.hex()}\n{problem}", file=out)
                return 1
    elapsed = max(time.monotonic() - start, 1e-9)
    for target in targets:
        print(f"{target.name:22s} {target.cases:9d} cases {target.accepted:8d} accepted", file=out)
    print(f"total {total} cases in {elapsed:.1f} s: {total / elapsed:,.0f} cases/s, "
          f"no violation", file=out)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="time box (default 60)")
    parser.add_argument("--cases", type=int, default=None,
                        help="stop after this many cases instead (deterministic)")
    parser.add_argument("--seed", type=int, default=0, help="numpy Generator seed (default 0)")
    args = parser.parse_args(argv)
    return fuzz(args.seconds, args.cases, args.seed)


if __name__ == "__main__":
    sys.exit(main())
