"""A live CAN bus through python-can's Bus API, named as ``interface:channel[@bitrate]``.

``virtual:car`` (python-can's in-process bus: buses with the same channel in one process see
each other's frames), ``socketcan:can0``, ``pcan:PCAN_USBBUS1@500000``, ``vector:0``, ... Any
interface python-can has; the test car's bus runs at 500 kbit/s (PROTOCOL.md §6).
"""

from __future__ import annotations

from dataclasses import dataclass

import can

from protocol.errors import ConfigError

CAR_BITRATE = 500_000


@dataclass(frozen=True)
class BusSpec:
    """Which bus to open.

    Attributes
    ----------
    interface : str
        python-can's interface name (``virtual``, ``socketcan``, ``pcan``, ...).
    channel : str
    bitrate : int or None
        bit/s; None leaves the interface's own setting (socketcan takes it from the kernel).
    """

    interface: str
    channel: str
    bitrate: int | None = CAR_BITRATE

    @classmethod
    def parse(cls, text: str) -> BusSpec:
        """``interface:channel[@bitrate]``.

        Raises
        ------
        ConfigError
            Not of that form.
        """
        interface, sep, rest = text.partition(":")
        channel, at, rate = rest.partition("@")
        if not sep or not interface or not channel:
            raise ConfigError(f"a CAN bus is interface:channel[@bitrate], not {text!r}")
        bitrate: int | None = CAR_BITRATE
        if at:
            try:
                bitrate = int(rate)
            except ValueError:
                raise ConfigError(f"bad bitrate {rate!r} in {text!r}") from None
            if bitrate <= 0:
                raise ConfigError(f"bad bitrate {rate!r} in {text!r}")
        return cls(interface.strip().lower(), channel.strip(), bitrate)

    def __str__(self) -> str:
        return f"{self.interface}:{self.channel}" + (f"@{self.bitrate}" if self.bitrate else "")


def open_bus(spec: BusSpec) -> can.BusABC:
    """Open the bus; the caller shuts it down.

    Raises
    ------
    ConfigError
        An unknown interface, a missing driver or device, or a channel the interface refuses
        (one line).
    """
    kwargs = {} if spec.bitrate is None else {"bitrate": spec.bitrate}
    if spec.interface == "socketcan":
        kwargs = {}  # the kernel owns a socketcan interface's bit rate
    try:
        return can.Bus(interface=spec.interface, channel=spec.channel, **kwargs)
    except (can.CanError, ImportError, ValueError, OSError, NotImplementedError) as exc:
        text = str(exc).strip().splitlines()
        raise ConfigError(f"cannot open CAN bus: {text[0] if text else type(exc).__name__}",
                          source=str(spec)) from None
