"""The ground MCU (the Arduino on the laptop's USB port): radio ↔ serial bridge.

One firmware loop, woken when the radio receives, when serial bytes land, or when the 1 Hz
timer is due (the emulation sleeps between wake-ups instead of spinning ``loop()``):

1. empty the RX FIFO at the start of every pass (a full RX FIFO means no ACK, and the drone
   retries), then feed those packets through the thesis' stage machine
   (:mod:`~firmware_sim.mcu.stage_machine`); a completed pair goes to the laptop as one 'S' frame;
2. decode serial input with :class:`~protocol.serial_frame.SerialFramer`: a 'P' frame's payload
   is queued as the next ACK payload, replacing one not yet sent
   (:mod:`~firmware_sim.mcu.ack_slot`); the laptop's 'H' is tracked; anything malformed is
   dropped and counted by the framer, never fatal;
3. at 1 Hz, 'T' link telemetry and 'H' heartbeat (role 1).

``Serial.write`` on an Arduino blocks once its 64-byte TX buffer is full, and so does this loop
(:meth:`McuUart.us_until_writable`): at loop rates the serial line cannot carry, the bridge stops
draining the radio and the drone's writes start failing, as on the bench.

Counters are the ones the firmware can observe: ``duplicates`` are packets byte-identical to the
one before (the chip discards true retransmissions silently; only ones that slip through, e.g.
after a drone reset, are visible), and ``rx_fifo_overflows`` counts the passes that found the RX
FIFO full (FIFO_STATUS.RX_FULL: packets may have been refused meanwhile).  The emulator's own
counts are in the chip's :class:`~firmware_sim.radio.RadioStats`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Protocol

from firmware_sim.mcu.ack_slot import AckPayloadSlot
from firmware_sim.mcu.drone import DRONE_TO_GROUND
from firmware_sim.mcu.stage_machine import StageMachine
from firmware_sim.radio import Nrf24Chip
from firmware_sim.scheduler import Scheduler
from protocol.errors import DecodeError
from protocol.serial_frame import (
    ERROR_TEXT_MAX,
    FRAME_HEARTBEAT,
    FRAME_PWM,
    FRAME_STATE,
    Frame,
    SerialFramer,
)
from protocol.serial_messages import PROTOCOL_VERSION, ErrorReport, Heartbeat, LinkTelemetry

LOOP_PRIORITY = 20
U32 = 0xFFFFFFFF

#: 'E' codes the ground MCU sends
ERROR_FORMAT_MISMATCH = 1
ERROR_VERSION_MISMATCH = 2
ERROR_PWM_REFUSED = 3


class McuUart(Protocol):
    """The MCU end of the serial line (a :class:`~firmware_sim.serial_line.SerialEndpoint`)."""

    def write(self, data: bytes) -> int: ...

    def read_available(self) -> bytes: ...

    def us_until_writable(self) -> int: ...

    def add_listener(self, callback) -> None: ...


@dataclass(frozen=True)
class GroundConfig:
    """How the ground MCU firmware is built.

    Attributes
    ----------
    fmt : str
        State/PWM format of the link (checked against the laptop's heartbeat).
    packet_cost_us : int
        MCU time per received radio packet: the SPI read and the stage machine (an estimate).
    frame_cost_us : int
        MCU time per received serial frame: COBS and a table-driven CRC-16 on a 16 MHz AVR
        (an estimate).
    telemetry_period_us : int
        'T' and 'H' period (1 s).
    address : bytes
        The address the drone writes to; read on pipe 1.
    """

    fmt: str = "binary"
    packet_cost_us: int = 100
    frame_cost_us: int = 50
    telemetry_period_us: int = 1_000_000
    address: bytes = DRONE_TO_GROUND


class GroundMcu:
    """The ground MCU firmware as a scheduler process, started at construction.

    Parameters
    ----------
    scheduler : Scheduler
    chip : Nrf24Chip
        The ground radio (PRX, listening on pipe 1).
    uart : McuUart
        The MCU end of the serial line.
    config : GroundConfig
    """

    PIPE = 1

    def __init__(self, scheduler: Scheduler, chip: Nrf24Chip, uart: McuUart,
                 config: GroundConfig | None = None):
        self.config = config or GroundConfig()
        self.chip = chip
        self.uart = uart
        self._sched = scheduler
        self.stages = StageMachine(self.config.fmt)
        self.slot = AckPayloadSlot(chip, self.PIPE)
        self.framer = SerialFramer()
        self._backlog: deque[bytes] = deque()
        self._last_packet = b""
        self._telemetry_due = False
        self.rx_packets = self.duplicates = self.rx_fifo_full_seen = 0
        self.state_frames_sent = self.unexpected_frames = self.errors_sent = 0
        self.laptop_heartbeats = 0
        self.laptop_seen_at_us: int | None = None
        self.laptop_heartbeat: Heartbeat | None = None
        self._wake = scheduler.signal("ground-mcu.wake")
        chip.open_reading_pipe(self.PIPE, self.config.address)
        chip.start_listening()
        uart.add_listener(self._wake.fire)
        chip.add_rx_listener(self._wake.fire)      # the nRF24 IRQ line wakes the loop
        # nothing here looks at the airframe: the kernel need not advance it for these events
        scheduler.every(self.config.telemetry_period_us, self._telemetry_tick,
                        priority=LOOP_PRIORITY, name="ground-mcu.1hz", world=False)
        self.process = scheduler.spawn(self._loop(), priority=LOOP_PRIORITY, name="ground-mcu",
                                       world=False)

    def _telemetry_tick(self, now_us: int) -> None:
        self._telemetry_due = True
        self._wake.fire()

    # -- the loop -------------------------------------------------------------------------
    def _loop(self):
        cfg, chip, uart, framer, backlog = (self.config, self.chip, self.uart, self.framer,
                                            self._backlog)
        while True:
            worked = False
            if chip.rx_fifo_full():
                self.rx_fifo_full_seen += 1
            # one pass takes the packets present when it starts (at most the 3 of the FIFO and
            # 3 held back by the last 'P'), then serial and the timer: under overload, with
            # Serial.write blocking, radio traffic must not starve the rest
            while chip.available():
                backlog.append(self._read_packet())
            for _ in range(len(backlog)):
                worked = True
                packet = backlog.popleft()
                if cfg.packet_cost_us:
                    yield cfg.packet_cost_us
                pair = self._on_packet(packet)
                if pair is not None:
                    yield from self._send(FRAME_STATE, pair)
            data = uart.read_available()
            if data:
                framer.feed(data)
            while (frame := framer.next_frame()) is not None:
                worked = True
                if cfg.frame_cost_us:
                    yield cfg.frame_cost_us
                yield from self._on_frame(frame)
            if self._telemetry_due:
                worked = True
                self._telemetry_due = False
                yield from self._send(LinkTelemetry.frame_type, self._telemetry().encode())
                yield from self._send(FRAME_HEARTBEAT, Heartbeat(
                    "ground_mcu", PROTOCOL_VERSION, cfg.fmt).encode())
            if not worked:
                yield self._wake

    def _read_packet(self) -> bytes:
        self.slot.packet_arrived()
        return self.chip.read()

    def _on_packet(self, packet: bytes) -> bytes | None:
        """The 'S' payload (packet L then Q) when ``packet`` completes a pair."""
        if packet == self._last_packet:
            self.duplicates += 1
            return None
        self._last_packet = packet
        self.rx_packets += 1
        pair = self.stages.feed(packet)
        if pair is None:
            return None
        self.state_frames_sent += 1
        return pair[0] + pair[1]

    def _on_frame(self, frame: Frame):
        if frame.type == FRAME_PWM:
            while self.chip.available():          # see ack_slot: empty the RX FIFO first
                self._backlog.append(self._read_packet())
            if not self.slot.offer(frame.payload):
                yield from self._error(ERROR_PWM_REFUSED, "ACK payload refused: TX FIFO full")
        elif frame.type == FRAME_HEARTBEAT:
            yield from self._on_heartbeat(frame.payload)
        else:
            self.unexpected_frames += 1

    def _on_heartbeat(self, payload: bytes):
        try:
            hb = Heartbeat.decode(payload)
        except DecodeError:
            self.unexpected_frames += 1
            return
        if hb.role != "laptop":
            self.unexpected_frames += 1
            return
        previous, self.laptop_heartbeat = self.laptop_heartbeat, hb
        self.laptop_heartbeats += 1
        self.laptop_seen_at_us = self._sched.now_us()
        if previous == hb:
            return                                # report a mismatch once, when it appears
        if hb.version != PROTOCOL_VERSION:
            yield from self._error(ERROR_VERSION_MISMATCH,
                                   f"laptop protocol v{hb.version}, MCU v{PROTOCOL_VERSION}")
        elif hb.format != self.config.fmt:
            yield from self._error(ERROR_FORMAT_MISMATCH,
                                   f"laptop {hb.format}, MCU {self.config.fmt}")

    def _error(self, code: int, text: str):
        self.errors_sent += 1
        yield from self._send(ErrorReport.frame_type,
                              ErrorReport(code, text[:ERROR_TEXT_MAX]).encode())

    def _send(self, frame_type: int, payload: bytes):
        """``Serial.write`` of one frame: blocks while the UART's TX buffer is full."""
        data = self.framer.encode(frame_type, payload)
        while data:
            n = self.uart.write(data)
            data = data[n:]
            if data:
                yield max(1, self.uart.us_until_writable())

    # -- reporting ------------------------------------------------------------------------
    def _telemetry(self) -> LinkTelemetry:
        return LinkTelemetry(
            t_ms=(self._sched.now_us() // 1000) & U32, rx_packets=self.rx_packets & U32,
            duplicates=self.duplicates & U32, resyncs=self.stages.resyncs & U32,
            ack_payloads_queued=self.slot.queued & U32,
            ack_payloads_replaced=self.slot.replaced & U32,
            rx_fifo_overflows=self.rx_fifo_full_seen & U32)

    def stats(self) -> dict:
        hb = self.laptop_heartbeat
        return {
            "rx_packets": self.rx_packets,
            "pairs": self.stages.pairs,
            "resyncs": self.stages.resyncs,
            "packets_dropped": self.stages.dropped,
            "duplicates_seen": self.duplicates,
            "rx_fifo_full_seen": self.rx_fifo_full_seen,
            "state_frames_sent": self.state_frames_sent,
            "payloads_queued": self.slot.queued,
            "payloads_replaced": self.slot.replaced,
            "payloads_refused": self.slot.refused,
            "serial_rx": dict(self.framer.stats),
            "unexpected_frames": self.unexpected_frames,
            "errors_sent": self.errors_sent,
            "laptop_heartbeats": self.laptop_heartbeats,
            "laptop_format": hb.format if hb is not None else None,
        }
