"""Names of the parameter sensitivities ``S = dz(t)/dq`` (``sensitivities=`` of
:class:`~f2bp_sym.Integrator` and :func:`~f2bp_sym.simulate`).

A name is a physical parameter of :func:`f2bp_sym.contract.sensitivity_parameters` (``"G"``,
``"m1"``, ``"m2"``, ``"I2[0,1]"`` (either triangle), ``"T2_300"``), or a block that stands for
all its entries: ``"I1"``/``"I2"`` (the six independent entries, upper triangle row by row),
``"T1"``/``"T2"`` (every inertia integral of degree 3..N of that body).  What a column means and
what is held fixed: :data:`f2bp_sym.contract.SENSITIVITY_LAYOUT` (the other physical parameters
fixed; an inertia entry moves I_ab and I_ba together, I^-1 following it).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

from ... import contract
from .errors import F2BPInputError

__all__ = ["resolve_sensitivities"]

_ENTRY = re.compile(r"^(I[12])\[\s*([0-2])\s*,\s*([0-2])\s*\]$")


def _expand(name: str, table: dict[str, int], order: int) -> list[str]:
    if name in table:
        return [name]
    m = _ENTRY.match(name)
    if m:
        a, b = sorted((int(m.group(2)), int(m.group(3))))
        return [f"{m.group(1)}[{a},{b}]"]
    if name in ("I1", "I2"):
        return [k for k in table if k.startswith(name + "[")]
    if name in ("T1", "T2"):
        found = [k for k in table if k.startswith(name + "_")]
        if not found:
            raise F2BPInputError(f"sensitivities: {name!r} has no inertia integrals at order "
                                 f"{order} (degree 3 and up need order >= 3)")
        return found
    if name in ("I1_inv", "I2_inv"):
        raise F2BPInputError(f"sensitivities: {name!r} is not a parameter (I^-1 follows I); "
                             f"take the sensitivity in {name[:2]!r} or one of its entries")
    if re.match(r"^T[12]_\d{3}$", name):
        raise F2BPInputError(f"sensitivities: no inertia integral {name!r} at order {order} "
                             f"(degrees 3..{order}, e.g. {next(iter(table), '')!r})")
    raise F2BPInputError(
        f"sensitivities: unknown parameter {name!r}; names: G, m1, m2, I1, I2, I1[a,b], "
        f"I2[a,b], T1, T2, T1_ijk/T2_ijk (degree 3..{order})")


def resolve_sensitivities(names: Any, order: int) -> tuple[tuple[str, ...], tuple[int, ...]]:
    """``(labels, indices)``: one label per column (``"I2[0,1]"``) and the entry of p its
    column reads, for the names of the module docstring; at most
    :data:`f2bp_sym.contract.SENSITIVITY_MAX` columns, no column twice."""
    if isinstance(names, str):
        names = (names,)
    if not isinstance(names, Sequence) or not names:
        raise F2BPInputError(f"sensitivities must be a non-empty sequence of parameter names, "
                             f"got {names!r}")
    table = contract.sensitivity_parameters(order)
    labels: list[str] = []
    for k, name in enumerate(names):
        if not isinstance(name, str):
            raise F2BPInputError(f"sensitivities[{k}] must be a parameter name, got {name!r}")
        for lab in _expand(name.strip(), table, order):
            if lab in labels:
                raise F2BPInputError(f"sensitivities: {lab!r} is selected twice "
                                     f"(sensitivities[{k}] = {name!r})")
            labels.append(lab)
    if len(labels) > contract.SENSITIVITY_MAX:
        raise F2BPInputError(f"sensitivities: {len(labels)} columns, at most "
                             f"{contract.SENSITIVITY_MAX} per run")
    return tuple(labels), tuple(table[lab] for lab in labels)
