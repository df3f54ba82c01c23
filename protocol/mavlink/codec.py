"""``MavlinkCodec``: encode messages to bytes and parse bytes to messages, no I/O."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as _common

from ..errors import DecodeError


def mavlink_messages():
    """The generated ``common`` dialect module (message classes and enums)."""
    return _common


class MavlinkCodec:
    """One MAVLink 2 endpoint identity (system, component) with its sequence numbers.

    Parameters
    ----------
    system_id, component_id : int
        Who we are on the link (PROTOCOL.md §5: vehicle 1/1, ground station 255/190).
    """

    def __init__(self, system_id: int, component_id: int):
        self._mav = _common.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._mav.robust_parsing = True
        self.bad_data = 0

    @property
    def mav(self):
        """The underlying pymavlink object: ``codec.mav.attitude_encode(...)`` builds messages."""
        return self._mav

    def pack(self, message) -> bytes:
        """The wire bytes of ``message`` (sequence number and our ids filled in)."""
        return message.pack(self._mav)

    def parse(self, data: bytes) -> list:
        """Every complete message in ``data`` (partial ones are kept for the next call).

        Corrupt bytes are counted in :attr:`bad_data` and skipped, never raised.
        """
        try:
            found = self._mav.parse_buffer(bytes(data)) or []
        except _common.MAVError as exc:  # pragma: no cover - robust_parsing keeps this rare
            raise DecodeError(f"MAVLink: {exc}") from exc
        good = []
        for msg in found:
            if msg.get_type() == "BAD_DATA":
                self.bad_data += 1
            else:
                good.append(msg)
        return good
