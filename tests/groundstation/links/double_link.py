"""A new kind of vehicle link, as a plugin would add one: this module and one registry entry.

:class:`DoubleLink` is a test double of a vehicle at the far end of some link nobody has built
yet: every 10 ms of link time it reports a hovering state (armed once it was sent "arm",
disarmed by "kill"), and it counts what it is sent.  Nothing else in the ground station is
changed to fly it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from groundstation.events import PeerSeen
from groundstation.links.base import LinkHealth, LinkListener, LinkStatus, NullListener
from groundstation.links.registry import LinkKind, LinkRequest, OpenedLink
from groundstation.realtime import WallClock
from protocol.pwm import PwmCommand
from protocol.state_packets import StateSample

PERIOD_US = 10_000


@dataclass(frozen=True)
class DoubleLinkHealth(LinkHealth):
    kind: ClassVar[str] = "double"


class FakeWall:
    """A wall clock that moves only when the loop sleeps (no real time passes)."""

    def __init__(self):
        self.t_ns = 0

    def now_ns(self) -> int:
        return self.t_ns

    def sleep(self, seconds: float) -> None:
        self.t_ns += round(seconds * 1e9)


class DoubleLink:
    lost = False

    def __init__(self):
        self.listener: LinkListener = NullListener()
        self.armed = False
        self.commands: list[PwmCommand] = []
        self.states = 0
        self.closed = False
        self._next_us = 0
        self._seq = 0

    @property
    def peer_seen(self) -> bool:
        return self.states > 0

    def poll(self, now_us: int) -> None:
        while now_us >= self._next_us:
            if self.states == 0:
                self.listener.on_link_event(PeerSeen(now_us, "the double answers"))
            self.states += 1
            self._seq += 1
            self._next_us += PERIOD_US
            self.listener.on_state(StateSample(
                seq=self._seq & 0xFF, t_ms=(now_us // 1000) & 0xFFFF, roll_rad=0.0,
                pitch_rad=0.0, yaw_rad=0.0, p_rad_s=0.0, q_rad_s=0.0, r_rad_s=0.0, u_m_s=0.0,
                v_m_s=0.0, w_m_s=0.0, x_m=0.0, y_m=0.0, z_m=-1.0 if self.armed else 0.0,
                vbat_v=15.0, armed=self.armed, failsafe=False, gnss_fix=True,
                estimator_ok=True), now_us)

    def send(self, command: PwmCommand, now_us: int) -> bool:
        self.commands.append(command)
        if command.command == "arm":
            self.armed = True
        elif command.command in ("kill", "disarm"):
            self.armed = False
        return True

    def health(self, now_us: int) -> DoubleLinkHealth:
        n = len(self.commands)
        return DoubleLinkHealth(
            t_us=now_us, status=LinkStatus.UP if self.states else LinkStatus.WAITING,
            peer_seen=self.peer_seen, peer_format=None, states_received=self.states,
            states_missed=0, duplicates=0, state_rate_hz=1e6 / PERIOD_US, loss_pct=0.0,
            rtt_ms=None, sent=n, acked=n, lost=0, crc_errors=0, resyncs=0, drops={},
            failsafe=False, failsafe_events=0, failsafe_countdown_s=None, armed=self.armed,
            lost_events=0, recoveries=0, last_error=None)

    def close(self) -> None:
        self.closed = True


def open_double(target: str, request: LinkRequest) -> OpenedLink:
    wall = FakeWall()
    return OpenedLink(DoubleLink(), f"double {target}",
                      WallClock(clock_ns=wall.now_ns, sleep=wall.sleep, handle_sigint=False))


#: The one registry entry the new kind needs.
KIND = LinkKind("double", ("double",), f"{__name__}:open_double", "a test double of a vehicle")
