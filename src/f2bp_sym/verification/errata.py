"""The paper's printed results against the derivation: ``generated/errata.md``.

Every entry compares a transcription (:mod:`.paper`) with the derived object by an exact
computation. For a difference it also records the corrected form, verified equal to the
derived one, and, where it tells something, which identity the printed version violates.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from ..definitions import state as s
from ..definitions.algebra import expand
from ..definitions.bodies import J_from_inertia, inertia_from_J
from ..definitions.so3 import antisym, bracket, gradient, hat, matrix_gradient, trace_pairing, vee
from ..derivation.euler_poincare import euler_poincare
from ..derivation.hamilton import hamilton_equations
from ..derivation.potential import mutual_potential
from ..derivation.system import DerivedSystem
from . import paper
from .identities import clear_delta, inverse_inertia_subs, legendre_map
from .structured import Form, Prose
from .witness import find_witness
from .zero import IDENTICALLY, classify, zero_identically, zero_on_so3

#: verdicts: the printed mathematics is right / wrong; "notation": the printed text is not
#: the mathematics as written (a misprint of notation) but the mathematics behind it is
#: confirmed by the computation named in the entry
AGREES, DIFFERS, NOTATION = "agrees", "differs", "notation"


@dataclass(frozen=True)
class Erratum:
    label: str  # \label in the LaTeX source, or section and nearby text
    where: str
    verdict: str
    printed: Form | Prose  # the printed form, from the expression the check uses
    derived: Form | Prose  # the derived (correct) form, likewise; Prose only for wording
    check: str  # the computation that decides, with its outcome
    seconds: float = 0.0
    witness: str = ""  # for "differs": an exact rational point where the printed form fails


def witness_text(residuals, so3: bool, what: str = "printed - derived") -> str:
    """``witness: ...`` for a list of residuals that are not all zero (on SO(3) when
    ``so3``): the rational point and the non-zero component, exactly. Raises if no tried
    point shows a non-zero value (a "differs" without a witness is not reported)."""
    w = find_witness([expand(e) for e in residuals], so3)
    if w is None:
        raise ValueError(f"no rational witness found for a claimed difference ({what})")
    return w.text(what)


def _zero(exprs, so3: bool = True) -> bool:
    exprs = [e for e in (exprs if isinstance(exprs, list | tuple) else list(exprs))]
    return all(zero_identically(e) or (so3 and zero_on_so3(e)) for e in exprs)


def nonzero_at_rational_point(e: sp.Expr, seed: int = 7) -> bool:
    """Exact evaluation at one rational point (R a rational rotation, inertia positive): a
    non-zero value proves that ``e`` is not identically zero (on SO(3))."""
    import random

    from ..definitions.orthogonality import quaternion_rotation

    rnd = random.Random(seed)
    q = [sp.Rational(rnd.randint(1, 9), rnd.randint(1, 9)) for _ in range(4)]
    Rq = quaternion_rotation(tuple(q))
    sub = dict(zip(list(s.R), list(Rq), strict=True))
    for x in sorted(e.free_symbols - set(s.R), key=lambda x: x.name):
        sub[x] = sp.Rational(rnd.randint(1, 30), rnd.randint(1, 7))
    for I in (s.I1, s.I2):  # a symmetric positive definite inertia: diagonally dominant
        for i in range(3):
            sub[I[i, i]] = sp.Integer(50 + 10 * i)
    return sp.nsimplify(e.xreplace(sub)) != 0


def _nc_zero(e: sp.Expr, inverses: list[tuple[sp.Symbol, sp.Symbol]]) -> bool:
    """Zero test in the free algebra of non-commuting symbols with ``Ainv*A = A*Ainv = 1``.

    An identity that holds in this word algebra holds for all invertible matrices (any group).
    """
    e = sp.expand(e)
    for _ in range(8):
        for a, ai in inverses:
            e = sp.expand(e.subs(ai * a, 1).subs(a * ai, 1))
    return e == 0


_NC = sp.symbols("A Ainv B Bdot Wone Wtwo S Sdot Stwo r rdot Lam", commutative=False)


def isolate_fixes(names: list[str], holds: Callable[[frozenset[str]], bool]) -> str:
    """Apply every combination of the named fixes, smallest first, and report which make
    the identity hold: the outcome of each combination and the minimal ones (no proper
    subset of a minimal combination holds)."""
    import itertools

    outcome = {}
    for k in range(len(names) + 1):
        for combo in itertools.combinations(names, k):
            outcome[frozenset(combo)] = holds(frozenset(combo))
    minimal = [c for c, ok in outcome.items() if ok and not any(
        outcome[o] for o in outcome if o < c)]

    def show(c):
        return " + ".join(n for n in names if n in c) or "no fix"

    parts = [f"{show(c)} {_ok(ok, 'holds', 'fails')}" for c, ok in outcome.items()]
    mins = "; ".join(show(c) for c in minimal) or "none"
    return f"fixes applied one combination at a time: {', '.join(parts)}; minimal: {mins}"


def _diff(a: sp.Matrix, b: sp.Matrix) -> list[sp.Expr]:
    return [expand(x - y) for x, y in zip(a, b, strict=True)]


def printed_form(form: sp.Basic, explicit: dict, target, so3: bool, what: str,
                 scalars: dict | None = None, lhs: sp.Basic | None = None, note: str = "",
                 zero=None) -> Form:
    """The column ``lhs = form`` (a :class:`~.structured.Form`) after proving that ``form``,
    with its matrix symbols replaced by ``explicit`` (and scalar symbols by ``scalars``),
    equals ``target`` (the expression a verdict is computed from; on SO(3) when ``so3``).
    Raises ``ValueError`` naming ``what`` otherwise, so a column can only show the expression
    that was checked. ``zero`` replaces the exact zero test (e.g. in a free algebra)."""
    return chain_form(lhs, [(form, target)], explicit, so3, what, scalars, zero, note)


def chain_form(lhs, chain, explicit, so3: bool, what: str, scalars=None, zero=None,
               note: str = "") -> Form:
    """``lhs = e_1 = e_2 = ...`` for ``chain = [(e_k, target_k), ...]``, each ``e_k`` proved
    equal to its ``target_k`` (:func:`~.structured.printed_form`)."""
    from .structured import printed_form as _checked

    return _checked(lhs, chain, explicit, so3, what, scalars, zero, note)


def _nc_test(inverses):
    return lambda e: _nc_zero(e, inverses)


def _vocab(V: sp.Expr):
    """Matrix symbols of the printed columns and the explicit matrices they stand for (state
    vectors, inertia, their inverses, hats, and for the potential ``V`` (arbitrary or
    derived) its gradient and the note's sum over the columns alpha_i of R)."""
    from types import SimpleNamespace

    from .structured import Named

    ms = sp.MatrixSymbol
    n = SimpleNamespace(
        G=ms(r"\Gamma", 3, 1), R=ms("R", 3, 3), P=ms("P", 3, 1), Pi1=ms(r"\Pi_1", 3, 1),
        Pi2=ms(r"\Pi_2", 3, 1), Om1=ms(r"\Omega_1", 3, 1), Om2=ms(r"\Omega_2", 3, 1),
        Gd=ms(r"\dot\Gamma", 3, 1), I1=ms(r"\mathbb{I}_1", 3, 3), I2=ms(r"\mathbb{I}_2", 3, 3),
        K1=ms(r"\mathbb{I}_1^{-1}", 3, 3), K2=ms(r"\mathbb{I}_2^{-1}", 3, 3),
        dVdG=Named(r"\frac{\partial V}{\partial\Gamma}", 3, 1),
        CS=Named(r"\sum_i\alpha_i\times\frac{\partial V}{\partial\alpha_i}", 3, 1),
        m=sp.Symbol("m", positive=True), V=sp.Symbol("V", real=True))
    n.explicit = {n.G: s.Gamma, n.R: s.R, n.P: s.P, n.Pi1: s.Pi1, n.Pi2: s.Pi2,
                  n.Om1: s.Omega1, n.Om2: s.Omega2, n.Gd: s.Gammadot, n.I1: s.I1, n.I2: s.I2,
                  n.K1: s.K1, n.K2: s.K2, n.dVdG: gradient(V, s.Gamma),
                  n.CS: paper.column_sum(V)}
    n.scalars = {n.m: s.m_red, n.V: V}
    return n


def _lhs(name: str, rows: int = 3, cols: int = 1):
    """A left side printed verbatim (a label: it is not part of the check)."""
    from .structured import Named

    return Named(name, rows, cols)


def _appendix_symbols():
    """Matrix symbols of the appendix forms and their explicit matrices."""
    from ..definitions.algebra import Norm3

    Gm, Rm = sp.MatrixSymbol(r"\Gamma", 3, 1), sp.MatrixSymbol("R", 3, 3)
    hG = sp.MatrixSymbol(r"\hat\Gamma", 3, 3)
    I1m, I2m = (sp.MatrixSymbol(rf"\mathbb{{I}}_{k}", 3, 3) for k in (1, 2))
    expl = {Gm: s.Gamma, Rm: s.R, hG: hat(s.Gamma), I1m: s.I1, I2m: s.I2}
    return Gm, Rm, hG, I1m, I2m, Norm3(*s.Gamma), expl


def _prose(text: str, why: str) -> Prose:
    return Prose(r"\text{" + text + "}", why)


#: _generic's results per derived system (id -> (system, results)): entries() is called once
#: per erratum by the derivation's worker pool, and the equations take seconds to derive
_GENERIC: dict[int, tuple[DerivedSystem, tuple]] = {}


def _generic(d: DerivedSystem):
    """EP and Hamilton equations for an arbitrary potential V(R, Gamma) (computed once per
    derived system and process)."""
    hit = _GENERIC.get(id(d))
    if hit is not None and hit[0] is d:
        return hit[1]
    V = paper.V_GENERIC
    lkin = expand(d.l + d.V)
    ep = euler_poincare(lkin - V)
    rhs = hamilton_equations(d.leg.H_kinetic + V)
    _GENERIC[id(d)] = (d, (V, lkin, ep, rhs))
    return V, lkin, ep, rhs


def _ok(flag: bool, yes: str, no: str) -> str:
    return yes if flag else no


def entries(d: DerivedSystem | None) -> list[Callable[[], Erratum]]:
    """The entries, in report order, each a callable computing its :class:`Erratum`. With
    ``d=None`` only the first ones, the algebra of section 2 that needs no derived system
    (:data:`N_ALGEBRA` of them: the fast local tests recompute these)."""
    R = s.R
    out: list[Callable[[], Erratum]] = []

    def add(fn):
        out.append(fn)
        return fn

    # ------------------------------------------------------------------------ section 2
    @add
    def in_tens():
        J = s.symmetric_matrix("J")
        Isym = s.symmetric_matrix("I")
        ok = _zero(list(J_from_inertia(inertia_from_J(J)) - J), so3=False)
        Im, Jm = sp.MatrixSymbol(r"\mathbb{I}", 3, 3), sp.MatrixSymbol(r"\mathbb{J}", 3, 3)
        Id = sp.MatrixSymbol(r"\mathrm{Id}", 3, 3)
        col_i = printed_form(sp.Trace(Jm) * Id - Jm, {Jm: J, Id: sp.eye(3)}, inertia_from_J(J),
                             False, "in_tens, I(J)", lhs=Im)
        col_j = printed_form(sp.Trace(Im) * Id / 2 - Im, {Im: Isym, Id: sp.eye(3)},
                             J_from_inertia(Isym), False, "in_tens, J(I)", lhs=Jm)
        return Erratum("in_tens", "section 2", _ok(ok, AGREES, DIFFERS), col_i, col_i + col_j,
                       "inverse map J(I(J)) = J identically: " + _ok(ok, "holds", "fails")
                       + "; kinetic identity: verification row kinetic_trace")

    @add
    def hat_map():
        from .structured import Cross, Hat, NamedScalar

        w = sp.Matrix(sp.symbols("w1:4"))
        x = sp.Matrix(sp.symbols("x1:4"))
        ok = _zero(list(paper.hat_as_printed(w) - hat(w)), so3=False)
        ok2 = _zero(list(hat(w) * x - w.cross(x)), so3=False)
        Om, xm = sp.MatrixSymbol(r"\Omega", 3, 1), sp.MatrixSymbol("x", 3, 1)
        comps = sp.Matrix([NamedScalar(rf"\Omega_{k}") for k in (1, 2, 3)])
        col_p = printed_form(sp.ImmutableMatrix(paper.hat_as_printed(comps)),
                             dict(zip(comps, w, strict=True)), paper.hat_as_printed(w), False,
                             "hat map, printed", lhs=Hat(Om))
        col_d = printed_form(Cross(Om, xm), {Om: w, xm: x}, hat(w) * x, False,
                             "hat map, derived", lhs=Hat(Om) * xm)
        return Erratum("section 2, hat map", "section 2", _ok(ok and ok2, AGREES, DIFFERS),
                       col_p, col_d,
                       "printed matrix = hat, and hat(w) x = w cross x: "
                       + _ok(ok and ok2, "holds", "fails"))

    @add
    def commutator():
        from .structured import Cross, Hat

        a, b = sp.Matrix(sp.symbols("a1:4")), sp.Matrix(sp.symbols("b1:4"))
        lhs, printed_rhs = bracket(hat(a), hat(b)), a.cross(b)
        typed = lhs.shape == printed_rhs.shape
        hatted = _zero(list(lhs - hat(printed_rhs)), so3=False)
        verdict = (AGREES if typed and _zero(list(lhs - printed_rhs), so3=False)
                   else NOTATION if hatted else DIFFERS)
        Om, La = sp.MatrixSymbol(r"\Omega", 3, 1), sp.MatrixSymbol(r"\Lambda", 3, 1)
        col_d = printed_form(Hat(Cross(Om, La)), {Om: a, La: b}, lhs, False,
                             "[hat a, hat b], derived", lhs=Hat(Om) * Hat(La) - Hat(La) * Hat(Om))
        return Erratum("section 2, 'For further reference'", "section 2", verdict,
                       _prose(r"$[\hat\Omega, \hat\Lambda] = \Omega\times\Lambda$",
                              "notation: the printed identity equates a 3x3 matrix with a "
                              "vector, so it is no expression; its hatted reading is the "
                              "derived column"), col_d,
                       f"the printed identity equates a {lhs.shape[0]}x{lhs.shape[1]} matrix "
                       f"with a {printed_rhs.shape[0]}x{printed_rhs.shape[1]} vector; the "
                       f"hatted form [hat a, hat b] = hat(a x b) {_ok(hatted, 'holds', 'fails')}"
                       " identically (also verification row so3_commutator)")

    @add
    def breve():
        from .structured import Dot, Hat, NamedScalar

        p, w = sp.Matrix(sp.symbols("p1:4")), sp.Matrix(sp.symbols("w1:4"))
        half = sp.Rational(1, 2)
        first, second = half * trace_pairing(hat(p), hat(w)), half * (hat(p) * hat(w).T).trace()
        ok = _zero([first - p.dot(w), second - p.dot(w)], so3=False)
        Pm, Om = sp.MatrixSymbol(r"\Pi", 3, 1), sp.MatrixSymbol(r"\Omega", 3, 1)
        ex = {Pm: p, Om: w}
        lhs = NamedScalar(r"\langle\breve\Pi,\hat\Omega\rangle")
        col_p = chain_form(lhs, [(sp.Trace(Hat(Pm).T * Hat(Om)) / 2, first),
                                 (sp.Trace(Hat(Pm) * Hat(Om).T) / 2, second)], ex, False,
                           "breve map, printed")
        col_d = chain_form(lhs, [(Dot(Pm, Om), p.dot(w))], ex, False, "breve map, derived")
        return Erratum("section 2, breve map", "section 2", _ok(ok, AGREES, DIFFERS),
                       col_p, col_d, "expand: " + _ok(ok, "holds", "fails"))

    def _star(label, left):
        from .structured import Antisym, Dot, Hat, Named, Pairing, Vee

        M = sp.Matrix(3, 3, sp.symbols("M1:10"))
        Q = sp.Matrix(3, 3, sp.symbols("Q1:10"))
        w = sp.Matrix(sp.symbols("w1:4"))
        W = hat(w)
        if left:
            lhs, X = trace_pairing(M, Q * W), Q.T * M
        else:
            lhs, X = trace_pairing(M, W * Q), M * Q.T
        chain = _zero([lhs - trace_pairing(X, W), lhs - trace_pairing(antisym(X), W)], False)
        last = _zero([lhs - trace_pairing(X - X.T, W)], False)
        half = _zero([lhs - trace_pairing(X - X.T, W) / 2], False)
        verdict = AGREES if (chain and last) else DIFFERS
        wit = "" if last else witness_text([lhs - trace_pairing(X - X.T, W)], False,
                                           "left side - last printed side")
        # <A, B> is tr(A^t B) here (the factor does not matter: the same on both sides)
        Mm, Rm, Om = Named(r"\hat M", 3, 3), sp.MatrixSymbol("R", 3, 3), \
            sp.MatrixSymbol(r"\Omega", 3, 1)
        Mg = sp.MatrixSymbol("M", 3, 3)
        ex = {Mm: M, Mg: M, Rm: Q, Om: w}
        Xm = Rm.T * Mm if left else Mm * Rm.T
        Xg = Rm.T * Mg if left else Mg * Rm.T
        first = Pairing(Mm, Rm * Hat(Om)) if left else Pairing(Mm, Hat(Om) * Rm)
        col_p = chain_form(first, [(Pairing(Antisym(Xm), Hat(Om)), trace_pairing(antisym(X), W)),
                                   (Pairing(Xm - Xm.T, Hat(Om)), trace_pairing(X - X.T, W))],
                           ex, False, f"{label}, printed")
        tr = sp.Trace(Mg.T * Rm * Hat(Om)) if left else sp.Trace(Mg.T * Hat(Om) * Rm)
        steps = [(Pairing(Antisym(Xg), Hat(Om)), lhs), (Pairing(Xg - Xg.T, Hat(Om)) / 2, lhs)]
        if left:
            steps.append((Dot(Vee(Xg - Xg.T), Om), lhs))
        col_d = chain_form(tr, steps, ex, False, f"{label}, derived",
                           note=r"\langle A, B\rangle = \mathrm{tr}(A^tB)"
                                r"\text{; any multiple gives the same factor}")
        return Erratum(label, "section 2", verdict, col_p, col_d,
                       f"trace pairing, general M and R: the chain up to the antisymmetric part "
                       f"{_ok(chain, 'holds', 'fails')}; the last equality "
                       f"{_ok(last, 'holds', 'fails (off by a factor 2)')}; with 1/2 it "
                       f"{_ok(half, 'holds', 'fails')} (the same pairing on both sides, so the "
                       "factor does not depend on which multiple of tr(A^t B) <.,.> is)",
                       witness=wit)

    add(lambda: _star("left_star", True))
    add(lambda: _star("right_star", False))

    @add
    def dot_o_and_g():
        from .structured import NamedScalar

        A, Ai, B, _, W1, W2, _, _, _, r, rd, _ = _NC  # R1 = A, R2 = B, R1dot = A W1, ...
        dAi = -Ai * (A * W1) * Ai  # d/dt(A^-1)
        Rrel = Ai * B
        d_rel, d_gam = dAi * B + Ai * (B * W2), dAi * r + Ai * rd
        printed_r, printed_g = Rrel * W2 - W1 * Rrel, Ai * rd - W1 * (Ai * r)
        ok1 = _nc_zero(d_rel - printed_r, [(A, Ai)])
        ok2 = _nc_zero(d_gam - printed_g, [(A, Ai)])
        # the columns in non-commuting symbols printed as the note's (R, Gamma = R1^-1 r)
        nc = {n: NamedScalar(n, commutative=False) for n in (
            "R", r"\Gamma", r"R_1^{-1}", "R_2", r"\hat\Omega_1", r"\hat\Omega_2",
            r"\dot{\mathbf r}", r"\mathbf r")}
        ex = {nc["R"]: Rrel, nc[r"\Gamma"]: Ai * r, nc[r"R_1^{-1}"]: Ai, nc["R_2"]: B,
              nc[r"\hat\Omega_1"]: W1, nc[r"\hat\Omega_2"]: W2, nc[r"\dot{\mathbf r}"]: rd,
              nc[r"\mathbf r"]: r}
        zero = _nc_test([(A, Ai)])
        Wn1, Wn2, Rn, Gn = nc[r"\hat\Omega_1"], nc[r"\hat\Omega_2"], nc["R"], nc[r"\Gamma"]
        rel_p = Rn * Wn2 - Wn1 * Rn
        gam_p = nc[r"R_1^{-1}"] * nc[r"\dot{\mathbf r}"] - Wn1 * Gn
        dR, dG = NamedScalar(r"\dot R"), NamedScalar(r"\dot\Gamma")
        col_p = (printed_form(rel_p, ex, printed_r, False, "dot-O-and-G, printed R", lhs=dR,
                              zero=zero)
                 + printed_form(gam_p, ex, printed_g, False, "dot-O-and-G, printed Gamma",
                                lhs=dG, zero=zero))
        dRn = NamedScalar(r"\frac{d}{dt}(R_1^{-1}R_2)")
        dGn = NamedScalar(r"\frac{d}{dt}(R_1^{-1}\mathbf r)")
        col_d = (printed_form(rel_p, ex, d_rel, False, "dot-O-and-G, derived R", lhs=dRn,
                              zero=zero)
                 + printed_form(gam_p, ex, d_gam, False, "dot-O-and-G, derived Gamma",
                                lhs=dGn, zero=zero))
        return Erratum("dot-O-and-G (and rel_R)", "section 2", _ok(ok1 and ok2, AGREES, DIFFERS),
                       col_p, col_d,
                       "differentiated with R_i' = R_i hat(Omega_i), d(R^-1) = -R^-1 dR R^-1, in "
                       "the free algebra of invertible matrices: " + _ok(ok1 and ok2, "holds",
                                                                       "fails"))

    def _so3_vectors():
        """R (nine symbols, results reduced on SO(3)), and vectors w, r, rdot, sigma,
        sigmadot of R^3 (hat w, hat sigma in so(3))."""
        return (s.R, *(sp.Matrix(sp.symbols(f"{n}1:4", real=True))
                       for n in ("w", "r", "rd", "sig", "sigd")))

    @add
    def theorem_gamma():
        # 3x3 matrices: R1 in SO(3), R1dot = R1 hat(w); r, rdot in R^3
        R1, w, r, rd, _, _ = _so3_vectors()
        W1 = hat(w)
        target = lambda G: R1.T * rd - W1 * G  # noqa: E731  (eq. dot-O-and-G for Gamma)
        g_printed, g_fixed = R1 * r, R1.T * r
        res_printed = list((R1 * W1) * r + R1 * rd - target(g_printed))  # d/dt(R1 r)
        res_fixed = list((R1 * W1).T * r + R1.T * rd - target(g_fixed))  # d/dt(R1^t r)
        ok = _zero(res_printed)
        okf = _zero(res_fixed)
        R1m, rm = sp.MatrixSymbol("R_1", 3, 3), sp.MatrixSymbol(r"\mathbf{r}", 3, 1)
        ex = {R1m: R1, rm: r}
        lhs = _lhs(r"\Gamma")
        col_p = printed_form(R1m * rm, ex, g_printed, False, "Theorem 2.1 Gamma, printed",
                             lhs=lhs)
        col_d = printed_form(R1m.T * rm, ex, g_fixed, False, "Theorem 2.1 Gamma, derived",
                             lhs=lhs, note=r"R_1^t = R_1^{-1}\text{ on }SO(3)")
        return Erratum("EL_full_two (statement: Gamma(t) = R_1(t) r(t))", "section 2, Theorem 2.1",
                       _ok(ok, AGREES, DIFFERS), col_p, col_d,
                       "3x3 matrices, R1 on SO(3), R1dot = R1 hat(w): d/dt(R1 r) = R1 hat(w) r "
                       "+ R1 rdot against eq. dot-O-and-G's R1^-1 rdot - hat(w) Gamma: "
                       + _ok(ok, "holds", "fails on SO(3)") + "; with Gamma = R1^t r: "
                       + _ok(okf, "holds", "fails"),
                       witness=witness_text(res_printed, True, "d/dt(R1 r) - (R1^t rdot - "
                                            "hat(w) R1 r)") if not ok else "")

    def _variation(bracket_order):
        """delta(R^-1 Rdot) - (sigmadot^ + [first, second]) for R on SO(3), Rdot = R hat(w),
        delta R = R hat(sig), delta Rdot = d/dt(delta R) = Rdot hat(sig) + R hat(sigd); also
        the column vocabulary (hat Omega, hat Sigma, its time derivative) and both sides."""
        R, w, _, _, sg, sgd = _so3_vectors()
        W, S, Sd = hat(w), hat(sg), hat(sgd)
        Rdot, dR = R * W, R * S
        dRdot = Rdot * S + R * Sd
        dW = dR.T * Rdot + R.T * dRdot  # delta(R^t Rdot), R^-1 = R^t on SO(3)
        want = Sd + (W * S - S * W if bracket_order == "WS" else S * W - W * S)
        res = list(dW - want)
        Wm, Sm = sp.MatrixSymbol(r"\hat\Omega_i", 3, 3), sp.MatrixSymbol(r"\hat\Sigma_i", 3, 3)
        Sdm = sp.MatrixSymbol(r"\dot{\hat\Sigma}_i", 3, 3)
        return _zero(res), res, (Wm, Sm, Sdm, {Wm: W, Sm: S, Sdm: Sd}), dW, want

    @add
    def variation_statement():
        ok, res, (Wm, Sm, Sdm, ex), dW, want = _variation("WS")
        form = Sdm + Wm * Sm - Sm * Wm
        col_p = printed_form(form, ex, want, False, "variations, printed",
                             lhs=_lhs(r"\delta\hat\Omega_i", 3, 3))
        col_d = printed_form(form, ex, dW, True, "variations, derived",
                             lhs=_lhs(r"\delta(R_i^{-1}\dot R_i)", 3, 3),
                             note=r"\hat\Sigma_i = R_i^{-1}\delta R_i")
        return Erratum("EL_full_two (iii): variations", "section 2, Theorem 2.1",
                       _ok(ok, AGREES, DIFFERS), col_p, col_d,
                       "3x3 matrices, R_i on SO(3), hat(Omega_i), hat(Sigma_i) in so(3): "
                       + _ok(ok, "holds on SO(3)", "fails"),
                       witness=witness_text(res, True, "delta(R^t Rdot) - printed right side")
                       if not ok else "")

    @add
    def variation_proof():
        ok, res, (Wm, Sm, Sdm, ex), dW, want = _variation("SW")
        col_p = printed_form(Sdm + Sm * Wm - Wm * Sm, ex, want, False, "variation proof, printed",
                             lhs=_lhs(r"\delta\hat\Omega_i", 3, 3))
        col_d = printed_form(Sdm + Wm * Sm - Sm * Wm, ex, dW, True, "variation proof, derived",
                             lhs=_lhs(r"\delta\hat\Omega_i", 3, 3))
        return Erratum("proof of Theorem 2.1, last line of the variation of Omega_i",
                       "section 2, proof", _ok(ok, AGREES, DIFFERS), col_p, col_d,
                       "the same computation (3x3 matrices on SO(3)) with the commutator "
                       "reversed: " + _ok(ok, "holds", "fails on SO(3)")
                       + " (sign slip in the last step)",
                       witness=witness_text(res, True, "delta(R^t Rdot) - printed right side")
                       if not ok else "")

    @add
    def d_gama():
        from .structured import NamedScalar

        A, Ai, B, _, _, _, S, _, S2, r, _, lam = _NC  # delta R1 = R1 S, delta r = R1 Lam
        dAi = -Ai * (A * S) * Ai
        var_g, var_r = dAi * r + Ai * (A * lam), dAi * B + Ai * (B * S2)
        printed_g, printed_r = lam - S * (Ai * r), (Ai * B) * S2 - S * (Ai * B)
        ok = _nc_zero(var_g - printed_g, [(A, Ai)])
        ok2 = _nc_zero(var_r - printed_r, [(A, Ai)])
        nc = {n: NamedScalar(n, commutative=False)
              for n in (r"\Lambda", r"\hat\Sigma_1", r"\hat\Sigma_2", r"\Gamma", "R")}
        ex = {nc[r"\Lambda"]: lam, nc[r"\hat\Sigma_1"]: S, nc[r"\hat\Sigma_2"]: S2,
              nc[r"\Gamma"]: Ai * r, nc["R"]: Ai * B}
        zero = _nc_test([(A, Ai)])
        S1n, S2n, Gn, Rn = (nc[k] for k in (r"\hat\Sigma_1", r"\hat\Sigma_2", r"\Gamma", "R"))
        fg, fr = nc[r"\Lambda"] - S1n * Gn, Rn * S2n - S1n * Rn
        dG, dR = NamedScalar(r"\delta\Gamma"), NamedScalar(r"\delta R")

        def col(tg, tr, what):
            return (printed_form(fg, ex, tg, False, f"d_gama, {what}", lhs=dG, zero=zero)
                    + printed_form(fr, ex, tr, False, f"delta R, {what}", lhs=dR, zero=zero))

        return Erratum("d_gama (and delta R)", "section 2, proof", _ok(ok and ok2, AGREES, DIFFERS),
                       col(printed_g, printed_r, "printed"), col(var_g, var_r, "derived"),
                       "computed in the free algebra of invertible matrices: "
                       + _ok(ok and ok2, "holds", "fails"))

    @add
    def t_vector_forms():
        from .structured import Named, Vee

        Dm = sp.Matrix(3, 3, sp.symbols("D1:10"))
        T1 = vee(R * Dm.T - Dm * R.T)
        T2 = vee(R.T * Dm - Dm.T * R)
        colsum = sp.zeros(3, 1)
        for i in range(3):
            colsum += R[:, i].cross(Dm[:, i])
        ok1 = _zero(list(T1 - colsum), False)
        ok1n = _zero(list(T1 + colsum), False)
        ok2 = _zero(list(T2 + colsum))
        ok2c = _zero(list(T2 - R.T * colsum))
        names = ["sign of the sum", "R^t before the sum"]

        def t_fixed(c, printed_sign):
            v = (-printed_sign if names[0] in c else printed_sign) * colsum
            return R.T * v if names[1] in c else v

        iso1 = isolate_fixes(names, lambda c: _zero(list(T1 - t_fixed(c, 1)), False))
        iso2 = isolate_fixes(names, lambda c: _zero(list(T2 - t_fixed(c, -1))))
        wit = "" if ok1 else witness_text(list(colsum - T1), False,
                                          "printed T1 - vee(R D^t - D R^t)")
        if ok1 and not ok2:
            wit = witness_text(list(-colsum - T2), True, "printed T2 - vee(R^t D - D^t R)")
        Rm = sp.MatrixSymbol("R", 3, 3)
        Dn = Named(r"\frac{\partial f}{\partial R}", 3, 3)
        cs_n = Named(r"\sum_i\alpha_i\times\frac{\partial f}{\partial\alpha_i}", 3, 1)
        ex = {Rm: R, Dn: Dm, cs_n: colsum}
        t1, t2 = sp.Symbol("T_1"), sp.Symbol("T_2")
        col_p = (printed_form(cs_n, ex, t_fixed(frozenset(), 1), False, "T1, printed", lhs=t1)
                 + printed_form(-cs_n, ex, t_fixed(frozenset(), -1), False, "T2, printed",
                                lhs=t2, note=r"\text{components of }\partial f/\partial\alpha_i"
                                r"\text{ printed in the order }(2, 1, 3)\text{: notation}"))
        col_d = (chain_form(t1, [(Vee(Rm * Dn.T - Dn * Rm.T), T1), (-cs_n, T1)], ex, False,
                            "T1, derived")
                 + chain_form(t2, [(Vee(Rm.T * Dn - Dn.T * Rm), T2), (Rm.T * cs_n, T2)], ex,
                              True, "T2, derived",
                              note=r"\partial f/\partial\alpha_i = (\partial_{\alpha_{i1}}f,"
                                   r"\partial_{\alpha_{i2}}f,\partial_{\alpha_{i3}}f)"))
        return Erratum("section 2, vector representation of T_1, T_2", "section 2",
                       _ok(ok1 and ok2, AGREES, DIFFERS), col_p, col_d,
                       f"general D = df/dR: printed T1 {_ok(ok1, 'holds', 'fails')}, "
                       f"-sum {_ok(ok1n, 'holds identically', 'fails')}; printed T2 "
                       f"{_ok(ok2, 'holds', 'fails even on SO(3)')}, R^t sum "
                       f"{_ok(ok2c, 'holds on SO(3)', 'fails')}; T1 {iso1}; T2 (on SO(3)) "
                       f"{iso2}; component order of df/dalpha_i misprinted (swapped first "
                       "two; notation, left in the printed column as a remark: every "
                       "computation here uses the gradient in the order "
                       "(d/dalpha_i1, d/dalpha_i2, d/dalpha_i3))", witness=wit)

    if d is None:
        return out
    V, lkin, ep, rhs = _generic(d)
    Om1 = sp.Matrix(d.leg.Omega1)
    cs = paper.column_sum(V)

    @add
    def red_lag():
        from .structured import SqNorm

        m = s.m_red
        v = s.Gammadot + s.Omega1.cross(s.Gamma)
        printed = ((s.Omega1.T * s.I1 * s.Omega1)[0] + (s.Omega2.T * s.I2 * s.Omega2)[0]) / 2 \
            + m / 2 * v.dot(v) - d.V
        ok = _zero([printed - d.l], False)
        from .structured import Cross, Dot

        n = _vocab(d.V)
        form = (Dot(n.Om1, n.I1 * n.Om1) / 2 + Dot(n.Om2, n.I2 * n.Om2) / 2
                + n.m / 2 * SqNorm(n.Gd + Cross(n.Om1, n.G)) - n.V)
        lhs = sp.Symbol("l")
        return Erratum("red-lag / red-l-vector", "section 2", _ok(ok, AGREES, DIFFERS),
                       printed_form(form, n.explicit, printed, False, "red-lag, printed",
                                    n.scalars, lhs=lhs),
                       printed_form(form, n.explicit, d.l, False, "red-lag, derived", n.scalars,
                                    lhs=lhs),
                       "L(Id, R, Gamma, hat W1, R hat W2, Gd + hat W1 Gamma) reduced on SO(3) "
                       "equals it: " + _ok(ok, "holds", "fails"))

    @add
    def ep_matrix():
        from .identities import ep_equals_hamilton
        from .structured import Hat, Named

        status = classify(ep_equals_hamilton(d))
        ok = status == IDENTICALLY
        # Theorem 2.1 (iv) for an arbitrary V, as the matrices ep.rhs*_matrix it is computed to
        n = _vocab(V)
        d1 = Named(r"\frac{\partial l}{\partial\Omega_1}", 3, 1)
        d2 = Named(r"\frac{\partial l}{\partial\Omega_2}", 3, 1)
        D = Named(r"\frac{\partial l}{\partial R}", 3, 3)
        ex = {**n.explicit, d1: ep.dl_dOmega1, d2: ep.dl_dOmega2, D: ep.dl_dR}
        W1, W2 = Hat(n.Om1), Hat(n.Om2)
        f1 = Hat(d1) * W1 - W1 * Hat(d1) + n.R * D.T - D * n.R.T
        f2 = Hat(d2) * W2 - W2 * Hat(d2) + n.R.T * D - D.T * n.R
        l1 = _lhs(r"\frac{d}{dt}\widehat{\frac{\partial l}{\partial\Omega_1}}", 3, 3)
        l2 = _lhs(r"\frac{d}{dt}\widehat{\frac{\partial l}{\partial\Omega_2}}", 3, 3)

        def col(what, note=""):
            return (printed_form(f1, ex, ep.rhs1_matrix, False, f"Theorem 2.1 (iv) 1, {what}",
                                 lhs=l1)
                    + printed_form(f2, ex, ep.rhs2_matrix, False, f"Theorem 2.1 (iv) 2, {what}",
                                   lhs=l2, note=note))

        return Erratum("ELequations (Theorem 2.1 (iv))", "section 2", _ok(ok, AGREES, DIFFERS),
                       col("printed"),
                       col("derived", r"\partial l/\partial R\text{ with the pairing }"
                                      r"\mathrm{tr}(A^tB)"),
                       "applied to l, pulled back from Hamilton's equations {z, H} through FL "
                       f"(the computation of verification row ep_hamilton): {status}; also the "
                       "Newton-Euler oracle test")

    @add
    def ep_vector():
        from .structured import Cross, Named

        pr = paper.ep_vector_printed(ep.dl_dOmega1, ep.dl_dOmega2, lkin - V)
        ok1 = _zero(_diff(pr["1"], ep.rhs1))
        ok2 = _zero(_diff(pr["2"], ep.rhs2))
        fix1 = ep.dl_dOmega1.cross(s.Omega1) - paper.column_sum(lkin - V)
        fix2 = ep.dl_dOmega2.cross(s.Omega2) + R.T * paper.column_sum(lkin - V)
        okf = _zero(_diff(fix1, ep.rhs1)) and _zero(_diff(fix2, ep.rhs2))
        names = ["sign of the sum", "R^t before the sum"]

        def fixed(c, k):
            return paper.ep_vector_printed(ep.dl_dOmega1, ep.dl_dOmega2, lkin - V,
                                           names[0] in c, names[1] in c)[k]

        iso = {k: isolate_fixes(names, lambda c, k=k, rhs=rhs: _zero(_diff(fixed(c, k), rhs)))
               for k, rhs in (("1", ep.rhs1), ("2", ep.rhs2))}
        wit = "" if ok1 and ok2 else witness_text(
            _diff(pr["1"], ep.rhs1) if not ok1 else _diff(pr["2"], ep.rhs2), True,
            f"printed - derived, eq. {1 if not ok1 else 2}")
        n = _vocab(V)
        d1 = Named(r"\frac{\partial l}{\partial\Omega_1}", 3, 1)
        d2 = Named(r"\frac{\partial l}{\partial\Omega_2}", 3, 1)
        csl = Named(r"\sum_i\alpha_i\times\frac{\partial l}{\partial\alpha_i}", 3, 1)
        ex = {**n.explicit, d1: ep.dl_dOmega1, d2: ep.dl_dOmega2,
              csl: paper.column_sum(lkin - V)}
        l1 = _lhs(r"\frac{d}{dt}\frac{\partial l}{\partial\Omega_1}")
        l2 = _lhs(r"\frac{d}{dt}\frac{\partial l}{\partial\Omega_2}")
        col_p = (printed_form(Cross(d1, n.Om1) + csl, ex, pr["1"], False, "ELeq-vector 1, printed",
                              lhs=l1)
                 + printed_form(Cross(d2, n.Om2) - csl, ex, pr["2"], False,
                                "ELeq-vector 2, printed", lhs=l2))
        col_d = (printed_form(Cross(d1, n.Om1) - csl, ex, ep.rhs1, True, "ELeq-vector 1, derived",
                              lhs=l1)
                 + printed_form(Cross(d2, n.Om2) + n.R.T * csl, ex, ep.rhs2, True,
                                "ELeq-vector 2, derived", lhs=l2))
        return Erratum("ELeq-vector", "section 2", _ok(ok1 and ok2, AGREES, DIFFERS),
                       col_p, col_d,
                       f"arbitrary V: printed eq. 1 {_ok(ok1, 'holds', 'fails')}, eq. 2 "
                       f"{_ok(ok2, 'holds', 'fails')} against vee of Theorem 2.1 (iv); the "
                       f"corrected forms {_ok(okf, 'hold on SO(3)', 'fail')}; eq. 1 "
                       f"{iso['1']}; eq. 2 {iso['2']}", witness=wit)

    @add
    def el_eq_here():
        from .structured import Cross

        pr = paper.ep_here_printed(V)
        ok1 = _zero(_diff(pr["1"], ep.rhs1))
        lhs1 = _zero(_diff(s.I1 * s.Omega1 + s.m_red * s.Gamma.cross(
            s.Gammadot + s.Omega1.cross(s.Gamma)), ep.dl_dOmega1), False)
        # eq. 2: I2 Omega2dot = d/dt(dl/dOmega2) since dl/dOmega2 = I2 Omega2
        ok2 = _zero(_diff(pr["2"], ep.rhs2))
        ok2c = _zero(_diff((s.I2 * s.Omega2).cross(s.Omega2) - R.T * cs, ep.rhs2))
        ok3 = _zero(_diff(pr["3"] * s.m_red, ep.rhs3))
        verdict = AGREES if (ok1 and ok2 and ok3 and lhs1) else DIFFERS
        bad = next((k for k, v in (("1", ok1), ("2", ok2), ("3", ok3)) if not v), None)
        wit = "" if bad is None else witness_text(
            _diff(pr["1"], ep.rhs1) if bad == "1" else _diff(pr["2"], ep.rhs2) if bad == "2"
            else _diff(pr["3"] * s.m_red, ep.rhs3), True, f"printed - derived, eq. {bad}")
        n = _vocab(V)
        ex, sc = n.explicit, n.scalars
        v = n.Gd + Cross(n.Om1, n.G)
        e1 = Cross(n.I1 * n.Om1, n.Om1) - n.m * Cross(Cross(v, n.G), n.Om1) + n.CS
        e3 = Cross(v, n.Om1) - n.dVdG / n.m
        lhs = [_lhs(r"\frac{d}{dt}\frac{\partial l}{\partial\Omega_1}"),
               _lhs(r"\mathbb{I}_2\dot\Omega_2"),
               _lhs(r"\frac{d}{dt}(\dot\Gamma + \Omega_1\times\Gamma)")]
        col_p = (printed_form(e1, ex, pr["1"], False, "EL-eq-here 1, printed", sc, lhs[0])
                 + printed_form(Cross(n.I2 * n.Om2, n.Om2) - n.CS, ex, pr["2"], False,
                                "EL-eq-here 2, printed", sc, lhs[1])
                 + printed_form(e3, ex, pr["3"], False, "EL-eq-here 3, printed", sc, lhs[2]))
        col_d = (printed_form(e1, ex, ep.rhs1, True, "EL-eq-here 1, derived", sc, lhs[0])
                 + printed_form(Cross(n.I2 * n.Om2, n.Om2) - n.R.T * n.CS, ex, ep.rhs2, True,
                                "EL-eq-here 2, derived", sc, lhs[1])
                 + printed_form(e3, ex, ep.rhs3 / s.m_red, True, "EL-eq-here 3, derived", sc,
                                lhs[2]))
        return Erratum("EL-eq-here", "section 2", verdict, col_p, col_d,
                       f"arbitrary V, against Theorem 2.1 (iv): eq. 1 {_ok(ok1, 'holds', 'fails')}"
                       f" (its left side is dl/dOmega1: {_ok(lhs1, 'holds', 'fails')}); eq. 2 "
                       f"{_ok(ok2, 'holds', 'fails')}, with R^t "
                       f"{_ok(ok2c, 'holds on SO(3)', 'fails')}"
                       f"; eq. 3 {_ok(ok3, 'holds', 'fails')}", witness=wit)

    # ------------------------------------------------------------------------ section 3
    @add
    def ham_2_b():
        from .structured import Cross, Dot, SqNorm

        FL, K = legendre_map(d), inverse_inertia_subs()
        E = lkin + d.V  # energy of a Lagrangian quadratic in the velocities
        ok = _zero([clear_delta(expand(d.H.xreplace(FL).xreplace(K) - E))], False)
        n = _vocab(d.V)
        energy = (Dot(n.Om1, n.I1 * n.Om1) / 2 + Dot(n.Om2, n.I2 * n.Om2) / 2
                  + n.m / 2 * SqNorm(n.Gd + Cross(n.Om1, n.G)) + n.V)
        col_d = printed_form(energy, n.explicit, E, False, "Ham_2_B, derived", n.scalars,
                             lhs=sp.Symbol(r"H \circ FL"))
        return Erratum("Ham_2_B", "section 3", _ok(ok, AGREES, DIFFERS),
                       Prose(r"H = \tfrac12\langle\pi_{R_1},\pi_{R_1}\rangle^*_1 + \tfrac12\langle"
                             r"\pi_{R_2},\pi_{R_2}\rangle^*_2 + \tfrac1{2m}p^2 + V",
                             "the unreduced H on T*SO(3) x T*SO(3) x T*R^3 with the dual "
                             "metrics, not transcribed: what it states (H is the energy) is "
                             "decided on the reduced H, derived column"), col_d,
                       "the derived reduced H at z = FL(q, qdot) equals l_kin + V: "
                       + _ok(ok, "holds", "fails"))

    for k, (lab, lhs, der) in enumerate((
        ("leg_1", r"\Pi_1", ep.dl_dOmega1),
        ("leg_2", r"\Pi_2", ep.dl_dOmega2),
        ("leg_3", r"P", ep.dl_dGammadot),
    )):
        printed = [
            s.I1 * s.Omega1 + s.m_red * s.Gamma.cross(s.Gammadot + s.Omega1.cross(s.Gamma)),
            s.I2 * s.Omega2,
            s.m_red * (s.Gammadot + s.Omega1.cross(s.Gamma)),
        ][k]

        def leg(k=k, lab=lab, lhs=lhs, der=der, printed=printed):
            from .structured import Cross

            ok = _zero(_diff(printed, der), False)
            n = _vocab(d.V)
            v = n.Gd + Cross(n.Om1, n.G)
            form = [n.I1 * n.Om1 + n.m * Cross(n.G, v), n.I2 * n.Om2, n.m * v][k]
            vel = [r"\Omega_1", r"\Omega_2", r"\dot\Gamma"][k]
            col_p = chain_form(_lhs(lhs), [(form, printed)], n.explicit, False,
                               f"{lab}, printed", n.scalars,
                               note=r"\text{printed as }\frac{d}{dt}\frac{\delta l}{\delta "
                                    + vel + r"}\text{: notation}")
            col_d = chain_form(_lhs(lhs), [(form, der)], n.explicit, False, f"{lab}, derived",
                               n.scalars, note=r"= \frac{\partial l}{\partial " + vel + "}")
            return Erratum(lab, "section 3", _ok(ok, NOTATION, DIFFERS), col_p, col_d,
                           "notation: the momentum is the derivative of l, not its time "
                           "derivative (d/dt misprinted); the printed right-hand side equals the "
                           "derived momentum dl/d(velocity): " + _ok(ok, "holds", "fails"),
                           witness="" if ok else witness_text(_diff(printed, der), False))
        add(leg)

    @add
    def ham_reduced():
        Hp = paper.hamiltonian_printed(d.V)
        ok = _zero([Hp - d.H], False)
        FL, K = legendre_map(d), inverse_inertia_subs()
        E = lkin + d.V
        # failure is proved by one exact rational point (delta_i = 1/det I_i there)
        from .identities import DELTA

        gap = (Hp.xreplace(FL).xreplace(K) - E).xreplace(
            {DELTA[0]: 1 / s.I1.det(), DELTA[1]: 1 / s.I2.det()})
        en = not nonzero_at_rational_point(gap)
        wit = "" if ok else witness_text([Hp - d.H], False, "printed H - derived H")
        iso = isolate_fixes(["sign of Gamma x P", "1/m for m"], lambda c: _zero(
            [paper.hamiltonian_printed(d.V, "sign of Gamma x P" in c, "1/m for m" in c) - d.H],
            False))
        # both columns printed from matrix expressions, each checked equal to the expression
        # the verdict uses (the transcription Hp, the derived d.H)
        from .structured import Scalar

        Pi1m, Pi2m, Pm = (sp.MatrixSymbol(n, 3, 1) for n in (r"\Pi_1", r"\Pi_2", "P"))
        hG = sp.MatrixSymbol(r"\hat\Gamma", 3, 3)
        K1m, K2m = (sp.MatrixSymbol(rf"\mathbb{{I}}_{k}^{{-1}}", 3, 3) for k in (1, 2))
        msym, Vsym = sp.Symbol("m", positive=True), sp.Symbol("V", real=True)

        def h_form(sign, mass):
            b = Pi1m + sign * hG * Pm
            return (Scalar(b.T * K1m * b) / 2 + Scalar(Pi2m.T * K2m * Pi2m) / 2
                    + mass * Scalar(Pm.T * Pm) / 2 + Vsym)

        expl = {Pi1m: s.Pi1, Pi2m: s.Pi2, Pm: s.P, hG: hat(s.Gamma), K1m: s.K1, K2m: s.K2}
        scal = {msym: s.m_red, Vsym: d.V}
        H = sp.Symbol("H")
        col_p = printed_form(h_form(1, msym), expl, Hp, False, "reduced Hamiltonian, printed",
                             scal, lhs=H)
        col_d = printed_form(h_form(-1, 1 / msym), expl, d.H, False,
                             "reduced Hamiltonian, derived", scal, lhs=H)
        return Erratum("section 3, reduced Hamiltonian", "section 3", _ok(ok, AGREES, DIFFERS),
                       col_p, col_d,
                       "printed H = derived H: " + _ok(ok, "holds", "fails")
                       + "; printed H at FL(q, qdot) = energy: "
                       + _ok(en, "holds", "fails (exact rational "
                                                          "counterexample)")
                       + "; " + iso, witness=wit)

    @add
    def bracket_def():
        from .structured import Hat, Named

        # the R-terms of {R_ij, H} with <A, B> = c tr(A^t B): the note defines c = 1/2 on
        # so(3); the bracket reproduces eq. R-dot-eq only if c = 1 (the Frobenius pairing)
        H1, H2 = gradient(d.H, s.Pi1), gradient(d.H, s.Pi2)
        Om2 = s.K2 * s.Pi2
        want = R * hat(Om2) - hat(Om1) * R  # eq. R-dot-eq with the derived velocities

        def r_bracket(c):
            return sp.Matrix(3, 3, lambda i, j: -c * trace_pairing(
                matrix_gradient(R[i, j], R), hat(H1) * R - R * hat(H2)))

        half = sp.Rational(1, 2)
        brackets = {c: r_bracket(c) for c in (half, sp.Integer(1))}
        res = {c: _diff(b, want) for c, b in brackets.items()}
        ok_note = _zero(res[half], False)
        ok_frob = _zero(res[sp.Integer(1)], False)
        # {R, H} = -c (hat(dH/dPi1) R - R hat(dH/dPi2)), since <E_ij, X> = c X_ij
        Rm = sp.MatrixSymbol("R", 3, 3)
        h1 = Named(r"\frac{\partial H}{\partial\Pi_1}", 3, 1)
        h2 = Named(r"\frac{\partial H}{\partial\Pi_2}", 3, 1)
        w1, w2 = sp.MatrixSymbol(r"\Omega_1", 3, 1), sp.MatrixSymbol(r"\Omega_2", 3, 1)
        ex = {Rm: R, h1: H1, h2: H2, w1: Om1, w2: Om2}
        terms = Hat(h1) * Rm - Rm * Hat(h2)
        lhs = _lhs(r"\{R, H\}", 3, 3)
        col_p = printed_form(-half * terms, ex, brackets[half], False, "Poisson_bra_1, printed",
                             lhs=lhs, note=r"\text{the R-terms for }F = R_{ij}\text{, }\langle "
                             r"A,B\rangle = \tfrac12\mathrm{tr}(A^tB)\text{ (the note's pairing)}")
        col_d = chain_form(lhs, [(-terms, brackets[sp.Integer(1)]),
                                 (Rm * Hat(w2) - Hat(w1) * Rm, want)], ex, False,
                           "Poisson_bra_1, derived",
                           note=r"\langle A,B\rangle = \mathrm{tr}(A^tB)\text{ in the R-terms}")
        return Erratum("Poisson_bra_1", "section 3", _ok(ok_note, AGREES, DIFFERS), col_p, col_d,
                       "{R, H} from the printed R-terms against eq. R-dot-eq: with the note's "
                       f"pairing 1/2 tr(A^t B) {_ok(ok_note, 'holds', 'fails (half of Rdot)')}"
                       f", with tr(A^t B) {_ok(ok_frob, 'holds', 'fails')}; the bracket's "
                       "other properties: verification rows antisymmetry, leibniz, jacobi, "
                       "casimir, ep_hamilton (Frobenius reading)",
                       witness="" if ok_note else witness_text(
                           res[half], False, "{R, H} (note's pairing) - Rdot"))

    @add
    def lambda_map():
        A = sp.Matrix(3, 3, sp.symbols("A1:10"))
        r = sp.Matrix(sp.symbols("r1:4"))
        R1 = sp.Matrix(3, 3, sp.symbols("C1:10"))
        # printed 4th component r is not invariant under the action r -> A r, (R1 -> A R1):
        inv_printed = _zero(list(A * r - r), False)
        inv_fixed = _zero([sp.cancel(x) for x in (A * R1).inv() * (A * r) - R1.inv() * r], False)
        from . import lambda_map as lm
        from .structured import Cross

        maps = lm.lambda_maps()
        br = {k: lm.poisson_brackets_of_map(v) for k, v in maps.items()}

        def brackets(k):
            b = br[k]
            if not b.failing:
                return f"all {b.n_pairs} brackets hold"
            pairs = ", ".join("{" + f"{a}, {c}" + "}" for a, c in b.failing)
            return f"{len(b.failing)} of {b.n_pairs} brackets fail: {pairs}"

        ok = inv_printed and not br["printed"].failing
        wit = "" if ok else (br["printed"].witness or witness_text(
            list(A * r - r), False, "r after the action - r"))
        # the columns: each coordinate of the map, as a matrix expression in the source
        # coordinates, checked against the component of lambda_maps()
        ms = sp.MatrixSymbol
        R1m, R2m, M1m, M2m = ms("R_1", 3, 3), ms("R_2", 3, 3), ms("M_1", 3, 1), ms("M_2", 3, 1)
        rm, pm = ms(r"\mathbf{r}", 3, 1), ms(r"\mathbf{p}", 3, 1)
        ex = {R1m: lm.R1, R2m: lm.R2, M1m: lm.M1, M2m: lm.M2, rm: lm.r, pm: lm.p}

        def col(key, forms):
            z = dict(zip(s.Z, maps[key], strict=True))
            out = None
            for (name, rows, cols), form, target in zip(
                    ((r"R", 3, 3), (r"\Pi_1", 3, 1), (r"\Pi_2", 3, 1), (r"\Gamma", 3, 1),
                     ("P", 3, 1)), forms, (s.R, s.Pi1, s.Pi2, s.Gamma, s.P), strict=True):
                f = printed_form(form, ex, target.xreplace(z), False, f"lambda map, {key}",
                                 lhs=_lhs(name, rows, cols))
                out = f if out is None else out + f
            return out

        col_p = col("printed", [R1m.T * R2m, M1m, M2m, rm, pm])
        col_p = Form(col_p.equations, col_p.where,
                     r"M_k = R_k^t\pi_{R_k}\text{; printed with }\pi_{R_1}\text{ twice: typo}")
        G1, P1 = R1m.T * rm, R1m.T * pm
        col_d = col("corrected", [R1m.T * R2m, M1m + Cross(G1, P1), M2m, G1, P1])
        return Erratum("section 3, the Poisson map lambda", "section 3",
                       _ok(ok, AGREES, DIFFERS), col_p, col_d,
                       "the canonical bracket of T*SO(3) x T*SO(3) x T*R^3 (body momenta M_k = "
                       "R_k^t pi_Rk) pushed through each map against Poisson_bra_1, every pair "
                       f"of the 21 coordinates: printed map: {brackets('printed')}; "
                       f"Gamma = R_1^t r, P = R_1^t p with Pi_1 = M_1: {brackets('invariant')}; "
                       f"with Pi_1 = M_1 + Gamma x P: {brackets('corrected')}. Invariance under "
                       f"the diagonal action (R_k, r, p) -> (A R_k, A r, A p): printed (r "
                       f"unchanged) {_ok(inv_printed, 'holds', 'fails')}, R_1^-1 r "
                       f"{_ok(inv_fixed, 'holds', 'fails')}: the printed map is Poisson but "
                       "does not factor through the quotient; typos pi_R1 (twice), T*SO*(3)",
                       witness=wit)

    hp = paper.ham_eq_printed(V)
    zdot = dict(zip(s.Z, list(rhs), strict=True))  # {z_k: dz_k/dt} of Hamilton's equations

    def rate(v: sp.Matrix) -> sp.Matrix:
        """d/dt of the state block ``v`` (R, Pi1, ...) from Hamilton's equations."""
        return v.applyfunc(lambda x: zdot[x])

    fixes = {
        "Ham-eq_1": (s.Pi1.cross(Om1) + cs, rate(s.Pi1)),
        "Ham-eq_2": (s.Pi2.cross(s.K2 * s.Pi2) - R.T * cs, rate(s.Pi2)),
        "Ham-eq_3": (s.P / s.m_red + s.Gamma.cross(Om1), rate(s.Gamma)),
        "Ham-eq_4": (s.P.cross(Om1) - gradient(V, s.Gamma), rate(s.P)),
    }

    def ham_columns(lab: str):
        """The printed and the corrected equation, each from a matrix expression checked
        equal to the transcription / to its component of {z, H}."""
        from .structured import Cross

        n = _vocab(V)
        w_p = n.K1 * (n.Pi1 + Cross(n.G, n.P))  # the note's Omega_1
        w_d = n.K1 * (n.Pi1 - Cross(n.G, n.P))
        forms = {
            "Ham-eq_1": (r"\dot\Pi_1", lambda w: Cross(n.Pi1, w) + n.CS, Cross(n.Pi1, w_d) + n.CS),
            "Ham-eq_2": (r"\dot\Pi_2", lambda w: Cross(n.Pi2, n.K2 * n.Pi2) - n.CS,
                         Cross(n.Pi2, n.K2 * n.Pi2) - n.R.T * n.CS),
            "Ham-eq_3": (r"\dot\Gamma", lambda w: n.P / n.m + Cross(n.G, w),
                         n.P / n.m + Cross(n.G, w_d)),
            "Ham-eq_4": (r"\dot P", lambda w: Cross(n.P, w) - n.dVdG, Cross(n.P, w_d) - n.dVdG),
        }
        name, printed, derived = forms[lab]
        note = r"\text{printed without }\sum_i\text{, read as the sum}" if lab == "Ham-eq_2" \
            else ""
        col_p = printed_form(printed(w_p), n.explicit, hp[lab], False, f"{lab}, printed",
                             n.scalars, lhs=_lhs(name), note=note)
        col_d = printed_form(derived, n.explicit, fixes[lab][1], True, f"{lab}, derived",
                             n.scalars, lhs=_lhs(name))
        return col_p, col_d

    # the printed vector field violates conservation: dC/dt and dH/dt along it
    w1p = paper.omega1_printed()
    Rdot_p = R * hat(s.K2 * s.Pi2) - hat(w1p) * R
    f_p = list(Rdot_p) + list(hp["Ham-eq_1"]) + list(hp["Ham-eq_2"]) + list(hp["Ham-eq_3"]) + list(
        hp["Ham-eq_4"])

    def _along(F):
        return expand(sum(sp.diff(F, z) * fz for z, fz in zip(s.Z, f_p, strict=True)))

    conserv: dict[str, bool] = {}

    def conservation() -> str:
        if not conserv:
            conserv["C"] = _zero([_along(d.C)])
            conserv["H"] = _zero([_along(paper.hamiltonian_printed(V))])
        return (f"along the printed equations (with the printed Omega_1 in eq. R-dot-eq), "
                f"dC/dt = 0 {_ok(conserv['C'], 'holds', 'fails')} and d(printed H)/dt = 0 "
                f"{_ok(conserv['H'], 'holds', 'fails')}")

    for lab in ("Ham-eq_1", "Ham-eq_2", "Ham-eq_3", "Ham-eq_4"):
        def ham(lab=lab):
            fix, der = fixes[lab]
            ok = _zero(_diff(hp[lab], der))
            okf = _zero(_diff(fix, der))
            col_p, col_d = ham_columns(lab)
            return Erratum(lab, "section 3", _ok(ok, AGREES, DIFFERS), col_p, col_d,
                           f"this equation alone, arbitrary V, against its component of "
                           f"{{z, H}}: printed {_ok(ok, 'holds', 'fails')}, "
                           f"corrected {_ok(okf, 'holds on SO(3)', 'fails')}; (all four "
                           "together) " + conservation(),
                           witness="" if ok else witness_text(_diff(hp[lab], der), True))
        add(ham)

    @add
    def r_dot_eq():
        from .structured import Cross, Hat

        Rd = rate(R)
        printed = R * hat(s.K2 * s.Pi2) - hat(Om1) * R
        ok = _zero(list(Rd - printed), False)
        n = _vocab(V)
        form = n.R * Hat(n.Om2) - Hat(n.Om1) * n.R
        ex = {**n.explicit, n.Om1: Om1, n.Om2: s.K2 * s.Pi2}  # the derived velocities
        lhs = _lhs(r"\dot R", 3, 3)
        vel = (printed_form(n.K1 * (n.Pi1 - Cross(n.G, n.P)), n.explicit, Om1,
                            False, "R-dot-eq, Omega_1", lhs=n.Om1)
               + printed_form(n.K2 * n.Pi2, n.explicit, s.K2 * s.Pi2, False,
                              "R-dot-eq, Omega_2", lhs=n.Om2))
        col_p = printed_form(form, ex, printed, False, "R-dot-eq, printed", lhs=lhs)
        col_d = printed_form(form, ex, Rd, False, "R-dot-eq, derived", lhs=lhs) + vel
        return Erratum("R-dot-eq", "section 3", _ok(ok, AGREES, DIFFERS), col_p, col_d,
                       "{R, H} with the derived velocities: " + _ok(ok, "holds", "fails"))

    @add
    def remark_1():
        from .structured import Cross

        printed = s.I1 * s.Omega1 + s.Gamma.cross(ep.dl_dGammadot)
        ok = _zero(_diff(printed, ep.dl_dOmega1), False)
        n = _vocab(V)
        ex = {**n.explicit, n.P: ep.dl_dGammadot}  # P = dl/dGammadot
        form = n.I1 * n.Om1 + Cross(n.G, n.P)
        note = r"P = \partial l/\partial\dot\Gamma"
        return Erratum("Remark 1 (Pi_1 = I_1 Omega_1 + Gamma x P)", "section 3",
                       _ok(ok, AGREES, DIFFERS),
                       printed_form(form, ex, printed, False, "Remark 1, printed",
                                    lhs=n.Pi1, note=note),
                       printed_form(form, ex, ep.dl_dOmega1, False, "Remark 1, derived",
                                    lhs=_lhs(r"\frac{\partial l}{\partial\Omega_1}"), note=note),
                       "dl/dOmega1 - I1 Omega1 - Gamma x dl/dGammadot = 0: "
                       + _ok(ok, "holds", "fails"))

    @add
    def remark_2_h():
        from .identities import lambda_hamiltonian_maciejewski
        from .structured import Dot, SqNorm

        status = classify(lambda_hamiltonian_maciejewski(d))
        # the column: the printed form in Lambda_1 (= Pi_1 - Gamma x P), checked equal to the
        # derived H written in (R, Lambda_1, Pi_2, Gamma, P)
        L1 = sp.Matrix(sp.symbols("Lambda1_x Lambda1_y Lambda1_z", real=True))
        H_w = d.H.xreplace(dict(zip(s.Pi1, L1 + s.Gamma.cross(s.P), strict=True)))
        n = _vocab(d.V)
        L1m, L2m = sp.MatrixSymbol(r"\Lambda_1", 3, 1), sp.MatrixSymbol(r"\Lambda_2", 3, 1)
        ex = {**n.explicit, L1m: L1, L2m: s.Pi2}
        form = (Dot(L1m, n.K1 * L1m) / 2 + Dot(L2m, n.K2 * L2m) / 2 + SqNorm(n.P) / (2 * n.m)
                + n.V)
        col = printed_form(form, ex, H_w, False, "Remark 2 H", n.scalars, lhs=sp.Symbol("H"),
                           note=r"\Lambda_1 = \Pi_1 - \Gamma\times P,\ \Lambda_2 = \Pi_2")
        return Erratum("Remark 2, Hamiltonian in (R, Lambda_1, Lambda_2, Gamma, P)", "section 3",
                       _ok(status == IDENTICALLY, AGREES, DIFFERS), col, col,
                       "the derived H with Pi_1 = Lambda_1 + Gamma x P minus the printed form "
                       f"(computation of verification row lambda_hamiltonian): {status}; "
                       "the bracket in these variables: verification row lambda_jacobi")

    @add
    def remark_2_eqs():
        from .structured import Cross, Named

        L1 = sp.Matrix(sp.symbols("Lambda1_x Lambda1_y Lambda1_z", real=True))
        back = {x: e for x, e in zip(s.Pi1, L1 + s.Gamma.cross(s.P), strict=True)}
        fwd = s.Pi1 - s.Gamma.cross(s.P)
        dL1 = sp.Matrix([expand(sum(sp.diff(fwd[k], z) * fz for z, fz in zip(s.Z, rhs,
                                                                              strict=True)))
                         for k in range(3)]).xreplace(back)
        der = {"Lambda1": dL1, "Lambda2": rate(s.Pi2).xreplace(back),
               "Gamma": rate(s.Gamma).xreplace(back), "P": rate(s.P).xreplace(back)}
        pr = paper.lambda_eq_printed(V, L1)
        res = {k: _zero(_diff(pr[k], der[k])) for k in pr}
        w = s.K1 * L1
        fix = {"Lambda2": s.Pi2.cross(s.K2 * s.Pi2) - R.T * cs, "P": s.P.cross(w)
               - gradient(V, s.Gamma)}
        resf = {k: _zero(_diff(fix[k], der[k])) for k in fix}
        txt = ", ".join(f"{k} {_ok(v, 'holds', 'fails')}" for k, v in res.items())
        bad = next((k for k, v in res.items() if not v), None)
        wit = "" if bad is None else witness_text(_diff(pr[bad], der[bad]), True,
                                                  f"printed - derived, d{bad}/dt")
        n = _vocab(V)
        L1m, L2m = sp.MatrixSymbol(r"\Lambda_1", 3, 1), sp.MatrixSymbol(r"\Lambda_2", 3, 1)
        G1 = Named(r"\Gamma_1", 3, 1)  # the printed scalar Gamma_1, read as (Gamma_1, 0, 0)
        ex = {**n.explicit, L1m: L1, L2m: s.Pi2, G1: sp.Matrix([s.Gamma[0], 0, 0])}
        lam1 = Cross(L1m, n.K1 * L1m) + n.CS + Cross(n.G, n.dVdG)
        gam = n.P / n.m + Cross(n.G, n.K1 * L1m)
        printed = {"Lambda1": lam1, "Lambda2": n.K2 * L2m - n.CS, "Gamma": gam,
                   "P": Cross(n.P, G1) - n.dVdG}
        derived = {"Lambda1": lam1, "Lambda2": Cross(L2m, n.K2 * L2m) - n.R.T * n.CS,
                   "Gamma": gam, "P": Cross(n.P, n.K1 * L1m) - n.dVdG}
        names = {"Lambda1": r"\dot\Lambda_1", "Lambda2": r"\dot\Lambda_2",
                 "Gamma": r"\dot\Gamma", "P": r"\dot P"}

        def col(forms, targets, so3, what, note=""):
            out = None
            for k in ("Lambda1", "Lambda2", "Gamma", "P"):
                f = printed_form(forms[k], ex, targets[k], so3, f"Remark 2 d{k}/dt, {what}",
                                 n.scalars, lhs=_lhs(names[k]), note=note if k == "P" else "")
                out = f if out is None else out + f
            return out

        col_p = col(printed, pr, False, "printed",
                    r"\Gamma_1\text{ read as }(\Gamma_1, 0, 0)\text{, }\mathbb{I}\text{ as }"
                    r"\mathbb{I}_1")
        col_d = col(derived, der, True, "derived")
        return Erratum("Remark 2, equations of motion in Lambda variables", "section 3",
                       _ok(all(res.values()), AGREES, DIFFERS), col_p, col_d,
                       "arbitrary V, {w, H} in w = (R, Lambda1, Pi2, Gamma, P): " + txt
                       + "; corrected Lambda2, P: "
                       + ", ".join(f"{k} {_ok(v, 'holds on SO(3)', 'fails')}"
                                   for k, v in resf.items()), witness=wit)

    @add
    def casimir_eq():
        from .structured import Cross, SqNorm

        L1 = s.Pi1 - s.Gamma.cross(s.P)
        M = L1 + R * s.Pi2 + s.Gamma.cross(s.P)
        ok = _zero([expand(M.dot(M) - d.C)], False)
        n = _vocab(V)
        L1m, L2m = sp.MatrixSymbol(r"\Lambda_1", 3, 1), sp.MatrixSymbol(r"\Lambda_2", 3, 1)
        ex = {**n.explicit, L1m: L1, L2m: s.Pi2}
        first = SqNorm(L1m + n.R * L2m + Cross(n.G, n.P))
        note = r"\Lambda_1 = \Pi_1 - \Gamma\times P,\ \Lambda_2 = \Pi_2"
        col_p = chain_form(sp.Symbol("C"), [(first, M.dot(M)),
                                            (SqNorm(n.Pi1 + n.R * n.Pi2), d.C)],
                           ex, False, "Casimir, printed", note=note)
        col_d = chain_form(sp.Symbol("C"), [(first, d.C), (SqNorm(n.Pi1 + n.R * n.Pi2), d.C)],
                           ex, False, "Casimir, derived", note=note)
        return Erratum("Casimir (and LP-eq, the momentum-map norm chain)", "section 3",
                       _ok(ok, AGREES, DIFFERS), col_p, col_d,
                       "equality of the two forms: " + _ok(ok, "holds", "fails")
                       + "; Casimir property: verification rows casimir, casimir_flow")

    # ------------------------------------------------------------------------ appendix
    @add
    def appendix_order():
        b1, b2 = d.body1, d.body2
        V3 = expand(mutual_potential(3, b1, b2, s.G, sp.eye(3), R, s.Gamma))
        nonzero = not _zero([V3 - d.V])
        why = ("wording: the order of the truncation; the computation compares the order-3 "
               "expansion with the printed (order-2) V, whose formula is entry "
               "'appendix, V(R, Gamma)'")
        return Erratum("appendix, 'truncated to the third order'", "appendix",
                       _ok(not nonzero, AGREES, DIFFERS),
                       _prose("``the potential truncated to the third order''", why),
                       _prose(r"second order: terms through $|\Gamma|^{-3}$", why),
                       "the printed V has terms through |Gamma|^-3 only; the derived order-3 "
                       "expansion adds |Gamma|^-4 terms (third inertia integrals): "
                       + _ok(nonzero, "they are non-zero", "they vanish"),
                       witness=witness_text([V3 - d.V], True, "order-3 V - printed (order-2) V")
                       if nonzero else "")

    @add
    def appendix_v():
        okp = _zero([paper.potential_printed() - d.V])
        okc = _zero([paper.potential_corrected() - d.V])
        iso = isolate_fixes(["masses exchanged", "R^t Gamma for R Gamma"], lambda c: _zero(
            [paper.potential_printed("masses exchanged" in c, "R^t Gamma for R Gamma" in c)
             - d.V]))
        wit = "" if okp else witness_text([paper.potential_printed() - d.V], True)
        from .structured import Scalar

        Gm, Rm, _, I1m, I2m, N, expl = _appendix_symbols()
        G, m1, m2 = s.G, s.m1, s.m2

        def v_form(c1, c2, RG):
            return (-G * m1 * m2 / N
                    - G / (2 * N**3) * (c1 * sp.Trace(I1m) + m1 * sp.Trace(I2m))
                    + 3 * G / (2 * N**5) * (c1 * Scalar(Gm.T * I1m * Gm)
                                            + c2 * Scalar(RG.T * I2m * RG)))

        Vs = sp.Symbol("V")
        col_p = printed_form(v_form(m1, m2, Rm * Gm), expl, paper.potential_printed(), False,
                             "appendix V, printed", lhs=Vs)
        col_d = printed_form(v_form(m2, m1, Rm.T * Gm), expl, d.V, True, "appendix V, derived",
                             lhs=Vs)
        return Erratum("appendix, V(R, Gamma)", "appendix", _ok(okp, AGREES, DIFFERS),
                       col_p, col_d,
                       f"against the expansion of the double integral (on SO(3)): printed "
                       f"{_ok(okp, 'holds', 'fails')}, corrected (masses exchanged, R^t Gamma) "
                       f"{_ok(okc, 'holds', 'fails')}; " + iso, witness=wit)

    @add
    def appendix_grad():
        from .structured import Scalar

        dV = gradient(d.V, s.Gamma)
        okp = _zero(_diff(paper.grad_potential_printed(), dV))
        gc = gradient(paper.potential_corrected(), s.Gamma)
        okc = _zero(_diff(gc, dV))
        wit = "" if okp else witness_text(_diff(paper.grad_potential_printed(), dV), True)
        names = ["sign of the |Gamma|^-4 term", "masses exchanged", "R^t for R"]
        iso = isolate_fixes(names, lambda c: _zero(_diff(paper.grad_potential_printed(
            names[0] in c, names[1] in c, names[2] in c), dV)))
        Gm, Rm, _, I1m, I2m, N, expl = _appendix_symbols()
        G, m1, m2 = s.G, s.m1, s.m2

        def g_form(sign, c1, c2, RG, RIR):
            scal = (G * m1 * m2 / N**2
                    + sign * 3 * G / (2 * N**4) * (c1 * sp.Trace(I1m) + m1 * sp.Trace(I2m))
                    - 15 * G / (2 * N**6) * (c1 * Scalar(Gm.T * I1m * Gm)
                                             + c2 * Scalar(RG.T * I2m * RG)))
            return scal / N * Gm + 3 * G / N**5 * (c1 * I1m + c2 * RIR) * Gm

        lhs = _lhs(r"\frac{\partial V}{\partial\Gamma}")
        col_p = printed_form(g_form(-1, m1, m2, Rm * Gm, Rm.T * I2m * Rm), expl,
                             paper.grad_potential_printed(), False, "appendix dV/dGamma, printed",
                             lhs=lhs, note=r"\text{the note's }\Lambda\text{ is }\Gamma")
        col_d = printed_form(g_form(1, m2, m1, Rm.T * Gm, Rm * I2m * Rm.T), expl, dV, True,
                             "appendix dV/dGamma, derived", lhs=lhs)
        return Erratum("appendix, dV/dLambda", "appendix", _ok(okp, AGREES, DIFFERS),
                       col_p, col_d,
                       f"against d/dGamma of the derived V: printed {_ok(okp, 'holds', 'fails')}"
                       f"; gradient of the corrected V {_ok(okc, 'holds', 'fails')}; " + iso,
                       witness=wit)

    @add
    def appendix_cross():
        dV = gradient(d.V, s.Gamma)
        der = s.Gamma.cross(dV)
        okp = _zero(_diff(paper.cross_grad_potential_printed(), der))
        from ..definitions.algebra import Norm3

        n = Norm3(*s.Gamma)
        g = s.Gamma
        fix = 3 * s.G / n**5 * (s.m2 * g.cross(s.I1 * g) + s.m1 * g.cross(R * s.I2 * R.T * g))
        okc = _zero(_diff(fix, der))
        wit = "" if okp else witness_text(_diff(paper.cross_grad_potential_printed(), der), True)
        Gm, Rm, hG, I1m, I2m, N, expl = _appendix_symbols()

        def c_form(c1, c2, RIR):
            return 3 * s.G / N**5 * (c1 * hG * I1m * Gm + c2 * hG * RIR * Gm)

        lhs = _lhs(r"\Gamma\times\frac{\partial V}{\partial\Gamma}")
        col_p = printed_form(c_form(s.m1, s.m2, Rm.T * I2m * Rm), expl,
                             paper.cross_grad_potential_printed(), False,
                             "appendix Gamma x dV/dGamma, printed", lhs=lhs)
        col_d = printed_form(c_form(s.m2, s.m1, Rm * I2m * Rm.T), expl, der, True,
                             "appendix Gamma x dV/dGamma, derived", lhs=lhs)
        return Erratum("appendix, Lambda x dV/dLambda", "appendix", _ok(okp, AGREES, DIFFERS),
                       col_p, col_d,
                       f"against Gamma x dV/dGamma: printed {_ok(okp, 'holds', 'fails')}, "
                       f"corrected {_ok(okc, 'holds on SO(3)', 'fails')}", witness=wit)

    @add
    def appendix_alpha():
        diag = {s.I2[0, 1]: 0, s.I2[0, 2]: 0, s.I2[1, 2]: 0}
        a1 = R[:, 0]
        # a single alpha_i term depends on how V is extended off SO(3) (only the sum over i is
        # tangential): take the corrected V, whose trace terms do not depend on R (proved
        # equal to the derived V on SO(3) by entry "appendix, V(R, Gamma)"), and also d.V
        der_general = a1.cross(gradient(paper.potential_corrected(), a1))
        der = der_general.xreplace(diag)
        okp = _zero(_diff(paper.alpha1_torque_printed(), der))
        okp_dv = _zero(_diff(paper.alpha1_torque_printed(),
                             a1.cross(gradient(d.V, a1)).xreplace(diag)))
        # the derived form, general I2 and diagonal, as matrix expressions checked equal
        from ..definitions.algebra import Norm3
        from .structured import Cross, NamedScalar, Scalar

        Gm, Rm, I2m = sp.MatrixSymbol(r"\Gamma", 3, 1), sp.MatrixSymbol("R", 3, 3), \
            sp.MatrixSymbol(r"\mathbb{I}_2", 3, 3)
        e1, ha1 = sp.MatrixSymbol("e_1", 3, 1), sp.MatrixSymbol(r"\hat\alpha_1", 3, 3)
        a1m, I21 = sp.MatrixSymbol(r"\alpha_1", 3, 1), sp.Symbol("I_{21}")
        N = Norm3(*s.Gamma)
        general = 3 * s.G * s.m1 / N**5 * Scalar(e1.T * I2m * Rm.T * Gm) * (ha1 * Gm)
        diagonal = 3 * s.G * s.m1 * I21 / N**5 * Scalar(a1m.T * Gm) * (ha1 * Gm)
        expl = {Gm: s.Gamma, Rm: R, I2m: s.I2, e1: sp.Matrix([1, 0, 0]), ha1: hat(a1),
                a1m: a1}
        lhs = _lhs(r"\alpha_1\times\frac{\partial V}{\partial\alpha_1}")
        col_d = (printed_form(general, expl, der_general, True,
                              "appendix alpha_1 entry, derived (general I2)", lhs=lhs)
                 + printed_form(diagonal, expl, der, True,
                                "appendix alpha_1 entry, derived (diagonal I2)",
                                {I21: s.I2[0, 0]}, lhs=lhs,
                                note=r"\text{the second for diagonal }\mathbb{I}_2"))
        # the printed column: Gamma_1 and the scalars alpha_1..3 (the components of alpha_1)
        # as printed, alpha_2, alpha_3 the other columns of R, I2 = diag(I21, I22, I23)
        g1 = NamedScalar(r"\Gamma_1")
        al = [NamedScalar(rf"\alpha_{{{k}}}") for k in (1, 2, 3)]
        Ik = [sp.Symbol(f"I_{{2{k}}}") for k in (1, 2, 3)]
        a2m, a3m = sp.MatrixSymbol(r"\alpha_2", 3, 1), sp.MatrixSymbol(r"\alpha_3", 3, 1)
        Dm = sp.MatrixSymbol(r"\mathbb{I}_2", 3, 3)
        misprint = sp.Add(Ik[0], -Ik[0], evaluate=False)  # printed I21 - I21, kept as printed
        vec = sp.ImmutableMatrix([al[1] * al[2] * (Ik[2] - Ik[1]), -al[2] * al[0] * (Ik[2] - Ik[0]),
                                  sp.Mul(al[0], al[1], misprint, evaluate=False)])
        printed_f = sp.MatAdd(sp.MatMul(2 * g1**2, vec),
                              2 * g1 * (Cross(a1m, Dm * a2m) + Cross(a1m, Dm * a3m)))
        pex = {a1m: a1, a2m: R[:, 1], a3m: R[:, 2], Dm: sp.diag(*(s.I2[k, k] for k in range(3))),
               g1: s.Gamma[0], **dict(zip(al, a1, strict=True)),
               **{Ik[k]: s.I2[k, k] for k in range(3)}}
        col_p = printed_form(printed_f, pex, paper.alpha1_torque_printed(), False,
                             "appendix alpha_1 entry, printed", lhs=lhs,
                             note=r"\alpha_k\text{ scalars: the components of }\alpha_1\text{; }"
                                  r"\mathbb{I}_2 = \mathrm{diag}(I_{21}, I_{22}, I_{23})")
        wit = "" if okp else witness_text(_diff(paper.alpha1_torque_printed(), der), True)
        names = ["factor 3 G m1/(2|Gamma|^5)", "I22 - I21 for I21 - I21"]
        iso = isolate_fixes(names, lambda c: _zero(_diff(
            paper.alpha1_torque_printed(names[0] in c, names[1] in c), der)))
        okfix = _zero(_diff(paper.alpha1_torque_printed(True, True), der))
        return Erratum("appendix, alpha_1 x dV/dalpha_1", "appendix", _ok(okp, AGREES, DIFFERS),
                       col_p, col_d,
                       "against alpha_1 x d/dalpha_1 of V (I2 diagonal; V extended off SO(3) "
                       "with R-free trace terms, as the corrected appendix V): printed "
                       f"{_ok(okp, 'holds', 'fails')}; against the derivation's own extension "
                       f"of V {_ok(okp_dv, 'holds', 'fails')} (no G, masses or |Gamma| factors; "
                       "I21 - I21 = 0 misprint); the derived form printed here (general and "
                       "diagonal I2) holds on SO(3); the named causes, " + iso
                       + ("" if okfix else ": they do not account for the difference (the "
                          "printed Gamma_1 and alpha_2, alpha_3 terms have another structure)"),
                       witness=wit)

    return out


#: how many entries :func:`entries` returns without a derived system
N_ALGEBRA = 12


def build(d: DerivedSystem) -> list[Erratum]:
    rows = []
    for fn in entries(d):
        t0 = time.perf_counter()
        e = fn()
        rows.append(Erratum(**{**e.__dict__, "seconds": time.perf_counter() - t0}))
    return rows
