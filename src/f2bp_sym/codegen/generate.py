"""Rendering of the derivation output into ``generated/``.

Typical use (``derive/derive_all.py``)::

    from f2bp_sym.codegen.generate import (load_spec, render_contract, render_order,
                                           render_package_files)
    render_contract(out)                         # f2bp_contract.h (order-independent)
    spec = load_spec(out / "expressions_o2.json")
    render_order(spec, out)                      # f2bp_o2.c, f2bp_o2.h, f2bp_o2_numpy.py
    render_package_files(out, [2], tool_versions())   # __init__.py, manifest.json

Everything written is a pure function of the expressions: no dates, versions or paths in the
file bodies (tool versions go to ``manifest.json`` only), so a rerun gives identical bytes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import sympy

from .. import contract
from .environment import render_template
from .kernels import Kernel, build_kernel, c_function_context, numpy_function_context
from .naming import code_names
from .specialise import closure, fix_parameters, zero_symbols
from .taylor import taylor_c_context

__all__ = [
    "CONTRACT_FUNCTIONS",
    "CONTRACT_HEADER",
    "DEFAULT_MAX_STATEMENTS",
    "NSTATE",
    "RHS_AUTO",
    "RHS_FAMILY",
    "RHS_SYM",
    "Spec",
    "call_symbol",
    "function_nin",
    "function_p_extra",
    "jacobian_expressions",
    "jacobian_sparsity",
    "load_spec",
    "make_spec",
    "order_file_names",
    "contract_context",
    "render_contract",
    "render_order",
    "render_package_files",
    "tool_versions",
    "taylor_contexts",
    "sensitivity_context",
    "variational_context",
    "SENSITIVITY",
    "VARIATIONAL",
]

NSTATE = contract.NSTATE

#: the functions of the interface contract (:data:`f2bp_sym.contract.FUNCTIONS`), in the order
#: they are generated: name -> (output shape per state, description)
CONTRACT_FUNCTIONS: dict[str, tuple[tuple[int, ...], str]] = {
    name: (f.shape, f.description) for name, f in contract.FUNCTIONS.items()
}
#: the order-independent header written by :func:`render_contract`
CONTRACT_HEADER = "f2bp_contract.h"
#: the kernel specialised for reflection-symmetric bodies, built here from ``rhs`` (its
#: parameters :func:`f2bp_sym.contract.reflection_zero_params` fixed to 0 before the CSE)
RHS_SYM = "rhs_sym"
#: the right-hand sides rendered by the same template code (batch and vectorised variants)
RHS_FAMILY = ("rhs", RHS_SYM)
#: C only (not in the contract): ``rhs_sym`` when p has exact zeros at every entry it takes
#: as 0, else ``rhs`` (the rule of the runtime's ``backends.select_system``); the generated
#: functions that evaluate the rhs first (``rhs_attitude``, ``rhs_variational``, ...) call it,
#: so they run the kernel the runtime runs for the plain ``rhs`` at the same p
RHS_AUTO = "rhs_auto"
_DERIVED = ("jacobian", RHS_SYM)  # computed here from rhs when the spec does not give it
#: contract functions a spec may leave out (they read the attitude-augmented state, or
#: entries of p after the order's parameters: ``rhs_tidal``)
_OPTIONAL = tuple(f.name for f in contract.FUNCTIONS.values()
                  if f.nin != contract.NSTATE or f.p_extra)
#: most entries of p any function reads after ``nparams`` (``Function.p_extra``)
_P_EXTRA_MAX = max(f.p_extra for f in contract.FUNCTIONS.values())
#: contract functions the templates build from generated ones, never given by a spec:
#: ``rhs_variational`` = [rhs, jacobian times Phi] (the product loop is the template's)
VARIATIONAL = "rhs_variational"
#: contract functions the templates build from the spec's dense parameter Jacobian
#: (:data:`f2bp_sym.contract.DENSE_PARAM_JACOBIAN`): the selected columns, and
#: ``rhs_sensitivity`` = [rhs_variational, J S + dzdot/dp[:, sel]]
SENSITIVITY = ("param_jacobian", "rhs_sensitivity")
#: contract functions a spec may leave out (the analysis' gradients and Hessians)
_OPTIONAL_Z = ("energy_gradient", "energy_hessian", "casimir_gradient", "casimir_hessian")

#: statements per C function before it is split into static parts
DEFAULT_MAX_STATEMENTS = 4000


@dataclass(frozen=True)
class Spec:
    """The derivation's output for one order: expressions over state and parameter symbols.

    ``params[k]`` is read from ``p[param_index[k]]``; ``nparams`` is the length of ``p``
    (several entries of ``p`` may hold the same value, e.g. both halves of a symmetric
    matrix, and be read through one symbol). ``spec.functions[name]`` (or
    ``spec["functions"][name]``) is a tuple of expressions.
    """

    order: int
    state: tuple[sympy.Symbol, ...]
    params: tuple[sympy.Symbol, ...]
    functions: dict[str, tuple[sympy.Expr, ...]]
    param_index: tuple[int, ...]
    nparams: int
    #: ordered assignments (symbol, expression) the functions may read (straight-line program)
    program: tuple[tuple[sympy.Symbol, sympy.Expr], ...] = ()
    #: function -> the functions whose outputs it reads (as :func:`call_symbol` symbols)
    calls: Mapping[str, tuple[str, ...]] = dataclasses.field(default_factory=dict)
    #: function -> its own input symbols (``nin`` of them), for a function whose input is not
    #: the first ``nin`` entries of ``state`` (``rhs_solar``: y = [z, R1, rb, vb, GMsun])
    inputs: Mapping[str, tuple[sympy.Symbol, ...]] = dataclasses.field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        if key not in ("order", "state", "params", "functions", "param_index", "nparams",
                       "program", "calls", "inputs"):
            raise KeyError(key)
        return getattr(self, key)

    def nin(self, name: str) -> int:
        """Number of state entries function ``name`` reads (contract: ``Function.nin``)."""
        return function_nin(name)

    def nout(self, name: str) -> int:
        """Number of outputs of function ``name`` per state."""
        if name in CONTRACT_FUNCTIONS:
            return _size(CONTRACT_FUNCTIONS[name][0])
        return len(self.functions[name])

    def inline(self, name: str) -> list[sympy.Expr]:
        """The outputs of function ``name`` with every program symbol substituted.

        Subexpressions stay shared in memory (one substitution per program statement), so
        the result is cheap to build; its printed form can be large.
        """
        values: dict[sympy.Symbol, sympy.Expr] = {}
        for sym, expr in self.program:
            values[sym] = expr.xreplace(values)
        exprs = jacobian_expressions(self) if name == "jacobian" and name not in self.functions \
            else list(self.functions[name])
        for callee in self.calls.get(name, ()):
            values.update({call_symbol(callee, k): e for k, e in enumerate(self.inline(callee))})
        return [e.xreplace(values) for e in exprs]


ParamEntry = sympy.Symbol | str | tuple[sympy.Symbol | str, int] | list


def function_nin(name: str) -> int:
    """State entries read by function ``name``: the contract's ``nin``, else ``NSTATE``."""
    f = contract.FUNCTIONS.get(name)
    return f.nin if f is not None else contract.NSTATE


def function_p_extra(name: str) -> int:
    """Entries of p function ``name`` reads after the order's ``nparams``: the contract's
    ``Function.p_extra`` (``rhs_tidal``: the tide block), else 0."""
    f = contract.FUNCTIONS.get(name)
    return f.p_extra if f is not None else 0


def call_symbol(function: str, k: int) -> sympy.Symbol:
    """Output ``k`` (flat) of ``function`` read by a function that calls it: the real symbol
    ``<function>__<k>`` (the name :mod:`f2bp_sym.derivation.attitude` writes)."""
    return sympy.Symbol(f"{function}__{k}", real=True)


def _as_symbol(s: sympy.Symbol | str, known: Mapping[str, sympy.Symbol]) -> sympy.Symbol:
    if isinstance(s, str):
        return known.get(s, sympy.Symbol(s, real=True))
    if not isinstance(s, sympy.Symbol):
        raise TypeError(f"expected a Symbol or a name, got {s!r}")
    return s


def _symbols_by_name(exprs: Iterable[sympy.Expr]) -> dict[str, sympy.Symbol]:
    """The symbol each name stands for in ``exprs`` (one variant per name, else real=True)."""
    variants: dict[str, set[sympy.Symbol]] = {}
    for e in exprs:
        for sym in e.free_symbols:
            variants.setdefault(sym.name, set()).add(sym)
    return {
        name: next(iter(v)) if len(v) == 1 else sympy.Symbol(name, real=True)
        for name, v in variants.items()
    }


def make_spec(
    order: int,
    state: Sequence[sympy.Symbol | str],
    params: Sequence[ParamEntry],
    functions: Mapping[str, Sequence[sympy.Expr]],
    *,
    nparams: int | None = None,
    program: Sequence[tuple[sympy.Symbol | str, sympy.Expr]] = (),
    calls: Mapping[str, Sequence[str]] | None = None,
    inputs: Mapping[str, Sequence[sympy.Symbol | str]] | None = None,
) -> Spec:
    """Build and check a :class:`Spec` from expressions in memory.

    ``params`` lists symbols (or names) for ``p[0], p[1], ...``, or ``(symbol or name,
    index)`` pairs, in which case ``nparams`` gives the length of ``p`` (default: largest
    index + 1). Free symbols of the expressions are matched to state and parameters by name;
    a name that is neither is an error. A name given as a string takes the symbol of that name
    found in the expressions (``Symbol(name, real=True)`` if absent or ambiguous).

    ``state`` has :data:`f2bp_sym.contract.NSTATE` names, or ``NSTATE_ATTITUDE`` (z, then R1),
    or ``NIN_IMPACT`` (z, R1, then the impulse ``dp`` and its point ``r_imp``);
    each function may read only the first ``nin`` of them (the contract's ``Function.nin``;
    ``NSTATE`` for further functions).

    The contract's functions (``rhs`` 21, ``energy`` 1, ``casimir`` 1, ``potential`` 19,
    ``velocities`` 9) are required; ``jacobian`` (441) is optional (else differentiated from
    ``rhs``), and so is ``rhs_attitude`` (30; needs the 30-entry state); further functions
    (lower-case identifiers) are generated after them.

    ``calls[name]`` lists functions (given earlier, without calls of their own) whose outputs
    function ``name`` reads as the symbols :func:`call_symbol` (``rhs__3``); the generated
    code evaluates each callee once, so those values are the callee's, bit for bit.

    ``program`` is an ordered list of ``(symbol or name, expression)`` assignments; each
    expression reads state, parameters and earlier program names, and the functions may read
    any program name (each generated function evaluates the statements it needs, in order).

    ``inputs[name]`` lists the input symbols (or names) of function ``name`` when they are not
    the first ``nin`` entries of ``state`` (exactly ``nin`` of them; symbols of ``state`` keep
    their meaning, the others are new and distinct from the parameters).
    """
    if isinstance(order, bool) or not isinstance(order, int) or order < 2:
        raise ValueError(f"order must be an integer >= 2, got {order!r}")
    names = _function_order(functions)
    raw = {name: tuple(sympy.sympify(e) for e in functions[name]) for name in names}
    raw_program = [(str(getattr(n, "name", n)), sympy.sympify(e)) for n, e in program]
    known = _symbols_by_name(
        [e for exprs in raw.values() for e in exprs] + [e for _, e in raw_program]
    )
    call_table = _check_calls(names, dict(calls or {}))

    state_syms = tuple(_as_symbol(s, known) for s in state)
    lengths = sorted({contract.NSTATE} | {f.nin for f in contract.FUNCTIONS.values()})
    if len(state_syms) not in lengths:
        raise ValueError(f"state has {len(state_syms)} names, expected one of {lengths} "
                         f"(z; y = [z, R1]; x = [z, R1, dp, r_imp])")
    pairs = [(e[0], e[1]) if isinstance(e, (tuple, list)) else (e, k) for k, e in enumerate(params)]
    param_syms = tuple(_as_symbol(s, known) for s, _ in pairs)
    param_index = tuple(int(k) for _, k in pairs)
    if nparams is None:
        nparams = max(param_index, default=-1) + 1
    if any(k < 0 or k >= nparams + _P_EXTRA_MAX for k in param_index):
        raise ValueError(f"parameter indices {param_index} outside 0..{nparams - 1} (and the "
                         f"{_P_EXTRA_MAX} entries after it that functions with p_extra read)")
    if len(set(param_index)) != len(param_index):
        raise ValueError("two parameters read the same entry of p")
    all_names = [s.name for s in state_syms + param_syms]
    if len(set(all_names)) != len(all_names):
        raise ValueError("state and parameter names must be distinct")
    canonical = {s.name: s for s in state_syms + param_syms}
    own_inputs = _check_inputs(names, dict(inputs or {}), known, canonical,
                               {s.name for s in param_syms})
    prog: list[tuple[sympy.Symbol, sympy.Expr]] = []
    for pname, expr in raw_program:
        if not (pname.isidentifier() and pname.isascii()) or pname in canonical:
            raise ValueError(f"program name {pname!r} is not a fresh identifier")
        expr = _rebind(expr, canonical, f"program {pname}")
        sym = known.get(pname) or sympy.Symbol(pname, real=True)
        canonical[pname] = sym
        prog.append((sym, expr))

    checked: dict[str, tuple[sympy.Expr, ...]] = {}
    if VARIATIONAL in raw:
        raise ValueError(f"function {VARIATIONAL!r} is built from rhs and jacobian by the "
                         f"templates; a spec does not give it")
    for name in SENSITIVITY:
        if name in raw:
            raise ValueError(f"function {name!r} is built from {contract.DENSE_PARAM_JACOBIAN} "
                             f"by the templates; a spec does not give it")
    for name, exprs in raw.items():
        if name in CONTRACT_FUNCTIONS:
            shape = CONTRACT_FUNCTIONS[name][0]
            if len(exprs) != _size(shape):
                raise ValueError(
                    f"function {name!r} has {len(exprs)} outputs, expected {_size(shape)}"
                )
        elif not exprs:
            raise ValueError(f"function {name!r} has no outputs")
        nin = function_nin(name)
        visible = dict(canonical)
        if name in own_inputs:
            for sym in state_syms:
                del visible[sym.name]
            visible.update({sym.name: sym for sym in own_inputs[name]})
        elif nin > len(state_syms):
            raise ValueError(f"function {name!r} reads {nin} state entries, the state has "
                             f"{len(state_syms)}")
        else:
            for sym in state_syms[nin:]:
                del visible[sym.name]
        p_len = int(nparams) + function_p_extra(name)
        for sym, k in zip(param_syms, param_index, strict=True):
            if k >= p_len:  # an entry after nparams: only functions with p_extra read it
                del visible[sym.name]
        for callee in call_table.get(name, ()):
            n_callee = _size(CONTRACT_FUNCTIONS[callee][0]) if callee in CONTRACT_FUNCTIONS \
                else len(raw[callee])
            visible.update({c.name: c for c in (call_symbol(callee, k) for k in range(n_callee))})
        checked[name] = tuple(_rebind(e, visible, name) for e in exprs)
    missing = [f for f in CONTRACT_FUNCTIONS
               if f not in _DERIVED and f not in _OPTIONAL and f not in _OPTIONAL_Z
               and f not in checked]
    if missing:
        raise ValueError(f"spec lacks functions {missing}")
    if prog and "jacobian" not in checked:
        raise ValueError("a spec with a program must give its jacobian")
    return Spec(
        order=order,
        state=state_syms,
        params=param_syms,
        functions=checked,
        param_index=param_index,
        nparams=int(nparams),
        program=tuple(prog),
        calls=call_table,
        inputs=own_inputs,
    )


def _check_inputs(names: Sequence[str], inputs: Mapping[str, Sequence[sympy.Symbol | str]],
                  known: Mapping[str, sympy.Symbol], canonical: Mapping[str, sympy.Symbol],
                  param_names: set[str]) -> dict[str, tuple[sympy.Symbol, ...]]:
    """``inputs`` as symbols: each a function of the spec with ``nin`` distinct inputs, the
    state's symbols as in ``state``, the others not parameters."""
    out: dict[str, tuple[sympy.Symbol, ...]] = {}
    for name, items in inputs.items():
        if name not in names:
            raise ValueError(f"inputs: {name!r} is not a function of the spec")
        syms = tuple(canonical.get(str(getattr(x, "name", x))) or _as_symbol(x, known)
                     for x in items)
        if len(syms) != function_nin(name) or len({x.name for x in syms}) != len(syms):
            raise ValueError(f"inputs: {name!r} needs {function_nin(name)} distinct inputs, "
                             f"got {len(syms)}")
        clash = sorted(x.name for x in syms if x.name in param_names)
        if clash:
            raise ValueError(f"inputs: {name!r} reads parameters {clash} as inputs")
        out[name] = syms
    return out


def _check_calls(names: Sequence[str], calls: Mapping[str, Sequence[str]]
                 ) -> dict[str, tuple[str, ...]]:
    """``calls`` with each caller and callee a function of the spec, callees generated before
    their caller and calling nothing themselves."""
    out: dict[str, tuple[str, ...]] = {}
    position = {n: k for k, n in enumerate(names)}
    for caller, callees in calls.items():
        if caller not in position:
            raise ValueError(f"calls: {caller!r} is not a function of the spec")
        for c in callees:
            if c not in position or position[c] >= position[caller] or c in calls:
                raise ValueError(f"calls: {caller!r} may call only functions generated before "
                                 f"it that call nothing, not {c!r}")
        if callees:
            out[caller] = tuple(callees)
    return out


def _size(shape: tuple[int, ...]) -> int:
    n = 1
    for d in shape:
        n *= d
    return n


def _function_order(functions: Mapping[str, Any]) -> list[str]:
    for name in functions:
        if (
            not name.isidentifier()
            or not name.isascii()
            or not name.islower()
            or name.startswith("_")
            or name in ("np", "numpy")
        ):
            raise ValueError(f"function names are lower-case identifiers: {name!r}")
    known = [f for f in CONTRACT_FUNCTIONS if f in functions]
    return known + sorted(f for f in functions if f not in CONTRACT_FUNCTIONS)


def _rebind(expr: sympy.Expr, canonical: Mapping[str, sympy.Symbol], where: str) -> sympy.Expr:
    if not isinstance(expr, sympy.Expr):
        raise TypeError(f"{where}: not a scalar expression: {expr!r}")
    free = expr.free_symbols
    unknown = sorted(s.name for s in free if s.name not in canonical)
    if unknown:
        raise ValueError(f"{where}: symbols {unknown} are neither state nor parameters")
    swap = {s: canonical[s.name] for s in free if s != canonical[s.name]}
    return expr.xreplace(swap) if swap else expr


_SREPR_NAMESPACE: dict[str, Any] = {}
exec("from sympy import *", _SREPR_NAMESPACE)  # the names srepr output refers to


def _parse_srepr(text: str, where: str) -> sympy.Expr:
    if not isinstance(text, str):
        raise TypeError(f"{where}: expected an srepr string, got {type(text).__name__}")
    try:
        return sympy.parse_expr(text, global_dict=dict(_SREPR_NAMESPACE), transformations=())
    except Exception as exc:  # report which entry failed
        raise ValueError(f"{where}: cannot parse {text[:80]!r}: {exc}") from exc


def load_spec(path: Path | str) -> Spec:
    """Read ``expressions_oN.json`` (see docs/architecture.md) into a :class:`Spec`.

    ``params`` is a list of names (``p[k]`` is the k-th) or of ``[name, index]`` pairs with
    ``nparams`` the length of ``p``. Symbols come back exactly as written by ``srepr``
    (including their assumptions).
    """
    path = Path(path)
    with path.open(encoding="utf-8") as fh:
        data = json.load(fh)
    for key in ("order", "state", "params", "functions"):
        if key not in data:
            raise ValueError(f"{path}: missing key {key!r}")
    functions = {
        name: [_parse_srepr(s, f"{path.name}:{name}[{i}]") for i, s in enumerate(items)]
        for name, items in data["functions"].items()
    }
    program = [
        (item[0], _parse_srepr(item[1], f"{path.name}:program[{i}]"))
        for i, item in enumerate(data.get("program", []))
    ]
    return make_spec(
        data["order"], data["state"], data["params"], functions, nparams=data.get("nparams"),
        program=program, calls=data.get("calls"), inputs=data.get("inputs"),
    )


def jacobian_expressions(spec: Spec) -> list[sympy.Expr]:
    """``d rhs_i / d z_j`` for i, j in 0..20, row-major (441 expressions)."""
    if spec.program:
        raise ValueError("the jacobian of a spec with a program must come with the spec")
    return [sympy.diff(f, zj) for f in spec.functions["rhs"] for zj in spec.state[:NSTATE]]


def program_closure(spec: Spec, exprs: Sequence[sympy.Expr]) -> list[tuple[sympy.Symbol,
                                                                         sympy.Expr]]:
    """The statements of ``spec.program`` that ``exprs`` depend on, in program order."""
    return closure(spec.program, exprs)


def _extra_inputs(spec: Spec) -> list[sympy.Symbol]:
    """Input symbols of functions with their own inputs that are not in ``spec.state``."""
    seen = set(spec.state)
    out = []
    for syms in spec.inputs.values():
        for x in syms:
            if x not in seen:
                seen.add(x)
                out.append(x)
    return out


def _kernels(spec: Spec, names: Mapping[sympy.Symbol, str]) -> list[Kernel]:
    taken = set(names.values()) | {s.name for s in spec.state + spec.params}
    taken |= {s.name for s, _ in spec.program}
    kernels = []
    for fname in _generated_functions(spec):
        if fname == RHS_SYM and fname not in spec.functions:
            zeros = zero_symbols(spec.params, spec.param_index,
                                 contract.reflection_zero_params(spec.order))
            prelude, exprs = fix_parameters(program_closure(spec, list(spec.functions["rhs"])),
                                            list(spec.functions["rhs"]), zeros)
        elif fname == "jacobian" and fname not in spec.functions:
            exprs = jacobian_expressions(spec)
            prelude = program_closure(spec, exprs)
        else:
            exprs = list(spec.functions[fname])
            prelude = program_closure(spec, exprs)
        shape, description = CONTRACT_FUNCTIONS.get(fname, ((len(exprs),), fname))
        calls = tuple(
            (callee, spec.nin(callee),
             tuple(call_symbol(callee, k) for k in range(spec.nout(callee))))
            for callee in spec.calls.get(fname, ())
        )
        kernels.append(build_kernel(fname, description, shape, exprs, taken, prelude=prelude,
                                    nin=spec.nin(fname), calls=calls))
    return kernels


def _generated_functions(spec: Spec) -> list[str]:
    names = [f for f in CONTRACT_FUNCTIONS
             if f in spec.functions or (f in _DERIVED and "rhs" in spec.functions)]
    return names + [f for f in spec.functions if f not in CONTRACT_FUNCTIONS]


def order_file_names(order: int) -> dict[str, str]:
    """File names written by :func:`render_order` for ``order`` (key: template name)."""
    return {
        "f2bp.c.jinja": f"f2bp_o{order}.c",
        "f2bp.h.jinja": f"f2bp_o{order}.h",
        "f2bp_numpy.py.jinja": f"f2bp_o{order}_numpy.py",
    }


def _write(path: Path, text: str) -> Path:
    data = text.encode("utf-8")
    if not path.is_file() or path.read_bytes() != data:  # keep mtimes of unchanged files
        path.write_bytes(data)
    return path


def render_order(
    spec: Spec,
    out_dir: Path | str,
    *,
    templates_dir: Path | str | None = None,
    max_statements: int = DEFAULT_MAX_STATEMENTS,
) -> list[Path]:
    """Write ``f2bp_oN.c``, ``f2bp_oN.h`` and ``f2bp_oN_numpy.py`` for ``spec.order``.

    Every function gets one CSE over all its outputs; the jacobian is differentiated here from
    ``rhs``. C functions with more than ``max_statements`` statements are split into static
    parts sharing a stack work array. Returns the paths written, in that order.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = code_names(tuple(spec.state) + tuple(_extra_inputs(spec)), spec.params,
                       spec.param_index)
    kernels = _kernels(spec, names)
    order = spec.order
    prefix = f"f2bp_o{order}"
    files = order_file_names(order)
    common: dict[str, Any] = {
        "order": order,
        "prefix": prefix,
        "macro": prefix.upper(),
        "nstate": contract.NSTATE,
        "nstate_attitude": contract.NSTATE_ATTITUDE,
        "contract_header": CONTRACT_HEADER,
        "nparams": spec.nparams,
        "state_names": [s.name for s in spec.state],
        "param_names": [
            f"{s.name}={k}" for k, s in sorted(zip(spec.param_index, spec.params, strict=True))
            if k < spec.nparams  # entries after p (the tide block) are listed per function
        ],
        "header": files["f2bp.h.jinja"],
    }
    state_index = {s: k for k, s in enumerate(spec.state)}
    inputs_index = {f: {s: k for k, s in enumerate(syms)} for f, syms in spec.inputs.items()}
    param_index = dict(zip(spec.params, spec.param_index, strict=True))
    c_functions = [
        c_function_context(k, f"{prefix}_{k.name}", inputs_index.get(k.name, state_index),
                           param_index, names, max_statements, prefix=prefix)
        for k in kernels
    ]
    np_functions = [numpy_function_context(k, inputs_index.get(k.name, state_index), param_index,
                                           names) for k in kernels]
    # the C functions that evaluate the rhs first call rhs_auto (the kernel for p), NumPy rhs
    c_rhs = RHS_AUTO if any(k.name == RHS_SYM for k in kernels) else "rhs"
    for ctx in c_functions:
        if ctx["name"] == RHS_SYM:
            ctx["sym_zero"] = list(contract.reflection_zero_params(order))
            ctx["auto_cname"] = f"{prefix}_{RHS_AUTO}"
        for c in ctx["calls"]:
            if c["name"] == "rhs":
                c["cname"] = f"{prefix}_{c_rhs}"
    jac = next(k for k in kernels if k.name == "jacobian")
    c_functions.append(variational_context(jac, prefix, c_rhs))
    np_functions.append(variational_context(jac, prefix))
    dense = next((k for k in kernels if k.name == contract.DENSE_PARAM_JACOBIAN), None)
    if dense is not None:
        for name in SENSITIVITY:
            c_functions.append(sensitivity_context(name, jac, dense, prefix, spec.nparams,
                                                   c_rhs))
            np_functions.append(sensitivity_context(name, jac, dense, prefix, spec.nparams))
    for ctx in c_functions + np_functions:  # p = [p, p_extra entries] (rhs_tidal)
        ctx["p_extra"] = function_p_extra(ctx["name"])
        ctx["rhs_family"] = ctx["name"] in RHS_FAMILY  # with the batched/vectorised variants
    # contract order (rhs_variational before the functions listed after it), then the others
    c_functions = _contract_ordered(c_functions)
    np_functions = _contract_ordered(np_functions)
    taylor = taylor_contexts(spec, kernels, prefix, param_index, names)
    common["taylor_functions"] = taylor
    common["taylor_max_order"] = contract.TAYLOR_MAX_ORDER
    written = []
    for template, context in (
        ("f2bp.c.jinja", {"functions": c_functions}),
        ("f2bp.h.jinja", {"functions": c_functions}),
        ("f2bp_numpy.py.jinja", {"functions": np_functions}),
    ):
        text = render_template(template, templates_dir, **common, **context)
        written.append(_write(out_dir / files[template], text))
    return written


def taylor_contexts(spec: Spec, kernels: Sequence[Kernel], prefix: str,
                    param_index: Mapping[sympy.Symbol, int],
                    names: Mapping[sympy.Symbol, str]) -> list[dict[str, Any]]:
    """Template contexts of the Taylor-coefficient functions
    (:data:`f2bp_sym.contract.TAYLOR_FUNCTIONS`) of ``spec.order``, each from the CSE'd
    kernel of its right-hand side; none when the order is not in
    :data:`f2bp_sym.contract.TAYLOR_MODEL_ORDERS`."""
    if spec.order not in contract.TAYLOR_MODEL_ORDERS:
        return []
    by_name = {k.name: k for k in kernels}
    out = []
    for f in contract.TAYLOR_FUNCTIONS.values():
        if f.rhs not in by_name:
            raise ValueError(f"order {spec.order}: {f.name} needs the kernel {f.rhs!r}")
        ctx = taylor_c_context(by_name[f.rhs], f"{prefix}_{f.name}",
                               list(spec.state[:contract.NSTATE]), param_index, names, prefix)
        ctx["name"] = f.name
        ctx["rhs"] = f"{prefix}_{f.rhs}"
        ctx["description"] = f.description
        out.append(ctx)
    return out


def jacobian_sparsity(jacobian: Kernel) -> list[list[int]]:
    """Per row i of the Jacobian, the columns j whose entry ``d zdot_i / d z_j`` is not
    identically zero (the kernel's output is not the literal 0), ascending."""
    n = contract.NSTATE
    if len(jacobian.outputs) != n * n:
        raise ValueError(f"jacobian has {len(jacobian.outputs)} outputs, expected {n * n}")
    return [[j for j in range(n) if jacobian.outputs[i * n + j] != 0] for i in range(n)]


def variational_context(jacobian: Kernel, prefix: str, rhs: str = "rhs") -> dict[str, Any]:
    """Template context of ``rhs_variational`` (C and NumPy): ``ydot = [zdot, J Phi]`` for
    ``y = [z, Phi]`` (:data:`f2bp_sym.contract.VARIATIONAL_BLOCKS`), the linearised flow
    ``dPhi/dt = J(z) Phi`` with ``J`` the generated jacobian (Hairer, Norsett & Wanner,
    Solving ODEs I, Sec. I.14).  The generated code calls ``rhs`` and ``jacobian`` on z and
    multiplies in a loop over the structurally nonzero entries of J (``sparsity``: CSR row
    pointers and column indices, from :func:`jacobian_sparsity`); ``rhs``: the function it
    evaluates zdot with (C: :data:`RHS_AUTO`)."""
    f = contract.FUNCTIONS[VARIATIONAL]
    rows = jacobian_sparsity(jacobian)
    rowptr = [0]
    for r in rows:
        rowptr.append(rowptr[-1] + len(r))
    cols = [j for r in rows for j in r]
    n = contract.NSTATE
    return {
        "name": f.name,
        "cname": f"{prefix}_{f.name}",
        "description": f.description,
        "nin": f.nin,
        "nout": f.nout,
        "shape": list(f.shape),
        "variational": {
            "n": n,
            "phi_offset": contract.PHI.start,
            "rhs": f"{prefix}_{rhs}",
            "jacobian": f"{prefix}_jacobian",
            "rowptr": rowptr,
            "cols": cols,
            "nnz": len(cols),
            "flops": 2 * n * len(cols),
        },
        "calls": [],
        "parts": [],
        "operations": f"rhs, jacobian, then {2 * n * len(cols)} flops (J Phi over the "
                      f"{len(cols)} structurally nonzero entries of J)",
    }


def _contract_ordered(functions: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Template contexts in contract order; the dense parameter Jacobian (internal: not in
    the NumPy module's tables) just before ``param_jacobian``, other further functions last.
    Every context gets ``internal`` (True only for the dense parameter Jacobian)."""
    by_name = {f["name"]: f for f in functions}
    out = []
    for name in CONTRACT_FUNCTIONS:
        if name == SENSITIVITY[0] and contract.DENSE_PARAM_JACOBIAN in by_name:
            out.append(by_name.pop(contract.DENSE_PARAM_JACOBIAN))
        if name in by_name:
            out.append(by_name.pop(name))
    out.extend(by_name.values())
    for f in out:
        f["internal"] = f["name"] == contract.DENSE_PARAM_JACOBIAN and SENSITIVITY[0] in \
            {g["name"] for g in out}
    return out


def sensitivity_context(name: str, jacobian: Kernel, dense: Kernel, prefix: str,
                        nparams: int, rhs: str = "rhs") -> dict[str, Any]:
    """Template context of ``param_jacobian`` or ``rhs_sensitivity`` (C and NumPy).

    ``param_jacobian`` copies the k selected columns of the dense ``d zdot/dp`` (the spec's
    :data:`f2bp_sym.contract.DENSE_PARAM_JACOBIAN`, 21 x nparams); ``rhs_sensitivity`` is the
    variational system with the parameter sensitivities ``S = dz/dp_sel``:
    ``dS/dt = J(z) S + d zdot/dp[:, sel]``, ``S(t0) = 0`` (Hairer, Norsett & Wanner, Solving
    ODEs I, Sec. I.14, eq. (14.8)), the product over J's structurally nonzero entries
    (:func:`jacobian_sparsity`) as in ``rhs_variational`` (``rhs``: the function zdot comes
    from, C: :data:`RHS_AUTO`)."""
    f = contract.FUNCTIONS[name]
    n = contract.NSTATE
    if len(dense.outputs) != n * nparams:
        raise ValueError(f"{dense.name} has {len(dense.outputs)} outputs, expected "
                         f"{n} x {nparams}")
    rows = jacobian_sparsity(jacobian)
    rowptr = [0]
    for r in rows:
        rowptr.append(rowptr[-1] + len(r))
    cols = [j for r in rows for j in r]
    common = {
        "n": n,
        "np": nparams,
        "kmax": contract.SENSITIVITY_MAX,
        "dense": f"{prefix}_{dense.name}",
        "dense_py": dense.name,
    }
    if name == SENSITIVITY[0]:
        key, extra = "param_jacobian", {}
        ops = f"{dense.name}, then a copy of the selected columns"
    else:
        key = "sensitivity"
        extra = {
            "prefix": prefix,
            "phi_offset": contract.PHI.start,
            "k_offset": contract.SENSITIVITY_BLOCKS[0].start,
            "rhs": f"{prefix}_{rhs}",
            "jacobian": f"{prefix}_jacobian",
            "rowptr": rowptr,
            "cols": cols,
            "nnz": len(cols),
        }
        ops = (f"rhs, jacobian, {dense.name}, then J Phi and J S over the {len(cols)} "
               f"structurally nonzero entries of J")
    return {
        "name": f.name,
        "cname": f"{prefix}_{f.name}",
        "description": f.description,
        "nin": f.nin,
        "nout": f.nout,
        "shape": list(f.shape),
        key: {**common, **extra},
        "calls": [],
        "parts": [],
        "operations": ops,
    }


def contract_context() -> dict[str, Any]:
    """The numbers of :mod:`f2bp_sym.contract` as template variables (``f2bp_contract.h``).

    Block macros are the block names upper-cased (``Pi1`` -> ``PI1``, ``I1_inv`` ->
    ``I1_INV``); status codes and event kinds in the contract's order.
    """

    def blocks(bs: Sequence[contract.Block]) -> list[dict[str, Any]]:
        return [{"macro": b.name.upper(), "start": b.start, "size": b.size} for b in bs]

    return {
        "nstate": contract.NSTATE,
        "nstate_attitude": contract.NSTATE_ATTITUDE,
        "nstate_variational": contract.NSTATE_VARIATIONAL,
        "phi_offset": contract.PHI.start,
        "nstate_solar": contract.NSTATE_SOLAR,
        "solar_blocks": blocks(contract.SOLAR_BLOCKS),
        "state_blocks": blocks(contract.STATE_BLOCKS + contract.ATTITUDE_BLOCKS),
        "param_blocks": blocks(contract.PARAM_BLOCKS),
        "param_fixed": contract.PARAM_FIXED,
        "status_codes": list(contract.STATUS_CODES.items()),
        "event_kinds": list(contract.EVENT_KINDS.items()),
    }


def render_contract(out_dir: Path | str, *, templates_dir: Path | str | None = None) -> Path:
    """Write ``f2bp_contract.h`` (the contract's layouts, status codes and event kinds as C
    macros, independent of the order) into ``out_dir``; every ``f2bp_oN.h`` includes it."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    text = render_template("f2bp_contract.h.jinja", templates_dir, **contract_context())
    return _write(out_dir / CONTRACT_HEADER, text)


def tool_versions() -> dict[str, str]:
    """Versions of the tools the generated bytes depend on (for ``manifest.json``)."""
    return {
        "jinja2": jinja2.__version__,
        "python": platform.python_version(),
        "sympy": sympy.__version__,
    }


def render_package_files(
    out_dir: Path | str,
    orders: Sequence[int],
    tool_versions: Mapping[str, str] | None = None,
    *,
    templates_dir: Path | str | None = None,
    extra_files: Sequence[str] = (),
    inputs: Mapping[str, Any] | None = None,
) -> list[Path]:
    """Write ``__init__.py`` (listing ``orders``) and ``manifest.json`` into ``out_dir``.

    Call after :func:`render_order` for every order: the manifest records the SHA-256 of each
    order's files found in ``out_dir`` (including ``expressions_oN.json``), of the files named
    in ``extra_files`` (the reports ``make derive`` writes, and ``__init__.py``) and, once,
    ``tool_versions`` (default: :func:`tool_versions`). ``inputs``, when given, is recorded
    verbatim as the manifest's ``"inputs"`` (``make derive`` puts the input fingerprint there).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    orders = sorted({int(o) for o in orders})
    versions = dict(tool_versions) if tool_versions is not None else _default_versions()
    init = render_template("generated_init.py.jinja", templates_dir, orders=orders)
    written = [_write(out_dir / "__init__.py", init)]
    hashes: dict[str, str] = {}
    if (out_dir / CONTRACT_HEADER).is_file():
        digest = hashlib.sha256((out_dir / CONTRACT_HEADER).read_bytes()).hexdigest()
        hashes[CONTRACT_HEADER] = digest
    for order in orders:
        for fname in [f"expressions_o{order}.json", *order_file_names(order).values()]:
            path = out_dir / fname
            if path.is_file():
                hashes[fname] = hashlib.sha256(path.read_bytes()).hexdigest()
    for fname in extra_files:
        path = out_dir / fname
        if not path.is_file():
            raise FileNotFoundError(f"extra_files: {fname!r} not found in {out_dir}")
        hashes[fname] = hashlib.sha256(path.read_bytes()).hexdigest()
    manifest = render_template(
        "manifest.json.jinja",
        templates_dir,
        inputs=dict(inputs) if inputs is not None else None,
        orders=orders,
        tool_versions={k: versions[k] for k in sorted(versions)},
        files={k: hashes[k] for k in sorted(hashes)},
    )
    json.loads(manifest)  # the template must produce valid JSON
    written.append(_write(out_dir / "manifest.json", manifest))
    return written


_default_versions = tool_versions
