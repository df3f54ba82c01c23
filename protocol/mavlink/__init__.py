"""MAVLink 2 as a sans-IO codec: a thin adapter over pymavlink's generated ``common`` dialect.

The only part of :mod:`protocol` that imports pymavlink.  Using the dialect's codec class directly
(not ``mavutil``) keeps it free of I/O and of the MAVLink-1-then-2 codec rebuild that silently
drops the signing setup (FIELD-NOTES).
"""

from .codec import MavlinkCodec, mavlink_messages

__all__ = ["MavlinkCodec", "mavlink_messages"]
