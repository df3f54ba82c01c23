"""Pieces every subcommand shares: preset option, JSON output, value checks."""

from __future__ import annotations

import argparse
import json
import math
import sys

from protocol.errors import ConfigError


def add_preset_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--preset", default="kth",
                        help="a shipped preset (kth, ae353, leuven, wpi, borgwarner) or a path "
                             "to a preset TOML file (default: kth)")


def number_arg(kind: type, *, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False, what: str = "a number"):
    """An argparse ``type=`` that parses ``kind`` and checks ``lo <= value <= hi`` (``lo <``
    with ``lo_open``); its error names the bound, so the CLI's one-line message says why."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        too_low = lo is not None and (value <= lo if lo_open else value < lo)
        if too_low or (hi is not None and value > hi):
            low = "" if lo is None else (f"> {_num(lo)}" if lo_open else f">= {_num(lo)}")
            high = "" if hi is None else f"<= {_num(hi)}"
            raise argparse.ArgumentTypeError(
                f"must be {' and '.join(b for b in (low, high) if b)}, got {text!r}")
        return value

    return parse


def _num(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else f"{value:g}"


positive_float = number_arg(float, lo=0.0, lo_open=True)
nonneg_float = number_arg(float, lo=0.0)
nonneg_int = number_arg(int, lo=0, what="an integer")
probability = number_arg(float, lo=0.0, hi=1.0)
#: 8N1 rates a USB-serial adapter can do (quadsim accepts the same range)
baud_rate = number_arg(int, lo=300, hi=4_000_000, what="an integer")


def write_json(result: dict, target: str | None) -> None:
    """Write ``result`` to ``target`` ('-' is stdout); nothing when target is None."""
    if target is None:
        return
    text = json.dumps(result, indent=2, sort_keys=False, allow_nan=False, default=_default)
    if target == "-":
        sys.stdout.write(text + "\n")
        return
    try:
        with open(target, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    except OSError as exc:
        raise ConfigError(f"cannot write JSON ({exc.strerror})", source=target) from exc


def _default(obj):
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
