"""Pieces every subcommand shares: preset option, JSON output, value checks.

The value checks (``number_arg`` and its instances) are quadsim's too, so they live in
:mod:`protocol.cli` and are re-exported here.
"""

from __future__ import annotations

import argparse
import json
import sys

from protocol.cli import (  # noqa: F401 - re-exported for the subcommands
    baud_rate,
    nonneg_float,
    nonneg_int,
    number_arg,
    port,
    positive_float,
    probability,
)
from protocol.errors import ConfigError


def add_preset_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--preset", default="kth",
                        help="a shipped preset (kth, ae353, leuven, wpi, borgwarner) or a path "
                             "to a preset TOML file (default: kth)")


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
