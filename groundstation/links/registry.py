"""Which link a vehicle URL means: one registry of link kinds, keyed by URL scheme.

    /dev/ttyUSB0, serial:/dev/ttyUSB0, socket://HOST:PORT, loop://, rfc2217://...
                                    a ground MCU on a serial port (pyserial URL)   -> serial
    pty:                            the embedded drone as a quadsim child on a pty  -> pty
    embedded:nrf24, embedded:ideal  the embedded drone in this process (lockstep)   -> embedded

A :class:`LinkKind` names its schemes and its opener as ``"module:function"``, imported only when
a flight uses it, so the registry costs nothing to import and knows no link's module (the
embedded vehicle's opener lives in :mod:`groundstation.sim`, the only package that may import
the simulator).  Adding a link kind is one :class:`LinkKind` entry and one module with its
opener; :func:`register` adds one at run time (tests, plugins).

An opener takes the target (the URL without its scheme where the kind wants that) and a
:class:`LinkRequest`, and returns an :class:`OpenedLink`: the link, how its time passes, and
what the ground station may know of it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from protocol.errors import ConfigError
from protocol.preset import VehicleParams
from protocol.pwm import PwmCommand
from protocol.wire_format import WireFormat

from .base import VehicleLink


@dataclass(frozen=True)
class SimVehicle:
    """What a simulated vehicle is asked to be (ignored by real links, refused if set).

    Attributes
    ----------
    preset : str
        The preset as given (a name or a TOML path), for a vehicle in another process.
    seed : int
    loss : str
        The air's loss model (``quadsim --loss`` syntax).
    estimator : str
        What the drone reports: ``kf``, ``kth-kf`` or ``truth``.
    data_rate : str
        The nRF24 data rate.
    serial_garble : float
        Probability that a serial byte is garbled.
    rate_cutoff_hz : float or None
        The drone's rate filter cut-off (None: its default).
    state12 : tuple of 12 float or None
        Start in the air in this state, armed (None: on the ground, disarmed).
    cut_link_at_s : float or None
        The air goes silent at this time (a link cut).
    failsafe_timeout_s : float
    setup : str or None
        The preset's power-train setup flown (None: the plain motor lag), for a vehicle in
        another process.
    rig : str or None
        The vehicle sits on the tuning rig with this axis free.
    spikes : str or None
        Motor-current spikes, ``rate_hz=R,amp_a=A,dur_ms=D``.
    """

    preset: str = "kth"
    seed: int = 0
    loss: str = "none"
    estimator: str = "kf"
    data_rate: str = "1M"
    serial_garble: float = 0.0
    rate_cutoff_hz: float | None = None
    state12: tuple[float, ...] | None = None
    cut_link_at_s: float | None = None
    failsafe_timeout_s: float = 0.5
    setup: str | None = None
    rig: str | None = None
    spikes: str | None = None


@dataclass(frozen=True)
class LinkRequest:
    """What the flight asks of the link it opens.

    Attributes
    ----------
    params : VehicleParams
    fmt : WireFormat or None
        Pin the wire format (None: the link follows its peer).
    baud : int
        Serial line rate.
    sim : SimVehicle or None
        For a simulated vehicle; a real link refuses it (it has its own radio).
    log_path : Path or None
        The flight's telemetry log (``FLIGHT.tlog``); a link that keeps logs of its own
        writes them beside it (:meth:`sibling_log`).
    realtime : bool
        A simulated vehicle in this process paces itself to the wall clock.
    debug_cut : bool
        Put a switch under the link that can cut it (the TUI's F9).
    signing_key : Path or None
        A MAVLink signing key (file of 64 hex characters, or a passphrase file).
    pwm_key : Path or None
        Authenticate the motor commands (PROTOCOL.md §3, :mod:`protocol.pwm_key`): a serial
        link signs them; a simulated drone is given the same key.  Other links refuse it.
    """

    params: VehicleParams
    fmt: WireFormat | None = None
    baud: int = 115_200
    sim: SimVehicle | None = None
    log_path: Path | None = None
    realtime: bool = False
    debug_cut: bool = False
    signing_key: Path | None = None
    pwm_key: Path | None = None

    def sibling_log(self, suffix: str) -> Path | None:
        """``FLIGHT.<suffix>`` beside the telemetry log (None without one)."""
        if self.log_path is None:
            return None
        return self.log_path.with_name(f"{self.log_path.stem}.{suffix}")


class FlightClock(Protocol):
    """How time passes for a link: the wall clock, or a simulation's scheduler that also runs
    the vehicle.  ``run`` polls the session until it is done."""

    realtime: bool

    def attach(self, session) -> None:
        """Wire the session's polls to this clock (before the first run)."""

    def every(self, period_us: int, fn) -> None:
        """Run ``fn(now_us)`` every ``period_us`` of the flight's time (a follow mode's car
        source, a recorder of figures)."""

    def run(self, session, *, limit_s: float | None = None, service=None,
            wake_fds=()) -> None:
        """Poll ``session`` until it is done (or ``limit_s`` of its time has passed);
        ``service(now_us)`` runs between polls and the loop wakes when a descriptor of
        ``wake_fds`` becomes readable (real time only)."""


@dataclass
class OpenedLink:
    """An open link and what the ground station may know of it.

    Attributes
    ----------
    link : VehicleLink
    label : str
        What is flown, for headers and messages.
    clock : FlightClock
        The wall clock, or the scheduler of a simulated vehicle in this process.
    command_delay_cycles : int
        Cycles between an answer and its taking effect (1 on the ACK-payload link).
    predictor_delay_s : float or None
        The link's known delay from state sample to command in effect (latency
        compensation); None when unknown.
    cut : object or None
        The debug switch (``set(bool)``, ``cut``), when asked for.
    vehicle : object or None
        The simulated vehicle, for truth figures (only in-process simulations).
    closers : list of callable
        Called in order by :meth:`close` (ports, child processes).
    summary : callable or None
        A last line about the vehicle's side once closed (quadsim's summary).
    vehicle_process : object or None
        The vehicle's process when the link started one (``alive``, ``returncode``).
    input_fds : list of int
        Descriptors that become readable when the link has input (the real-time loop wakes
        on them at once, and polls at its period otherwise).
    commands : type
        What the link sends: motor pulses (:class:`~protocol.pwm.PwmCommand`, the laptop
        computes them) or set-points (``SetpointCommand``, the vehicle flies itself).
    gimbal : AimLimits or None
        The vehicle's camera gimbal, when it has one.
    state_period_us : int or None
        How often the vehicle reports its state (None: the preset's MCU period), for the
        loop timing's late cycles.
    """

    link: VehicleLink
    label: str
    clock: FlightClock
    command_delay_cycles: int = 1
    predictor_delay_s: float | None = None
    cut: object | None = None
    vehicle: object | None = None
    closers: list[Callable[[], object]] = field(default_factory=list)
    summary: Callable[[], str | None] | None = None
    vehicle_process: object | None = None
    input_fds: list[int] = field(default_factory=list)
    commands: type = PwmCommand
    gimbal: object | None = None
    state_period_us: int | None = None

    def close(self) -> None:
        """Close the link, then everything else it holds (each step runs even if one
        fails)."""
        steps = [self.link.close, *self.closers]
        self.closers = []
        _run_all(steps)


def _run_all(steps: list[Callable[[], object]]) -> None:
    if not steps:
        return
    try:
        steps[0]()
    finally:
        _run_all(steps[1:])


Opener = Callable[[str, LinkRequest], OpenedLink]


@dataclass(frozen=True)
class LinkKind:
    """One kind of link (see the module docstring).

    Attributes
    ----------
    name : str
    schemes : tuple of str
        URL schemes this kind answers; ``""`` is a bare path (a device).
    opener : str
        ``"module:function"`` of its :data:`Opener`.
    description : str
        One line for help and errors.
    keep_scheme : bool
        The opener takes the whole URL (pyserial wants ``socket://...``), not the rest.
    """

    name: str
    schemes: tuple[str, ...]
    opener: str
    description: str
    keep_scheme: bool = False

    def open(self, target: str, request: LinkRequest) -> OpenedLink:
        module_name, _, function = self.opener.partition(":")
        return getattr(importlib.import_module(module_name), function)(target, request)


#: pyserial's URL handlers (``serial_for_url``) are serial links too.
SERIAL_URL_SCHEMES = ("socket", "loop", "rfc2217", "spy", "alt", "hwgrep", "cp2110")

_KINDS: dict[str, LinkKind] = {}


def register(kind: LinkKind) -> None:
    """Add a link kind; its schemes must be new."""
    taken = [s for s in kind.schemes if s in _KINDS]
    if taken:
        raise ValueError(f"schemes {taken} already belong to {_KINDS[taken[0]].name}")
    for scheme in kind.schemes:
        _KINDS[scheme] = kind


def unregister(name: str) -> None:
    for scheme in [s for s, k in _KINDS.items() if k.name == name]:
        del _KINDS[scheme]


def kinds() -> list[LinkKind]:
    """Every registered kind, once each, in registration order."""
    return list(dict.fromkeys(_KINDS.values()))


def resolve(url: str) -> tuple[LinkKind, str]:
    """The kind a URL means and the target its opener takes.

    Raises
    ------
    ConfigError
        No kind answers the URL's scheme (one line naming the known ones).
    """
    scheme, sep, rest = url.partition(":")
    if not sep or "/" in scheme:
        scheme, rest = "", url  # a device path
    kind = _KINDS.get(scheme.lower())
    if kind is None:
        known = ", ".join(f"{s}:" for s in _KINDS if s)
        raise ConfigError(f"no vehicle link for {scheme}: (known: {known} or a device path)",
                          source=url)
    return kind, url if kind.keep_scheme or not scheme else rest.removeprefix("//")


def open_link(url: str, request: LinkRequest) -> OpenedLink:
    """Open the link ``url`` means (see :func:`resolve`)."""
    kind, target = resolve(url)
    return kind.open(target, request)


register(LinkKind("serial", ("", "serial", *SERIAL_URL_SCHEMES),
                  "groundstation.links.serial_open:open_serial_link",
                  "a ground MCU on a serial port, pty or pyserial URL", keep_scheme=True))
register(LinkKind("pty", ("pty",), "groundstation.sim.quadsim_child:open_quadsim_pty",
                  "the embedded drone as a quadsim child process on a pty"))
register(LinkKind("embedded", ("embedded",), "groundstation.sim.embedded_link:open_embedded",
                  "the embedded drone in this process, on the simulation clock"))
register(LinkKind("quadsim-pixhawk", ("quadsim-pixhawk",),
                  "groundstation.sim.quadsim_child:open_quadsim_pixhawk",
                  "the Pixhawk-class drone as a quadsim child process, MAVLink on UDP"))
register(LinkKind("mavlink", ("mavlink", "udpin", "udpout"),
                  "groundstation.links.mavlink_open:open_mavlink",
                  "a MAVLink 2 vehicle on UDP", keep_scheme=True))
