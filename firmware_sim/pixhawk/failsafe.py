"""The GCS-loss failsafe as a pure class (PROTOCOL.md §5).

It trips when the vehicle is armed, a ground station has been heard, and no GCS HEARTBEAT has
arrived for ``timeout_us``.  It trips once per loss: the heartbeat coming back re-arms the
detector but does not undo the action (the vehicle stays in the failsafe's mode until it is
commanded otherwise).
"""

from __future__ import annotations


class GcsLossFailsafe:
    """Parameters: ``timeout_us`` (FS_GCS_TIMEOUT), changeable with :meth:`set_timeout`."""

    def __init__(self, timeout_us: int):
        self.timeout_us = int(timeout_us)
        self.last_heartbeat_us: int | None = None
        self.lost = False            # tripped, and no heartbeat since
        self.events = 0
        self.events_at_us: list[int] = []

    def set_timeout(self, timeout_us: int) -> None:
        self.timeout_us = int(timeout_us)

    def heartbeat(self, now_us: int) -> None:
        """A ground station's HEARTBEAT arrived."""
        self.last_heartbeat_us = now_us
        self.lost = False

    def check(self, now_us: int, armed: bool) -> bool:
        """True exactly when the failsafe trips now."""
        if (not armed or self.lost or self.last_heartbeat_us is None
                or now_us - self.last_heartbeat_us < self.timeout_us):
            return False
        self.lost = True
        self.events += 1
        self.events_at_us.append(now_us)
        return True

    def remaining_us(self, now_us: int) -> int | None:
        """Time left before it trips (None: no GCS seen yet, or already tripped)."""
        if self.last_heartbeat_us is None or self.lost:
            return None
        return max(0, self.timeout_us - (now_us - self.last_heartbeat_us))
