"""The order-N mutual potential, its gradient and Hessian as a straight-line program (issue 5).

Regrouping the expansion of :mod:`.potential` (with ``c = a - b``, ``C(a, b)/a! = 1/(b! c!)``):

    V = -G sum_b Q_b / b! * E_b,     E_b = sum_c (-1)^|c| mu1[X^c] / c! * D_(b+c),

over multi-indices with ``|b| + |c| <= N`` and ``|b|, |c| != 1``, where

* ``D_a = d^a (1/|Gamma|)``, computed by the recurrence obtained by applying ``d^a`` to
  ``|Gamma|^2 d_i (1/|Gamma|) = -Gamma_i / |Gamma|`` (Leibniz rule):
  ``|G|^2 D_(a+e_i) = -G_i D_a - a_i D_(a-e_i) - 2 sum_j a_j G_j D_(a-e_j+e_i)
  - sum_j a_j (a_j - 1) D_(a-2e_j+e_i)``;
* ``Q_b = mu2[Y^b]`` with ``Y = R X`` body 2's points in body 1's frame, and more generally
  the mixed moments ``M(b, c) = mu2[Y^b X^c]``, computed by rotating one factor at a time,
  ``M(b + e_i, c) = sum_k R_ik M(b, c + e_k)`` (since ``Y_i = sum_k R_ik X_k``), starting from
  the inertia integrals ``M(0, c) = T2_c``.

Derivatives are exact on all of R^9 (no orthogonality is used):
``dQ_b/dR_jk = b_j M(b - e_j, e_k)``, ``d^2 Q_b / dR_jk dR_lm = b_j (b - e_j)_l
M(b - e_j - e_l, e_k + e_m)``, and ``d/dGamma_i`` raises the index of D. Every statement is
short; the program's size grows like the number of multi-index pairs, not like the fully
expanded polynomial. Rows ``program_*`` of the verification table check the recurrences
symbolically and the program's V, gradient and Hessian against the expansion of
:mod:`.potential` exactly at rational points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache

import sympy as sp

from ..definitions import state as s
from ..definitions.bodies import RigidBody
from ..definitions.potential import MomentFunctional
from .generic_potential import CONFIG_SLOTS, GRADIENT, V_SYMBOL, hessian_symbol
from .potential import multi_indices

MAX_ORDER = 8
Multi = tuple[int, int, int]

_E = ((1, 0, 0), (0, 1, 0), (0, 0, 1))


def _add(a: Multi, b: Multi) -> Multi:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a: Multi, b: Multi) -> Multi | None:
    c = (a[0] - b[0], a[1] - b[1], a[2] - b[2])
    return c if min(c) >= 0 else None


def _fact(a: Multi) -> int:
    return math.factorial(a[0]) * math.factorial(a[1]) * math.factorial(a[2])


def _name(prefix: str, *parts: Multi) -> str:
    return prefix + "_" + "_".join(str(x) for p in parts for x in p)


def _sym(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


@dataclass
class Program:
    """Ordered assignments ``symbol = expression``; each reads inputs or earlier symbols."""

    statements: list[tuple[sp.Symbol, sp.Expr]] = field(default_factory=list)
    _defined: dict[str, sp.Symbol] = field(default_factory=dict)

    def let(self, name: str, expr: sp.Expr) -> sp.Symbol:
        if name in self._defined:
            raise ValueError(f"{name} assigned twice")
        sym = _sym(name)
        self.statements.append((sym, sp.sympify(expr)))
        self._defined[name] = sym
        return sym


class _Builder:
    def __init__(self, order: int, body1: RigidBody, body2: RigidBody) -> None:
        self.N = order
        self.mu1 = MomentFunctional(body1, 1)
        self.mu2 = MomentFunctional(body2, 2)
        self.prog = Program()
        g = s.Gamma
        self.rsq = self.prog.let("rsq", g[0] ** 2 + g[1] ** 2 + g[2] ** 2)
        self.rinv = self.prog.let("rinv", 1 / sp.sqrt(self.rsq))
        self.rinv2 = self.prog.let("rinv2", self.rinv**2)
        self._memo: dict[tuple, sp.Expr] = {}

    def _memoised(self, key: tuple, make) -> sp.Expr:
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    # -- D_a = d^a (1/|Gamma|) -----------------------------------------------------------
    def D(self, a: Multi) -> sp.Expr:
        return self._memoised(("D", a), lambda: self._D(a))

    def _D(self, a: Multi) -> sp.Expr:
        if min(a) < 0:
            return sp.Integer(0)
        if a == (0, 0, 0):
            return self.rinv
        i = next(k for k in range(3) if a[k])
        b = _sub(a, _E[i])  # a = b + e_i
        assert b is not None
        g = s.Gamma
        terms = g[i] * self.D(b)
        if b[i]:
            terms += b[i] * self.D(_sub(b, _E[i]))
        for j in range(3):
            if b[j]:
                terms += 2 * b[j] * g[j] * self.D(_add(_sub(b, _E[j]), _E[i]))
            if b[j] >= 2:
                terms += b[j] * (b[j] - 1) * self.D(_add(_sub(b, _add(_E[j], _E[j])), _E[i]))
        return self.prog.let(_name("dr", a), -self.rinv2 * terms)

    # -- M(b, c) = mu2[Y^b X^c] -----------------------------------------------------------
    def M(self, b: Multi, c: Multi) -> sp.Expr:
        return self._memoised(("M", b, c), lambda: self._M(b, c))

    def _M(self, b: Multi, c: Multi) -> sp.Expr:
        n = sum(b) + sum(c)
        if n == 1:
            return sp.Integer(0)
        if b == (0, 0, 0):
            return self.mu2(c)
        i = next(k for k in range(3) if b[k])
        bb = _sub(b, _E[i])
        assert bb is not None
        expr = sp.Add(*[s.R[i, k] * self.M(bb, _add(c, _E[k])) for k in range(3)])
        return self.prog.let(_name("mr", b, c), expr)

    # -- body 1 coefficients and the field sums E_(b, gamma) ------------------------------
    def t1(self, c: Multi) -> sp.Expr:
        return self._memoised(("t1", c), lambda: self._t1(c))

    def _t1(self, c: Multi) -> sp.Expr:
        val = (-1) ** sum(c) * self.mu1(c) / _fact(c)
        if sum(c) == 0:
            return val
        return self.prog.let(_name("t1", c), val)

    def coefficients_1(self, max_degree: int) -> list[Multi]:
        return [c for n in range(max_degree + 1) if n != 1 for c in multi_indices(n)]

    def E(self, b: Multi, gamma: Multi) -> sp.Expr:
        return self._memoised(("E", b, gamma), lambda: self._E(b, gamma))

    def _E(self, b: Multi, gamma: Multi) -> sp.Expr:
        terms = [self.t1(c) * self.D(_add(_add(b, c), gamma))
                 for c in self.coefficients_1(self.N - sum(b))]
        return self.prog.let(_name("ef", b, gamma), sp.Add(*terms))

    def indices_2(self) -> list[Multi]:
        return [b for n in range(self.N + 1) if n != 1 for b in multi_indices(n)]


def _slot_R(a: int) -> tuple[int, int]:
    return a // 3, a % 3


@dataclass(frozen=True)
class PotentialProgram:
    """The straight-line program of the order-N potential and what it defines."""

    order: int
    statements: tuple[tuple[sp.Symbol, sp.Expr], ...]
    value: sp.Symbol  # V
    gradient: dict[int, sp.Symbol]  # state slot -> dV/dz_a
    hessian: dict[tuple[int, int], sp.Symbol]  # (a <= b) -> d2V/dz_a dz_b


@cache
def potential_program(order: int) -> PotentialProgram:
    """Build the program for the symbolic bodies of :func:`.system.bodies`."""
    from .system import bodies

    if isinstance(order, bool) or not isinstance(order, int) or not 2 <= order <= MAX_ORDER:
        raise ValueError(f"order must be an integer in 2..{MAX_ORDER}, got {order!r}")
    b1, b2 = bodies()
    B = _Builder(order, b1, b2)
    Gc = -s.G
    bs = B.indices_2()
    zero: Multi = (0, 0, 0)

    def qsum(gamma: Multi) -> sp.Expr:  # -G sum_b Q_b / b! E_(b, gamma)
        return Gc * sp.Add(*[B.M(b, zero) * B.E(b, gamma) / _fact(b) for b in bs])

    def rsum(j: int, k: int, gamma: Multi) -> sp.Expr:  # -G sum_b dQ_b/dR_jk / b! E_(b, g)
        terms = []
        for b in bs:
            if b[j]:
                bj = _sub(b, _E[j])
                terms.append(b[j] * B.M(bj, _E[k]) * B.E(b, gamma) / _fact(b))
        return Gc * sp.Add(*terms)

    def rrsum(j: int, k: int, l: int, m: int) -> sp.Expr:
        terms = []
        for b in bs:
            if not b[j]:
                continue
            bj = _sub(b, _E[j])
            if not bj[l]:
                continue
            bjl = _sub(bj, _E[l])
            terms.append(b[j] * bj[l] * B.M(bjl, _add(_E[k], _E[m])) * B.E(b, zero) / _fact(b))
        return Gc * sp.Add(*terms)

    prog = B.prog
    value = prog.let(V_SYMBOL.name, qsum(zero))
    grad: dict[int, sp.Symbol] = {}
    for a in CONFIG_SLOTS:
        if a >= 15:
            e = qsum(_E[a - 15])
        else:
            e = rsum(*_slot_R(a), zero)
        grad[a] = prog.let(GRADIENT[a].name, e)
    hess: dict[tuple[int, int], sp.Symbol] = {}
    for ia, a in enumerate(CONFIG_SLOTS):
        for b in CONFIG_SLOTS[ia:]:
            if a >= 15:  # both Gamma
                e = qsum(_add(_E[a - 15], _E[b - 15]))
            elif b >= 15:  # R_a, Gamma_b
                e = rsum(*_slot_R(a), _E[b - 15])
            else:
                (j, k), (l, m) = _slot_R(a), _slot_R(b)
                e = rrsum(j, k, l, m)
            hess[(a, b)] = prog.let(hessian_symbol(a, b).name, e)
    return PotentialProgram(
        order=order,
        statements=tuple(prog.statements),
        value=value,
        gradient=grad,
        hessian=hess,
    )


def closure(statements: tuple[tuple[sp.Symbol, sp.Expr], ...],
            needed: set[sp.Symbol]) -> list[tuple[sp.Symbol, sp.Expr]]:
    """The statements ``needed`` symbols depend on, in program order."""
    defined = {sym: k for k, (sym, _) in enumerate(statements)}
    want = {x for x in needed if x in defined}
    keep: set[int] = set()
    stack = list(want)
    while stack:
        x = stack.pop()
        k = defined[x]
        if k in keep:
            continue
        keep.add(k)
        stack.extend(y for y in statements[k][1].free_symbols if y in defined)
    return [statements[k] for k in sorted(keep)]
