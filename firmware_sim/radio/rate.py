"""How fast the L + Q + ACK-payload exchange of PROTOCOL.md §2–3 can run over the radio alone.

:func:`lq_cycle_time_us` is the closed form (two first-attempt-successful writes, see
:func:`~firmware_sim.radio.timing.write_time_us`); :func:`measure_lq_loop` runs two emulated chips
back to back (the drone writes L then Q as fast as ``write()`` returns, the ground side answers
each Q with an ACK payload) and measures; :func:`max_loop_rate_hz` is the benchmark's entry point.
Neither MCU spends any time of its own here, so these are upper bounds for the whole link.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_sim.radio.air import Air
from firmware_sim.radio.chip import Nrf24Chip
from firmware_sim.radio.timing import RadioConfig, write_time_us
from firmware_sim.scheduler import Scheduler
from protocol.wire_format import WireFormat

DRONE_TO_GROUND = b"QGND1"
L_LEN, Q_LEN = WireFormat.BINARY.state_packet_lengths
PWM_LEN = WireFormat.BINARY.pwm_format.payload_length


def lq_cycle_time_us(config: RadioConfig, *, l_len: int = L_LEN, q_len: int = Q_LEN,
                     ack_len: int = PWM_LEN) -> float:
    """One cycle by formula: L (its ACK carries the reply to the last Q) then Q (plain ACK)."""
    return write_time_us(l_len, ack_len, config) + write_time_us(q_len, 0, config)


@dataclass(frozen=True)
class LoopMeasurement:
    """What :func:`measure_lq_loop` saw."""

    cycle_us: float        # mean cycle time, the first cycle (no reply queued yet) excluded
    rate_hz: float
    cycles: int
    writes_acked: int
    writes_lost: int
    replies_received: int  # ACK payloads the drone read


def measure_lq_loop(config: RadioConfig, *, cycles: int = 200, l_len: int = L_LEN,
                    q_len: int = Q_LEN, ack_len: int = PWM_LEN, loss: str = "none",
                    seed: int = 0) -> LoopMeasurement:
    """Run ``cycles`` back-to-back L + Q cycles between two emulated chips and time them."""
    if cycles < 2:
        raise ValueError("need at least 2 cycles")
    sched = Scheduler()
    air = Air(np.random.default_rng(seed), loss)
    drone = Nrf24Chip(sched, air, config, name="drone")
    ground = Nrf24Chip(sched, air, config, name="ground")
    drone.open_writing_pipe(DRONE_TO_GROUND)
    ground.open_reading_pipe(1, DRONE_TO_GROUND)
    ground.start_listening()
    starts: list[int] = []
    replies = [0]

    def drone_loop():
        yield 200                                  # let the receiver settle into RX
        for k in range(cycles + 1):
            starts.append(sched.now_us())
            seq = k & 0xFF
            for key, length in ((b"L", l_len), (b"Q", q_len)):
                yield from drone.write((key + bytes([seq])).ljust(length, b"\0"))
                while drone.available():
                    drone.read()
                    replies[0] += 1
        sched.stop()

    def ground_loop():
        while True:
            yield ground.rx_signal
            while ground.available():
                data = ground.read()
                if data[:1] == b"Q":
                    ground.write_ack_payload(1, (b"P" + data[1:2]).ljust(ack_len, b"\0"))

    sched.spawn(ground_loop(), name="ground")
    sched.spawn(drone_loop(), name="drone")
    sched.run_until(10**12)
    cycle_us = (starts[-1] - starts[1]) / (cycles - 1)
    return LoopMeasurement(cycle_us=cycle_us, rate_hz=1e6 / cycle_us, cycles=cycles,
                           writes_acked=drone.stats.acked, writes_lost=drone.stats.lost,
                           replies_received=replies[0])


def max_loop_rate_hz(data_rate_bps: int, *, cycles: int = 200, **config_overrides) -> float:
    """The highest L + Q + ACK-payload loop rate the radio sustains, measured by emulation (Hz)."""
    config = RadioConfig(data_rate_bps=data_rate_bps, **config_overrides)
    return measure_lq_loop(config, cycles=cycles).rate_hz
