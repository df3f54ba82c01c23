"""Byte links between the ground station and a vehicle, and what the ground station knows of them.

``transports`` opens real byte streams (pyserial ``serial_for_url``), ``serial_link`` speaks the
ground-MCU serial protocol over any :class:`~protocol.transport.ByteTransport`, and ``health``
turns what the laptop observes into link-health figures.
"""

from groundstation.links.health import LinkHealth, LinkHealthEstimator
from groundstation.links.serial_link import SerialLink
from groundstation.links.transports import SerialTransport, TransportClosedError, open_serial

__all__ = ["LinkHealth", "LinkHealthEstimator", "SerialLink", "SerialTransport",
           "TransportClosedError", "open_serial"]
