"""Typed reading of scenario tables: every value checked, every error naming the file and the
field (``"didymos.toml: body1.mass must be > 0, got -1.0"``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...core.errors import F2BPInputError

__all__ = ["Reader"]


class Reader:
    """Reads fields of the parsed TOML ``data`` of the scenario called ``source`` (used in the
    error messages)."""

    def __init__(self, data: dict, source: str) -> None:
        self.data = data
        self.source = source

    def err(self, msg: str) -> F2BPInputError:
        """The input error ``"<source>: <msg>"``."""
        return F2BPInputError(f"{self.source}: {msg}")

    def table(self, key: str, required: bool, allowed: set[str] | None = None) -> dict:
        """The top-level table ``[key]`` ({} if absent and not required), its keys checked."""
        if key not in self.data:
            if required:
                raise self.err(f"missing table [{key}]")
            return {}
        t = self.data[key]
        if not isinstance(t, dict):
            raise self.err(f"{key} must be a table ([{key}]), got {t!r}")
        if allowed is not None:
            self.check_keys(t, key, allowed)
        return t

    @staticmethod
    def field_name(where: str, key: str) -> str:
        """``where.key`` (``key`` at top level)."""
        return key if not where else f"{where}.{key}"

    def check_keys(self, t: dict, where: str, allowed: set[str]) -> None:
        """Reject a key of ``t`` not in ``allowed``, listing the allowed ones."""
        for k in t:
            if k not in allowed:
                place = f"in [{where}]" if where else "at top level"
                raise self.err(f"unknown field {self.field_name(where, k)} (allowed {place}: "
                               f"{', '.join(sorted(allowed))})")

    def number(self, t: dict, where: str, key: str, default: float | None = None, *,
               positive: bool = False, nonneg: bool = False,
               required: bool = False) -> float | None:
        """A finite real (TOML integer or float, not a boolean)."""
        f = self.field_name
        if key not in t:
            if required:
                raise self.err(f"missing field {f(where, key)}")
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.err(f"{f(where, key)} must be a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.err(f"{f(where, key)} must be finite, got {v!r}")
        if positive and not v > 0:
            raise self.err(f"{f(where, key)} must be > 0, got {v!r}")
        if nonneg and v < 0:
            raise self.err(f"{f(where, key)} must be >= 0, got {v!r}")
        return v

    def integer(self, t: dict, where: str, key: str, default: int | None = None, *,
                minimum: int | None = None) -> int | None:
        """A TOML integer, at least ``minimum``."""
        if key not in t:
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(f"{self.field_name(where, key)} must be an integer, got {v!r}")
        if minimum is not None and v < minimum:
            raise self.err(f"{self.field_name(where, key)} must be >= {minimum}, got {v!r}")
        return v

    def string(self, t: dict, where: str, key: str, default: str | None = None,
               choices: Any = None) -> str | None:
        """A string, one of ``choices`` if given."""
        if key not in t:
            return default
        v = t[key]
        if not isinstance(v, str):
            raise self.err(f"{self.field_name(where, key)} must be a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.err(f"{self.field_name(where, key)} = {v!r} is not one of "
                           f"{', '.join(map(repr, choices))}")
        return v

    def vector(self, t: dict, where: str, key: str, n: int = 3) -> np.ndarray:
        """A list of ``n`` finite numbers."""
        v = t[key]
        if (not isinstance(v, list) or len(v) != n
                or any(isinstance(x, bool) or not isinstance(x, int | float) for x in v)):
            raise self.err(f"{self.field_name(where, key)} must be a list of {n} numbers, "
                           f"got {v!r}")
        arr = np.array(v, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise self.err(f"{self.field_name(where, key)} must be finite, got {v!r}")
        return arr

    def matrix(self, t: dict, where: str, key: str) -> np.ndarray:
        """A 3x3 matrix given as 3 rows of 3 finite numbers."""
        v = t[key]
        if not (isinstance(v, list) and len(v) == 3 and all(
                isinstance(r, list) and len(r) == 3
                and all(not isinstance(x, bool) and isinstance(x, int | float) for x in r)
                for r in v)):
            raise self.err(f"{self.field_name(where, key)} must be a 3x3 matrix (a list of 3 "
                           f"rows of 3 numbers), got {v!r}")
        arr = np.array(v, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise self.err(f"{self.field_name(where, key)} must be finite, got {v!r}")
        return arr

    def unit(self, t: dict, key: str, names: dict[str, float],
             default: str) -> tuple[str, float]:
        """``units.key``: a name in ``names`` or a positive number of SI units; returns
        (display name, SI value)."""
        if key not in t:
            return default, names[default]
        v = t[key]
        if isinstance(v, str):
            if v not in names:
                raise self.err(f"units.{key} = {v!r} is not one of "
                               f"{', '.join(map(repr, names))} (or a positive number)")
            return v, names[v]
        x = self.number(t, "units", key, positive=True)
        return f"({x:g} SI)", x
