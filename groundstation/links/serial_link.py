"""The laptop's end of the ground-MCU serial link (PROTOCOL.md §4), a :class:`VehicleLink`.

Clock-agnostic: the lockstep simulation polls it with simulated µs, the real-time loop with wall
µs; nothing here reads a clock or sleeps.  Each poll reads what has arrived, deframes it (bad
frames are dropped and counted by cause), decodes every 'S' frame into a state for the listener
(which answers with :meth:`SerialLink.send`: one 'P' frame), takes in 'T', 'H' and 'E', sends the
laptop's 'H' at 1 Hz and watches for LINK LOST.

LINK LOST: no 'S' frame for ``lost_after_s`` (0.25 s).  No 'S' means nothing to answer, so no PWM
goes out and the drone's own failsafe acts after its timeout; the link reports the loss and the
recovery.  What the pilot must do then (re-arm after a failsafe) is the mode machine's business.

The wire format: the ground MCU's heartbeat names the format it and the drone are configured
for, and a state payload's length tells it too.  A link opened without a format learns it from
the first of these and adapts (a notice says so); a link pinned to a format refuses a peer that
speaks another with :class:`PeerFormatError`, one line, at the first heartbeat.

Authenticated commands (PROTOCOL.md §3): with a :class:`~protocol.pwm.PwmSigner` every 'P'
frame carries the signed ``'p'`` payload, which only the binary format has; a peer that speaks
ascii is refused.
"""

from __future__ import annotations

from protocol.errors import ConfigError, DecodeError, QuadstackError
from protocol.pwm import PwmCommand, PwmSigner, encode_pwm
from protocol.serial_frame import (
    DROP_CAUSES,
    FRAME_ERROR,
    FRAME_HEARTBEAT,
    FRAME_PWM,
    FRAME_STATE,
    FRAME_TELEMETRY,
    MAX_ENCODED_LEN,
    Frame,
    SerialFramer,
)
from protocol.serial_messages import ErrorReport, Heartbeat, LinkTelemetry
from protocol.state_packets import decode_state
from protocol.transport import ByteTransport
from protocol.wire_format import WireFormat

from ..events import FailsafeReported, LinkBack, LinkLost, Notice, PeerSeen
from ..telemetry.traffic_log import TrafficLog
from .base import LinkListener, NullListener
from .serial_health import SerialHealthEstimator, SerialLinkHealth

#: Drops the link adds to the framer's causes: frames with a good CRC that still cannot be used,
#: and ``startup``: the tail of a frame already under way when the laptop started listening.
LINK_DROP_CAUSES = ("bad_state", "bad_message", "unexpected", "startup")

LOST_AFTER_US = 250_000
HEARTBEAT_PERIOD_US = 1_000_000
#: CRC errors are reported in the log at most this often.
CRC_NOTICE_PERIOD_US = 1_000_000


class PeerFormatError(QuadstackError):
    """The ground MCU speaks another wire format than the one the link was pinned to."""


class SerialLink:
    """Speaks PROTOCOL.md §4 over a byte transport for the laptop.

    Parameters
    ----------
    transport : ByteTransport
        The serial port, pty, socket or in-memory line to the ground MCU.
    fmt : WireFormat or str, optional
        The state/PWM format; None (the default) learns it from the peer, binary until then.
    lost_after_s : float
        LINK LOST after this long without an 'S' frame.
    heartbeat_period_s : float
        Period of the laptop's 'H' frames.
    failsafe_timeout_s, expected_rate_hz
        Passed to :class:`~groundstation.links.serial_health.SerialHealthEstimator`.
    traffic : TrafficLog, optional
        Told of every frame read or written and every frame dropped (the flight's
        ``*.serial.log``).
    signer : PwmSigner, optional
        Sign every command (the drone was given the same key); needs the binary format.

    Attributes
    ----------
    fmt : WireFormat
        The format in use now.
    listener : LinkListener
    drops : dict of str to int
        Frames with a good CRC that could not be used, by cause (:data:`LINK_DROP_CAUSES`).
    """

    def __init__(self, transport: ByteTransport, *, fmt: WireFormat | str | None = None,
                 lost_after_s: float = LOST_AFTER_US / 1e6,
                 heartbeat_period_s: float = HEARTBEAT_PERIOD_US / 1e6,
                 failsafe_timeout_s: float = 0.5, expected_rate_hz: float | None = None,
                 traffic: TrafficLog | None = None, signer: PwmSigner | None = None):
        self.transport = transport
        self.signer = signer
        self.traffic = traffic
        self._drops_logged = dict.fromkeys(DROP_CAUSES, 0)
        self.pinned = fmt is not None
        self.fmt = WireFormat.parse(fmt or WireFormat.BINARY, error=ConfigError,
                                    what="format", key="--format")
        if signer is not None and self.fmt.signed_pwm_format is None:
            raise ConfigError(f"authenticated commands need the binary format, not "
                              f"{self.fmt.value}", key="--pwm-key")
        self.listener: LinkListener = NullListener()
        self._framer = SerialFramer()
        self._health = SerialHealthEstimator(self.fmt, failsafe_timeout_s=failsafe_timeout_s,
                                             expected_rate_hz=expected_rate_hz)
        self._lost_after_us = int(round(lost_after_s * 1e6))
        self._heartbeat_period_us = int(round(heartbeat_period_s * 1e6))
        self._heartbeat_wire = self._heartbeat_frame()
        self._next_heartbeat_us: int | None = None
        self._last_state_us: int | None = None
        self._lost_since_us = 0
        self.drops = dict.fromkeys(LINK_DROP_CAUSES, 0)
        self.own_heartbeats_echoed = 0
        self.heartbeats_sent = 0
        self.lost = False
        self._peer_seen = False
        self._synced = False
        self._head = bytearray()
        self._failsafe_seen = 0
        self._crc_seen = 0
        self._crc_notice_due_us = 0
        self._closed = False

    # ------------------------------------------------------------------ VehicleLink

    @property
    def peer_seen(self) -> bool:
        return self._peer_seen

    def poll(self, now_us: int) -> None:
        """Do everything that is due at ``now_us``: read, decode, heartbeat, LINK LOST."""
        data = self.transport.read_available()
        if data:
            if not self._synced:
                data = self._sync(data, now_us)
            self._framer.feed(data)
            while (frame := self._framer.next_frame()) is not None:
                if self.traffic is not None:
                    self.traffic.frame(now_us, "rx", frame.type, frame.payload)
                self._dispatch(frame, now_us)
            if self.traffic is not None:
                self._log_drops(now_us)
        self._watch_state_timeout(now_us)
        self._heartbeat(now_us)
        self._watch_counters(now_us)

    def send(self, command: PwmCommand, now_us: int) -> bool:
        """Frame ``command`` as 'P' and write it; False if the port did not take it whole."""
        if not self.fmt.carries_command and command.command != "none":
            # the format has no command byte: the drone arms on the pulses alone
            command = PwmCommand(command.seq, command.pwm_us)
        if self.signer is not None:
            payload = self.signer.sign(command)
        else:
            payload = encode_pwm(command, self.fmt.pwm_format)
        wire = self._framer.encode(FRAME_PWM, payload)
        taken = self.transport.write(wire)
        if taken != len(wire):
            return False  # a frame the port refused or cut short never reaches the MCU
        if self.traffic is not None:
            self.traffic.frame(now_us, "tx", FRAME_PWM, payload)
        self._health.on_pwm_written(
            now_us, command.command if self.fmt.carries_command else None)
        return True

    def health(self, now_us: int) -> SerialLinkHealth:
        """A snapshot of the link's health at ``now_us``."""
        return self._health.snapshot(now_us, self._framer.stats, self.drops,
                                     heartbeats_sent=self.heartbeats_sent,
                                     pwm_auth=self.signer is not None)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        close = getattr(self.transport, "close", None)
        if close is not None:
            close()

    # ------------------------------------------------------------------ frames

    def _sync(self, data: bytes, now_us: int) -> bytes:
        """Up to the first delimiter: a whole frame, or the tail of one we joined halfway.

        Opening a port on a running ground MCU usually lands inside a frame; that tail is
        counted as ``startup``, not as a CRC error of the link.
        """
        idx = data.find(b"\x00")
        if idx < 0:
            self._head += data
            del self._head[:-MAX_ENCODED_LEN]
            return b""
        head, rest = bytes(self._head) + data[:idx + 1], data[idx + 1:]
        self._synced = True
        self._head.clear()
        probe = SerialFramer()
        probe.feed(head)
        frame = probe.next_frame()
        if frame is not None:
            if self.traffic is not None:
                self.traffic.frame(now_us, "rx", frame.type, frame.payload)
            self._dispatch(frame, now_us)
        elif head != b"\x00":
            self.drops["startup"] += 1
        return rest

    def _dispatch(self, frame: Frame, now_us: int) -> None:
        try:
            if frame.type == FRAME_STATE:
                self._on_state_frame(frame.payload, now_us)
            elif frame.type == FRAME_TELEMETRY:
                self._health.on_telemetry(now_us, LinkTelemetry.decode(frame.payload))
            elif frame.type == FRAME_HEARTBEAT:
                self._on_heartbeat(Heartbeat.decode(frame.payload), now_us)
            elif frame.type == FRAME_ERROR:
                self._health.on_error(now_us, ErrorReport.decode(frame.payload))
            else:
                self.drops["unexpected"] += 1  # 'P' travels laptop → MCU only
        except DecodeError:
            self.drops["bad_message"] += 1

    def _on_state_frame(self, payload: bytes, now_us: int) -> None:
        fmt = self.fmt
        sent = WireFormat.of_state_payload(payload)
        if sent is not None and sent is not fmt:
            if self.pinned:
                raise PeerFormatError(
                    f"the ground MCU speaks {sent.value} (its state frames), but the link was "
                    f"asked for {fmt.value} (drop --format to follow the peer)")
            if self._health.heartbeat is None:  # its heartbeat, once heard, decides
                self._adopt(sent, now_us, "its state frames")
                fmt = sent
        n_l = fmt.state_packet_lengths[0]
        try:
            if len(payload) != fmt.state_payload_length:
                raise DecodeError("state payload length")
            sample = decode_state(payload[:n_l], payload[n_l:], fmt)
        except DecodeError:
            self.drops["bad_state"] += 1  # e.g. an ascii drone talking to a binary laptop
            return
        self._last_state_us = now_us
        if self.lost:
            self.lost = False
            self._health.on_recovered(now_us)
            self.listener.on_link_event(LinkBack(now_us, (now_us - self._lost_since_us) / 1e6))
        self._seen(now_us, f"the ground MCU answers ({fmt.value})")
        self._health.on_state(now_us, seq=sample.seq, t_ms=sample.t_ms, armed=sample.armed,
                              failsafe=sample.failsafe, ready=sample.estimator_ok)
        self.listener.on_state(sample, now_us)

    def _on_heartbeat(self, heartbeat: Heartbeat, now_us: int) -> None:
        if heartbeat.role == "laptop":
            self.own_heartbeats_echoed += 1  # loop:// or a wiring mistake: not a peer
            return
        self._health.on_heartbeat(heartbeat)
        peer = WireFormat(heartbeat.format)
        if peer is not self.fmt:
            if self.pinned:
                raise PeerFormatError(
                    f"the ground MCU speaks {peer.value}, but the link was asked for "
                    f"{self.fmt.value} (drop --format to follow the peer)")
            self._adopt(peer, now_us, "its heartbeat")
        self._seen(now_us, f"the ground MCU answers ({self.fmt.value})")

    def _adopt(self, fmt: WireFormat, now_us: int, how: str) -> None:
        if self.signer is not None and fmt.signed_pwm_format is None:
            raise PeerFormatError(f"the ground MCU speaks {fmt.value} ({how}), which has no "
                                  "authenticated commands (--pwm-key needs binary)")
        self.fmt = self._health.fmt = fmt
        self._heartbeat_wire = self._heartbeat_frame()
        self.listener.on_link_event(Notice(
            now_us, f"the ground MCU speaks {fmt.value} ({how}): following it", severity=5))

    def _seen(self, now_us: int, text: str) -> None:
        if not self._peer_seen:
            self._peer_seen = True
            self.listener.on_link_event(PeerSeen(now_us, text))

    # ------------------------------------------------------------------ timers

    def _watch_state_timeout(self, now_us: int) -> None:
        if self._last_state_us is None or self.lost:
            return
        if now_us - self._last_state_us >= self._lost_after_us:
            self.lost = True
            self._lost_since_us = now_us
            self._health.on_lost(now_us)
            self.listener.on_link_event(LinkLost(now_us))

    def _watch_counters(self, now_us: int) -> None:
        health = self._health
        health.check_silence(now_us)
        if health.failsafe_events != self._failsafe_seen:
            self._failsafe_seen = health.failsafe_events
            self.listener.on_link_event(FailsafeReported(now_us))
        crc = self._framer.stats["crc"]
        if crc != self._crc_seen and now_us >= self._crc_notice_due_us:
            self._crc_seen = crc
            self._crc_notice_due_us = now_us + CRC_NOTICE_PERIOD_US
            self.listener.on_link_event(Notice(now_us, f"serial CRC errors: {crc}",
                                                   severity=4))

    def _heartbeat(self, now_us: int) -> None:
        if self._next_heartbeat_us is not None and now_us < self._next_heartbeat_us:
            return
        if self.transport.write(self._heartbeat_wire) == len(self._heartbeat_wire):
            self.heartbeats_sent += 1
            if self.traffic is not None:
                self.traffic.frame(now_us, "tx", FRAME_HEARTBEAT, self._heartbeat_payload)
        nxt = (now_us if self._next_heartbeat_us is None else self._next_heartbeat_us) \
            + self._heartbeat_period_us
        # after a stall, keep the phase but do not send a burst of missed heartbeats
        self._next_heartbeat_us = nxt if nxt > now_us else now_us + self._heartbeat_period_us

    def _heartbeat_frame(self) -> bytes:
        self._heartbeat_payload = Heartbeat("laptop", format=self.fmt.value).encode()
        return self._framer.encode(FRAME_HEARTBEAT, self._heartbeat_payload)

    def _log_drops(self, now_us: int) -> None:
        stats = self._framer.stats
        for cause in DROP_CAUSES:
            for _ in range(stats[cause] - self._drops_logged[cause]):
                self.traffic.drop(now_us, cause)
            self._drops_logged[cause] = stats[cause]
