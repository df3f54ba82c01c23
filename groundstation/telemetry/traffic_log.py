"""A line log of the serial traffic between laptop and ground MCU.

One line per frame or drop, UTF-8 text, flushed per line::

    <t_us> <dir> <kind> <hex>

``t_us``: ground-station time in µs (integer); ``dir``: ``rx`` (from the ground MCU) or ``tx``
(to it); ``kind``: the frame type letter (``S`` ``P`` ``T`` ``H`` ``E``) or ``drop:<cause>``
(``crc``, ``cobs``, ``oversize``, ``unknown_type``, ``bad_payload``); ``hex``: the frame payload
(for ``S``: packet L then packet Q as received over the air), lower-case hex, ``-`` when empty.
Lines starting with ``#`` are comments.  :func:`parse_traffic_line` reads it back.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from protocol.errors import ConfigError, DecodeError

KINDS = ("S", "P", "T", "H", "E")
DROP_CAUSES = ("crc", "cobs", "oversize", "unknown_type", "bad_payload")


@dataclass(frozen=True)
class TrafficRecord:
    t_us: int
    direction: str
    kind: str
    payload: bytes


class TrafficLog:
    """Writes the documented line format (see module docstring)."""

    def __init__(self, path: str | os.PathLike):
        try:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(path, "a", encoding="utf-8", buffering=1)  # line-buffered
        except OSError as exc:
            raise ConfigError(f"cannot open traffic log ({exc.strerror})",
                              source=str(path)) from exc
        self._fh.write("# quadstack serial traffic: t_us dir kind hex\n")

    def frame(self, t_us: int, direction: str, type_byte: int, payload: bytes) -> None:
        self._fh.write(f"{int(t_us)} {direction} {chr(type_byte)} {payload.hex() or '-'}\n")

    def drop(self, t_us: int, cause: str) -> None:
        self._fh.write(f"{int(t_us)} rx drop:{cause} -\n")

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()


def parse_traffic_line(line: str) -> TrafficRecord | None:
    """One record, or None for a comment/blank line; DecodeError on anything else."""
    text = line.strip()
    if not text or text.startswith("#"):
        return None
    parts = text.split(" ")
    if len(parts) != 4:
        raise DecodeError(f"traffic log line needs 4 fields, got {len(parts)}: {text[:60]!r}")
    t_txt, direction, kind, hex_txt = parts
    if not t_txt.isdigit() or direction not in ("rx", "tx"):
        raise DecodeError(f"bad time or direction in traffic log line {text[:60]!r}")
    if kind not in KINDS and not (kind.startswith("drop:") and kind[5:] in DROP_CAUSES):
        raise DecodeError(f"unknown kind {kind!r} in traffic log line")
    try:
        payload = b"" if hex_txt == "-" else bytes.fromhex(hex_txt)
    except ValueError:
        raise DecodeError(f"bad hex in traffic log line {text[:60]!r}") from None
    return TrafficRecord(int(t_txt), direction, kind, payload)
