"""The ideal link: state and PWM bytes cross between drone and ground station at once, lossless.

Even here only bytes cross: the drone side encodes its state with the wire codec, the ground
station's :class:`IdealLink` decodes it, and the PWM answer comes back as an encoded ACK payload
that the drone side decodes.  What is ideal is the channel (no delay, no loss, no serial hop, no
failsafe), so controller problems show up apart from link ones.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

from firmware_sim.plant import Plant
from firmware_sim.scheduler import Scheduler
from protocol.errors import DecodeError
from protocol.pwm import PWM_CODECS, PwmCommand
from protocol.state_packets import STATE_CODECS
from protocol.wire_format import WireFormat

from ..events import PeerSeen
from ..links.base import LinkHealth, LinkListener, LinkStatus, NullListener

RATE_WINDOW_US = 1_000_000


def values_from_truth(plant: Plant, seq: int, t_us: int, *, armed: bool = True) -> tuple:
    """The drone's report when its state source is the plant itself (no sensors), as the
    :class:`~protocol.state_sample.StateSample` field values (FIELD_NAMES order).

    Honestly named: this is what a perfect estimator would report, quantised only by the wire.
    """
    x = plant.x[:12].tolist()  # Python floats: cheaper to round and pack than numpy scalars
    return (seq & 0xFF, (t_us // 1000) & 0xFFFF, *x, plant.battery_v, armed, False, True, True)


class Handover:
    """Where the ideal link's bytes land: it calls the ground station's poll at once, inside
    the drone's own event.

    A kernel signal would wake the poll in an event of its own at the same microsecond, run
    next whatever else is due (nothing else is between the two), so calling it directly
    changes what a cycle costs, never what it does.
    """

    def __init__(self):
        self._polls: list[Callable[[int], object]] = []

    def connect(self, poll: Callable[[int], object]) -> None:
        """Call ``poll(now_us)`` whenever bytes land."""
        self._polls.append(poll)

    def ring(self, now_us: int) -> None:
        for poll in self._polls:
            poll(now_us)


@dataclass(frozen=True)
class IdealLinkHealth(LinkHealth):
    kind: ClassVar[str] = "ideal"


class IdealVehicle:
    """The drone's side: samples the plant every MCU cycle, sends its L/Q bytes, applies the
    PWM bytes it gets back.

    Arms on 'arm', cuts the motors on 'disarm' and 'kill' (``armed`` is where it starts).
    Exposes ``plant`` and ``esc_pwm_us`` as the emulated vehicle does; it reports the plant's
    truth itself, so it has no state source (no estimator to compare with the truth).
    """

    state_source = None

    def __init__(self, scheduler: Scheduler, plant: Plant, link: IdealLink, *,
                 armed: bool = False):
        self.plant = plant
        self._scheduler = scheduler
        self.link = link
        self.armed = armed
        self.seq = 0
        self.esc_pwm_us: tuple[int, ...] | None = None
        self._off = tuple(plant.actuation.motors_off_pwm().tolist())
        # the codecs of the link's format, looked up once (they run every cycle)
        self._encode_state = STATE_CODECS[link.fmt].encode_values
        self._decode_pwm = PWM_CODECS[link.fmt.pwm_format].decode
        link.vehicle = self
        scheduler.every(plant.params.rates.mcu_period_us, self._cycle, priority=10,
                        name="ideal-link-cycle")

    def _cycle(self, now_us: int) -> None:
        values = values_from_truth(self.plant, self.seq, now_us, armed=self.armed)
        self.seq += 1
        self.link.deliver(*self._encode_state(values), now_us)

    def apply(self, payload: bytes) -> None:
        cmd = self._decode_pwm(payload, None)
        if cmd.command == "arm":
            self.armed = True
        elif cmd.command in ("disarm", "kill"):
            self.armed = False
        self.esc_pwm_us = cmd.pwm_us if self.armed else self._off
        self._scheduler.sync_worlds()       # called from the ground station's poll
        self.plant.apply_pwm(self.esc_pwm_us)


class IdealLink:
    """The ground station's side of the ideal link, a :class:`VehicleLink`.

    Parameters
    ----------
    fmt : WireFormat or str

    Attributes
    ----------
    arrival : Handover
        Rings when the drone's bytes land.
    """

    lost = False

    def __init__(self, *, fmt: WireFormat | str = WireFormat.BINARY):
        self.fmt = WireFormat(fmt)
        self.arrival = Handover()
        self._carries_command = self.fmt.carries_command
        # the codecs of the format, looked up once (they run every cycle)
        self._decode_state = STATE_CODECS[self.fmt].decode
        self._encode_pwm = PWM_CODECS[self.fmt.pwm_format].encode
        self.listener: LinkListener = NullListener()
        self.vehicle: IdealVehicle | None = None
        self.sent = self.states = self.bad_states = 0
        self._inbox: deque[tuple[bytes, bytes]] = deque()
        self._arrivals: deque[int] = deque()
        self._peer_seen = False

    @property
    def peer_seen(self) -> bool:
        return self._peer_seen

    def deliver(self, l_pkt: bytes, q_pkt: bytes, now_us: int) -> None:
        """The drone's packets of one cycle land (called by the vehicle side)."""
        self._inbox.append((l_pkt, q_pkt))
        self.arrival.ring(now_us)

    def poll(self, now_us: int) -> None:
        inbox = self._inbox
        while inbox:
            l_pkt, q_pkt = inbox.popleft()
            try:
                sample = self._decode_state(l_pkt, q_pkt)
            except DecodeError:
                self.bad_states += 1
                continue
            self.states += 1
            self._arrivals.append(now_us)
            if not self._peer_seen:
                self._peer_seen = True
                self.listener.on_link_event(PeerSeen(now_us, "the embedded vehicle answers "
                                                             "(ideal link)"))
            self.listener.on_state(sample, now_us)

    def send(self, command: PwmCommand, now_us: int) -> bool:
        if not self._carries_command and command.command != "none":
            command = PwmCommand(command.seq, command.pwm_us)
        self.vehicle.apply(self._encode_pwm(command, None, None))
        self.sent += 1
        return True

    def health(self, now_us: int) -> IdealLinkHealth:
        arrivals = self._arrivals
        while arrivals and arrivals[0] <= now_us - RATE_WINDOW_US:
            arrivals.popleft()
        sample = None if self.vehicle is None else self.vehicle.armed
        return IdealLinkHealth(
            t_us=now_us, status=LinkStatus.UP if self._peer_seen else LinkStatus.WAITING,
            peer_seen=self._peer_seen, peer_format=self.fmt.value, states_received=self.states,
            states_missed=0, duplicates=0, state_rate_hz=len(arrivals) / (RATE_WINDOW_US / 1e6),
            loss_pct=0.0 if self.states else None, rtt_ms=None, sent=self.sent,
            acked=self.sent, lost=0, crc_errors=0, resyncs=0,
            drops={"bad_state": self.bad_states}, failsafe=False, failsafe_events=0,
            failsafe_countdown_s=None, armed=sample, lost_events=0, recoveries=0,
            last_error=None)

    def close(self) -> None:
        pass
