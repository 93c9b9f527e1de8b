"""Parameter sensitivities and the Hessians of energy and Casimir (issue 12, sections 2-3).

Parameter Jacobian.  The right-hand side is ``zdot_k = sum_l B_kl(z) Hz_l`` with the structure
matrix ``B`` free of the parameters (:mod:`.generic_potential`), so

    d zdot_k / d q = sum_l B_kl(z) dHz_l / dq.

``dHz_l/dq`` is obtained by forward-mode differentiation of the straight-line program (the
order-N potential program of :mod:`.potential_program`, then ``Hz_l``): every statement
``s = e(x_1, ..)`` gets the statements ``d_s__q = de/dq + sum_x de/dx d_x__q`` for the
parameters ``q`` it depends on (identically zero derivatives are dropped).  The result is one
more straight-line program, exact (no numerical differentiation).

Physical parameters and what is held fixed.  A column is the derivative with respect to one
physical parameter with all the other physical parameters (G, m1, m2, the entries of I1 and I2
and the inertia integrals T1_ijk, T2_ijk of degree >= 3) held fixed.  The inverse inertia
tensors ``K = I^-1`` are not independent: the column of an inertia entry ``I_ab`` includes the
chain rule through ``K``, ``dK = -K dI K`` with ``dI = E_ab`` (ones at (a, b) and (b, a): the
symmetric entry moves as one).  A mass column holds the inertia tensor and the inertia
integrals of that body fixed (the body gets heavier with the same second and higher moments;
degree 0 of the mass moments is the mass itself).  Columns of the lower triangle of I1/I2 and
of I1^-1/I2^-1 are zero (not independent parameters); see
:data:`f2bp_sym.contract.SENSITIVITY_LAYOUT`.

Hessians.  ``d^2 H / dz_l dz_j`` is the kinetic part's second derivative plus the potential's
Hessian symbols ``Vzz_a_b`` in the configuration slots; ``d^2 C / dz_l dz_j`` of the
quadratic Casimir is exact.  Both feed the energy-Casimir test of
:mod:`f2bp_sym.runtime.analysis.linearisation`.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from ..definitions import state as s
from ..definitions.algebra import expand
from .generic_potential import (
    CONFIG_SLOTS,
    GenericSystem,
    hamiltonian_gradient_symbol,
    hessian_symbol,
)
from .potential_program import closure

__all__ = [
    "derivative_symbol",
    "energy_hessian",
    "casimir_hessian",
    "param_jacobian",
    "physical_parameters",
    "total_symbol",
]


def derivative_symbol(x: sp.Symbol, q: sp.Symbol) -> sp.Symbol:
    """The program name of ``dx/dq``: ``d_<x>__<q>`` (real)."""
    return sp.Symbol(f"d_{x.name}__{q.name}", real=True)


def total_symbol(x: sp.Symbol, q: sp.Symbol) -> sp.Symbol:
    """The program name of the total derivative of ``x`` in the physical parameter ``q``
    (through ``K = I^-1`` for inertia entries): ``t_<x>__<q>`` (real)."""
    return sp.Symbol(f"t_{x.name}__{q.name}", real=True)


def physical_parameters(order: int) -> list[sp.Symbol]:
    """The parameter symbols a sensitivity may be taken in, in the order of ``p``: G, m1, m2,
    the upper-triangle entries of I1 and I2, the inertia integrals (not K1, K2)."""
    layout = s.param_layout(order)
    inverse = set(s.K1) | set(s.K2)
    return [q for q, _ in sorted(layout.index.items(), key=lambda t: t[1]) if q not in inverse]


Statements = list[tuple[sp.Symbol, sp.Expr]]


def _forward(statements: Statements, params: list[sp.Symbol]
             ) -> tuple[Statements, dict[sp.Symbol, dict[sp.Symbol, sp.Symbol]]]:
    """Forward-mode derivative statements of ``statements`` in every parameter of ``params``.

    Returns the new statements (in an order valid after ``statements``) and, per program
    symbol, the map parameter -> its derivative symbol (absent: identically zero)."""
    pset = set(params)
    deriv: dict[sp.Symbol, dict[sp.Symbol, sp.Symbol]] = {}
    out: list[tuple[sp.Symbol, sp.Expr]] = []
    for sym, e in statements:
        free = e.free_symbols
        inner = [x for x in free if x in deriv]
        qs = {q for q in free if q in pset}
        for x in inner:
            qs.update(deriv[x])
        mine: dict[sp.Symbol, sp.Symbol] = {}
        partial_inner = {x: sp.diff(e, x) for x in inner}
        for q in sorted(qs, key=lambda t: t.name):
            d = sp.diff(e, q) if q in free else sp.Integer(0)
            for x in inner:
                if q in deriv[x]:
                    d += partial_inner[x] * deriv[x][q]
            if d != 0:
                ds = derivative_symbol(sym, q)
                out.append((ds, d))
                mine[q] = ds
        if mine:
            deriv[sym] = mine
    return out, deriv


@cache
def _inverse_chain(body: int) -> dict[tuple[sp.Symbol, sp.Symbol], sp.Expr]:
    """``dK_cd / dI_ab`` for the symbols of body ``body``: ``-(K E_ab K)[c, d]`` (c <= d)."""
    I, K = (s.I1, s.K1) if body == 1 else (s.I2, s.K2)
    out = {}
    for a in range(3):
        for b in range(a, 3):
            E = sp.zeros(3, 3)
            E[a, b] = E[b, a] = 1
            dK = -(K * E * K)
            for c in range(3):
                for d in range(c, 3):
                    out[(K[c, d], I[a, b])] = expand(dK[c, d])
    return out


def param_jacobian(g: GenericSystem, statements: list[tuple[sp.Symbol, sp.Expr]], order: int
                   ) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """The program extension and the outputs of ``param_jacobian`` (``21 x nparams(order)``
    row-major, ``out[i * nparams + k] = d zdot_i / d q`` for the physical parameter ``q`` read
    at ``p[k]``; zero for the other columns).  ``statements`` is the order's program (the
    potential program, then ``Hz_l``)."""
    layout = s.param_layout(order)
    direct = [q for q, _ in sorted(layout.index.items(), key=lambda t: t[1])]
    needed = {hamiltonian_gradient_symbol(l) for l in range(len(s.Z))}
    prelude = closure(tuple(statements), needed)
    extra, deriv = _forward(prelude, direct)
    n = len(s.Z)
    hz = [hamiltonian_gradient_symbol(l) for l in range(n)]
    chains = {**_inverse_chain(1), **_inverse_chain(2)}
    inertia = set(s.I1) | set(s.I2)
    totals: dict[tuple[int, sp.Symbol], sp.Expr] = {}
    for l in range(n):
        dl = deriv.get(hz[l], {})
        for q in physical_parameters(order):
            e = dl.get(q, sp.Integer(0))
            if q in inertia:
                for (kk, ii), c in chains.items():
                    if ii == q and kk in dl:
                        e = e + c * dl[kk]
                if e != 0 and not isinstance(e, sp.Symbol):
                    t = total_symbol(hz[l], q)
                    extra.append((t, e))
                    e = t
            if e != 0:
                totals[(l, q)] = e
    np_ = layout.size
    outs: list[sp.Expr] = [sp.Integer(0)] * (n * np_)
    for q in physical_parameters(order):
        k = layout.index[q]
        for i in range(n):
            terms = [g.B[i, l] * totals[(l, q)] for l in range(n)
                     if g.B[i, l] != 0 and (l, q) in totals]
            outs[i * np_ + k] = expand(sp.Add(*terms))
    return extra, outs


def energy_hessian(g: GenericSystem) -> list[sp.Expr]:
    """``d^2 H / dz_l dz_j`` (21 x 21 row-major): the kinetic second derivatives plus the
    potential's Hessian symbols ``Vzz_a_b`` (program names) in the configuration slots."""
    n = len(s.Z)
    out = []
    for l in range(n):
        dl = sp.diff(g.H_kinetic, s.Z[l])
        for j in range(n):
            e = expand(sp.diff(dl, s.Z[j]))
            if l in CONFIG_SLOTS and j in CONFIG_SLOTS:
                e += hessian_symbol(l, j)
            out.append(e)
    return out


def casimir_hessian(g: GenericSystem) -> list[sp.Expr]:
    """``d^2 C / dz_l dz_j`` (21 x 21 row-major) of ``C = |Pi1 + R Pi2|^2`` (exact)."""
    n = len(s.Z)
    return [expand(sp.diff(g.C, s.Z[l], s.Z[j])) for l in range(n) for j in range(n)]
