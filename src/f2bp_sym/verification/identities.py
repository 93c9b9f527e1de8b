"""The identities the theory promises, each a symbolic computation that fails on wrong equations.

Every check returns a :class:`Row`: the identity, where it holds (identically on R^21, only on
SO(3), or not at all), the method and the time taken. ``make derive`` writes the table to
``generated/verification.md``; the tests assert each row's expected status.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from .. import contract
from ..definitions import state as s
from ..definitions.algebra import expand
from ..definitions.bodies import RigidBody
from ..definitions.bracket import poisson_bracket, structure_matrix
from ..definitions.orthogonality import QUATERNION, quaternion_rotation
from ..definitions.so3 import antisym, bracket, breve_pairing, gradient, hat, trace_pairing, vee
from ..derivation.euler_poincare import column_form_T1
from ..derivation.system import DerivedSystem
from .zero import FAILS, IDENTICALLY, ON_SO3, classify, zero_identically


@dataclass(frozen=True)
class Row:
    key: str
    identity: str
    status: str
    expected: str
    method: str
    seconds: float

    @property
    def ok(self) -> bool:
        return self.status == self.expected


def _vec(name: str) -> sp.Matrix:
    return sp.Matrix(sp.symbols(f"{name}_1:4", real=True))


def _mat(name: str) -> sp.Matrix:
    return sp.Matrix(3, 3, sp.symbols(f"{name}_1:10", real=True))


# ---------------------------------------------------------------- so(3) and bodies (section 2)
def so3_commutator() -> list[sp.Expr]:
    """[hat a, hat b] = hat(a x b)."""
    a, b = _vec("a"), _vec("b")
    return list(bracket(hat(a), hat(b)) - hat(a.cross(b)))


def breve_pairing_identity() -> list[sp.Expr]:
    """<breve Pi, hat W> = 1/2 tr(hat Pi^T hat W) = 1/2 tr(hat Pi hat W^T) = Pi.W."""
    p, w = _vec("p"), _vec("w")
    return [
        breve_pairing(p, w) - p.dot(w),
        sp.Rational(1, 2) * (hat(p) * hat(w).T).trace() - p.dot(w),
    ]


def left_star_corrected() -> list[sp.Expr]:
    """tr(M^T R hat W) = <(R^T M)_A, hat W> = 1/2 <R^T M - M^T R, hat W> (trace pairing)."""
    M, R, w = _mat("M"), _mat("Q"), _vec("w")
    W = hat(w)
    lhs = trace_pairing(M, R * W)
    return [
        lhs - trace_pairing(R.T * M, W),
        lhs - trace_pairing(antisym(R.T * M), W),
        lhs - sp.Rational(1, 2) * trace_pairing(R.T * M - M.T * R, W),
        lhs - vee(R.T * M - M.T * R).dot(w),
    ]


def right_star_corrected() -> list[sp.Expr]:
    """tr(M^T hat W R) = <(M R^T)_A, hat W> = 1/2 <M R^T - R M^T, hat W>."""
    M, R, w = _mat("M"), _mat("Q"), _vec("w")
    W = hat(w)
    lhs = trace_pairing(M, W * R)
    return [
        lhs - trace_pairing(M * R.T, W),
        lhs - trace_pairing(antisym(M * R.T), W),
        lhs - sp.Rational(1, 2) * trace_pairing(M * R.T - R * M.T, W),
    ]


def kinetic_trace_identity() -> list[sp.Expr]:
    """1/2 tr(hat W J hat W^T) = 1/2 W^T I W with I = tr(J) Id - J, J general symmetric."""
    J = s.symmetric_matrix("J")
    body = RigidBody("general body", sp.Symbol("mu", positive=True), J)
    w = _vec("w")
    return [body.kinetic_energy_trace(hat(w)) - sp.Rational(1, 2) * (w.T * body.I * w)[0, 0]]


def column_form_identity() -> list[sp.Expr]:
    """vee(R D^T - D R^T) = -sum_i alpha_i x df/dalpha_i for f with D = df/dR (any R)."""
    f = sp.Function("f")(*list(s.R))
    D = s.R.applyfunc(lambda x: sp.diff(f, x))
    return list(vee(s.R * D.T - D * s.R.T) - column_form_T1(f, s.R))


def reduction_invariance(d: DerivedSystem) -> list[sp.Expr]:
    """L(R1, R1 R, R1 Gamma, R1 hat W1, R1 R hat W2, R1(Gd + hat W1 Gamma)) kinetic = l kinetic.

    R1 is the quaternion-parametrised rotation (exactly orthogonal); the numerator still
    depends on R = R1^T R2 and vanishes only on SO(3) (reduced modulo its Groebner basis).
    """
    R1 = quaternion_rotation()
    W1, W2 = hat(s.Omega1), hat(s.Omega2)
    m = s.m_red
    k1 = d.body1.kinetic_energy_trace(R1 * W1)
    k2 = sp.Rational(1, 2) * ((R1 * s.R * W2) * d.body2.J * (R1 * s.R * W2).T).trace()
    v = R1 * (s.Gammadot + W1 * s.Gamma)
    kt = m / 2 * v.dot(v)
    lkin = expand(d.l + d.V)
    e = sp.cancel(sp.together(k1 + k2 + kt - lkin))
    return [sp.expand(sp.numer(e))]


# ------------------------------------------------------------------ the bracket (section 3)
def bracket_antisymmetry() -> list[sp.Expr]:
    """{F, H} = -{H, F} for arbitrary functions F, H of the 21 coordinates."""
    F, H = sp.Function("F")(*s.Z), sp.Function("H")(*s.Z)
    return [expand(poisson_bracket(F, H) + poisson_bracket(H, F))]


def bracket_leibniz() -> list[sp.Expr]:
    """{F G, H} = F {G, H} + G {F, H} for arbitrary functions."""
    F, G, H = (sp.Function(n)(*s.Z) for n in ("F", "G", "H"))
    return [
        expand(
            poisson_bracket(F * G, H) - F * poisson_bracket(G, H) - G * poisson_bracket(F, H)
        )
    ]


def structure_antisymmetry() -> list[sp.Expr]:
    """B_ij = {z_i, z_j} is antisymmetric."""
    B = structure_matrix()
    return list(B + B.T)


def jacobi_all_triples() -> list[sp.Expr]:
    """Jacobi identity {z_i,{z_j,z_k}} + cyclic = 0 on every triple of coordinates."""
    B = structure_matrix()
    n = len(s.Z)
    dB = [[[sp.diff(B[j, k], s.Z[l]) for l in range(n)] for k in range(n)] for j in range(n)]
    out = []
    for i, j, k in itertools.combinations(range(n), 3):
        e = sp.Integer(0)
        for l in range(n):
            if B[i, l] != 0:
                e += B[i, l] * dB[j][k][l]
            if B[j, l] != 0:
                e += B[j, l] * dB[k][i][l]
            if B[k, l] != 0:
                e += B[k, l] * dB[i][j][l]
        out.append(expand(e))
    return out


def casimir_commutes(d: DerivedSystem) -> list[sp.Expr]:
    """{C, z_k} = 0 for every coordinate z_k (C is a Casimir)."""
    return [expand(poisson_bracket(d.C, z)) for z in s.Z]


def hamiltonian_self_bracket(d: DerivedSystem) -> list[sp.Expr]:
    """{H, H} = 0."""
    return [expand(poisson_bracket(d.H, d.H))]


def _along_flow(F: sp.Expr, f: sp.Matrix) -> sp.Expr:
    return expand(sum(sp.diff(F, z) * fz for z, fz in zip(s.Z, f, strict=True)))


def energy_conserved(d: DerivedSystem) -> list[sp.Expr]:
    """dH/dt = grad H . zdot = 0 along the derived vector field."""
    return [_along_flow(d.H, d.rhs)]


def casimir_conserved(d: DerivedSystem) -> list[sp.Expr]:
    """dC/dt = grad C . zdot = 0 along the derived vector field."""
    return [_along_flow(d.C, d.rhs)]


def orthogonality_preserved(d: DerivedSystem) -> list[sp.Expr]:
    """d/dt (R^T R) = Rdot^T R + R^T Rdot = 0 along the flow."""
    Rdot = sp.Matrix(3, 3, list(d.rhs[contract.R]))
    M = Rdot.T * s.R + s.R.T * Rdot
    return [expand(M[i, j]) for i in range(3) for j in range(i, 3)]


# ------------------------------------------------------- Euler-Poincare = Hamilton (section 3)
#: delta_i stands for 1 / det(I_i) in K_i = adj(I_i) delta_i (cleared by :func:`clear_delta`)
DELTA = sp.symbols("delta_1 delta_2", positive=True)


def inverse_inertia_subs() -> dict[sp.Symbol, sp.Expr]:
    """``K_i = adj(I_i) * delta_i`` with ``delta_i = 1/det(I_i)`` kept as a symbol."""
    sub = {}
    for I, K, dl in ((s.I1, s.K1, DELTA[0]), (s.I2, s.K2, DELTA[1])):
        A = I.adjugate()
        for i in range(3):
            for j in range(i, 3):
                sub[K[i, j]] = A[i, j] * dl
    return sub


def clear_delta(e: sp.Expr) -> sp.Expr:
    """Substitute ``delta_i = 1/det(I_i)`` exactly: ``sum_k c_k delta^k -> sum_k c_k det^(n-k)``.

    Returns a polynomial that vanishes exactly when ``e`` does (det(I_i) > 0).
    """
    from ..definitions.algebra import lcm_numerator

    e = lcm_numerator(e)
    for dl, I in zip(DELTA, (s.I1, s.I2), strict=True):
        if dl not in e.free_symbols:
            continue
        p = sp.Poly(e, dl)
        n = p.degree()
        det = expand(I.det())
        e = expand(sp.Add(*[c * det ** (n - k) for (k,), c in p.terms()]))
    return e


def legendre_map(d: DerivedSystem) -> dict[sp.Symbol, sp.Expr]:
    """The reduced Legendre map as a substitution: momenta ``Pi1, Pi2, P`` by their expressions
    in the velocities (``d.leg``)."""
    sub = dict(zip(s.Pi1, d.leg.Pi1, strict=True))
    sub.update(zip(s.Pi2, d.leg.Pi2, strict=True))
    sub.update(zip(s.P, d.leg.P, strict=True))
    return sub


def legendre_roundtrip(d: DerivedSystem) -> list[sp.Expr]:
    """FL^-1(FL(q, qdot)) = qdot with K = I^-1: the inversion solves eqs. leg_1..leg_3."""
    FL, K = legendre_map(d), inverse_inertia_subs()
    vel = list(d.leg.Omega1) + list(d.leg.Omega2) + list(d.leg.Gammadot)
    want = list(s.Omega1) + list(s.Omega2) + list(s.Gammadot)
    return [clear_delta(expand(v.xreplace(FL).xreplace(K) - w))
            for v, w in zip(vel, want, strict=True)]


def ep_equals_hamilton(d: DerivedSystem) -> list[sp.Expr]:
    """The Hamiltonian vector field pulled back by the Legendre map solves the EP equations.

    Along the flow, d/dt(dl/dOmega_i) = d/dt(Pi_i) = {Pi_i, H} and d/dt(dl/dGammadot) =
    {P, H}; evaluated at z = FL(q, qdot) (with K = I^-1) they must equal the EP right-hand
    sides of Theorem 2.1 (iv); {R, H} and {Gamma, H} must give Rdot and Gammadot.
    """
    FL, K = legendre_map(d), inverse_inertia_subs()
    rhs = d.rhs

    def pull(e: sp.Expr) -> sp.Expr:
        return expand(e.xreplace(FL).xreplace(K))

    res = []
    res += [pull(rhs[k]) - d.ep.Rdot[k // 3, k % 3] for k in range(9)]
    res += [pull(rhs[9 + k]) - d.ep.rhs1[k] for k in range(3)]
    res += [pull(rhs[12 + k]) - d.ep.rhs2[k] for k in range(3)]
    res += [pull(rhs[15 + k]) - s.Gammadot[k] for k in range(3)]
    res += [pull(rhs[18 + k]) - d.ep.rhs3[k] for k in range(3)]
    return [clear_delta(expand(r)) for r in res]


# ------------------------------------------------------------ Lambda variables (remark 2)
def _lambda_symbols() -> sp.Matrix:
    return sp.Matrix(sp.symbols("Lambda1_x Lambda1_y Lambda1_z", real=True))


def lambda_coordinates(d: DerivedSystem):
    """Coordinates w = (R, Lambda1 = Pi1 - Gamma x P, Pi2, Gamma, P) and their bracket."""
    L1 = _lambda_symbols()
    new_of_old = list(s.R) + list(s.Pi1 - s.Gamma.cross(s.P)) + list(s.Pi2) + list(s.Gamma) + list(
        s.P
    )
    old_of_new = {x: e for x, e in zip(s.Pi1, L1 + s.Gamma.cross(s.P), strict=True)}
    W = list(s.R) + list(L1) + list(s.Pi2) + list(s.Gamma) + list(s.P)
    # pushed-forward structure: {w_a, w_b} = {new_a, new_b} expressed in w
    n = len(W)
    Bw = sp.Matrix(
        n, n,
        lambda a, b: expand(poisson_bracket(new_of_old[a], new_of_old[b]).xreplace(old_of_new)),
    )
    H_w = expand(d.H.xreplace(old_of_new))
    return W, Bw, H_w, L1


def lambda_jacobi(d: DerivedSystem) -> list[sp.Expr]:
    """The bracket in the Lambda variables satisfies the Jacobi identity (all triples)."""
    W, B, _, _ = lambda_coordinates(d)
    n = len(W)
    out = []
    for i, j, k in itertools.combinations(range(n), 3):
        e = sp.Integer(0)
        for l in range(n):
            e += B[i, l] * sp.diff(B[j, k], W[l]) + B[j, l] * sp.diff(B[k, i], W[l])
            e += B[k, l] * sp.diff(B[i, j], W[l])
        out.append(expand(e))
    return out


def lambda_hamiltonian_maciejewski(d: DerivedSystem) -> list[sp.Expr]:
    """H(Pi1 = Lambda1 + Gamma x P) = 1/2 L1.K1 L1 + 1/2 Pi2.K2 Pi2 + P^2/(2m) + V (Mac95)."""
    _, _, H_w, L1 = lambda_coordinates(d)
    mac = (
        (L1.T * s.K1 * L1)[0] / 2 + (s.Pi2.T * s.K2 * s.Pi2)[0] / 2 + s.P.dot(s.P) / (2 * s.m_red)
        + d.V
    )
    return [expand(H_w - mac)]


# ------------------------------------------------------------------------------- the table
Check = Callable[[], list[sp.Expr]]


def checks(d: DerivedSystem) -> list[tuple[str, str, str, str, Check]]:
    """(key, identity, expected status, method, computation) for every verification row."""
    gb = "numerator reduced modulo a Groebner basis of the SO(3) ideal"
    return [
        ("so3_commutator", "[hat a, hat b] = hat(a x b)", IDENTICALLY, "expand", so3_commutator),
        ("breve_pairing", "1/2 tr(hat Pi^T hat W) = 1/2 tr(hat Pi hat W^T) = Pi.W",
         IDENTICALLY, "expand", breve_pairing_identity),
        ("left_star", "tr(M^T R hat W) = <(R^T M)_A, hat W> = 1/2 <R^T M - M^T R, hat W>",
         IDENTICALLY, "expand, general M, R", left_star_corrected),
        ("right_star", "tr(M^T hat W R) = <(M R^T)_A, hat W> = 1/2 <M R^T - R M^T, hat W>",
         IDENTICALLY, "expand, general M, R", right_star_corrected),
        ("kinetic_trace", "1/2 tr(hat W J hat W^T) = 1/2 W^T I W, I = tr(J) Id - J",
         IDENTICALLY, "expand, general symmetric J", kinetic_trace_identity),
        ("column_form", "vee(R D^T - D R^T) = -sum_i alpha_i x df/dalpha_i", IDENTICALLY,
         "arbitrary f(R)", column_form_identity),
        ("reduction", "kinetic L(R1, R1 R, R1 Gamma, ...) = kinetic l (SO(3)-invariance)",
         ON_SO3, "R1 = quaternion rotation; " + gb, lambda: reduction_invariance(d)),
        ("antisymmetry", "{F, H} = -{H, F} (arbitrary F, H)", IDENTICALLY,
         "undefined functions", bracket_antisymmetry),
        ("leibniz", "{F G, H} = F{G, H} + G{F, H}", IDENTICALLY, "undefined functions",
         bracket_leibniz),
        ("structure_antisymmetry", "B_ij = {z_i, z_j} = -B_ji", IDENTICALLY, "expand",
         structure_antisymmetry),
        ("jacobi", "Jacobi identity on all 1330 triples of coordinates", IDENTICALLY,
         "expand", jacobi_all_triples),
        ("casimir", "{C, z_k} = 0 for all 21 coordinates, C = |Pi1 + R Pi2|^2", ON_SO3, gb,
         lambda: casimir_commutes(d)),
        ("self_bracket", "{H, H} = 0", IDENTICALLY, "expand", lambda: hamiltonian_self_bracket(d)),
        ("energy", "dH/dt = 0 along zdot = {z, H}", IDENTICALLY, "expand",
         lambda: energy_conserved(d)),
        ("casimir_flow", "dC/dt = 0 along zdot = {z, H}", ON_SO3, gb,
         lambda: casimir_conserved(d)),
        ("orthogonality", "d/dt(R^T R) = 0 along the flow", ON_SO3, gb,
         lambda: orthogonality_preserved(d)),
        ("legendre_inverse", "FL^-1 o FL = id (Omega1, Omega2, Gammadot), K = I^-1",
         IDENTICALLY, "K = adj(I)/det(I), denominators cleared", lambda: legendre_roundtrip(d)),
        ("ep_hamilton", "Euler-Poincare equations = Hamilton's equations through FL",
         IDENTICALLY, "pull back {z, H} by FL with K = adj(I)/det(I)",
         lambda: ep_equals_hamilton(d)),
        ("lambda_jacobi", "bracket in (R, Lambda1, Pi2, Gamma, P) satisfies Jacobi",
         IDENTICALLY, "push-forward of the structure matrix", lambda: lambda_jacobi(d)),
        ("lambda_hamiltonian", "H in Lambda variables = Maciejewski's form", IDENTICALLY,
         "expand", lambda: lambda_hamiltonian_maciejewski(d)),
    ]


def run_row(key: str, identity: str, expected: str, method: str, fn: Check) -> Row:
    t0 = time.perf_counter()
    status = classify(fn())
    return Row(key, identity, status, expected, method, time.perf_counter() - t0)


def verify(d: DerivedSystem, only: list[str] | None = None) -> list[Row]:
    """Run every check (or those named in ``only``)."""
    return [run_row(*c) for c in checks(d) if only is None or c[0] in only]


__all__ = ["FAILS", "IDENTICALLY", "ON_SO3", "Row", "checks", "verify", "zero_identically",
           "gradient", "QUATERNION"]
