"""Test doubles for the far side of the serial link: byte queues and a ground MCU + drone.

:class:`FakeGroundMcu` is a deliberately small stand-in for the airborne side, written from
PROTOCOL.md alone (the real one is ``firmware_sim``): every drone cycle it applies the newest
PWM that arrived (one cycle of ACK-payload delay), runs the drone's arm/disarm/kill handling and
its latched 0.5 s failsafe, and sends the plant's true state as an 'S' frame; 'T' and 'H' at
1 Hz.  Only bytes cross, so the ground station under test cannot tell it from the real thing.

:func:`fake_session` flies a :class:`~groundstation.session.FlightSession` on a
:class:`~groundstation.links.serial_link.SerialLink` over such a transport, :func:`run_lockstep`
steps both on one simulated clock, and :class:`FakeWallClock` stands in for the wall clock of
:class:`~groundstation.realtime.WallClock` (time passes only when the loop sleeps).
"""

from __future__ import annotations

import signal

from groundstation.autopilot import Autopilot
from groundstation.control.loop import ControlLoop
from groundstation.control.lqr import design_lqr
from groundstation.events import FlightEvent
from groundstation.links.serial_link import SerialLink
from groundstation.links.transports import TransportClosedError
from groundstation.realtime import WallClock
from groundstation.session import FlightSession
from groundstation.teleop.pilot import TeleopPilot
from protocol.errors import DecodeError
from protocol.pwm import PwmCommand, decode_pwm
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
    """The laptop's ByteTransport on a pair of memory lines.

    :meth:`hang_up` makes it behave like a port whose peer went away: every read and write
    raises :class:`TransportClosedError` from then on.
    """

    def __init__(self, rx: MemoryLine, tx: MemoryLine):
        self.rx, self.tx = rx, tx
        self.written: list[bytes] = []
        self.closed = False
        self.gone: str | None = None

    def hang_up(self, reason: str = "fake://: peer closed the port (gone)") -> None:
        self.gone = reason

    def write(self, data: bytes) -> int:
        if self.gone is not None:
            raise TransportClosedError(self.gone)
        self.written.append(bytes(data))
        return self.tx.write(data)

    def read_available(self) -> bytes:
        if self.gone is not None:
            raise TransportClosedError(self.gone)
        return self.rx.take()

    def fileno(self) -> None:
        return None  # nothing to wake on: the real-time loop polls at its period

    def close(self) -> None:
        self.closed = True


class Answerer:
    """A link listener that answers states the way the session does: one PWM command per state,
    carrying its seq, sent at once with ``link.send``.

    ``skip``: seqs left unanswered; ``command(seq)``: the command byte of each answer.  Keeps
    ``calls`` (now_us, seq) of every state and ``events`` of every link event.
    """

    def __init__(self, link=None, *, pwm_us=(1000,) * 4, command=lambda seq: "none",
                 skip=()):
        self.link = None
        self.pwm_us = tuple(pwm_us)
        self.command = command
        self.skip = set(skip)
        self.calls: list[tuple[int, int]] = []
        self.events: list[FlightEvent] = []
        if link is not None:
            self.attach(link)

    def attach(self, link):
        self.link = link
        link.listener = self
        return link

    def on_state(self, sample, now_us: int) -> None:
        self.calls.append((now_us, sample.seq))
        if sample.seq not in self.skip:
            self.link.send(PwmCommand(sample.seq, self.pwm_us, self.command(sample.seq)),
                           now_us)

    def on_link_event(self, event: FlightEvent) -> None:
        self.events.append(event)

    def of_type(self, kind) -> list:
        return [e for e in self.events if isinstance(e, kind)]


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
        self.bad_pwm = 0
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
                    try:
                        command = decode_pwm(frame.payload, self.fmt)
                    except DecodeError:
                        self.bad_pwm += 1  # another format's 'P': the drone ignores it
                        continue
                    self.replaced += self._pending is not None
                    self.queued += 1
                    self._pending = command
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


def fake_session(transport, params, script=None, *, fmt=None, duration_s=None,
                 peer_timeout_s=None, timer=None, link_label="fake://",
                 traffic=None) -> FlightSession:
    """A flight session on a serial link over ``transport``, built from the same parts as
    :func:`~groundstation.flight.build_flight` (the preset's LQR, the keyboard's pilot).

    ``fmt`` None follows the peer's format, as ``quadgs fly`` does by default.
    """
    pilot = TeleopPilot()
    link = SerialLink(transport, fmt=fmt, failsafe_timeout_s=pilot.config.failsafe_timeout_s,
                      expected_rate_hz=float(params.rates.mcu_hz), traffic=traffic)
    autopilot = Autopilot(ControlLoop(params, design_lqr(params)), pilot)
    return FlightSession(link, autopilot, pilot, script, duration_s=duration_s,
                         peer_timeout_s=peer_timeout_s, link_label=link_label,
                         ground_z_m=pilot.config.ground_z_m, timer=timer)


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

    ``interrupt_at_s``: once the clock passes each of these times, a Ctrl+C arrives: the
    SIGINT handler in place is called as the interpreter would call it (the
    :class:`WallClock`'s own while it runs).  ``close_at_s``: from then on the fake vehicle's
    port is gone (its reads and writes raise :class:`TransportClosedError`).
    """

    def __init__(self, mcu=None, interrupt_at_s=(), close_at_s=None):
        self.t_ns = 0
        self.mcu = mcu
        self.interrupts = sorted(interrupt_at_s)
        self.close_at_s = close_at_s

    def now_ns(self):
        return self.t_ns

    def wall_clock(self, **kw) -> WallClock:
        """A :class:`WallClock` on this fake time."""
        return WallClock(clock_ns=self.now_ns, sleep=self.sleep, **kw)

    def sleep(self, seconds):
        self.t_ns += round(seconds * 1e9)
        if self.mcu is not None:
            self.mcu.step_to(self.t_ns // 1000)
        if self.close_at_s is not None and self.t_ns >= self.close_at_s * 1e9:
            self.mcu.host.hang_up()
        if self.interrupts and self.t_ns >= self.interrupts[0] * 1e9:
            self.interrupts.pop(0)
            handler = signal.getsignal(signal.SIGINT)
            if callable(handler):
                handler(signal.SIGINT, None)
            elif handler == signal.SIG_DFL:
                raise KeyboardInterrupt
