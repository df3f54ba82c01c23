"""The registry's opener for serial links: a ground MCU on a port, a pty or a pyserial URL."""

from __future__ import annotations

from protocol.errors import ConfigError
from protocol.pwm import PwmSigner
from protocol.pwm_key import open_signer

from ..realtime import WallClock
from ..telemetry.traffic_log import TrafficLog
from .cut import LinkCut
from .registry import LinkRequest, OpenedLink
from .serial_link import SerialLink
from .transports import open_serial


def open_serial_link(url: str, request: LinkRequest) -> OpenedLink:
    """Open ``url`` (``serial:`` prefix optional) as a :class:`SerialLink` on the wall clock.

    Raises
    ------
    ConfigError
        Simulator options for a real link, a port that does not open, a traffic log that
        cannot be written.
    """
    if request.sim is not None and request.sim.loss != "none":
        raise ConfigError("--loss sets the embedded drone's radio; a real link has its own",
                          key="--loss")
    port = url.removeprefix("serial:")
    return serial_link_on(port, request, label=f"{port} @ {request.baud} baud")


def open_traffic_log(request: LinkRequest) -> TrafficLog | None:
    """The serial link's own log, ``FLIGHT.serial.log`` beside the flight's tlog (if any)."""
    path = request.sibling_log("serial.log")
    return None if path is None else TrafficLog(path)


def pwm_signer(request: LinkRequest) -> PwmSigner | None:
    """The signer of ``--pwm-key`` (None without one), its counter going on above every
    counter this key has signed before; refused in one line before anything is opened."""
    return None if request.pwm_key is None else open_signer(request.pwm_key)


def refuse_pwm_key(request: LinkRequest, what: str) -> None:
    """A link whose commands are not nRF24 PWM payloads cannot take ``--pwm-key``."""
    if request.pwm_key is not None:
        raise ConfigError(f"--pwm-key authenticates the nRF24 link's motor commands; {what}",
                          key="--pwm-key")


def serial_link_on(port: str, request: LinkRequest, *, label: str) -> OpenedLink:
    """A serial link to ``port`` on the wall clock (also the quadsim child's pty)."""
    signer = pwm_signer(request)
    traffic = open_traffic_log(request)
    try:
        transport = open_serial(port, request.baud)
    except BaseException:
        if traffic is not None:
            traffic.close()
        raise
    cut = LinkCut(transport) if request.debug_cut else None
    link = SerialLink(cut or transport, fmt=request.fmt,
                      expected_rate_hz=float(request.params.rates.mcu_hz), traffic=traffic,
                      signer=signer)
    closers = [traffic.close] if traffic is not None else []
    fd = transport.fileno()
    return OpenedLink(link, label, WallClock(), command_delay_cycles=1, cut=cut,
                      closers=closers, input_fds=[] if fd is None else [fd])
