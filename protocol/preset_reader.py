"""Typed access to a parsed preset TOML document: every bad value is a PresetError naming the
file and the dotted key."""

from __future__ import annotations

import math

from .errors import PresetError


class PresetReader:
    """Typed access to a parsed TOML document, raising PresetError with the dotted key."""

    _MISSING = object()

    def __init__(self, doc: dict, source: str):
        self.doc = doc
        self.source = source

    def get(self, key: str, default=_MISSING):
        """The raw value at dotted ``key`` (``default`` when absent, else PresetError)."""
        node = self.doc
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                if default is not self._MISSING:
                    return default
                raise PresetError("missing key", source=self.source, key=key)
            node = node[part]
        return node

    def _fail(self, key: str, what: str):
        raise PresetError(what, source=self.source, key=key)

    def str(self, key: str) -> str:
        value = self.get(key)
        if not isinstance(value, str) or not value:
            self._fail(key, "must be a non-empty string")
        return value

    def num(self, key: str, default=_MISSING) -> float:
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            self._fail(key, f"must be a finite number, got {value!r}")
        return float(value)

    def pos(self, key: str, default=_MISSING) -> float:
        value = self.num(key, default)
        if value <= 0:
            self._fail(key, f"must be positive, got {value:g}")
        return value

    def nonneg(self, key: str, default=_MISSING) -> float:
        value = self.num(key, default)
        if value < 0:
            self._fail(key, f"must not be negative, got {value:g}")
        return value

    def int_pos(self, key: str) -> int:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            self._fail(key, f"must be a positive integer, got {value!r}")
        return value

    def list(self, key: str, n: int) -> list:
        value = self.get(key)
        if not isinstance(value, list) or len(value) != n:
            self._fail(key, f"must be a list of {n} values")
        return value

    def vec(self, key: str, n: int) -> tuple[float, ...]:
        out = []
        for i, v in enumerate(self.list(key, n)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                self._fail(f"{key}[{i}]", f"must be a finite number, got {v!r}")
            out.append(float(v))
        return tuple(out)

    def vec_pos(self, key: str, n: int) -> tuple[float, ...]:
        values = self.vec(key, n)
        for i, v in enumerate(values):
            if v <= 0:
                self._fail(f"{key}[{i}]", f"must be positive, got {v:g}")
        return values

    def vec_nonneg(self, key: str, n: int) -> tuple[float, ...]:
        values = self.vec(key, n)
        for i, v in enumerate(values):
            if v < 0:
                self._fail(f"{key}[{i}]", f"must not be negative, got {v:g}")
        return values
