"""heyoka models of the same equations: built from the SymPy expressions in
generated/expressions_o2.json with ``heyoka.from_sympy`` (program statements first, each a
heyoka expression over the earlier ones, then the right-hand sides over them).

* State variables: heyoka variables named like the state symbols (``R_00`` ... ``P_z``).
* Parameters: ``heyoka.par[k]`` with k the index into the f2bp parameter vector p (so heyoka
  gets the same 39-vector at run time), or, for :func:`rhs_cfunc` with ``constants``, the
  numeric values of p folded into the expressions.
* Rationals other than integers are given as doubles (:func:`rationals_as_floats`).
* ``x**n`` with a state variable x and an integer n >= 3 is given to heyoka as the product
  x*x*x: heyoka's Taylor recurrence for a general power divides by the base, which gives NaN at
  t0 where a component is exactly 0 (Gamma_z = 0 in the Didymos state).  Squares are fine.
* ``scale``: optional diagonal change of variables z = diag(scale) w (powers of two, so exact);
  heyoka's error control uses the infinity norm of the whole state, so states whose components
  differ by 13 orders of magnitude (R ~ 1, Pi1 ~ 3e13 in SI units) need it to control the small
  components.  The integrator then runs in w, with w' = f(S w) / S.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from bench_common import BLOCKS


def load_spec():
    from bench_common import SPEC_PATH

    from f2bp_sym.codegen.generate import load_spec as _load

    return _load(SPEC_PATH)


def block_scale(z0: np.ndarray) -> np.ndarray:
    """Power-of-two scale factors per block: 2**round(log2 |z0_block|)."""
    s = np.ones(21)
    for sl in BLOCKS.values():
        n = float(np.linalg.norm(z0[sl]))
        s[sl] = 2.0 ** round(math.log2(n)) if n > 0 else 1.0
    return s


def _symbol_map(hy, spec, scale: np.ndarray | None, params: np.ndarray | None):
    import sympy

    # the spec's state lists z, then the inputs of the augmented functions (R1 of rhs_attitude,
    # dp and r_imp of impact); rhs reads z alone
    z_syms = list(spec.state)[:len(spec.functions["rhs"])]
    vars_ = [hy.expression(s.name) for s in z_syms]
    sd: dict = {}
    for k, (sym, v) in enumerate(zip(z_syms, vars_, strict=True)):
        sd[sym] = v if scale is None else float(scale[k]) * v
    for sym, k in zip(spec.params, spec.param_index, strict=True):
        if k >= spec.nparams:  # the tide block appended to p (read by rhs_tidal only)
            continue
        sd[sym] = hy.par[k] if params is None else hy.expression(float(params[k]))
    # integer powers >= 3 of state variables as products (see the module docstring)
    state = set(z_syms)
    everything = [e for exprs in spec.functions.values() for e in exprs]
    everything += [e for _, e in spec.program]
    for e in everything:
        for pw in e.atoms(sympy.Pow):
            if (pw.base in state and pw.exp.is_Integer and int(pw.exp) >= 3
                    and pw not in sd):
                sd[pw] = hy.prod([sd[pw.base]] * int(pw.exp))
    # the straight-line program (potential and Hamiltonian gradient), statement by statement:
    # heyoka receives the same structured equations as the generated code
    for sym, e in spec.program:
        sd[sym] = hy.from_sympy(rationals_as_floats(e), sd)
    return vars_, sd


def rationals_as_floats(e):
    """``e`` with its non-integer rationals (1/3, 5/16 in the order >= 3 programs) as double
    floats: heyoka's ``from_sympy`` refuses them (integers and floats pass)."""
    import sympy

    qs = {q: sympy.Float(float(q), 17) for q in e.atoms(sympy.Rational) if not q.is_Integer}
    return e.xreplace(qs) if qs else e


def rhs_expressions(hy, spec, scale: np.ndarray | None = None,
                    params: np.ndarray | None = None) -> tuple[list, list]:
    """(variables, right-hand sides) as heyoka expressions (see the module docstring)."""
    vars_, sd = _symbol_map(hy, spec, scale, params)
    out = []
    for k, e in enumerate(spec.functions["rhs"]):
        ex = hy.from_sympy(rationals_as_floats(e), sd)
        if scale is not None and scale[k] != 1.0:
            ex = ex / float(scale[k])
        out.append(ex)
    return vars_, out


def ode_system(hy, spec, scale: np.ndarray | None = None) -> list:
    vars_, rhs = rhs_expressions(hy, spec, scale)
    return list(zip(vars_, rhs, strict=True))


def rhs_cfunc(hy, spec, constants: np.ndarray | None = None):
    """A heyoka compiled function of the 21 right-hand sides over the 21 state variables, with
    p as ``par[]`` (default) or folded in as numeric ``constants``."""
    vars_, rhs = rhs_expressions(hy, spec, None, constants)
    return hy.cfunc(rhs, vars_)


def decomposition_ops(cf) -> dict[str, int]:
    """Elementary operations in a cfunc's decomposition (n-ary sums/products count n-1)."""
    import re

    counts = {"add/sub": 0, "mul": 0, "div": 0, "pow/sqrt": 0, "other": 0}
    for e in cf.dc:
        s = str(e)
        if re.fullmatch(r"[A-Za-z_][A-Za-z_0-9]*", s) or re.fullmatch(r"u_\d+", s):
            continue
        if s.startswith("(") and s.endswith(")"):
            inner = s[1:-1]
            counts["add/sub"] += inner.count(" + ") + inner.count(" - ")
            counts["mul"] += inner.count(" * ")
        elif s.startswith("div("):
            counts["div"] += 1
        elif s.startswith("sub("):
            counts["add/sub"] += 1
        elif "**" in s or s.startswith("sqrt("):
            counts["pow/sqrt"] += 1
        else:
            counts["other"] += 1
    counts["total"] = sum(counts.values())
    return counts


def taylor(hy, system: list, w0: np.ndarray, p: np.ndarray, tol: float | None,
           fp: Any = float, high_accuracy: bool = False, compact_mode: bool = True):
    """A taylor_adaptive integrator (compact mode: see the benchmarks' notes)."""
    kw: dict[str, Any] = {"compact_mode": compact_mode, "high_accuracy": high_accuracy}
    if tol is not None:
        kw["tol"] = fp(tol)
    if fp is not float:
        kw["fp_type"] = fp
    return hy.taylor_adaptive(system, np.asarray(w0, dtype=fp), pars=np.asarray(p, dtype=fp),
                              **kw)


def propagate(ta, w0: np.ndarray, t_eval: np.ndarray, fp: Any = float) -> tuple[np.ndarray, Any]:
    """Reset ``ta`` to (t_eval[0], w0) and propagate over the grid; (states, outcome tuple)."""
    ta.time = fp(t_eval[0])
    ta.state[:] = np.asarray(w0, dtype=fp)
    res = ta.propagate_grid(np.asarray(t_eval, dtype=fp))
    return np.asarray(res[-1]), res
