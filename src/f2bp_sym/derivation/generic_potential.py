"""Hamilton's equations for an arbitrary potential ``V(R, Gamma)`` (issue 5).

The reduced Hamiltonian is ``H = H_kin + V`` with ``H_kin`` from the Legendre transform (it does
not depend on V) and V a function of the configuration ``(R, Gamma)`` only. The bracket of
eq. Poisson_bra_1 is a first-order differential operator in each argument, so
``{z_k, V} = sum_a {z_k, z_a} dV/dz_a`` needs only the 12 partials ``dV/dz_a`` (a in the R and
Gamma slots). Replacing V by ``sum_a Vz_a z_a`` with free symbols ``Vz_a`` gives the right-hand
side for every potential at once; the code generator then supplies the partials of the
order-N expansion (:mod:`.potential_program`). The Jacobian follows by the chain rule with the
Hessian symbols ``Vzz_a_b``.

Verification (rows ``generic_*``): the split reproduces the fully expanded order-2 equations
identically, and energy, Casimir and orthogonality are conserved for every V.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .. import contract
from ..definitions import state as s
from ..definitions.algebra import expand
from ..definitions.bracket import casimir, poisson_bracket, structure_matrix
from .legendre import Legendre, legendre
from .reduction import reduced_lagrangian

#: state slots the potential depends on: R (0..8) and Gamma (15..17)
CONFIG_SLOTS: tuple[int, ...] = tuple(range(9)) + (15, 16, 17)

#: the value of V and its partials / second partials in the state slots, as free symbols
V_SYMBOL = sp.Symbol("Vz", real=True)
GRADIENT: dict[int, sp.Symbol] = {a: sp.Symbol(f"Vz_{a}", real=True) for a in CONFIG_SLOTS}


def hessian_symbol(a: int, b: int) -> sp.Symbol:
    """``d^2 V / dz_a dz_b`` (one symbol per unordered pair)."""
    a, b = min(a, b), max(a, b)
    return sp.Symbol(f"Vzz_{a}_{b}", real=True)


@dataclass(frozen=True)
class GenericSystem:
    """Hamilton's equations with the potential kept as symbols (value, partials, Hessian).

    The right-hand side is written as ``zdot_k = sum_l B_kl(z) Hz_l`` with the structure matrix
    ``B_kl = {z_k, z_l}`` (linear in z) and ``Hz_l = dH/dz_l`` (``dH_kin/dz_l + Vz_l``) given
    by :attr:`gradient_statements`, the short program the code generator evaluates first.
    """

    leg: Legendre
    H_kinetic: sp.Expr
    H: sp.Expr  # H_kin + Vz
    B: sp.Matrix  # structure matrix {z_k, z_l}
    gradient_statements: tuple[tuple[sp.Symbol, sp.Expr], ...]  # Hz_l = dH/dz_l
    rhs: sp.Matrix  # B . Hz
    jacobian: sp.Matrix  # 21 x 21, chain rule through Hz_l(z) and Vz_a(z)
    C: sp.Expr
    torque1: sp.Matrix  # {Pi1, V}
    torque2: sp.Matrix  # {Pi2, V}

    def potential_outputs(self) -> list[sp.Expr]:
        """[V, dV/dGamma, dV/dR row-major, {Pi1,V}, {Pi2,V}] (contract order)."""
        return (
            [V_SYMBOL] + [GRADIENT[a] for a in (15, 16, 17)] + [GRADIENT[a] for a in range(9)]
            + list(self.torque1) + list(self.torque2)
        )

    def velocity_outputs(self) -> list[sp.Expr]:
        return list(self.leg.Omega1) + list(self.leg.Omega2) + list(self.leg.Gammadot)

    def rhs_explicit(self) -> sp.Matrix:
        """The right-hand side with ``Hz_l`` replaced by their expressions (still in Vz_a)."""
        return self.rhs.xreplace(self.gradient_values()).applyfunc(expand)

    def gradient_values(self) -> dict[sp.Symbol, sp.Expr]:
        """``Hz_l`` as expressions in the state, parameters and ``Vz_a`` (statements resolved
        in order: later ones read earlier ones)."""
        vals: dict[sp.Symbol, sp.Expr] = {}
        for sym, expr in self.gradient_statements:
            vals[sym] = expand(expr.xreplace(vals))
        return vals


def hamiltonian_gradient_symbol(l: int) -> sp.Symbol:
    """``dH/dz_l`` as a symbol of the generated program."""
    return sp.Symbol(f"Hz_{l}", real=True)


def linear_potential() -> sp.Expr:
    """``sum_a Vz_a z_a``: the bracket sees V only through these partials."""
    return sp.Add(*[GRADIENT[a] * s.Z[a] for a in CONFIG_SLOTS])


def substitute_partials(e: sp.Expr, V: sp.Expr) -> sp.Expr:
    """Replace the symbols ``Vz``, ``Vz_a`` (and ``Vzz_a_b``) by those of a concrete ``V``."""
    sub: dict[sp.Symbol, sp.Expr] = {V_SYMBOL: V}
    grads = {a: sp.diff(V, s.Z[a]) for a in CONFIG_SLOTS}
    sub.update({GRADIENT[a]: g for a, g in grads.items()})
    syms = e.free_symbols
    for a in CONFIG_SLOTS:
        for b in CONFIG_SLOTS:
            h = hessian_symbol(a, b)
            if a <= b and h in syms:
                sub[h] = sp.diff(grads[a], s.Z[b])
    return e.xreplace(sub)


def _linear_factor(Omega: sp.Matrix, K: sp.Matrix) -> sp.Matrix:
    """``b`` with ``Omega = K b`` (checked)."""
    b = sp.Matrix([sp.diff(Omega[0], K[0, j]) for j in range(3)])
    if not all(expand(Omega[i] - (K[i, :] * b)[0]) == 0 for i in range(3)):
        raise ValueError("Omega is not K times a vector free of K")
    return b


def _factor_through(e: sp.Expr, omegas) -> sp.Expr:
    """Write ``e = e0 + sum_i c_i Omega_i`` (c_i free of K) when the K-terms allow it.

    ``omegas``: (K, Omega symbols, b) with ``Omega = K b``. The K-linear part of ``e`` is
    ``sum_ij K_ij f_ij``; a factorisation must have ``f_ii = c_i b_i``, so ``c_i`` is the exact
    quotient, and the result is accepted only if it expands back to ``e``.
    """
    out = e
    for K, om, b in omegas:
        ks = sorted({K[i, j] for i in range(3) for j in range(3)}, key=sp.default_sort_key)
        part = expand(sum(sp.diff(out, k) * k for k in ks))
        if part == 0:
            continue
        c = []
        for i in range(3):
            q, r = sp.div(expand(sp.diff(part, K[i, i])), expand(b[i]),
                          *sorted(s.Z, key=sp.default_sort_key))
            if r != 0:
                return e
            c.append(q)
        trial = sum((K[i, :] * b)[0] * c[i] for i in range(3))
        if expand(trial - part) != 0:
            return e
        out = expand(out - part) + sp.Add(*[c[i] * om[i] for i in range(3)])
    return out


@cache
def derive_generic() -> GenericSystem:
    """Legendre transform of the kinetic Lagrangian, then ``{z, H_kin + V}`` with V symbolic."""
    from .system import bodies

    b1, b2 = bodies()

    def zero(R1: sp.Matrix, R2: sp.Matrix, r: sp.Matrix) -> sp.Expr:
        return sp.Integer(0)

    l_kin = reduced_lagrangian(b1, b2, zero)
    leg = legendre(l_kin, sp.Integer(0))
    Hk = leg.H_kinetic
    n = len(s.Z)
    B = structure_matrix()
    Hfull = Hk + linear_potential()
    grad = [expand(sp.diff(Hfull, z)) for z in s.Z]
    hz = [hamiltonian_gradient_symbol(l) if grad[l] != 0 else sp.Integer(0) for l in range(n)]
    # Hz_9..11 = Omega1 = K1 b1 and Hz_12..14 = Omega2 = K2 Pi2; the other partials are
    # rewritten through them where possible (checked by expansion in _factor_through)
    omegas = ((s.K1, hz[contract.PI1], _linear_factor(leg.Omega1, s.K1)),
              (s.K2, hz[contract.PI2], _linear_factor(leg.Omega2, s.K2)))
    stmts = tuple(
        (hz[l], grad[l] if 9 <= l < 15 else _factor_through(grad[l], omegas))
        for l in range(n) if grad[l] != 0
    )
    rhs = sp.Matrix([sp.Add(*[B[k, l] * hz[l] for l in range(n) if B[k, l] != 0])
                     for k in range(n)])
    # J_kj = sum_l dB_kl/dz_j Hz_l + B_kl dHz_l/dz_j, with dHz_l/dz_j the kinetic second
    # derivative plus, in the configuration slots, the potential's Hessian symbol
    jac = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            e = sp.Integer(0)
            for l in range(n):
                if B[k, l] == 0:
                    continue
                e += sp.diff(B[k, l], s.Z[j]) * hz[l]
                d2 = sp.diff(sp.diff(Hk, s.Z[l]), s.Z[j])
                if l in CONFIG_SLOTS and j in CONFIG_SLOTS:
                    d2 += hessian_symbol(l, j)
                e += B[k, l] * d2
            jac[k, j] = expand(e)
    t1 = sp.Matrix([expand(poisson_bracket(x, linear_potential())) for x in s.Pi1])
    t2 = sp.Matrix([expand(poisson_bracket(x, linear_potential())) for x in s.Pi2])
    return GenericSystem(
        leg=leg,
        H_kinetic=Hk,
        H=Hk + V_SYMBOL,
        B=B,
        gradient_statements=stmts,
        rhs=rhs,
        jacobian=jac,
        C=expand(casimir()),
        torque1=t1,
        torque2=t2,
    )
