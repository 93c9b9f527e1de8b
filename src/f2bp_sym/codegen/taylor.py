"""Taylor-mode program of a right-hand-side kernel (automatic differentiation in time).

For ``zdot = f(z)`` the normalised Taylor coefficients ``z^{[k]}`` of the solution through
``z`` (``z(t0 + h) = sum_k z^{[k]} h^k``) follow from ``z^{[0]} = z`` and
``z^{[k+1]} = f(z)^{[k]} / (k + 1)``, where ``f(z)^{[k]}`` is coefficient ``k`` of the series
obtained by propagating the series of ``z`` through every statement of the program of ``f``.
Each expression of the CSE'd program (:class:`f2bp_sym.codegen.kernels.Kernel`) is split
here into elementary operations whose coefficient ``k`` depends on coefficients ``0..k`` of
their operands only (R. E. Moore, *Interval Analysis*, Prentice-Hall 1966, ch. 11;
A. Jorba & M. Zou, "A software package for the numerical integration of ODEs by means of
high-order Taylor methods", *Experimental Mathematics* 14 (2005) 99-117, sec. 2.1):

* sum ``c = sum_i s_i a_i (+ const)``: ``c_k = sum_i s_i a_{i,k}`` (the constant at k = 0);
* product ``c = a b``: ``c_k = sum_{j=0}^{k} a_j b_{k-j}``;
* scaling by a state-independent value ``c = s a``: ``c_k = s a_k``;
* power ``c = a^alpha`` (rational alpha that is not a positive integer, incl. ``1/a``,
  ``sqrt`` and ``1/sqrt``): ``c_0 = a_0^alpha``,
  ``c_k = (1/(k a_0)) sum_{j=0}^{k-1} (alpha (k - j) - j) a_{k-j} c_j``; a positive integer
  power is a chain of products (its base may vanish).

Values that depend on the parameters only (*constants*: coefficients of order >= 1 vanish)
are computed once before the loop over the coefficient order; every other value (the 21
state entries first) owns a series of ``order + 1`` doubles in the work array. Anything else
SymPy may leave in an expression (functions, non-rational exponents) raises ``ValueError``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import sympy

from .kernels import Kernel
from .printers import F2BPCPrinter

__all__ = ["TaylorProgram", "taylor_c_context", "taylor_program"]


@dataclass
class TaylorProgram:
    """Elementary operations of one kernel in Taylor mode.

    ``constants``: (name, expression) evaluated once, in order (they read p and earlier
    constants); ``ops``: statements on series slots, each a dict with ``kind`` (``"add"``,
    ``"mul"``, ``"sqr"``, ``"scale"``, ``"pow"``) and slot indices; ``outputs[i]``: the slot of
    ``zdot_i`` or None with ``output_constants[i]`` its constant expression; slots
    ``0 .. nstate - 1`` are the state entries; ``nslots`` series in all.
    """

    nstate: int
    constants: list[tuple[sympy.Symbol, sympy.Expr]] = field(default_factory=list)
    ops: list[dict[str, object]] = field(default_factory=list)
    outputs: list[int | None] = field(default_factory=list)
    output_constants: list[sympy.Expr | None] = field(default_factory=list)
    nslots: int = 0


class _Builder:
    def __init__(self, kernel: Kernel, state: list[sympy.Symbol]):
        self.prog = TaylorProgram(nstate=len(state))
        self.slot: dict[sympy.Basic, int] = {s: i for i, s in enumerate(state)}
        self.prog.nslots = len(state)
        self.const_syms: set[sympy.Symbol] = set()
        self.memo: dict[sympy.Basic, int] = {}
        self.const_memo: dict[sympy.Expr, sympy.Symbol] = {}
        self.n_const = 0
        self.kernel = kernel

    # -- classification --------------------------------------------------------------------
    def is_const(self, expr: sympy.Basic) -> bool:
        return not any(s in self.slot for s in expr.free_symbols)

    def constant(self, expr: sympy.Expr) -> sympy.Expr:
        """``expr`` (state-independent) as a number, a constant symbol or a fresh constant."""
        if expr.is_Number or expr.is_Symbol:
            return expr
        sym = self.const_memo.get(expr)
        if sym is None:
            sym = sympy.Symbol(f"tc{self.n_const}", real=True)
            self.n_const += 1
            self.const_memo[expr] = sym
            self.const_syms.add(sym)
            self.prog.constants.append((sym, expr))
        return sym

    def new(self, op: dict[str, object]) -> int:
        j = self.prog.nslots
        self.prog.nslots += 1
        op["target"] = j
        self.prog.ops.append(op)
        return j

    # -- decomposition of a state-dependent expression -------------------------------------
    def series(self, expr: sympy.Expr) -> int:
        """Slot of the series of the state-dependent ``expr``."""
        if expr in self.slot:
            return self.slot[expr]
        if expr in self.memo:
            return self.memo[expr]
        if isinstance(expr, sympy.Add):
            const = [a for a in expr.args if self.is_const(a)]
            terms = []
            for a in expr.args:
                if self.is_const(a):
                    continue
                coeff, rest = a.as_coeff_Mul()
                if coeff in (1, -1):
                    terms.append((int(coeff), self.series(rest)))
                else:
                    terms.append((self.constant(coeff), self.series(rest)))
            c0 = self.constant(sympy.Add(*const)) if const else None
            j = self.new({"kind": "add", "terms": terms, "const": c0})
        elif isinstance(expr, sympy.Mul):
            const = [a for a in expr.args if self.is_const(a)]
            var = [a for a in expr.args if not self.is_const(a)]
            acc = self.series(var[0])
            for a in var[1:]:
                acc = self.new({"kind": "mul", "a": acc, "b": self.series(a)})
            if const:
                c = sympy.Mul(*const)
                if c == -1:
                    acc = self.new({"kind": "add", "terms": [(-1, acc)], "const": None})
                elif c != 1:
                    acc = self.new({"kind": "scale", "s": self.constant(c), "a": acc})
            j = acc
        elif isinstance(expr, sympy.Pow):
            alpha = expr.exp
            if not isinstance(alpha, sympy.Rational):
                raise ValueError(f"{self.kernel.name}: power with a non-rational or "
                                 f"state-dependent exponent in Taylor mode: {expr}")
            base = self.series(expr.base)
            if alpha.is_integer and alpha > 0:
                j = self.int_power(base, int(alpha))
            else:
                j = self.new({"kind": "pow", "a": base, "alpha": alpha})
        else:
            raise ValueError(f"{self.kernel.name}: no Taylor-mode recurrence for "
                             f"{type(expr).__name__} in {expr}")
        self.memo[expr] = j
        return j

    def int_power(self, base: int, n: int) -> int:
        """``a^n`` for a positive integer ``n`` by squaring (products only)."""
        if n == 1:
            return base
        half = self.int_power(base, n // 2)
        sq = self.new({"kind": "sqr", "a": half})
        return self.new({"kind": "mul", "a": sq, "b": base}) if n % 2 else sq


def taylor_program(kernel: Kernel, state: list[sympy.Symbol]) -> TaylorProgram:
    """The Taylor-mode program of ``kernel`` (outputs: the derivatives of ``state``).

    ``kernel.outputs[i]`` is ``d state[i] / dt``; kernel temporaries that depend on the
    parameters only become constants, the others series slots.
    """
    if kernel.calls:
        raise ValueError(f"{kernel.name}: a kernel with calls has no Taylor-mode program")
    if len(kernel.outputs) != len(state):
        raise ValueError(f"{kernel.name}: {len(kernel.outputs)} outputs for a state of "
                         f"{len(state)} entries")
    b = _Builder(kernel, list(state))
    for sym, expr in kernel.temps:
        if b.is_const(expr):
            b.const_syms.add(sym)
            b.prog.constants.append((sym, expr))
        else:
            b.slot[sym] = b.series(expr)
    for expr in kernel.outputs:
        if b.is_const(expr):
            b.prog.outputs.append(None)
            b.prog.output_constants.append(expr)
        else:
            b.prog.outputs.append(b.series(expr))
            b.prog.output_constants.append(None)
    return b.prog


def _term(s: object, code: str) -> str:
    if s == 1:
        return f"+ {code}"
    if s == -1:
        return f"- {code}"
    return f"+ {s} * {code}"


def taylor_c_context(
    kernel: Kernel,
    cname: str,
    state: list[sympy.Symbol],
    param_index: Mapping[sympy.Symbol, int],
    names: Mapping[sympy.Symbol, str],
    prefix: str,
) -> dict[str, object]:
    """Template context of ``cname(order, z, p, work, coef)`` for ``kernel``.

    ``constants``: C statements before the loop; ``statements``: the loop body computing
    coefficient ``k`` of every slot (series j is ``work + j*n1``, ``n1 = order + 1``);
    ``outputs``: per state entry, the code of ``zdot_i^{[k]}``; the statements call the
    template's helpers ``<prefix>_tm_mul``, ``_tm_sqr`` and ``_tm_pow``; ``nwork``: series
    slots (the work array holds ``nwork * (order + 1)`` doubles).
    """
    prog = taylor_program(kernel, state)
    clash = sorted({s.name for s, _ in prog.constants} & set(names.values()))
    if clash:
        raise ValueError(f"{kernel.name}: Taylor constants clash with code names {clash}")
    printer = F2BPCPrinter(symbol_names={**names, **{s: s.name for s, _ in prog.constants}})

    def c(expr: object) -> str:
        return expr if isinstance(expr, str) else printer.doprint(expr)

    def el(j: int, k: str = "k") -> str:
        return f"work[{j} * n1 + {k}]"

    def ptr(j: int) -> str:
        return f"work + {j} * n1"

    used_p = set()
    for _, e in prog.constants:
        used_p |= {s for s in e.free_symbols if s in param_index}
    for e in prog.output_constants:
        if e is not None:
            used_p |= {s for s in e.free_symbols if s in param_index}
    for op in prog.ops:  # parameters read directly as scale factors or constant terms
        refs = [op.get("s"), op.get("const")] + [s for s, _ in op.get("terms", [])]  # type: ignore
        used_p |= {r for r in refs if isinstance(r, sympy.Symbol) and r in param_index}
    constants = [{"name": s.name, "code": c(e)} for s, e in prog.constants]
    statements = []
    for op in prog.ops:
        t = op["target"]
        kind = op["kind"]
        if kind == "add":
            terms = " ".join(_term(s if isinstance(s, int) else c(s), el(a))
                             for s, a in op["terms"])  # type: ignore[attr-defined]
            terms = terms[2:] if terms.startswith("+ ") else "-" + terms[2:]
            if op["const"] is not None:
                terms += f" + (k == 0 ? {c(op['const'])} : 0.0)"
            code = f"{el(t)} = {terms};"
        elif kind == "scale":
            code = f"{el(t)} = {c(op['s'])} * {el(op['a'])};"  # type: ignore[arg-type]
        elif kind == "mul":
            code = f"{el(t)} = {prefix}_tm_mul(k, {ptr(op['a'])}, {ptr(op['b'])});"  # type: ignore
        elif kind == "sqr":
            code = f"{el(t)} = {prefix}_tm_sqr(k, {ptr(op['a'])});"  # type: ignore[arg-type]
        else:  # pow
            alpha = op["alpha"]
            a0 = sympy.Symbol("TM_A0")
            head = F2BPCPrinter(symbol_names={a0: el(op["a"], "0")}).doprint(  # type: ignore
                sympy.Pow(a0, alpha, evaluate=False))
            code = (f"{el(t)} = k == 0 ? {head} : {prefix}_tm_pow(k, ({c(alpha)}), {ptr(op['a'])}, "
                    f"{ptr(t)});")  # type: ignore[arg-type]
        statements.append(code)
    outputs = []
    for i, (slot, const) in enumerate(zip(prog.outputs, prog.output_constants, strict=True)):
        code = el(slot) if slot is not None else f"(k == 0 ? {c(const)} : 0.0)"
        outputs.append({"index": i, "code": code})
    return {
        "name": kernel.name,
        "cname": cname,
        "nstate": len(state),
        "nwork": prog.nslots,
        "nconst": len(prog.constants),
        "nops": len(prog.ops),
        "p": sorted(({"index": param_index[s], "name": names[s]} for s in used_p),
                    key=lambda v: v["index"]),
        "constants": constants,
        "statements": statements,
        "outputs": outputs,
    }
