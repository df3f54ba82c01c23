"""What the drone's state packets carry (PROTOCOL.md §2): :class:`StateSample`, the checks
every format's codec shares, and :class:`StateCodec`, the shape of one format's codec.  The
formats themselves: :mod:`protocol.state_packets` (binary, and the public functions over
every format) and :mod:`protocol.state_ascii`."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType

from protocol.errors import EncodeError, TruncatedError, UnknownTypeError
from protocol.wire_format import WireFormat

#: Packet lengths in bytes per format: (L, Q).
PACKET_LENGTHS: Mapping[WireFormat, tuple[int, int]] = MappingProxyType(
    {fmt: fmt.state_packet_lengths for fmt in WireFormat})

KEY_L = b"L"
KEY_Q = b"Q"


@dataclass(frozen=True, kw_only=True)
class StateSample:
    """One control cycle's state as the drone reports it (SI units, NED world, FRD body).

    Attributes
    ----------
    seq : int or None
        Cycle counter, 0..255 (None in ascii).
    t_ms : int or None
        Drone clock, ms, wraps at 65536 (None in ascii).
    roll_rad, pitch_rad, yaw_rad : float
        Euler ZYX angles, rad.
    p_rad_s, q_rad_s, r_rad_s : float
        Body FRD rates, rad/s.
    u_m_s, v_m_s, w_m_s : float
        Body FRD velocity, m/s.
    x_m, y_m : float or None
        NED position from the arming point, m (None in ascii).
    z_m : float
        NED down position, m.
    vbat_v : float or None
        Battery voltage, V (None in ascii).
    armed, failsafe, gnss_fix, estimator_ok : bool or None
        Status flags (None in ascii).
    """

    seq: int | None = None
    t_ms: int | None = None
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    p_rad_s: float
    q_rad_s: float
    r_rad_s: float
    u_m_s: float
    v_m_s: float
    w_m_s: float
    x_m: float | None = None
    y_m: float | None = None
    z_m: float
    vbat_v: float | None = None
    armed: bool | None = None
    failsafe: bool | None = None
    gnss_fix: bool | None = None
    estimator_ok: bool | None = None


FIELD_NAMES = tuple(f.name for f in fields(StateSample))


def sample_from_values(values) -> StateSample:
    """A :class:`StateSample` from all its field values in :data:`FIELD_NAMES` order.

    For the per-cycle paths (the binary decoder, a simulated drone's report): filling the
    frozen instance's ``__dict__`` at once costs a third of the generated ``__init__``, which
    sets 19 fields one ``object.__setattr__`` at a time.  The values are taken as given.
    """
    sample = object.__new__(StateSample)
    d = sample.__dict__
    # one unpacking into the instance's dict, in FIELD_NAMES order (a test holds the two
    # equal): twice as fast as updating it from zip(FIELD_NAMES, values)
    (d["seq"], d["t_ms"], d["roll_rad"], d["pitch_rad"], d["yaw_rad"], d["p_rad_s"],
     d["q_rad_s"], d["r_rad_s"], d["u_m_s"], d["v_m_s"], d["w_m_s"], d["x_m"], d["y_m"],
     d["z_m"], d["vbat_v"], d["armed"], d["failsafe"], d["gnss_fix"],
     d["estimator_ok"]) = values
    return sample


STATUS_FLAGS = ("armed", "failsafe", "gnss_fix", "estimator_ok")  # bit 0 upwards


def check_packet(data: bytes, key: bytes, length: int, what: str) -> None:
    if len(data) != length:
        raise TruncatedError(f"{what} packet {key.decode()} must be {length} bytes, "
                             f"not {len(data)}")
    if data[:1] != key:
        raise UnknownTypeError(f"{what} packet must start with {key!r}, not {bytes(data[:1])!r}")


def finite_value(value: float | None, name: str) -> float:
    if value is None or isinstance(value, bool):
        raise EncodeError(f"{name} is required for this format")
    value = float(value)
    if math.isnan(value):
        raise EncodeError(f"{name} is NaN")
    return value


def wrap_deg(rad: float, name: str) -> float:
    """Degrees in [-180, 180]."""
    deg = math.degrees(finite_value(rad, name))
    if math.isinf(deg):
        raise EncodeError(f"{name} is infinite; an angle cannot be wrapped")
    return math.remainder(deg, 360.0)


@dataclass(frozen=True)
class StateCodec:
    """One wire format's encoder and decoders of the two state packets.

    Attributes
    ----------
    encode : callable
        ``encode(sample) -> (L, Q)``; out-of-range values saturate.
    decode_l, decode_q : callable
        ``decode_l(data) -> dict``: the :class:`StateSample` fields one packet carries.
    decode : callable
        ``decode(l_packet, q_packet) -> StateSample``: one cycle's pair.
    encode_values : callable, optional
        ``encode_values(values) -> (L, Q)``: ``encode`` of the sample whose field values these
        are (:data:`FIELD_NAMES` order), without building it where the format can; by default
        the sample is built and encoded.
    """

    encode: Callable[[StateSample], tuple[bytes, bytes]]
    decode_l: Callable[[bytes], dict]
    decode_q: Callable[[bytes], dict]
    decode: Callable[[bytes, bytes], StateSample]
    encode_values: Callable[[tuple], tuple[bytes, bytes]] | None = None

    def __post_init__(self):
        if self.encode_values is None:
            encode = self.encode
            object.__setattr__(self, "encode_values",
                               lambda values: encode(sample_from_values(values)))
