"""Specialisation of a function at generation time: chosen parameters fixed to 0 before the CSE.

The ``rhs_sym`` family (:data:`f2bp_sym.contract.FUNCTIONS`) is ``rhs`` for bodies symmetric
under the three reflections of their body frames: the entries
:func:`f2bp_sym.contract.reflection_zero_params` of p (every moment with an odd exponent, the
products of inertia among them) are replaced by 0 in the program and the outputs, and the
zeros are propagated through the straight-line program (a statement that becomes a constant
or a copy of another symbol is substituted into the statements after it), so the terms they
multiply disappear symbolically and the statements only they fed are dropped.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import sympy

__all__ = ["closure", "fix_parameters", "zero_symbols"]

Statement = tuple[sympy.Symbol, sympy.Expr]


def zero_symbols(params: Sequence[sympy.Symbol], param_index: Sequence[int],
                 zero_entries: Iterable[int]) -> dict[sympy.Symbol, sympy.Expr]:
    """``{symbol: 0}`` for the parameter symbols read from one of ``zero_entries`` of p."""
    zeros = set(zero_entries)
    return {s: sympy.Integer(0) for s, k in zip(params, param_index, strict=True) if k in zeros}


def fix_parameters(
    program: Sequence[Statement],
    outputs: Sequence[sympy.Expr],
    values: Mapping[sympy.Symbol, sympy.Expr],
) -> tuple[list[Statement], list[sympy.Expr]]:
    """The program statements the ``outputs`` need, and the outputs, with ``values``
    substituted (constants and copies propagated, dead statements dropped).

    Raises ``ValueError`` naming the statement if a substitution produces a non-finite
    constant (a division by a parameter fixed to 0)."""
    subs: dict[sympy.Symbol, sympy.Expr] = dict(values)
    kept: list[Statement] = []
    for sym, expr in program:
        new = expr.xreplace(subs) if expr.free_symbols & subs.keys() else expr
        if new.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
            raise ValueError(f"statement {sym.name}: fixing parameters gives {new}")
        if new.is_Number or new.is_Symbol:
            subs[sym] = new
        else:
            kept.append((sym, new))
    outs = []
    for k, e in enumerate(outputs):
        new = e.xreplace(subs) if e.free_symbols & subs.keys() else e
        if new.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
            raise ValueError(f"output {k}: fixing parameters gives {new}")
        outs.append(new)
    return closure(kept, outs), outs


def closure(program: Sequence[Statement], exprs: Sequence[sympy.Expr]) -> list[Statement]:
    """The statements of the straight-line ``program`` that ``exprs`` depend on (directly or
    through other statements), in program order."""
    defined = {sym: k for k, (sym, _) in enumerate(program)}
    keep: set[int] = set()
    stack = [x for e in exprs for x in e.free_symbols if x in defined]
    while stack:
        k = defined[stack.pop()]
        if k not in keep:
            keep.add(k)
            stack.extend(x for x in program[k][1].free_symbols if x in defined)
    return [program[k] for k in sorted(keep)]
