"""The serial link's health from what the laptop can observe of it (PROTOCOL.md §2–4).

The laptop sees, for every 'S' frame, its arrival time on the laptop clock ``a`` and (binary
format only) the drone's cycle counter ``seq``, the drone clock ``t_ms`` and its status bits; for
every 'P' frame it writes, the write time ``w``, the state it answers and its command byte; the
ground MCU's cumulative counters in 'T' frames; heartbeats and error reports.  It cannot see when
the drone applies a command: no state field echoes it.  The figures below are defined from those
observations only.

Definitions
-----------
state rate
    'S' frames that arrived in the last ``window_s`` (1 s), per second of that window (in the
    first second of a link: frames after the first, per second since the first).
loss %
    Binary: from seq gaps over the same window, ``missed / (missed + received)``; a cycle whose
    seq never arrives counts once, a repeated seq counts as a duplicate, not as loss.  Gaps
    longer than the 8-bit seq can tell apart (256 cycles) are sized with ``t_ms``.  Ascii
    carries no seq and no clock: the laptop can measure the arrival rate but cannot tell a lost
    cycle from a slower drone loop, nor a repeated state from a new one, so ``loss_pct`` is None
    and, when the expected cycle rate is known, ``rate_deficit_pct = 1 - rate / expected`` is
    the best proxy.
round trip (``rtt_ms``)
    The command round trip laptop → ground MCU → radio → drone → radio → ground MCU → laptop:
    from writing the first 'P' that carries an ``arm``, ``disarm`` or ``kill`` command the
    drone's state does not yet show, to the arrival of the first 'S' whose status bits show it
    (armed set, or armed cleared).  It includes the wait for the drone's next packet to carry the
    ACK payload.  Measured at every such command (binary only; an attempt the drone has not
    confirmed within 2 s is abandoned); the last value is reported.
ACK-payload age (``ack_age_ms``)
    When state ``m`` arrives, the newest 'P' the laptop has written answers some state ``n``;
    it is what the ground MCU offers the drone on the ACKs of cycle ``m`` (at best: a 'P'
    written just before ``a_m`` may reach the ground MCU only after the drone's packet).  Its
    age is ``t_ms(m) - t_ms(n)`` on the drone's clock (binary) or ``a_m - a_n`` on the laptop's
    (ascii).  One drone cycle when every state is answered before the next arrives; one more
    cycle for every state left unanswered.
failsafe countdown (``failsafe_countdown_s``)
    ``failsafe_timeout_s - (now - w_last)``, at least 0, where ``w_last`` is when the last 'P'
    was written.  The drone restarts its timer when the payload *arrives*, later than ``w_last``,
    so this is a lower bound on the time the drone has left: conservative.
failsafe state
    The drone's status bit 1 in the newest state (binary); ``failsafe_events`` counts its rising
    edges.  In ascii it is inferred: an event is counted when no 'P' was written for
    ``failsafe_timeout_s`` after PWM had been flowing.
sent / acked / lost
    ``sent``: 'P' frames written.  ``acked``: the payloads the ground MCU reports it put on an
    ACK, ``ack_payloads_queued - ack_payloads_replaced`` from its newest 'T' (counted since the
    MCU started; None before any 'T').  ``lost``: of the 'P' frames written at least
    ``IN_FLIGHT_GUARD_US`` before that 'T' arrived (so they must have reached the MCU before it
    sent the 'T'), those it does not report as acked: dropped on the serial line or replaced in
    its one-deep queue.  Payloads written after the newest 'T' are in neither count yet.
resyncs
    ``serial_resyncs``: frames the laptop's deframer dropped (each costs a resynchronisation at
    the next 0x00; ``drops`` has them by cause, ``crc_errors`` the CRC ones), and
    ``mcu_resyncs``: the ground MCU's L/Q receive-stage resyncs from its newest 'T'.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import ClassVar

from protocol.serial_messages import ErrorReport, Heartbeat, LinkTelemetry
from protocol.wire_format import WireFormat

from .base import LinkHealth, LinkStatus

SEQ_MODULUS = 256
T_MS_MODULUS = 1 << 16
RTT_GIVE_UP_US = 2_000_000
#: A 'P' written this shortly before a 'T' arrives may still be on its way to the ground MCU
#: (a 16-byte 'P' plus a 31-byte 'T' take 4.1 ms at 115200 baud).
IN_FLIGHT_GUARD_US = 5_000


@dataclass(frozen=True)
class SerialLinkHealth(LinkHealth):
    """The serial link's snapshot: the common figures plus what only this link can tell (see
    the module docstring).  ``resyncs`` is ``serial_resyncs + mcu_resyncs``."""

    kind: ClassVar[str] = "serial"

    format: str = "binary"
    rate_deficit_pct: float | None = None
    ack_age_ms: float | None = None
    serial_resyncs: int = 0
    mcu_resyncs: int | None = None
    heartbeats_sent: int = 0
    heartbeats_received: int = 0
    errors_received: int = 0
    #: the commands are authenticated (signed 'p' payloads, PROTOCOL.md §3)
    pwm_auth: bool = False
    mcu: LinkTelemetry | None = field(default=None, repr=False)

    def stats(self) -> dict:
        out = super().stats()
        out["mcu"] = None if self.mcu is None else {
            f.name: getattr(self.mcu, f.name) for f in fields(self.mcu)}
        return out


@dataclass
class _State:
    arrival_us: int
    seq: int | None
    t_ms: int | None


class SerialHealthEstimator:
    """Accumulates observations; :meth:`snapshot` gives a :class:`SerialLinkHealth`.

    Parameters
    ----------
    fmt : WireFormat
        What the state packets can tell (see the module docstring); the link updates
        :attr:`fmt` when it learns its peer speaks another format.
    window_s : float
        Window of the rate and loss figures.
    failsafe_timeout_s : float
        The drone's failsafe timeout (PROTOCOL.md §3: 0.5 s by default).
    expected_rate_hz : float, optional
        The drone's cycle rate, for ``rate_deficit_pct``.
    """

    def __init__(self, fmt: WireFormat = WireFormat.BINARY, *, window_s: float = 1.0,
                 failsafe_timeout_s: float = 0.5, expected_rate_hz: float | None = None):
        self.fmt = WireFormat(fmt)
        self.window_us = int(window_s * 1e6)
        self.failsafe_timeout_us = int(failsafe_timeout_s * 1e6)
        self.expected_rate_hz = expected_rate_hz
        self._window: deque[tuple[int, int, int]] = deque()  # (arrival, received, missed)
        self._last: _State | None = None
        self._first_us: int | None = None
        self._answered: _State | None = None                  # the state the newest P answers
        self._period_ms: float | None = None
        self.states_received = self.states_missed = self.duplicates = 0
        self.sent = 0
        self.last_write_us: int | None = None
        self._recent_writes: deque[int] = deque(maxlen=256)
        self._sent_before_telemetry = 0
        self.ack_age_ms: float | None = None
        self.rtt_ms: float | None = None
        self._rtt_pending: tuple[str, int] | None = None      # (command, first write time)
        self.ready: bool | None = None
        self.armed: bool | None = None
        self.failsafe: bool | None = None
        self.failsafe_events = 0
        self._silence_counted = False                         # ascii: this silence counted
        self.lost_events = self.recoveries = 0
        self.link_lost = False
        self.telemetry: LinkTelemetry | None = None
        self.heartbeat: Heartbeat | None = None
        self.heartbeats_received = 0
        self.errors: deque[tuple[int, ErrorReport]] = deque(maxlen=16)
        self.errors_received = 0

    # ------------------------------------------------------------------ observations

    def on_state(self, now_us: int, *, seq: int | None = None, t_ms: int | None = None,
                 armed: bool | None = None, failsafe: bool | None = None,
                 ready: bool | None = None) -> None:
        """A good 'S' frame arrived at ``now_us`` (seq, t_ms and flags: binary only).

        ``ready`` is the drone's "estimator healthy" bit; while disarmed it means ready to arm,
        and an arm sent before that is not a round trip (the drone is waiting for a fix).
        """
        self.ready = ready
        state = _State(now_us, seq, t_ms)
        if self._first_us is None:
            self._first_us = now_us
        received, missed = 1, 0
        if seq is not None and self._last is not None and self._last.seq is not None:
            cycles = self._cycles_between(self._last, state)
            if cycles == 0:
                self.duplicates += 1
                received = 0
            else:
                missed = cycles - 1
        self.states_received += received
        self.states_missed += missed
        self._window.append((now_us, received, missed))
        self._age_of_offered_command(state)
        self._last = state
        self._status(now_us, armed, failsafe)
        self._trim(now_us)

    def on_pwm_written(self, now_us: int, command: str | None = None) -> None:
        """The laptop wrote the 'P' answering the newest state (command None in ascii)."""
        self.sent += 1
        self.check_silence(now_us)
        self._silence_counted = False
        self.last_write_us = now_us
        self._recent_writes.append(now_us)
        if self._last is not None:
            self._answered = self._last
        if command in ("arm", "disarm", "kill") and self._rtt_pending is None \
                and self.armed is not None and self.armed != (command == "arm") \
                and not (command == "arm" and self.ready is False):
            self._rtt_pending = (command, now_us)

    def on_telemetry(self, now_us: int, telemetry: LinkTelemetry) -> None:
        self.telemetry = telemetry
        in_flight = sum(1 for w in self._recent_writes if w > now_us - IN_FLIGHT_GUARD_US)
        self._sent_before_telemetry = self.sent - in_flight

    def on_heartbeat(self, heartbeat: Heartbeat) -> None:
        self.heartbeat = heartbeat
        self.heartbeats_received += 1

    def on_error(self, now_us: int, report: ErrorReport) -> None:
        self.errors.append((now_us, report))
        self.errors_received += 1

    def on_lost(self, now_us: int) -> None:
        self.link_lost = True
        self.lost_events += 1

    def on_recovered(self, now_us: int) -> None:
        self.link_lost = False
        self.recoveries += 1

    # ------------------------------------------------------------------ figures

    def failsafe_countdown_s(self, now_us: int) -> float | None:
        if self.last_write_us is None:
            return None
        return max(0, self.failsafe_timeout_us - (now_us - self.last_write_us)) / 1e6

    def snapshot(self, now_us: int, framer_stats: Mapping[str, int],
                 link_drops: Mapping[str, int] | None = None, *,
                 heartbeats_sent: int = 0, pwm_auth: bool = False) -> SerialLinkHealth:
        """The figures at ``now_us``; ``framer_stats`` is :attr:`SerialFramer.stats`."""
        self._trim(now_us)
        self.check_silence(now_us)
        drops = {cause: n for cause, n in framer_stats.items() if cause != "frames"}
        serial_resyncs = sum(drops.values())
        drops.update(link_drops or {})
        received = sum(r for _, r, _ in self._window)
        missed = sum(m for _, _, m in self._window)
        rate_hz = received / (self.window_us / 1e6)
        if self._first_us is not None and now_us - self._first_us < self.window_us:
            # younger than the window: the rate over the time there has been a link
            span_us = (self._window[-1][0] - self._first_us) if self._window else 0
            rate_hz = (received - 1) / (span_us / 1e6) if received > 1 and span_us > 0 else 0.0
        loss = None
        if self.fmt.carries_seq and received + missed > 0:
            loss = 100.0 * missed / (received + missed)
        deficit = None
        if self.expected_rate_hz and self._last is not None:
            deficit = max(0.0, 100.0 * (1.0 - rate_hz / self.expected_rate_hz))
        acked = lost = mcu_resyncs = None
        if self.telemetry is not None:
            t = self.telemetry
            acked = max(0, t.ack_payloads_queued - t.ack_payloads_replaced)
            lost = max(0, self._sent_before_telemetry - acked)
            mcu_resyncs = t.resyncs
        status = (LinkStatus.WAITING if self._last is None
                  else LinkStatus.LOST if self.link_lost else LinkStatus.UP)
        last_error = None
        if self.errors:
            report = self.errors[-1][1]
            last_error = f"{report.code}: {report.text}" if report.text else str(report.code)
        return SerialLinkHealth(
            t_us=now_us, status=status, lost_events=self.lost_events,
            recoveries=self.recoveries, states_received=self.states_received,
            states_missed=self.states_missed, duplicates=self.duplicates, state_rate_hz=rate_hz,
            loss_pct=loss, rate_deficit_pct=deficit, rtt_ms=self.rtt_ms,
            ack_age_ms=self.ack_age_ms, sent=self.sent, acked=acked,
            lost=lost, crc_errors=drops.get("crc", 0),
            resyncs=serial_resyncs + (mcu_resyncs or 0), serial_resyncs=serial_resyncs,
            mcu_resyncs=mcu_resyncs, drops=drops, failsafe=self.failsafe,
            failsafe_events=self.failsafe_events,
            failsafe_countdown_s=self.failsafe_countdown_s(now_us), armed=self.armed,
            peer_seen=self._last is not None or self.heartbeat is not None,
            peer_format=None if self.heartbeat is None else self.heartbeat.format,
            heartbeats_sent=heartbeats_sent, heartbeats_received=self.heartbeats_received,
            errors_received=self.errors_received, last_error=last_error, mcu=self.telemetry,
            format=self.fmt.value, pwm_auth=pwm_auth)

    # ------------------------------------------------------------------ internals

    def _cycles_between(self, prev: _State, cur: _State) -> int:
        """Drone cycles from ``prev`` to ``cur``: the seq step, sized with t_ms past 255."""
        cycles = (cur.seq - prev.seq) % SEQ_MODULUS
        if prev.t_ms is not None and cur.t_ms is not None and self._period_ms:
            dt_ms = (cur.t_ms - prev.t_ms) % T_MS_MODULUS
            wraps = round((dt_ms / self._period_ms - cycles) / SEQ_MODULUS)
            cycles += SEQ_MODULUS * max(0, wraps)
        if cycles == 1 and prev.t_ms is not None and cur.t_ms is not None:
            dt_ms = (cur.t_ms - prev.t_ms) % T_MS_MODULUS
            self._period_ms = dt_ms if self._period_ms is None \
                else 0.9 * self._period_ms + 0.1 * dt_ms
        return cycles

    def _age_of_offered_command(self, state: _State) -> None:
        answered = self._answered
        if answered is None:
            return
        if state.t_ms is not None and answered.t_ms is not None:
            self.ack_age_ms = float((state.t_ms - answered.t_ms) % T_MS_MODULUS)
        else:
            self.ack_age_ms = (state.arrival_us - answered.arrival_us) / 1e3

    def _status(self, now_us: int, armed: bool | None, failsafe: bool | None) -> None:
        if failsafe and self.failsafe is False:
            self.failsafe_events += 1
        if failsafe is not None:
            self.failsafe = failsafe
        if armed is not None:
            self.armed = armed
            pending = self._rtt_pending
            if pending is not None:
                command, t0_us = pending
                if armed == (command == "arm"):
                    self.rtt_ms = (now_us - t0_us) / 1e3
                    self._rtt_pending = None
                elif now_us - t0_us > RTT_GIVE_UP_US:
                    self._rtt_pending = None

    def check_silence(self, now_us: int) -> None:
        """Without status bits (ascii) the failsafe is inferred: count each silence of
        ``failsafe_timeout`` after PWM had been flowing, once."""
        if self.fmt.carries_status or self.last_write_us is None or self._silence_counted:
            return
        if now_us - self.last_write_us >= self.failsafe_timeout_us:
            self.failsafe_events += 1
            self._silence_counted = True

    def _trim(self, now_us: int) -> None:
        horizon = now_us - self.window_us
        while self._window and self._window[0][0] <= horizon:
            self._window.popleft()
