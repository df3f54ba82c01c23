"""What the ground station knows of a MAVLink link (PROTOCOL.md §5), as a typed snapshot.

Figures, from what the ground station sees:

heartbeat age
    Since the vehicle's last HEARTBEAT.
loss %
    From the vehicle's 8-bit sequence numbers (autopilot component): gaps over gaps plus
    packets received, since the link came up.
sent / acked / lost
    COMMAND_LONG / COMMAND_INT written; those answered by a COMMAND_ACK (any result); those
    unanswered for :data:`ACK_TIMEOUT_US` after their last try.  ``denied`` counts the answers
    that were not MAV_RESULT_ACCEPTED.  Set-points carry no answer: ``setpoints_sent``.
signing
    Packets rejected: unsigned, bad signature, replayed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .base import LinkHealth

#: A command with no COMMAND_ACK this long after its last try is lost.
ACK_TIMEOUT_US = 1_500_000


@dataclass(frozen=True)
class MavlinkLinkHealth(LinkHealth):
    """The MAVLink link's snapshot: the common figures plus MAVLink's own."""

    kind: ClassVar[str] = "mavlink"

    heartbeat_age_s: float | None = None
    mode: str | None = None
    system_status: str | None = None
    denied: int = 0
    setpoints_sent: int = 0
    aims_sent: int = 0
    packets_received: int = 0
    bad_crc: int = 0
    unsigned_rejected: int = 0
    bad_signature: int = 0
    replayed: int = 0
    signed: bool = False
    gimbal_pitch_deg: float | None = None
    gimbal_yaw_deg: float | None = None
    vbat_v: float | None = None
    last_status_text: str | None = None

    @property
    def signing_rejections(self) -> int:
        return self.unsigned_rejected + self.bad_signature + self.replayed
