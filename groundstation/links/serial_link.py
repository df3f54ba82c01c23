"""The laptop's end of the ground-MCU serial link (PROTOCOL.md §4), driven by ``poll(now_us)``.

Clock-agnostic: the lockstep simulation calls :meth:`SerialLink.poll` with simulated µs, the
real-time runner with wall µs; nothing here reads a clock or sleeps.  Each poll reads what has
arrived, deframes it (bad frames are dropped and counted by cause), answers every 'S' frame with
one 'P' frame (the payload ``on_state`` returns: the :class:`~groundstation.autopilot.Autopilot`),
takes in 'T', 'H' and 'E', sends the laptop's 'H' at 1 Hz and watches for LINK LOST.

LINK LOST: no 'S' frame for ``lost_after_s`` (0.25 s).  No 'S' means nothing to answer, so no PWM
goes out and the drone's own failsafe acts after its timeout; the link flags the loss, counts it,
and flags the recovery when 'S' frames return.  What the pilot must do then (re-arm after a
failsafe) is the mode machine's business, not the link's.
"""

from __future__ import annotations

from collections.abc import Callable

from protocol.errors import DecodeError
from protocol.pwm import decode_pwm, unpack_pwm_auth
from protocol.serial_frame import (
    FRAME_ERROR,
    FRAME_HEARTBEAT,
    FRAME_PWM,
    FRAME_STATE,
    FRAME_TELEMETRY,
    MAX_ENCODED_LEN,
    Frame,
    SerialFramer,
)
from protocol.serial_messages import (
    ErrorReport,
    Heartbeat,
    LinkTelemetry,
    pwm_payload_format,
    split_state_payload,
)
from protocol.state_packets import decode_l
from protocol.transport import ByteTransport

from .health import LinkHealth, LinkHealthEstimator

#: (l_packet, q_packet, now_us) -> PWM ACK payload to send, or None to send nothing.
StateHandler = Callable[[bytes, bytes, int], bytes | None]

#: Drops the link adds to the framer's causes: frames with a good CRC that still cannot be used,
#: and ``startup``: the tail of a frame already under way when the laptop started listening.
LINK_DROP_CAUSES = ("bad_state", "bad_message", "unexpected", "startup")

LOST_AFTER_US = 250_000
HEARTBEAT_PERIOD_US = 1_000_000


class SerialLink:
    """Speaks PROTOCOL.md §4 over a byte transport for the laptop.

    Parameters
    ----------
    transport : ByteTransport
        The serial port, pty, socket or in-memory line to the ground MCU.
    on_state : StateHandler
        Called for every good 'S' frame with packets L and Q; its return value is framed as 'P'.
    fmt : str
        ``"binary"`` or ``"ascii"``: the state/PWM format both ends are configured with.
    lost_after_s : float
        LINK LOST after this long without an 'S' frame.
    heartbeat_period_s : float
        Period of the laptop's 'H' frames.
    failsafe_timeout_s, expected_rate_hz
        Passed to :class:`~groundstation.links.health.LinkHealthEstimator`.

    Attributes
    ----------
    lost : bool
        LINK LOST now.
    peer_seen : bool
        A ground MCU has answered: an 'S' frame, or an 'H' frame with role ground_mcu (our own
        heartbeat echoed by ``loop://`` does not count).
    health_estimator : LinkHealthEstimator
        Everything observed (its ``errors`` holds the ground MCU's 'E' reports with arrival
        times); :meth:`health` gives a snapshot.
    drops : dict of str to int
        Frames with a good CRC that could not be used, by cause (:data:`LINK_DROP_CAUSES`).
    """

    def __init__(self, transport: ByteTransport, on_state: StateHandler, *,
                 fmt: str = "binary", lost_after_s: float = LOST_AFTER_US / 1e6,
                 heartbeat_period_s: float = HEARTBEAT_PERIOD_US / 1e6,
                 failsafe_timeout_s: float = 0.5, expected_rate_hz: float | None = None):
        if fmt not in ("binary", "ascii"):
            raise ValueError(f"format must be 'binary' or 'ascii', not {fmt!r}")
        self.transport = transport
        self.on_state = on_state
        self.fmt = fmt
        self.framer = SerialFramer()
        self.health_estimator = LinkHealthEstimator(fmt, failsafe_timeout_s=failsafe_timeout_s,
                                                    expected_rate_hz=expected_rate_hz)
        self._lost_after_us = int(round(lost_after_s * 1e6))
        self._heartbeat_period_us = int(round(heartbeat_period_s * 1e6))
        self._heartbeat_wire = self.framer.encode(
            FRAME_HEARTBEAT, Heartbeat("laptop", format=fmt).encode())
        self._next_heartbeat_us: int | None = None
        self._last_state_us: int | None = None
        self.drops = dict.fromkeys(LINK_DROP_CAUSES, 0)
        self.own_heartbeats_echoed = 0
        self.heartbeats_sent = 0
        self.bytes_in = self.bytes_out = 0
        self.lost = False
        self._synced = False
        self._head = bytearray()

    # ------------------------------------------------------------------ public

    @property
    def peer_seen(self) -> bool:
        est = self.health_estimator
        return est.states_received > 0 or est.heartbeat is not None

    def poll(self, now_us: int) -> None:
        """Do everything that is due at ``now_us``: read, answer, heartbeat, LINK LOST."""
        data = self.transport.read_available()
        if data:
            self.bytes_in += len(data)
            if not self._synced:
                data = self._sync(data, now_us)
            self.framer.feed(data)
            while (frame := self.framer.next_frame()) is not None:
                self._dispatch(frame, now_us)
        self._watch_state_timeout(now_us)
        self._heartbeat(now_us)

    def health(self, now_us: int) -> LinkHealth:
        """A snapshot of the link's health at ``now_us``."""
        return self.health_estimator.snapshot(now_us, self.framer.stats, self.drops)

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
            self._dispatch(frame, now_us)
        elif head != b"\x00":
            self.drops["startup"] += 1
        return rest

    def _dispatch(self, frame: Frame, now_us: int) -> None:
        try:
            if frame.type == FRAME_STATE:
                self._on_state_frame(frame.payload, now_us)
            elif frame.type == FRAME_TELEMETRY:
                self.health_estimator.on_telemetry(now_us, LinkTelemetry.decode(frame.payload))
            elif frame.type == FRAME_HEARTBEAT:
                self._on_heartbeat(Heartbeat.decode(frame.payload))
            elif frame.type == FRAME_ERROR:
                self.health_estimator.on_error(now_us, ErrorReport.decode(frame.payload))
            else:
                self.drops["unexpected"] += 1  # 'P' travels laptop → MCU only
        except DecodeError:
            self.drops["bad_message"] += 1

    def _on_state_frame(self, payload: bytes, now_us: int) -> None:
        try:
            packet_l, packet_q = split_state_payload(payload, self.fmt)
            header = decode_l(packet_l, "binary") if self.fmt == "binary" else None
        except DecodeError:
            self.drops["bad_state"] += 1  # e.g. an ascii drone talking to a binary laptop
            return
        self._last_state_us = now_us
        est = self.health_estimator
        if self.lost:
            self.lost = False
            est.on_recovered(now_us)
        if header is None:
            est.on_state(now_us)
        else:
            est.on_state(now_us, seq=header["seq"], t_ms=header["t_ms"],
                         armed=header["armed"], failsafe=header["failsafe"],
                         ready=header.get("estimator_ok"))
        answer = self.on_state(packet_l, packet_q, now_us)
        if answer is not None:
            self._write_pwm(answer, now_us)

    def _write_pwm(self, payload: bytes, now_us: int) -> None:
        wire = self.framer.encode(FRAME_PWM, payload)
        taken = self.transport.write(wire)
        self.bytes_out += taken
        if taken == len(wire):  # a frame the port refused or cut short never reaches the MCU
            self.health_estimator.on_pwm_written(now_us, _command_of(payload))

    def _on_heartbeat(self, heartbeat: Heartbeat) -> None:
        if heartbeat.role == "laptop":
            self.own_heartbeats_echoed += 1  # loop:// or a wiring mistake: not a peer
            return
        self.health_estimator.on_heartbeat(heartbeat)

    # ------------------------------------------------------------------ timers

    def _watch_state_timeout(self, now_us: int) -> None:
        if self._last_state_us is None or self.lost:
            return
        if now_us - self._last_state_us >= self._lost_after_us:
            self.lost = True
            self.health_estimator.on_lost(now_us)

    def _heartbeat(self, now_us: int) -> None:
        if self._next_heartbeat_us is not None and now_us < self._next_heartbeat_us:
            return
        self.bytes_out += self.transport.write(self._heartbeat_wire)
        self.heartbeats_sent += 1
        nxt = (now_us if self._next_heartbeat_us is None else self._next_heartbeat_us) \
            + self._heartbeat_period_us
        # after a stall, keep the phase but do not send a burst of missed heartbeats
        self._next_heartbeat_us = nxt if nxt > now_us else now_us + self._heartbeat_period_us


def _command_of(payload: bytes) -> str | None:
    """The command byte of a PWM payload we are sending (None for ascii, which has none)."""
    try:
        fmt = pwm_payload_format(payload)
        if fmt == "binary":
            return decode_pwm(payload, "binary").command
        if fmt == "auth":
            return unpack_pwm_auth(payload).command.command
    except DecodeError:
        pass
    return None
