"""The registry's opener for MAVLink links: a vehicle on UDP (``udpin:`` / ``udpout:``).

``quadgs fly --mavlink udpin:127.0.0.1:14550`` (the CLI writes ``mavlink:udpin:...``) listens
where a vehicle (``quadsim --vehicle pixhawk --mavlink udpout:127.0.0.1:14550``, ArduPilot SITL,
a radio modem's UDP bridge) sends.  With a signing key every packet is signed and only signed
ones are accepted.  The raw traffic both ways goes to ``FLIGHT.mavlink.tlog`` beside the
flight's log.
"""

from __future__ import annotations

import time

from protocol.mavlink import SigningKey

from ..commands import SetpointCommand
from ..realtime import WallClock
from ..teleop.gimbal import AimLimits
from .datagram import UdpTransport
from .mavlink_link import STATE_PERIOD_US, MavlinkLink
from .registry import LinkRequest, OpenedLink
from .serial_open import refuse_pwm_key


def open_mavlink(url: str, request: LinkRequest) -> OpenedLink:
    """Open ``url`` (``mavlink:`` prefix optional) as a :class:`MavlinkLink` on the wall
    clock.

    Raises
    ------
    ConfigError
        A malformed URL, a port that cannot be bound, a key file that cannot be read.
    """
    target = url.removeprefix("mavlink:")
    transport = UdpTransport(target)
    try:
        return mavlink_link_on(transport, request, label=f"MAVLink vehicle on {target}")
    except BaseException:
        transport.close()
        raise


def mavlink_link_on(transport: UdpTransport, request: LinkRequest, *,
                    label: str) -> OpenedLink:
    """A MAVLink link on an open UDP transport, on the wall clock (also the quadsim child's)."""
    refuse_pwm_key(request, "a MAVLink vehicle signs with --signing-key")
    signing = SigningKey.read(request.signing_key) if request.signing_key else None
    clock = WallClock()
    traffic = mavlink_traffic_log(request)
    link = MavlinkLink(transport, signing=signing,
                       epoch_us=time.time_ns() // 1000 - clock.now_us(), traffic=traffic)
    return OpenedLink(link, f"{label}{' (signed)' if signing else ''}", clock,
                      command_delay_cycles=0, input_fds=[transport.fileno()],
                      commands=SetpointCommand, gimbal=AimLimits(),
                      state_period_us=STATE_PERIOD_US)


def mavlink_traffic_log(request: LinkRequest):
    """``FLIGHT.mavlink.tlog``: every packet both ways (None without a flight log)."""
    path = request.sibling_log("mavlink.tlog")
    if path is None:
        return None
    from ..telemetry.tlog import TlogWriter

    return TlogWriter(path)
