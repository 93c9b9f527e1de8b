"""The ensemble specification: the ``[ensemble]`` table of a scenario file and the samples it
defines.

::

    [ensemble]
    samples = 1000              # number of samples (f2bp ensemble --samples N: the first N)
    seed = 2022                 # ? 0: the key of the per-sample random streams
    chunk = 16                  # ? 16: samples per task and per Zarr chunk along `sample`
    trajectory_every = 0        # ? 0: also keep every k-th output of each run (t and z)

    [ensemble.vary]             # one entry per varied field, by its dotted scenario path
    "body2.density" = { normal = [2400.0, 300.0] }   # mean, standard deviation
    "impact.beta" = { uniform = [2.2, 4.9] }         # low, high (high excluded)
    "integrator.method" = { choice = ["dop853", "gbs"] }   # equally likely
    "orbit.phase_deg" = { grid = [0.0, 90.0, 4] }    # 4 evenly spaced values, ends included
    "body1.period_hours" = { values = [2.25, 2.26] } # a fixed list

Paths name a table and a key of the scenario file (``impact.beta`` is the key of the only
``[[impact]]`` table; ``impact.1.beta`` the second's); unquoted dotted keys (``body2.density =
{ ... }``) work the same. Random fields (``normal``, ``uniform``, ``choice``) draw from a
stream of their own per sample: a Philox generator keyed by ``SeedSequence(seed, spawn_key=(i,
crc32(path)))``, so sample ``i`` has the same values whatever the number of workers, the chunk
size, a resume, or which other fields are varied. Grid fields (``grid``, ``values``) take their
values in a fixed order from the sample index, as the digits of a mixed-radix number (the first
grid field varies fastest): ``samples`` = the product of their lengths is the full factorial.
"""

from __future__ import annotations

import copy
import hashlib
import math
import tomllib
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...core.errors import F2BPInputError
from ..scenario import resolve_scenario_file
from ..scenario.loader import build_scenario
from ..scenario.system import Scenario

__all__ = ["DISTRIBUTIONS", "ENSEMBLE_KEYS", "Ensemble", "Variable", "apply_value"]

#: distribution name -> what its list holds
DISTRIBUTIONS = {
    "normal": "[mean, standard deviation >= 0]",
    "uniform": "[low, high] with low <= high",
    "choice": "a non-empty list of values",
    "grid": "[first, last, count >= 1]",
    "values": "a non-empty list of values",
}
RANDOM = ("normal", "uniform", "choice")
ENSEMBLE_KEYS = {"samples", "seed", "chunk", "trajectory_every", "vary"}


@dataclass(frozen=True)
class Variable:
    """One varied scenario field: its dotted ``path``, the distribution ``kind`` (a key of
    :data:`DISTRIBUTIONS`) and its arguments."""

    path: str
    kind: str
    args: tuple[Any, ...]

    @property
    def random(self) -> bool:
        return self.kind in RANDOM

    @property
    def levels(self) -> tuple[Any, ...]:
        """The values of a grid field in order (empty for random fields)."""
        if self.kind == "grid":
            a, b, n = self.args
            return tuple(float(x) for x in np.linspace(a, b, int(n)))
        return tuple(self.args) if self.kind == "values" else ()

    @property
    def dtype(self) -> np.dtype:
        """The dtype of the field's column in the store: float64 for numbers, int64 when every
        value of a list is an integer, bool, or fixed-width unicode for strings."""
        if self.kind in ("normal", "uniform", "grid"):
            return np.dtype(float)
        vals = self.args
        if all(isinstance(x, bool) for x in vals):
            return np.dtype(bool)
        if all(isinstance(x, int) and not isinstance(x, bool) for x in vals):
            return np.dtype(np.int64)
        if all(_number(x) for x in vals):
            return np.dtype(float)
        if all(isinstance(x, str) for x in vals):
            return np.dtype(f"<U{max(1, max(len(x) for x in vals))}")
        raise F2BPInputError(f"[ensemble.vary] {self.path}: the values must all be numbers, "
                             f"all booleans or all strings, got {list(vals)!r}")

    def typical(self) -> Any:
        """A representative value (checks the path and the value type once)."""
        if self.kind == "normal":
            return float(self.args[0])
        if self.kind == "uniform":
            return 0.5 * (self.args[0] + self.args[1])
        return self.args[0] if self.kind == "choice" else self.levels[0]

    def draw(self, seed: int, i: int) -> Any:
        """The value of sample ``i`` for a random field (its own counter-based stream)."""
        ss = np.random.SeedSequence(seed, spawn_key=(i, zlib.crc32(self.path.encode())))
        rng = np.random.Generator(np.random.Philox(ss))
        if self.kind == "normal":
            return float(rng.normal(self.args[0], self.args[1]))
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        return self.args[int(rng.integers(len(self.args)))]


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _variable(path: str, spec: Any, where: str) -> Variable:
    if not (isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in DISTRIBUTIONS):
        raise F2BPInputError(
            f"{where}: {path} = {spec!r}: expected one of "
            + ", ".join(f"{{ {k} = {v} }}" for k, v in DISTRIBUTIONS.items()))
    kind, args = next(iter(spec.items()))
    bad = F2BPInputError(f"{where}: {path} = {{ {kind} = {args!r} }}: {kind} takes "
                         f"{DISTRIBUTIONS[kind]}")
    if not isinstance(args, list) or not args:
        raise bad
    if kind in ("normal", "uniform"):
        if len(args) != 2 or not all(_number(a) for a in args):
            raise bad
        if (kind == "normal" and args[1] < 0) or (kind == "uniform" and args[0] > args[1]):
            raise bad
        args = [float(a) for a in args]
    elif kind == "grid":
        if (len(args) != 3 or not all(_number(a) for a in args[:2])
                or not isinstance(args[2], int) or isinstance(args[2], bool) or args[2] < 1):
            raise bad
    return Variable(path=path, kind=kind, args=tuple(args))


def _flatten(table: dict, prefix: str, where: str) -> list[tuple[str, Any]]:
    """``(dotted path, distribution table)`` of ``[ensemble.vary]``, quoted or nested keys."""
    out: list[tuple[str, Any]] = []
    for key, val in table.items():
        path = f"{prefix}{key}"
        if isinstance(val, dict) and not (len(val) == 1 and next(iter(val)) in DISTRIBUTIONS):
            if not val:
                raise F2BPInputError(f"{where}: {path}: an empty table, expected a distribution")
            out += _flatten(val, path + ".", where)
        else:
            out.append((path, val))
    return out


def apply_value(data: dict, path: str, value: Any, where: str = "ensemble") -> None:
    """Set the field ``path`` (``table.key``, ``impact.key`` for the only ``[[impact]]``,
    ``impact.N.key`` for the N-th) of the parsed scenario ``data`` to ``value`` in place."""
    parts = path.split(".")
    if len(parts) < 2 or not all(parts):
        raise F2BPInputError(f"{where}: {path!r}: expected a dotted path table.key "
                             "(e.g. body2.density)")
    target: Any = data
    for k, p in enumerate(parts[:-1]):
        here = ".".join(parts[: k + 1])
        if isinstance(target, list):
            if p.isdigit():
                if int(p) >= len(target):
                    raise F2BPInputError(f"{where}: {path}: {here} is past the last of the "
                                         f"{len(target)} tables")
                target = target[int(p)]
                continue
            if len(target) != 1:
                raise F2BPInputError(f"{where}: {path}: the scenario has {len(target)} "
                                     f"[[{parts[k - 1]}]] tables; name one by its index "
                                     f"({parts[k - 1]}.0.{'.'.join(parts[k:])})")
            target = target[0]
        if not isinstance(target, dict):
            raise F2BPInputError(f"{where}: {path}: {here} is not a table")
        if p not in target:
            if p == "impact":
                raise F2BPInputError(f"{where}: {path}: the scenario has no [[impact]] table")
            target[p] = {}
        target = target[p]
    if isinstance(target, list):
        if len(target) != 1:
            raise F2BPInputError(f"{where}: {path}: {len(target)} tables; name one by index")
        target = target[0]
    if not isinstance(target, dict):
        raise F2BPInputError(f"{where}: {path}: {'.'.join(parts[:-1])} is not a table")
    target[parts[-1]] = value


class Ensemble:
    """The samples of a scenario's ``[ensemble]`` table (module docstring).

    ``text``: the scenario's TOML (with its ``[ensemble]`` table); ``samples`` overrides the
    table's count (the samples are then the first ``samples`` of the full set: the values do
    not depend on the count). :meth:`sample` gives sample ``i``'s values, :meth:`scenario` its
    validated :class:`~f2bp_sym.runtime.app.scenario.Scenario`."""

    def __init__(self, text: str, source: str = "<string>", folder: str | Path | None = None,
                 samples: int | None = None, default_name: str = "scenario") -> None:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise F2BPInputError(f"{source}: invalid TOML: {exc}") from None
        where = f"{source}: [ensemble]"
        table = data.pop("ensemble", None)
        if not isinstance(table, dict):
            raise F2BPInputError(f"{source}: no [ensemble] table (samples, seed, "
                                 "[ensemble.vary]): see docs/ensemble.md")
        unknown = sorted(set(table) - ENSEMBLE_KEYS)
        if unknown:
            raise F2BPInputError(f"{where}: unknown key(s) {', '.join(unknown)} (known: "
                                 f"{', '.join(sorted(ENSEMBLE_KEYS))})")
        self.text, self.source, self.default_name = text, source, default_name
        self.folder = Path.cwd() if folder is None else Path(folder)
        self.base = data
        self.seed = self._int(table, "seed", 0, 0, where)
        self.chunk = self._int(table, "chunk", 16, 1, where)
        self.trajectory_every = self._int(table, "trajectory_every", 0, 0, where)
        full = self._int(table, "samples", None, 1, where)
        if samples is not None:
            if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
                raise F2BPInputError(f"samples must be an integer >= 1, got {samples!r}")
        self.samples = full if samples is None else samples
        vary = table.get("vary")
        if not isinstance(vary, dict) or not vary:
            raise F2BPInputError(f"{where}: missing or empty [ensemble.vary] (the varied "
                                 "fields, e.g. \"impact.beta\" = { uniform = [2.2, 4.9] })")
        self.variables = tuple(_variable(p, s, f"{where} vary") for p, s in
                               _flatten(vary, "", where))
        self._check()

    @staticmethod
    def _int(table: dict, key: str, default: int | None, minimum: int, where: str) -> int:
        if key not in table:
            if default is None:
                raise F2BPInputError(f"{where}: missing {key} (an integer >= {minimum})")
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise F2BPInputError(f"{where}: {key} must be an integer >= {minimum}, got {v!r}")
        return v

    @classmethod
    def from_scenario(cls, spec: str | Path, samples: int | None = None) -> Ensemble:
        """The ensemble of a scenario file (path) or shipped name (``"dart-ensemble"``)."""
        text, source, folder = resolve_scenario_file(spec)
        return cls(text, source=source, folder=folder, samples=samples,
                   default_name=Path(str(spec)).stem)

    # ------------------------------------------------------------------ identity
    @property
    def fingerprint(self) -> str:
        """SHA-256 of the scenario text: a store is resumed only by the same text."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    @property
    def names(self) -> tuple[str, ...]:
        """The dotted paths of the varied fields, in the file's order."""
        return tuple(v.path for v in self.variables)

    @property
    def n_chunks(self) -> int:
        return -(-self.samples // self.chunk)

    def chunk_range(self, k: int) -> range:
        """The sample indices of chunk ``k``."""
        if not 0 <= k < self.n_chunks:
            raise F2BPInputError(f"chunk {k} out of range 0..{self.n_chunks - 1}")
        return range(k * self.chunk, min(self.samples, (k + 1) * self.chunk))

    # ------------------------------------------------------------------ samples
    def sample(self, i: int) -> dict[str, Any]:
        """``{path: value}`` of sample ``i`` (0-based; any ``i >= 0``, also past ``samples``)."""
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or i < 0:
            raise F2BPInputError(f"sample index must be an integer >= 0, got {i!r}")
        i = int(i)
        out: dict[str, Any] = {}
        rest = i
        for v in self.variables:
            if v.random:
                out[v.path] = v.draw(self.seed, i)
            else:
                levels = v.levels
                out[v.path] = levels[rest % len(levels)]
                rest //= len(levels)
        return out

    def _build(self, values: dict[str, Any], what: str) -> Scenario:
        data = copy.deepcopy(self.base)
        for path, value in values.items():
            apply_value(data, path, value, where=f"{self.source}: {what}")
        return build_scenario(data, source=f"{self.source} ({what})", text=self.text,
                              default_name=self.default_name, folder=self.folder)

    def scenario(self, i: int) -> Scenario:
        """Sample ``i``'s scenario (F2BPInputError when its values are not a valid scenario)."""
        values = self.sample(i)
        return self._build(values, f"sample {i}: " + ", ".join(f"{k} = {v!r}"
                                                              for k, v in values.items()))

    def _check(self) -> None:
        """Each path names a field: the scenario with typical values must be valid."""
        for v in self.variables:
            _ = v.dtype  # mixed value types are refused here
        typical = {v.path: v.typical() for v in self.variables}
        #: the scenario at typical values (means, midpoints, first values): units, order, grid
        self.reference = self._build(typical, "[ensemble.vary] at typical values")
