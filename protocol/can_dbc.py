"""DBC-driven codec of the test car's CAN frames: VBOX GNSS and chassis (PROTOCOL.md §6).

cantools does the bit layout from DBC files: the shipped ``protocol/dbc/vbox3i.dbc`` (VBOX
0x301-0x309) and ``protocol/dbc/testcar.dbc`` (chassis 0x180, 0x181), plus any the user adds; a
message in a later file replaces the one with the same identifier.  This module turns cantools'
signal dictionaries into typed frames and back, with the wire's conventions undone at the edge:

* VBOX latitude and longitude are minutes * 1e5, longitude **west positive** -> degrees, east
  positive; speed 0.01 knot -> m/s; heading 0.01 deg -> rad in [0, 2*pi); with fewer than 3
  satellites only 0x301 is sent, its bytes 2-8 zero (the frame has no latitude then);
* the chassis reports ISO 8855 vehicle axes (z up: yaw rate positive counter-clockwise, lateral
  acceleration positive left, as the DBC's comments say) -> NED/FRD: yaw rate clockwise
  positive, lateral acceleration rightward; wheel speeds 0.01 km/h -> m/s.

Classical CAN only: 11-bit identifiers (``is_extended_id=False``); an identifier no DBC names
decodes to :class:`UnknownCanFrame` (the caller counts it), a DBC message with no typed frame here
to :class:`OtherDbcFrame`.  A payload whose length is not the DBC's raises
:class:`~protocol.errors.TruncatedError`, a signal outside its DBC range
:class:`~protocol.errors.FieldRangeError`, anything else cantools cannot unpack
:class:`SignalDecodeError`: all :class:`~protocol.errors.DecodeError`.  No I/O beyond reading
the DBC files at :meth:`CanDbcCodec.load`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import ClassVar

import cantools

from .errors import ConfigError, DecodeError, EncodeError, FieldRangeError, TruncatedError

#: The DBC files shipped in ``protocol/dbc``, loaded first.
SHIPPED_DBC = ("vbox3i.dbc", "testcar.dbc")
#: Below this many satellites the VBOX has no fix and sends only 0x301, zeroed.
MIN_SATELLITES = 3
KNOT_M_S = 1852.0 / 3600.0
KMH_M_S = 1.0 / 3.6
_TWO_PI = 2.0 * math.pi


class SignalDecodeError(DecodeError):
    """cantools could not unpack a frame's signals (its payload length was right)."""


@dataclass(frozen=True)
class VboxLatitudeFrame:
    """VBOX 0x301: satellites, UTC time of day and latitude.

    Attributes
    ----------
    satellites : int
    time_of_day_s : float
        UTC seconds since midnight (0 without a fix).
    lat_deg : float or None
        North positive; None with fewer than :data:`MIN_SATELLITES` satellites.
    """

    FRAME_ID: ClassVar[int] = 0x301
    SIGNALS: ClassVar[tuple[str, ...]] = ("Sats", "Time_Since_Midnight", "Latitude")

    satellites: int
    time_of_day_s: float
    lat_deg: float | None

    @property
    def has_fix(self) -> bool:
        return self.satellites >= MIN_SATELLITES

    @classmethod
    def from_signals(cls, s: Mapping[str, float]) -> VboxLatitudeFrame:
        sats = int(s["Sats"])
        lat = s["Latitude"] / 60.0 if sats >= MIN_SATELLITES else None
        return cls(sats, float(s["Time_Since_Midnight"]), lat)

    def to_signals(self) -> dict[str, float]:
        if not self.has_fix:  # bytes 2-8 zero, whatever the fields say
            return {"Sats": self.satellites, "Time_Since_Midnight": 0, "Latitude": 0}
        if self.lat_deg is None:
            raise EncodeError(f"0x301 with {self.satellites} satellites needs a latitude")
        return {"Sats": self.satellites, "Time_Since_Midnight": self.time_of_day_s,
                "Latitude": self.lat_deg * 60.0}


@dataclass(frozen=True)
class VboxLongitudeFrame:
    """VBOX 0x302: longitude, ground speed and course over ground.

    Attributes
    ----------
    lon_deg : float
        East positive (the wire is west positive).
    speed_m_s : float
    heading_rad : float
        Clockwise from north, [0, 2*pi).
    """

    FRAME_ID: ClassVar[int] = 0x302
    SIGNALS: ClassVar[tuple[str, ...]] = ("Longitude", "Velocity_Kts", "Heading")

    lon_deg: float
    speed_m_s: float
    heading_rad: float

    @classmethod
    def from_signals(cls, s: Mapping[str, float]) -> VboxLongitudeFrame:
        return cls(-s["Longitude"] / 60.0, s["Velocity_Kts"] * KNOT_M_S,
                   math.radians(s["Heading"]) % _TWO_PI)

    def to_signals(self) -> dict[str, float]:
        # Wrapped in centidegrees, so that 359.996 deg goes out as 0.00, not as 360.00 (out of
        # the signal's range).
        centideg = round(math.degrees(self.heading_rad) * 100.0) % 36000
        return {"Longitude": -self.lon_deg * 60.0, "Velocity_Kts": self.speed_m_s / KNOT_M_S,
                "Heading": centideg / 100.0}


@dataclass(frozen=True)
class VboxAltitudeFrame:
    """VBOX 0x303: altitude, vertical velocity and status bytes.

    Attributes
    ----------
    alt_m : float
        WGS-84 ellipsoidal height.
    climb_rate_m_s : float
        Vertical velocity, positive up (as the VBOX sends it).
    status_1, status_2 : int
        Status bytes (``status_2`` bit 0 is always set, bit 4 DGPS active, bit 5 dual lock).
    """

    FRAME_ID: ClassVar[int] = 0x303
    SIGNALS: ClassVar[tuple[str, ...]] = ("Altitude", "Vertical_Velocity", "Status_1",
                                          "Status_2")

    alt_m: float
    climb_rate_m_s: float = 0.0
    status_1: int = 0
    status_2: int = 0x01

    @classmethod
    def from_signals(cls, s: Mapping[str, float]) -> VboxAltitudeFrame:
        return cls(float(s["Altitude"]), float(s["Vertical_Velocity"]), int(s["Status_1"]),
                   int(s["Status_2"]))

    def to_signals(self) -> dict[str, float]:
        return {"Altitude": self.alt_m, "Vertical_Velocity": self.climb_rate_m_s,
                "Status_1": self.status_1, "Status_2": self.status_2}


@dataclass(frozen=True)
class ChassisYawAccelFrame:
    """Chassis 0x180: yaw rate, accelerations and the alive counter, in NED/FRD.

    Attributes
    ----------
    yaw_rate_rad_s : float
        Clockwise seen from above positive (NED ``r``); the wire is counter-clockwise positive.
    accel_lon_m_s2 : float
        Forward.
    accel_lat_m_s2 : float
        Rightward (FRD y); the wire is leftward positive.
    counter : int
        4-bit alive counter, 0-15.
    """

    FRAME_ID: ClassVar[int] = 0x180
    SIGNALS: ClassVar[tuple[str, ...]] = ("YawRate", "AccelX", "AccelY", "Counter")

    yaw_rate_rad_s: float
    accel_lon_m_s2: float
    accel_lat_m_s2: float
    counter: int

    @classmethod
    def from_signals(cls, s: Mapping[str, float]) -> ChassisYawAccelFrame:
        return cls(-math.radians(s["YawRate"]), float(s["AccelX"]), -float(s["AccelY"]),
                   int(s["Counter"]))

    def to_signals(self) -> dict[str, float]:
        return {"YawRate": -math.degrees(self.yaw_rate_rad_s), "AccelX": self.accel_lon_m_s2,
                "AccelY": -self.accel_lat_m_s2, "Counter": self.counter}


@dataclass(frozen=True)
class WheelSpeedFrame:
    """Chassis 0x181: the four wheel speeds, m/s (magnitudes)."""

    FRAME_ID: ClassVar[int] = 0x181
    SIGNALS: ClassVar[tuple[str, ...]] = ("WheelFL", "WheelFR", "WheelRL", "WheelRR")

    front_left_m_s: float
    front_right_m_s: float
    rear_left_m_s: float
    rear_right_m_s: float

    @classmethod
    def from_signals(cls, s: Mapping[str, float]) -> WheelSpeedFrame:
        return cls(*(s[name] * KMH_M_S for name in cls.SIGNALS))

    def to_signals(self) -> dict[str, float]:
        values = (self.front_left_m_s, self.front_right_m_s, self.rear_left_m_s,
                  self.rear_right_m_s)
        return {name: v / KMH_M_S for name, v in zip(self.SIGNALS, values, strict=True)}


@dataclass(frozen=True)
class OtherDbcFrame:
    """A frame a DBC describes but no typed frame here does (VBOX 0x304-0x309, a user's own):
    its signals as cantools scales them (read-only mapping)."""

    arbitration_id: int
    name: str
    signals: Mapping[str, float]


@dataclass(frozen=True)
class UnknownCanFrame:
    """A frame whose identifier no loaded DBC names (counted and skipped by the caller)."""

    arbitration_id: int
    is_extended_id: bool
    length: int


TypedFrame = (VboxLatitudeFrame | VboxLongitudeFrame | VboxAltitudeFrame | ChassisYawAccelFrame
              | WheelSpeedFrame)
CanFrame = TypedFrame | OtherDbcFrame | UnknownCanFrame

#: The typed frames, each decoded from (and encoded to) the DBC message with its FRAME_ID.
FRAME_KINDS: tuple[type, ...] = (VboxLatitudeFrame, VboxLongitudeFrame, VboxAltitudeFrame,
                                 ChassisYawAccelFrame, WheelSpeedFrame)
_KIND_BY_ID = {kind.FRAME_ID: kind for kind in FRAME_KINDS}


@dataclass(frozen=True)
class _Entry:
    message: cantools.database.Message
    kind: type | None
    limits: tuple[tuple[str, float, float], ...]  # DBC range, widened by half a bit
    source: str


class CanDbcCodec:
    """Decode and encode the car's classical CAN frames by the loaded DBC messages.

    Build it with :meth:`load`.  ``decode`` costs a dictionary look-up and cantools' unpack
    (about 3 us a frame).
    """

    def __init__(self, entries: Mapping[int, _Entry]):
        self._entries = dict(entries)

    @classmethod
    def load(cls, dbc_paths: Iterable[str | os.PathLike] = (), *,
             shipped: bool = True) -> CanDbcCodec:
        """The shipped DBC files (unless ``shipped`` is False), then ``dbc_paths`` in order; a
        message replaces an earlier one with the same identifier.

        Raises
        ------
        ConfigError
            A file is missing, unreadable or not a DBC cantools accepts (overlapping signals
            included), no message is left, or a message a typed frame decodes lacks a signal it
            needs (one line naming the file).
        """
        sources: list[tuple[str, str]] = []
        if shipped:
            folder = resources.files("protocol") / "dbc"
            sources += [(f"protocol/dbc/{name}", _read_text(folder / name))
                        for name in SHIPPED_DBC]
        for path in dbc_paths:
            sources.append((os.fspath(path), _read_text(path)))
        entries: dict[int, _Entry] = {}
        for label, text in sources:
            for message in _parse_dbc(label, text):
                if message.is_extended_frame:
                    continue  # an 11-bit bus: such a frame decodes as unknown
                entries[message.frame_id] = _entry(message, label)
        if not entries:
            raise ConfigError("no 11-bit CAN messages in the DBC files",
                              source=", ".join(label for label, _ in sources) or None)
        return cls(entries)

    @property
    def frame_ids(self) -> tuple[int, ...]:
        """Every identifier the loaded DBCs name, ascending."""
        return tuple(sorted(self._entries))

    def message_name(self, arbitration_id: int) -> str | None:
        entry = self._entries.get(arbitration_id)
        return None if entry is None else entry.message.name

    def decode(self, arbitration_id: int, data: bytes, *,
               is_extended_id: bool = False) -> CanFrame:
        """The typed frame for one CAN frame's identifier and payload.

        Raises
        ------
        TruncatedError
            The payload's length is not the DBC message's.
        FieldRangeError
            A signal decodes outside its DBC range (a VBOX heading of 400 deg).
        SignalDecodeError
            cantools cannot unpack it otherwise.
        """
        entry = None if is_extended_id else self._entries.get(arbitration_id)
        if entry is None:
            return UnknownCanFrame(arbitration_id, is_extended_id, len(data))
        message = entry.message
        if len(data) != message.length:
            raise TruncatedError(f"0x{arbitration_id:03X} {message.name}: {len(data)} data "
                                 f"bytes, its DBC message has {message.length}")
        try:
            signals = message.decode(bytes(data), decode_choices=False, allow_excess=False)
        except (cantools.database.DecodeError, ValueError, KeyError) as exc:
            raise SignalDecodeError(f"0x{arbitration_id:03X} {message.name}: {exc}") from None
        for name, lo, hi in entry.limits:
            value = signals.get(name)
            if value is not None and not lo <= value <= hi:
                raise FieldRangeError(f"0x{arbitration_id:03X} {message.name}: {name} = {value}"
                                      f" outside [{lo:g}, {hi:g}]")
        if entry.kind is None:
            return OtherDbcFrame(arbitration_id, message.name, MappingProxyType(signals))
        return entry.kind.from_signals(signals)

    def encode(self, frame: TypedFrame) -> tuple[int, bytes]:
        """``(arbitration_id, payload)`` of a typed frame (11-bit identifier).

        Raises
        ------
        EncodeError
            No loaded DBC message for it, or a value out of its signal's range or not finite.
        """
        kind = type(frame)
        entry = self._entries.get(getattr(kind, "FRAME_ID", -1))
        if entry is None or entry.kind is not kind:
            raise EncodeError(f"no DBC message encodes {kind.__name__}")
        try:
            data = entry.message.encode(frame.to_signals(), scaling=True, strict=True)
        except (cantools.database.EncodeError, ValueError, OverflowError, KeyError) as exc:
            raise EncodeError(f"0x{kind.FRAME_ID:03X} {entry.message.name}: "
                              f"{_one_line(exc)}") from None
        return kind.FRAME_ID, data


def _read_text(path) -> str:
    """A DBC file's text (a path, or a shipped resource); DBC files are Windows-1252."""
    source = path if hasattr(path, "open") else Path(path)
    try:
        with source.open(encoding="cp1252", errors="replace") as f:
            return f.read()
    except OSError as exc:
        raise ConfigError(f"cannot read DBC file: {exc.strerror or exc}",
                          source=str(path)) from None


def _parse_dbc(label: str, text: str) -> list:
    try:
        database = cantools.database.load_string(text, database_format="dbc", strict=True)
    except (cantools.database.Error, ValueError, LookupError, TypeError) as exc:
        raise ConfigError(f"not a usable DBC: {_one_line(exc)}", source=label) from None
    return list(database.messages)


def _entry(message, label: str) -> _Entry:
    kind = _KIND_BY_ID.get(message.frame_id)
    if kind is not None:
        have = {signal.name for signal in message.signals}
        missing = [name for name in kind.SIGNALS if name not in have]
        if missing:
            raise ConfigError(f"message 0x{message.frame_id:03X} {message.name} lacks "
                              f"{', '.join(missing)}, which {kind.__name__} needs", source=label)
    limits = tuple((s.name, s.minimum - abs(s.scale) / 2, s.maximum + abs(s.scale) / 2)
                   for s in message.signals if s.minimum is not None and s.maximum is not None)
    return _Entry(message, kind, limits, label)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
