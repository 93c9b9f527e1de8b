"""Lowering of one generated function: one CSE over all its outputs, then straight-line code.

A :class:`Kernel` holds the common subexpressions (``x0, x1, ...``) and the reduced outputs of
one function, the state and parameter entries it reads and its operation counts. The C and
NumPy contexts for the templates are built from the same kernel, so both backends evaluate the
same expressions in the same order.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import sympy

from .naming import temporaries
from .printers import F2BPCPrinter, F2BPNumPyPrinter, power_plan

__all__ = [
    "Kernel",
    "build_kernel",
    "c_function_context",
    "numpy_function_context",
    "operation_counts",
    "format_operations",
]


@dataclass(frozen=True)
class Kernel:
    """One function after common-subexpression elimination."""

    name: str
    description: str
    shape: tuple[int, ...]
    temps: tuple[tuple[sympy.Symbol, sympy.Expr], ...]
    outputs: tuple[sympy.Expr, ...]
    #: state entries read (``z[0 .. nin-1]``)
    nin: int = 21
    #: (callee, its nin, symbols of its outputs): functions evaluated first on the same state,
    #: whose outputs the expressions read
    calls: tuple[tuple[str, int, tuple[sympy.Symbol, ...]], ...] = ()

    @property
    def nout(self) -> int:
        """Number of doubles per state."""
        n = 1
        for d in self.shape:
            n *= d
        return n


def build_kernel(
    name: str,
    description: str,
    shape: tuple[int, ...],
    exprs: Sequence[sympy.Expr],
    taken_names: Iterable[str],
    prelude: Sequence[tuple[sympy.Symbol, sympy.Expr]] = (),
    nin: int = 21,
    calls: Sequence[tuple[str, int, Sequence[sympy.Symbol]]] = (),
) -> Kernel:
    """CSE over all ``exprs`` at once (``order="canonical"``, temporaries ``x0, x1, ...``).

    ``prelude`` statements (a straight-line program the expressions read) are part of the
    CSE too; they keep their names and order, with temporaries defined just before first use.
    ``calls`` are (function, its nin, output symbols): the generated code evaluates each
    function on the same state first, and the expressions read its outputs through those
    symbols.
    """
    exprs = [sympy.sympify(e) for e in exprs]
    expected = 1
    for d in shape:
        expected *= d
    if len(exprs) != expected:
        raise ValueError(f"{name}: {len(exprs)} expressions for output shape {shape}")
    taken = set(taken_names) | {s.name for s, _ in prelude}
    program = [s for s, _ in prelude]
    replacements, reduced = sympy.cse(
        [e for _, e in prelude] + exprs, symbols=temporaries(taken), order="canonical"
    )
    merged = _merge_program(replacements, list(zip(program, reduced[: len(program)], strict=True)))
    temps, outputs = _hoist_power_bases(merged, reduced[len(program):], taken, set(program))
    return Kernel(
        name=name,
        description=description,
        shape=tuple(shape),
        temps=tuple(temps),
        outputs=tuple(outputs),
        nin=int(nin),
        calls=tuple((c, int(n), tuple(syms)) for c, n, syms in calls),
    )


def _merge_program(
    replacements: Sequence[tuple[sympy.Symbol, sympy.Expr]],
    program: Sequence[tuple[sympy.Symbol, sympy.Expr]],
) -> list[tuple[sympy.Symbol, sympy.Expr]]:
    """Interleave CSE temporaries with program statements so that each is defined before use.

    Program statements keep their order; each temporary is emitted just before the first
    statement (or output) that needs it, after the temporaries it needs itself (in CSE order).
    Temporaries only the outputs need come last.
    """
    if not program:
        return list(replacements)
    order = {sym: k for k, (sym, _) in enumerate(replacements)}
    defs = dict(replacements)
    done: set[sympy.Symbol] = set()
    out: list[tuple[sympy.Symbol, sympy.Expr]] = []

    def need(expr: sympy.Expr) -> None:
        todo = sorted((x for x in expr.free_symbols if x in order and x not in done),
                      key=order.__getitem__)
        for x in todo:
            if x in done:
                continue
            need(defs[x])
            done.add(x)
            out.append((x, defs[x]))

    for sym, expr in program:
        need(expr)
        out.append((sym, expr))
    for sym, expr in replacements:
        if sym not in done:
            done.add(sym)
            out.append((sym, expr))
    return out


def _repeats_base(exp: sympy.Basic) -> bool:
    """Whether the printers write the base of ``base**exp`` more than once (``b*b``)."""
    plan = power_plan(exp)
    return plan is not None and plan[1] + int(plan[2]) >= 2


def _hoist_power_bases(
    replacements: Sequence[tuple[sympy.Symbol, sympy.Expr]],
    reduced: Sequence[sympy.Expr],
    taken: set[str],
    keep: set[sympy.Symbol] | None = None,
) -> tuple[list[tuple[sympy.Symbol, sympy.Expr]], list[sympy.Expr]]:
    """Give each compound base of a power printed as a product its own temporary.

    ``(a + b)**2`` is printed ``x*x`` with ``x = a + b`` instead of ``(a + b)*(a + b)``, so the
    base is evaluated once. The temporaries are then renumbered in order of definition.
    """
    fresh = (sympy.Dummy(f"hoisted{k}") for k in itertools.count())
    temps: list[tuple[sympy.Symbol, sympy.Expr]] = []
    bases: dict[sympy.Expr, sympy.Symbol] = {}
    memo: dict[sympy.Basic, sympy.Basic] = {}

    def visit(expr: sympy.Basic) -> sympy.Basic:
        if expr.is_Atom or not expr.args:
            return expr
        if expr in memo:
            return memo[expr]
        args = tuple(visit(a) for a in expr.args)
        new = expr.func(*args) if args != expr.args else expr
        if isinstance(new, sympy.Pow) and not new.base.is_Atom and _repeats_base(new.exp):
            sym = bases.get(new.base)
            if sym is None:
                sym = next(fresh)
                bases[new.base] = sym
                temps.append((sym, new.base))
            new = sympy.Pow(sym, new.exp)
        memo[expr] = new
        return new

    for sym, expr in replacements:
        temps.append((sym, visit(expr)))
    outputs = [visit(e) for e in reduced]
    if not bases:
        return temps, outputs
    keep = keep or set()
    rename = dict(zip((s for s, _ in temps if s not in keep), temporaries(taken), strict=False))
    rename.update({s: s for s in keep})
    temps = [(rename[s], e.xreplace(rename)) for s, e in temps]
    outputs = [e.xreplace(rename) for e in outputs]
    return temps, outputs


# -- operation counts ----------------------------------------------------------------------


def operation_counts(exprs: Iterable[sympy.Basic]) -> Counter[str]:
    """``sympy.count_ops(visual=True)`` summed over ``exprs``: operation name -> count."""
    counts: Counter[str] = Counter()
    for expr in exprs:
        visual = sympy.count_ops(expr, visual=True)
        if visual == 0:
            continue
        for op, n in visual.as_coefficients_dict().items():
            counts[str(op).lower()] += int(n)
    return counts


def format_operations(counts: Mapping[str, int]) -> str:
    """``operations: 123 (45 mul, 30 add, ...)``, most frequent first."""
    total = sum(counts.values())
    if not total:
        return "operations: 0"
    items = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
    return f"operations: {total} (" + ", ".join(f"{n} {op}" for op, n in items) + ")"


# -- statement lists -----------------------------------------------------------------------


def _statements(kernel: Kernel) -> list[tuple[str, object, sympy.Expr]]:
    stmts: list[tuple[str, object, sympy.Expr]] = [("temp", s, e) for s, e in kernel.temps]
    stmts += [("out", i, e) for i, e in enumerate(kernel.outputs)]
    return stmts


def _inputs_used(
    symbols: set[sympy.Symbol], index: Mapping[sympy.Symbol, int], names: Mapping[sympy.Symbol, str]
) -> list[dict[str, object]]:
    used = sorted((index[s], names[s]) for s in symbols if s in index)
    return [{"index": i, "name": n} for i, n in used]


def c_function_context(
    kernel: Kernel,
    cname: str,
    state_index: Mapping[sympy.Symbol, int],
    param_index: Mapping[sympy.Symbol, int],
    names: Mapping[sympy.Symbol, str],
    max_statements: int,
    prefix: str = "",
) -> dict[str, object]:
    """Template context of one C function, split into parts of at most ``max_statements``.

    With more than one part, each part is a static function; temporaries needed by a later
    part are stored in a work array ``w`` (one slot per such temporary) and read back there.
    A function with calls evaluates ``<prefix>_<callee>(z, p, c_<callee>)`` into a stack array
    first and reads its outputs there (such a function is never split).
    """
    if max_statements < 1:
        raise ValueError("max_statements must be positive")
    calls, call_names = _call_context(kernel, "{buf}[{k}]")
    names = {**names, **call_names}
    stmts = _statements(kernel)
    if calls and len(stmts) > max_statements:
        raise ValueError(f"{kernel.name}: a function with calls is not split")
    temp_set = {s for s, _ in kernel.temps}
    chunks = [stmts[i : i + max_statements] for i in range(0, len(stmts), max_statements)]
    chunks = chunks or [[]]
    free = [[e.free_symbols for _, _, e in chunk] for chunk in chunks]

    # temporaries read by a part other than the one defining them live in w
    defined_in: dict[sympy.Symbol, int] = {}
    for c, chunk in enumerate(chunks):
        for kind, target, _ in chunk:
            if kind == "temp":
                defined_in[target] = c  # type: ignore[index]
    shared: set[sympy.Symbol] = set()
    for c, syms in enumerate(free):
        for fs in syms:
            shared.update(s for s in fs if s in temp_set and defined_in[s] != c)
    slots = {s: k for k, (s, _) in enumerate(t for t in kernel.temps if t[0] in shared)}

    parts = []
    total: Counter[str] = Counter()
    for c, chunk in enumerate(chunks):
        used: set[sympy.Symbol] = set().union(*free[c]) if free[c] else set()
        local_names = dict(names)
        local_names.update({s: f"w[{slots[s]}]" for s in used if s in slots})
        local_names.update({t: t.name for kind, t, _ in chunk if kind == "temp"})
        printer = F2BPCPrinter(symbol_names=local_names)
        statements: list[dict[str, object]] = []
        for kind, target, expr in chunk:
            code = printer.doprint(expr)
            if kind == "temp":
                statements.append({"kind": "temp", "target": target.name, "code": code})
                if target in slots:
                    statements.append(
                        {"kind": "store", "slot": slots[target], "source": target.name}
                    )
            else:
                statements.append({"kind": "out", "index": target, "code": code})
        counts = operation_counts(e for _, _, e in chunk)
        total += counts
        parts.append(
            {
                "name": f"{cname}_part{c}",
                "z": _inputs_used(used, state_index, names),
                "p": _inputs_used(used, param_index, names),
                "uses_w": any(s in slots for s in used)
                or any(st["kind"] == "store" for st in statements),
                "writes_out": any(kind == "out" for kind, _, _ in chunk),
                "statements": statements,
                "operations": format_operations(counts),
            }
        )
    for c in calls:
        c["cname"] = f"{prefix}_{c['name']}"
    return {
        "name": kernel.name,
        "cname": cname,
        "description": kernel.description,
        "nin": kernel.nin,
        "nout": kernel.nout,
        "shape": list(kernel.shape),
        "operations": format_operations(total),
        "parts": parts,
        "nwork": len(slots),
        "calls": calls,
    }


def _call_context(kernel: Kernel, pattern: str
                  ) -> tuple[list[dict[str, object]], dict[sympy.Symbol, str]]:
    """Template entries of the kernel's calls and the code names of the callees' outputs
    (``pattern`` with ``buf`` the buffer name and ``k`` the output index)."""
    calls: list[dict[str, object]] = []
    names: dict[sympy.Symbol, str] = {}
    for callee, nin, syms in kernel.calls:
        buf = f"c_{callee}"
        calls.append({"name": callee, "buffer": buf, "nin": nin, "nout": len(syms)})
        names.update({s: pattern.format(buf=buf, k=k) for k, s in enumerate(syms)})
    return calls, names


def numpy_function_context(
    kernel: Kernel,
    state_index: Mapping[sympy.Symbol, int],
    param_index: Mapping[sympy.Symbol, int],
    names: Mapping[sympy.Symbol, str],
) -> dict[str, object]:
    """Template context of one NumPy function (outputs that are exactly zero are skipped).

    A function with calls evaluates ``c_<callee> = <callee>(z[..., :nin], p)`` first (flat
    outputs) and reads the callee's outputs there.
    """
    calls, call_names = _call_context(kernel, "{buf}[..., {k}]")
    names = {**names, **call_names}
    printer = F2BPNumPyPrinter(symbol_names=names)
    used: set[sympy.Symbol] = set()
    for _, e in kernel.temps:
        used |= e.free_symbols
    for e in kernel.outputs:
        used |= e.free_symbols
    temps = [{"target": s.name, "code": printer.doprint(e)} for s, e in kernel.temps]
    outputs = []
    for flat, e in enumerate(kernel.outputs):
        if e == 0:
            continue
        index = []
        rest = flat
        for d in reversed(kernel.shape):
            index.append(rest % d)
            rest //= d
        outputs.append({"index": list(reversed(index)), "code": printer.doprint(e)})
    counts = operation_counts([e for _, e in kernel.temps] + list(kernel.outputs))
    return {
        "name": kernel.name,
        "description": kernel.description,
        "nin": kernel.nin,
        "nout": kernel.nout,
        "shape": list(kernel.shape),
        "calls": calls,
        "operations": format_operations(counts),
        "z": _inputs_used(used, state_index, names),
        "p": _inputs_used(used, param_index, names),
        "temps": temps,
        "outputs": outputs,
    }
