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


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def nonneg_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {text!r}")
    return value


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
