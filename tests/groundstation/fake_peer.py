"""Test doubles for the far side of the serial link: byte queues and a ground MCU + drone.

:class:`FakeGroundMcu` is a deliberately small stand-in for the airborne side, written from
PROTOCOL.md alone (the real one is ``firmware_sim``): every drone cycle it applies the newest
PWM that arrived (one cycle of ACK-payload delay), runs the drone's arm/disarm/kill handling and
its latched 0.5 s failsafe, and sends the plant's true state as an 'S' frame; 'T' and 'H' at
1 Hz.  Only bytes cross, so the ground station under test cannot tell it from the real thing.
"""

from __future__ import annotations

from protocol.pwm import decode_pwm
from protocol.serial_frame import (
    FRAME_HEARTBEAT,
    FRAME_PWM,
    FRAME_STATE,
    FRAME_TELEMETRY,
    SerialFramer,
)
from protocol.serial_messages import Heartbeat, LinkTelemetry
from protocol.state_packets import StateSample, encode_state


class MemoryLine:
    """One direction of an in-memory serial line."""

    def __init__(self):
        self.buffer = bytearray()

    def write(self, data: bytes) -> int:
        self.buffer += data
        return len(data)

    def take(self) -> bytes:
        data = bytes(self.buffer)
        self.buffer.clear()
        return data


class HostEnd:
    """The laptop's ByteTransport on a pair of memory lines."""

    def __init__(self, rx: MemoryLine, tx: MemoryLine):
        self.rx, self.tx = rx, tx
        self.written: list[bytes] = []
        self.closed = False

    def write(self, data: bytes) -> int:
        self.written.append(bytes(data))
        return self.tx.write(data)

    def read_available(self) -> bytes:
        return self.rx.take()

    def close(self) -> None:
        self.closed = True


def state_sample(seq=0, t_ms=0, *, z_m=0.0, w_m_s=0.0, armed=False, failsafe=False, x_m=0.0,
                 y_m=0.0, yaw_rad=0.0) -> StateSample:
    return StateSample(seq=seq, t_ms=t_ms, roll_rad=0.0, pitch_rad=0.0, yaw_rad=yaw_rad,
                       p_rad_s=0.0, q_rad_s=0.0, r_rad_s=0.0, u_m_s=0.0, v_m_s=0.0,
                       w_m_s=w_m_s, x_m=x_m, y_m=y_m, z_m=z_m, vbat_v=15.0, armed=armed,
                       failsafe=failsafe, gnss_fix=True, estimator_ok=True)


def state_frame(sample: StateSample, fmt: str = "binary") -> bytes:
    l_pkt, q_pkt = encode_state(sample, fmt)
    return SerialFramer().encode(FRAME_STATE, l_pkt + q_pkt)


class FakeGroundMcu:
    """Plant + drone logic + ground MCU as bytes (see the module docstring).

    ``silent_between`` is a list of (t0_us, t1_us) spans during which nothing crosses the line
    in either direction (a radio outage).
    """

    def __init__(self, params, *, fmt: str = "binary", failsafe_timeout_s: float = 0.5,
                 silent_between=()):
        from firmware_sim.plant import Plant  # tests may use the simulator; the package not

        self.plant = Plant(params)
        self.fmt = fmt
        self.period_us = params.rates.mcu_period_us
        self.to_host, self.from_host = MemoryLine(), MemoryLine()
        self.host = HostEnd(self.to_host, self.from_host)
        self.framer = SerialFramer()
        self.failsafe_timeout_us = int(failsafe_timeout_s * 1e6)
        self.silent_between = tuple(silent_between)
        self.armed = fmt == "ascii"
        self.failsafe = False
        self.pwm_us = tuple(self.plant.actuation.motors_off_pwm().tolist())
        self.last_pwm_us_at: int | None = None
        self.seq = 0
        self.next_cycle_us = 0
        self.queued = self.replaced = 0
        self._pending = None
        self.commands: list[tuple[int, str]] = []

    def _silent(self, t_us: int) -> bool:
        return any(t0 <= t_us < t1 for t0, t1 in self.silent_between)

    def step_to(self, t_us: int) -> None:
        while self.next_cycle_us <= t_us:
            self._cycle(self.next_cycle_us)
            self.next_cycle_us += self.period_us

    def _cycle(self, now_us: int) -> None:
        self.plant.advance_to(now_us)
        data = self.from_host.take()
        if not self._silent(now_us):
            self.framer.feed(data)
            while (frame := self.framer.next_frame()) is not None:
                if frame.type == FRAME_PWM:
                    self.replaced += self._pending is not None
                    self.queued += 1
                    self._pending = decode_pwm(frame.payload, self.fmt)
        if self._pending is not None:
            self._apply(self._pending, now_us)
            self._pending = None
        if self.armed and not self.failsafe and self.last_pwm_us_at is not None \
                and now_us - self.last_pwm_us_at >= self.failsafe_timeout_us:
            self.failsafe = True
        if self.armed and not self.failsafe:
            self.plant.apply_pwm(self.pwm_us)
        else:
            self.plant.motors_off()
        x = self.plant.x[:12].tolist()
        sample = StateSample(
            seq=self.seq & 0xFF, t_ms=(now_us // 1000) & 0xFFFF, roll_rad=x[0], pitch_rad=x[1],
            yaw_rad=x[2], p_rad_s=x[3], q_rad_s=x[4], r_rad_s=x[5], u_m_s=x[6], v_m_s=x[7],
            w_m_s=x[8], x_m=x[9], y_m=x[10], z_m=x[11], vbat_v=15.0, armed=self.armed,
            failsafe=self.failsafe, gnss_fix=True, estimator_ok=True)
        self.seq += 1
        if self._silent(now_us):
            return
        l_pkt, q_pkt = encode_state(sample, self.fmt)
        self.to_host.write(self.framer.encode(FRAME_STATE, l_pkt + q_pkt))
        if now_us % 1_000_000 < self.period_us:
            self.to_host.write(self.framer.encode(FRAME_TELEMETRY, LinkTelemetry(
                now_us // 1000, rx_packets=2 * self.seq, ack_payloads_queued=self.queued,
                ack_payloads_replaced=self.replaced).encode()))
            self.to_host.write(self.framer.encode(
                FRAME_HEARTBEAT, Heartbeat("ground_mcu", format=self.fmt).encode()))

    def _apply(self, cmd, now_us: int) -> None:
        self.last_pwm_us_at = now_us
        if cmd.command != "none":
            self.commands.append((now_us, cmd.command))
        if cmd.command == "arm":
            self.armed, self.failsafe = True, False
        elif cmd.command in ("disarm", "kill"):
            self.armed = False
        if self.fmt == "ascii" and self.failsafe and max(cmd.pwm_us) <= 1000:
            self.failsafe = False  # crude: the 1 s of all-000 rule, shortened
        self.pwm_us = cmd.pwm_us


def run_lockstep(session, mcu: FakeGroundMcu, *, until_s: float, poll_us: int = 1000):
    """Step the fake airborne side and poll the session on one simulated clock."""
    t_us = 0
    end_us = int(until_s * 1e6)
    while t_us <= end_us and not session.done:
        mcu.step_to(t_us)
        session.poll(t_us)
        t_us += poll_us
    return t_us


class FakeWallClock:
    """Stands in for the wall clock: sleeping advances it (and the fake vehicle with it).

    ``interrupt_at_s``: raise KeyboardInterrupt once the clock passes each of these times (a
    Ctrl+C); ``close_at_s``: from then on the port is gone (TransportClosedError).
    """

    def __init__(self, mcu=None, interrupt_at_s=(), close_at_s=None):
        self.t_ns = 0
        self.mcu = mcu
        self.interrupts = sorted(interrupt_at_s)
        self.close_at_s = close_at_s

    def now_ns(self):
        return self.t_ns

    def sleep(self, seconds):
        from groundstation.links.transports import TransportClosedError

        self.t_ns += round(seconds * 1e9)
        if self.mcu is not None:
            self.mcu.step_to(self.t_ns // 1000)
        if self.interrupts and self.t_ns >= self.interrupts[0] * 1e9:
            self.interrupts.pop(0)
            raise KeyboardInterrupt
        if self.close_at_s is not None and self.t_ns >= self.close_at_s * 1e9:
            raise TransportClosedError("fake://: peer closed the port (gone)")
