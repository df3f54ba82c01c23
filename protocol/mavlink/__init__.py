"""MAVLink 2 as a sans-IO codec: a thin adapter over pymavlink's generated ``common`` dialect.

The only part of :mod:`protocol` that imports pymavlink.  Using the dialect's codec class directly
(not ``mavutil``) keeps it free of I/O and of the MAVLink-1-then-2 codec rebuild that silently
drops the signing setup (FIELD-NOTES).  Signing (:mod:`.signing`) checks a packet's signature
before its timestamp, so a forged packet cannot lock the real peer out.
"""

from .codec import DEFAULT_UNSIGNED_OK, MavlinkCodec, MavlinkStats, SenderStats, mavlink_messages
from .signing import (
    SIGNING_EPOCH_UNIX_US,
    SignatureVerifier,
    SigningKey,
    Verdict,
    signing_timestamp,
)

__all__ = ["DEFAULT_UNSIGNED_OK", "MavlinkCodec", "MavlinkStats", "SenderStats",
           "mavlink_messages", "SIGNING_EPOCH_UNIX_US", "SignatureVerifier", "SigningKey",
           "Verdict", "signing_timestamp"]
