"""A minimal stand-in for the ground station, speaking only bytes on the vehicle's serial end.

Not a controller: it answers every 'S' frame with a 'P' frame of fixed pulses (or sends at its
own rate), optionally arming first, and records what it received.  The real ground station lives
in ``groundstation/``; tests of the airborne side must not depend on it.
"""

from __future__ import annotations

from protocol.pwm import PwmCommand, PwmSigner, encode_pwm
from protocol.serial_frame import (
    FRAME_ERROR,
    FRAME_HEARTBEAT,
    FRAME_PWM,
    FRAME_STATE,
    FRAME_TELEMETRY,
    SerialFramer,
)
from protocol.serial_messages import (
    ErrorReport,
    Heartbeat,
    LinkTelemetry,
    split_state_payload,
)
from protocol.state_packets import decode_state
from protocol.wire_format import WireFormat


class FakeLaptop:
    """Answers the vehicle over ``transport`` (the vehicle's ``host`` endpoint).

    Parameters
    ----------
    scheduler : Scheduler
    transport : SerialEndpoint
        Must offer ``add_listener`` (arrival callbacks).
    fmt : str
        ``"binary"`` or ``"ascii"``.
    pwm_us : tuple of 4 int
        Pulses to send.
    arm : bool or "always"
        Send the ``arm`` command in the first answers (binary), or in every answer.
    answer_every_state : bool
        True: one 'P' per 'S' received.  False: ``period_us`` timer (with the newest seq).
    period_us : int
        Own sending period when not answering each state.
    extra_stale : bool
        Before each answer, send an older answer too (tests the one-payload slot).
    key : bytes, optional
        Sign payloads (authenticated format).
    heartbeat : bool
        Send the laptop 'H' at 1 Hz.
    """

    def __init__(self, scheduler, transport, *, fmt="binary", pwm_us=(1000,) * 4, arm=True,
                 answer_every_state=True, period_us=10_000, extra_stale=False, key=None,
                 heartbeat=False, heartbeat_format=None):
        self.sched = scheduler
        self.transport = transport
        self.fmt = WireFormat(fmt)
        self.pwm_us = tuple(pwm_us)
        self.arm = arm
        self.extra_stale = extra_stale
        self.signer = PwmSigner(key) if key is not None else None
        self.framer = SerialFramer()
        self.states = []            # (t_us, StateSample)
        self.telemetry = []         # (t_us, LinkTelemetry)
        self.heartbeats = []        # (t_us, Heartbeat)
        self.errors = []            # ErrorReport
        self.sent = 0
        self.enabled = True
        self._last_seq = 0
        self._arm_always = arm == "always"
        self._arm_left = 3 if arm else 0
        self._heartbeat_format = heartbeat_format or fmt
        transport.add_listener(self._on_bytes)
        if not answer_every_state:
            scheduler.every(period_us, lambda now: self._send(self._last_seq), name="laptop")
        self._answer_each = answer_every_state
        if heartbeat:
            scheduler.every(1_000_000, self._heartbeat, name="laptop-hb")

    def arm_next(self, n=3):
        """Send ``arm`` in the next ``n`` answers."""
        self._arm_left = n

    def _heartbeat(self, now_us):
        self._write(FRAME_HEARTBEAT, Heartbeat("laptop", 1, self._heartbeat_format).encode())

    def _on_bytes(self):
        self.framer.feed(self.transport.read_available())
        while (frame := self.framer.next_frame()) is not None:
            now = self.sched.now_us()
            if frame.type == FRAME_STATE:
                packet_l, packet_q = split_state_payload(frame.payload, self.fmt)
                sample = decode_state(packet_l, packet_q, self.fmt)
                self.states.append((now, sample))
                self._last_seq = sample.seq if sample.seq is not None else 0
                if self._answer_each:
                    if self.extra_stale:
                        self._send((self._last_seq - 1) & 0xFF)
                    self._send(self._last_seq)
            elif frame.type == FRAME_TELEMETRY:
                self.telemetry.append((now, LinkTelemetry.decode(frame.payload)))
            elif frame.type == FRAME_HEARTBEAT:
                self.heartbeats.append((now, Heartbeat.decode(frame.payload)))
            elif frame.type == FRAME_ERROR:
                self.errors.append(ErrorReport.decode(frame.payload))

    def _send(self, seq):
        if not self.enabled:
            return
        command = "none"
        if (self._arm_always or self._arm_left) and self.fmt.carries_command:
            command = "arm"
            self._arm_left = max(0, self._arm_left - 1)
        pwm_format = self.fmt.pwm_format
        cmd = PwmCommand(seq=seq if pwm_format.carries_seq else None, pwm_us=self.pwm_us,
                         command=command)
        if self.signer is not None:
            payload = self.signer.sign(cmd)
        else:
            payload = encode_pwm(cmd, pwm_format)
        self._write(FRAME_PWM, payload)
        self.sent += 1

    def _write(self, frame_type, payload):
        wire = self.framer.encode(frame_type, payload)
        assert self.transport.write(wire) == len(wire)
