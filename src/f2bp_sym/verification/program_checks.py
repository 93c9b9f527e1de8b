"""Checks of what the code generator is given: the generic-V equations and the potential program.

Generic rows (order independent, symbolic): the bracket is the bivector ``B`` (so the
right-hand side is ``B grad H``); the split ``H = H_kin + V`` with V's partials as symbols
reproduces the fully expanded order-2 equations identically; energy is conserved for every
``V(R, Gamma)`` identically, the Casimir and ``R^T R`` on SO(3); the Jacobian is the derivative
of the right-hand side for an arbitrary V. The attitude-augmented flow ``ydot = [zdot,
R1 hat(Omega1)]`` (the generated ``rhs_attitude``) keeps ``R1^T R1 = Id`` on SO(3), and
``R2 = R1 R`` obeys body 2's attitude equation ``dR2/dt = R2 hat(Omega2)`` identically.

Per-order rows: the program's recurrences (``D_a = d^a 1/|Gamma|``, the rotated moments
``M(b, c) = mu2[Y^b X^c]``) hold identically; its V equals the order-N expansion of
:mod:`f2bp_sym.derivation.potential` exactly (polynomial identity in every parameter) at random
rational configurations; its gradient and Hessian equal the first and second derivatives of its
own V, obtained by truncated Taylor arithmetic through the statements (so the hand-derived
derivative formulas are checked against the chain rule); energy, Casimir and orthogonality are
conserved along the complete generated vector field of order N, exactly at random rational
points. A wrong statement gives a non-zero rational number: a proof of failure.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable

import sympy as sp

from .. import contract
from ..definitions import state as s
from ..definitions.algebra import Norm3, expand
from ..definitions.bracket import poisson_bracket
from ..definitions.orthogonality import quaternion_rotation
from ..definitions.so3 import hat
from ..derivation.attitude import explicit_attitude_rhs
from ..derivation.export import function_table, program_statements
from ..derivation.generic_potential import (
    CONFIG_SLOTS,
    GRADIENT,
    V_SYMBOL,
    GenericSystem,
    derive_generic,
    hessian_symbol,
    substitute_partials,
)
from ..derivation.potential import (
    _X,
    _inverse_distance_derivatives,
    mutual_potential,
)
from ..derivation.potential_program import potential_program
from ..derivation.system import DerivedSystem, bodies
from .identities import Row
from .zero import FAILS, IDENTICALLY, ON_SO3, classify

AT_POINTS = "holds at exact rational points"
#: rotated moments are expanded and compared up to this degree (the recurrence is the same at
#: every degree; higher degrees are covered by the value and derivative rows)
MOMENT_DEGREE = 4
_T = sp.Symbol("t_taylor", real=True)


# ------------------------------------------------------------------------------ generic rows
def bivector_form() -> list[sp.Expr]:
    """{z_k, F} = sum_l B_kl dF/dz_l for an arbitrary function F (B_kl = {z_k, z_l})."""
    g = derive_generic()
    F = sp.Function("F")(*s.Z)
    out = []
    for k, z in enumerate(s.Z):
        lhs = poisson_bracket(z, F)
        rhs = sp.Add(*[g.B[k, l] * sp.diff(F, s.Z[l]) for l in range(len(s.Z))])
        out.append(expand(lhs - rhs))
    return out


def generic_split(d: DerivedSystem) -> list[sp.Expr]:
    """rhs(H_kin + V) with V's partials substituted = the expanded order-2 Hamilton equations."""
    g = derive_generic()
    rhs = g.rhs_explicit()
    return [expand(substitute_partials(rhs[k], d.V) - d.rhs[k]) for k in range(len(s.Z))]


def _along(F: sp.Expr, f: sp.Matrix) -> sp.Expr:
    return sp.Add(*[sp.diff(F, z) * fz for z, fz in zip(s.Z, f, strict=True)])


def generic_energy() -> list[sp.Expr]:
    """dH/dt = grad H_kin . f + sum_a Vz_a f_a = 0 for every V(R, Gamma)."""
    g = derive_generic()
    f = g.rhs_explicit()
    dV = sp.Add(*[GRADIENT[a] * f[a] for a in CONFIG_SLOTS])
    return [expand(_along(g.H_kinetic, f) + dV)]


def generic_casimir() -> list[sp.Expr]:
    """dC/dt = 0 for every V (C = |Pi1 + R Pi2|^2)."""
    g = derive_generic()
    return [expand(_along(g.C, g.rhs_explicit()))]


def generic_orthogonality() -> list[sp.Expr]:
    """d/dt (R^T R) = 0 for every V."""
    f = derive_generic().rhs_explicit()
    Rdot = sp.Matrix(3, 3, list(f[contract.R]))
    M = Rdot.T * s.R + s.R.T * Rdot
    return [expand(M[i, j]) for i in range(3) for j in range(i, 3)]


def generic_jacobian() -> list[sp.Expr]:
    """The generated Jacobian = d rhs / dz for an arbitrary function V(R, Gamma)."""
    g = derive_generic()
    V = sp.Function("V")(*[s.Z[a] for a in CONFIG_SLOTS])
    sub = {GRADIENT[a]: sp.diff(V, s.Z[a]) for a in CONFIG_SLOTS}
    for a in CONFIG_SLOTS:
        for b in CONFIG_SLOTS:
            if a <= b:
                sub[hessian_symbol(a, b)] = sp.diff(V, s.Z[a], s.Z[b])
    f = g.rhs_explicit().xreplace(sub)
    n = len(s.Z)
    hz = g.gradient_values()
    return [expand(sp.diff(f[i], s.Z[j]) - g.jacobian[i, j].xreplace(hz).xreplace(sub))
            for i in range(n) for j in range(n)]


def _attitude_flow(outputs: list[sp.Expr] | None) -> tuple[sp.Matrix, sp.Matrix]:
    """(Rdot, R1dot) of the augmented flow: the outputs of ``rhs_attitude`` as exported
    (or ``outputs``), with the derived zdot and the Legendre map's Omega1 for its calls."""
    g = derive_generic()
    f = explicit_attitude_rhs(g, outputs if outputs is not None
                              else function_table(g)["rhs_attitude"])
    n = len(s.Z)
    return sp.Matrix(3, 3, list(f[contract.R])), sp.Matrix(3, 3, list(f[n:n + 9]))


def attitude_orthogonality(outputs: list[sp.Expr] | None = None) -> list[sp.Expr]:
    """d/dt (R1^T R1) = R1dot^T R1 + R1^T R1dot along ydot = rhs_attitude(y), with R1
    renamed R (and R renamed) so that the SO(3) tests, which reduce in R, apply to R1."""
    _, R1dot = _attitude_flow(outputs)
    M = R1dot.T * s.R1 + s.R1.T * R1dot
    fresh = sp.symbols("Rrel_0:9", real=True)
    swap = dict(zip(list(s.R1), list(s.R), strict=True))
    swap.update(zip(list(s.R), fresh, strict=True))
    return [expand(M[i, j]).xreplace(swap) for i in range(3) for j in range(i, 3)]


def attitude_body2(outputs: list[sp.Expr] | None = None) -> list[sp.Expr]:
    """R2 := R1 R obeys dR2/dt = R2 hat(Omega2) along ydot = rhs_attitude(y): the entries of
    R1dot R + R1 Rdot - R1 R hat(Omega2), Omega2 = velocities[3:6] (Legendre map)."""
    Rdot, R1dot = _attitude_flow(outputs)
    Om2 = sp.Matrix(derive_generic().velocity_outputs()[3:6])
    D = R1dot * s.R + s.R1 * Rdot - s.R1 * s.R * hat(Om2)
    return [expand(x) for x in D]


def generic_checks(d: DerivedSystem) -> list[tuple[str, str, str, str, Callable]]:
    gb = "numerator reduced modulo a Groebner basis of the SO(3) ideal"
    return [
        ("bivector", "{z_k, F} = sum_l B_kl dF/dz_l, B_kl = {z_k, z_l} (arbitrary F)",
         IDENTICALLY, "undefined function", bivector_form),
        ("generic_split", "B grad(H_kin + V) with V's partials substituted = expanded order-2 "
         "{z, H}", IDENTICALLY, "expand", lambda: generic_split(d)),
        ("generic_energy", "dH/dt = 0 for every potential V(R, Gamma)", IDENTICALLY,
         "partials of V as free symbols", generic_energy),
        ("generic_casimir", "dC/dt = 0 for every potential V(R, Gamma)", ON_SO3, gb,
         generic_casimir),
        ("generic_orthogonality", "d/dt(R^T R) = 0 for every potential V(R, Gamma)", ON_SO3, gb,
         generic_orthogonality),
        ("generic_jacobian", "generated Jacobian = d zdot/dz (chain rule through V's partials)",
         IDENTICALLY, "arbitrary V(R, Gamma) as an undefined function", generic_jacobian),
        ("attitude_orthogonality", "d/dt(R1^T R1) = 0 along ydot = [zdot, R1 hat(Omega1)] "
         "(generated rhs_attitude)", ON_SO3, gb + " (R1 in the place of R)",
         attitude_orthogonality),
        ("attitude_body2", "R2 = R1 R obeys dR2/dt = R2 hat(Omega2) along rhs_attitude",
         IDENTICALLY, "expand (Omega1, Omega2 from the Legendre map)", attitude_body2),
    ]


# ------------------------------------------------------------------------------ rational points
_QUADRUPLES = ((2, 3, 6), (1, 4, 8), (4, 4, 7), (2, 6, 9), (6, 6, 7), (3, 4, 12))


def _rat(rnd: random.Random, lo: int = -9, hi: int = 9) -> sp.Rational:
    return sp.Rational(rnd.randint(lo, hi), rnd.randint(1, 7))


def _nonzero(rnd: random.Random) -> sp.Rational:
    return sp.Rational(rnd.choice((-1, 1)) * rnd.randint(1, 9), rnd.randint(1, 7))


def rational_state(rnd: random.Random, so3: bool) -> dict[sp.Symbol, sp.Expr]:
    """A rational state: R a rational rotation (``so3``) or any rational matrix; |Gamma|
    rational (Pythagorean quadruple times a random rational, at least 5 units)."""
    if so3:
        q = [sp.Rational(rnd.randint(1, 9), rnd.randint(1, 5)) for _ in range(4)]
        Rm = list(quaternion_rotation(tuple(q)))
    else:
        Rm = [_rat(rnd) for _ in range(9)]
    vals: dict[sp.Symbol, sp.Expr] = dict(zip(list(s.R), Rm, strict=True))
    quad = rnd.choice(_QUADRUPLES)
    k = sp.Rational(rnd.randint(5, 12), rnd.randint(1, 3))
    signs = [rnd.choice((-1, 1)) for _ in range(3)]
    vals.update({g: k * c * sg for g, c, sg in zip(s.Gamma, quad, signs, strict=True)})
    for v in (s.Pi1, s.Pi2, s.P):
        vals.update({x: _rat(rnd) for x in v})
    return vals


def rational_parameters(rnd: random.Random, order: int) -> dict[sp.Symbol, sp.Expr]:
    """Random rational parameters with K_i = I_i^-1 exactly (I_i symmetric, diagonally
    dominant), positive masses and G, random inertia integrals of degree 3..order."""
    vals: dict[sp.Symbol, sp.Expr] = {
        s.G: sp.Rational(rnd.randint(1, 9), rnd.randint(1, 9)),
        s.m1: sp.Rational(rnd.randint(5, 30), rnd.randint(1, 4)),
        s.m2: sp.Rational(rnd.randint(5, 30), rnd.randint(1, 4)),
    }
    for I, K in ((s.I1, s.K1), (s.I2, s.K2)):
        M = sp.zeros(3, 3)
        for i in range(3):
            for j in range(i, 3):
                M[i, j] = M[j, i] = sp.Integer(rnd.randint(30, 50)) if i == j else _rat(rnd)
        Minv = M.inv()
        for i in range(3):
            for j in range(i, 3):
                vals[I[i, j]] = M[i, j]
                vals[K[i, j]] = Minv[i, j]
    for sym in s.param_layout(order).index:
        vals.setdefault(sym, _rat(rnd))
    return vals


def _truncate(e: sp.Expr, degree: int) -> sp.Expr:
    """Taylor polynomial of ``e`` in ``_T`` up to ``degree`` (exact)."""
    e = sp.expand(e)
    if _T not in e.free_symbols:
        return e
    try:
        poly = sp.Poly(e, _T)
    except sp.PolynomialError:
        return sp.expand(sp.series(e, _T, 0, degree + 1).removeO())
    if any(g != _T for g in poly.gens):
        return sp.expand(sp.series(e, _T, 0, degree + 1).removeO())
    return sp.Add(*[c * _T**k for (k,), c in poly.terms() if k <= degree])


def run_program(statements, values: dict[sp.Symbol, sp.Expr], degree: int = 0
                ) -> dict[sp.Symbol, sp.Expr]:
    """Evaluate statements in order with exact arithmetic (inputs may be polynomials in the
    Taylor variable: then every value is truncated after ``degree``)."""
    vals = dict(values)
    for sym, expr in statements:
        v = expr.xreplace(vals)
        vals[sym] = _truncate(v, degree) if degree else sp.expand(v)
    return vals


def _coeff(e: sp.Expr, k: int) -> sp.Expr:
    return sp.expand(e).coeff(_T, k) if k else sp.expand(e).subs(_T, 0)


# ---------------------------------------------------------------------------- per-order rows
def program_recurrences(order: int) -> list[sp.Expr]:
    """D_a = d^a (1/|Gamma|) (|a| <= N+2) and M(b, c) = mu2[(R X)^b X^c], identically."""
    prog = potential_program(order)
    b1, b2 = bodies()
    from ..definitions.potential import MomentFunctional

    mu2 = MomentFunctional(b2, 2)
    nrm = Norm3(*s.Gamma)
    vals: dict[sp.Symbol, sp.Expr] = {}
    direct_D = _inverse_distance_derivatives(order + 2)
    dsub = dict(zip(sp.symbols("d_0 d_1 d_2", real=True), s.Gamma, strict=True))
    out = []
    Y = s.R * sp.Matrix(_X)
    for sym, expr in prog.statements:
        name = sym.name
        if name == "rinv":
            vals[sym] = 1 / nrm
            continue
        if name == "rsq":
            vals[sym] = nrm**2
            continue
        if not name.startswith(("dr_", "mr_", "rinv2")):
            continue  # only the recurrences are checked here
        if name.startswith("mr_") and sum(int(x) for x in name.split("_")[1:]) > MOMENT_DEGREE:
            continue
        vals[sym] = expand(expr.xreplace(vals))
        if name.startswith("dr_"):
            a = tuple(int(x) for x in name.split("_")[1:])
            out.append(expand(vals[sym] - direct_D[a].xreplace(dsub)))
        elif name.startswith("mr_"):
            idx = [int(x) for x in name.split("_")[1:]]
            b, c = idx[:3], idx[3:]
            mono = sp.Mul(*[Y[k] ** b[k] * _X[k] ** c[k] for k in range(3)])
            out.append(expand(vals[sym] - mu2.integrate(sp.Poly(expand(mono), *_X))))
    return out


def program_value(order: int, points: int = 2, seed: int = 5) -> list[sp.Expr]:
    """Program V = order-N expansion V at rational configurations, all parameters symbolic."""
    prog = potential_program(order)
    b1, b2 = bodies()
    rnd = random.Random(seed + order)
    out = []
    for _ in range(points):
        z0 = rational_state(rnd, so3=False)
        R0 = sp.Matrix(3, 3, [z0[x] for x in s.R])
        G0 = sp.Matrix([z0[x] for x in s.Gamma])
        ref = mutual_potential(order, b1, b2, s.G, sp.eye(3), R0, G0)
        ref = sp.expand(ref.replace(Norm3, lambda a, b, c: sp.sqrt(a**2 + b**2 + c**2)))
        need = _closure(prog.statements, {prog.value})
        vals = run_program(need, z0)
        out.append(sp.expand(vals[prog.value] - ref))
    return out


def _closure(statements, needed):
    from ..derivation.potential_program import closure

    return closure(tuple(statements), set(needed))


def program_derivatives(order: int, points: int = 2, directions: int = 2, seed: int = 7
                        ) -> list[sp.Expr]:
    """Program gradient / Hessian = first / second derivatives of the program's own V along
    random directions (Taylor arithmetic through the statements), rational parameters."""
    prog = potential_program(order)
    rnd = random.Random(seed + order)
    out = []
    for _ in range(points):
        z0 = rational_state(rnd, so3=False)
        par = rational_parameters(rnd, order)
        base = {**z0, **par}
        vals = run_program(prog.statements, base)
        for _ in range(directions):
            dirv = {a: _nonzero(rnd) for a in CONFIG_SLOTS}
            moved = dict(base)
            for a in CONFIG_SLOTS:
                moved[s.Z[a]] = base[s.Z[a]] + _T * dirv[a]
            need = _closure(prog.statements, {prog.value})
            tv = run_program(need, moved, degree=2)[prog.value]
            d1 = sum(vals[prog.gradient[a]] * dirv[a] for a in CONFIG_SLOTS)
            d2 = sum(vals[h] * dirv[a] * dirv[b] * (1 if a == b else 2)
                     for (a, b), h in prog.hessian.items())
            out += [_coeff(tv, 1) - d1, 2 * _coeff(tv, 2) - d2]
    return out


def _generated_field(order: int, z0: dict, par: dict) -> tuple[list[sp.Expr], dict]:
    """The complete order-N right-hand side at a rational point, through the program."""
    g = derive_generic()
    stmts = program_statements(order)
    vals = run_program(stmts, {**z0, **par})
    f = [sp.expand(e.xreplace(vals)) for e in g.rhs]
    return f, vals


def flow_conservation(order: int, what: str, points: int = 3, seed: int = 11
                      ) -> list[sp.Expr]:
    """dH/dt (energy), dC/dt (casimir) or d(R^T R)/dt (orthogonality) along the order-N field.

    The rate of change of V is the first Taylor coefficient of the program's V along the field
    (not the program's gradient), so the check closes the loop V -> partials -> rhs -> dV/dt.
    """
    g = derive_generic()
    prog = potential_program(order)
    rnd = random.Random(seed + 17 * order)
    out = []
    for _ in range(points):
        z0 = rational_state(rnd, so3=(what != "energy"))
        par = rational_parameters(rnd, order)
        f, vals = _generated_field(order, z0, par)
        base = {**z0, **par}
        if what == "energy":
            kin = sum(sp.diff(g.H_kinetic, z).xreplace(base) * fz
                      for z, fz in zip(s.Z, f, strict=True))
            moved = dict(base)
            for a in CONFIG_SLOTS:
                moved[s.Z[a]] = base[s.Z[a]] + _T * f[a]
            need = _closure(prog.statements, {prog.value})
            dV = _coeff(run_program(need, moved, degree=1)[prog.value], 1)
            out.append(sp.expand(kin + dV))
        elif what == "casimir":
            out.append(sp.expand(sum(sp.diff(g.C, z).xreplace(base) * fz
                                     for z, fz in zip(s.Z, f, strict=True))))
        else:
            Rdot = sp.Matrix(3, 3, f[contract.R])
            R0 = sp.Matrix(3, 3, [base[x] for x in s.R])
            M = Rdot.T * R0 + R0.T * Rdot
            out += [sp.expand(M[i, j]) for i in range(3) for j in range(i, 3)]
    return out


def order_checks(order: int) -> list[tuple[str, str, str, str, Callable]]:
    """(key, identity, expected, method, computation) for the rows of one order."""
    pts = "exact rational arithmetic at random rational points"
    npts = 2 if order <= 4 else 1  # one random point already refutes a wrong polynomial w.h.p.
    return [
        (f"program_recurrences_o{order}",
         "program: D_a = d^a(1/|Gamma|) for |a| <= N+2, M(b, c) = mu2[(R X)^b X^c]",
         IDENTICALLY, f"statements substituted and expanded (M up to degree {MOMENT_DEGREE})",
         lambda: program_recurrences(order)),
        (f"program_value_o{order}", f"program V = order-{order} expansion of the mutual "
         "potential", AT_POINTS, f"{npts} rational (R, Gamma), R not orthogonal; every "
         "parameter symbolic (polynomial identity)", lambda: program_value(order, npts)),
        (f"program_derivatives_o{order}", "program dV/dz, d2V/dz2 = derivatives of the "
         "program's V", AT_POINTS, pts + f" ({npts} x 2 directions, Taylor arithmetic)",
         lambda: program_derivatives(order, npts)),
        (f"energy_o{order}", f"dH/dt = 0 along the generated order-{order} field", AT_POINTS,
         pts + " (3 points, dV/dt by Taylor arithmetic on V)",
         lambda: flow_conservation(order, "energy")),
        (f"casimir_o{order}", f"dC/dt = 0 along the generated order-{order} field, on SO(3)",
         AT_POINTS, pts + " of SO(3) (3 points)", lambda: flow_conservation(order, "casimir")),
        (f"orthogonality_o{order}", f"d/dt(R^T R) = 0 along the order-{order} field, on SO(3)",
         AT_POINTS, pts + " of SO(3) (3 points)",
         lambda: flow_conservation(order, "orthogonality")),
    ]


def run_order_row(key: str, identity: str, expected: str, method: str, fn: Callable) -> Row:
    t0 = time.perf_counter()
    values = fn()
    if expected == AT_POINTS:
        status = AT_POINTS if all(sp.sympify(v) == 0 for v in values) else FAILS
    else:
        status = classify(values)
    return Row(key, identity, status, expected, method, time.perf_counter() - t0)


__all__ = ["AT_POINTS", "GenericSystem", "V_SYMBOL", "generic_checks", "order_checks",
           "run_order_row", "rational_parameters", "rational_state", "run_program"]
