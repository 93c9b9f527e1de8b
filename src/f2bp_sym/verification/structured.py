"""The derived equations in vector and matrix form, each checked equal to the expanded result.

Every structured form is a SymPy matrix expression in matrix symbols (``Pi_1``, ``\\hat\\Gamma``,
``\\mathbb I_1``, ...); :func:`structured_equations` replaces the symbols by the explicit
matrices of :mod:`f2bp_sym.definitions.state`, expands, and requires the difference to the
derivation's result to vanish (identically, or on SO(3) where the form uses R^t R = Id). A form
that does not reduce to the derivation raises, so ``generated/equations.md`` can only print
forms that were proved equal to what the code generator uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..definitions import state as s
from ..definitions.algebra import Norm3, expand
from ..definitions.so3 import hat
from ..derivation.system import DerivedSystem
from .latex import tex
from .zero import zero_identically, zero_on_so3

__all__ = ["Antisym", "Cross", "Dot", "Form", "Hat", "Named", "NamedScalar", "Pairing", "Prose",
           "Scalar", "SqNorm", "StructuredEquation", "Vee", "explicit_value", "printed_form",
           "structured_equations"]


@dataclass(frozen=True)
class StructuredEquation:
    name: str  # what it is (eq. label of the note where there is one)
    lhs: str  # LaTeX of the left side
    form: sp.Basic  # the structured right side (matrix symbols, the norm |Gamma|)
    where: str  # "identically" or "on SO(3)": where it was proved equal to the derivation

    def latex(self) -> str:
        return f"{self.lhs} = {tex(self.form)}"


def _ms(name: str, n: int = 3, m: int = 1) -> sp.MatrixSymbol:
    return sp.MatrixSymbol(name, n, m)


def structured_equations(d: DerivedSystem) -> list[StructuredEquation]:
    """Reduced Lagrangian, momenta, velocities, Hamiltonian, potential and Casimir of ``d`` in
    structured form, each verified equal to the expanded result (raises ``ValueError`` naming
    the form that is not)."""
    Pi1, Pi2, P, Gam = _ms(r"\Pi_1"), _ms(r"\Pi_2"), _ms("P"), _ms(r"\Gamma")
    Om1, Om2, Gd = _ms(r"\Omega_1"), _ms(r"\Omega_2"), _ms(r"\dot\Gamma")
    hG, hOm1 = _ms(r"\hat\Gamma", 3, 3), _ms(r"\hat\Omega_1", 3, 3)
    I1, I2 = _ms(r"\mathbb{I}_1", 3, 3), _ms(r"\mathbb{I}_2", 3, 3)
    K1, K2 = _ms(r"\mathbb{I}_1^{-1}", 3, 3), _ms(r"\mathbb{I}_2^{-1}", 3, 3)
    R = _ms("R", 3, 3)
    G, m1, m2 = s.G, s.m1, s.m2
    m, Vs = sp.Symbol("m", positive=True), sp.Symbol("V", real=True)
    N = Norm3(*s.Gamma)
    explicit = {
        Pi1: s.Pi1, Pi2: s.Pi2, P: s.P, Gam: s.Gamma, Om1: s.Omega1, Om2: s.Omega2,
        Gd: s.Gammadot, hG: hat(s.Gamma), hOm1: hat(s.Omega1), I1: s.I1, I2: s.I2,
        K1: s.K1, K2: s.K2, R: s.R,
    }
    scalars = {m: s.m_red}
    half = sp.Rational(1, 2)
    v = Gd + hOm1 * Gam  # velocity of the relative position in the frame of body 1
    b = Pi1 - hG * P
    RtG = R.T * Gam
    V = (-G * m1 * m2 / N
         - G / (2 * N**3) * (m2 * sp.Trace(I1) + m1 * sp.Trace(I2))
         + 3 * G / (2 * N**5) * (m2 * Scalar(Gam.T * I1 * Gam) + m1 * Scalar(RtG.T * I2 * RtG)))
    forms = [
        ("reduced Lagrangian (eq. red-lag)", "l",
         half * Scalar(Om1.T * I1 * Om1) + half * Scalar(Om2.T * I2 * Om2)
         + m / 2 * Scalar(v.T * v) - Vs, d.l),
        ("momentum (eq. leg_1)", r"\Pi_1", I1 * Om1 + m * hG * v, d.leg.Pi1),
        ("momentum (eq. leg_2)", r"\Pi_2", I2 * Om2, d.leg.Pi2),
        ("momentum (eq. leg_3)", "P", m * v, d.leg.P),
        ("velocity", r"\Omega_1", K1 * b, d.leg.Omega1),
        ("velocity", r"\Omega_2", K2 * Pi2, d.leg.Omega2),
        ("velocity", r"\dot\Gamma", P / m + hG * K1 * b, d.leg.Gammadot),
        ("reduced Hamiltonian", "H",
         half * Scalar(b.T * K1 * b) + half * Scalar(Pi2.T * K2 * Pi2)
         + Scalar(P.T * P) / (2 * m) + Vs, d.H),
        (f"mutual potential (order {d.order})", "V", V, d.V),
        ("Casimir (eq. Casimir)", "C", Scalar((Pi1 + R * Pi2).T * (Pi1 + R * Pi2)), d.C),
    ]
    if d.order != 2:
        forms = [f for f in forms if f[0] not in ("reduced Lagrangian (eq. red-lag)",
                                                  "reduced Hamiltonian")
                 and not f[0].startswith("mutual potential")]
    out = []
    for name, lhs, form, derived in forms:
        where = _proved_equal(form, explicit, {**scalars, Vs: V}, derived)
        if where is None:
            raise ValueError(f"structured form of {name} ({lhs}) is not the derived one")
        out.append(StructuredEquation(name, lhs, form, where))
    return out


class Scalar(sp.Function):
    r"""The value of a 1x1 matrix expression as a scalar (so it adds to scalars), printed as
    the matrix expression itself (``\Gamma^T \mathbb I_1 \Gamma``)."""

    nargs = 1
    is_commutative = True

    def _latex(self, printer) -> str:
        return r"\left(" + printer._print(self.args[0]) + r"\right)"

    def explicit(self) -> sp.Expr:
        """The scalar, once the matrix symbols were replaced by explicit matrices."""
        return sp.Matrix(self.args[0].doit())[0, 0]


def explicit_value(form: sp.Basic, explicit: dict, scalars: dict | None = None) -> sp.Matrix:
    """``form`` with its matrix symbols replaced by the matrices of ``explicit`` and its
    scalar symbols by ``scalars``, evaluated to an explicit (column or 1x1) matrix."""
    scalars = scalars or {}
    e = form.xreplace(scalars)
    e = e.xreplace({k: sp.ImmutableMatrix(v) if isinstance(v, sp.MatrixBase) else v
                    for k, v in explicit.items()})
    # bottom-up: the project's own nodes (Scalar, Cross, Hat, ...) by their explicit values
    e = e.replace(lambda x: isinstance(x, _EXPLICIT), lambda x: x.explicit()).doit()
    return sp.Matrix(e) if isinstance(e, sp.MatrixBase | sp.MatrixExpr) else sp.Matrix([e])


def _proved_equal(form: sp.Basic, explicit: dict, scalars: dict, derived) -> str | None:
    value = explicit_value(form, explicit, scalars)
    want = sp.Matrix(derived) if isinstance(derived, sp.MatrixBase) else sp.Matrix([derived])
    res = [expand(a - b) for a, b in zip(value, want, strict=True)]
    if all(zero_identically(r) for r in res):
        return "identically"
    if all(zero_identically(r) or zero_on_so3(r) for r in res):
        return "on SO(3)"
    return None


# ---------------------------------------------------------------- printed columns of the errata
class Named(sp.MatrixSymbol):
    r"""A matrix symbol printed verbatim (its name is LaTeX, e.g. ``\frac{\partial V}
    {\partial\Gamma}``); it stands for the explicit matrix it is mapped to in a check."""

    def _latex(self, printer) -> str:
        return str(self.name)


class NamedScalar(sp.Symbol):
    r"""A scalar (or non-commuting) symbol printed verbatim (``R_1^{-1}``, ``\hat\Omega_1``)."""

    def _latex(self, printer) -> str:
        return self.name


class Pairing(sp.Function):
    r"""``\langle A, B\rangle`` of two 3x3 matrix expressions; its value is the trace pairing
    ``tr(A^T B)`` (:func:`~f2bp_sym.definitions.so3.trace_pairing`)."""

    nargs = 2
    is_commutative = True

    def _latex(self, printer) -> str:
        a, b = (printer._print(x) for x in self.args)
        return rf"\left\langle {a}, {b}\right\rangle"

    def explicit(self) -> sp.Expr:
        a, b = (sp.Matrix(x.doit()) for x in self.args)
        return (a.T * b).trace()


class Antisym(sp.MatrixExpr):
    r"""The antisymmetric part ``(X)_A = (X - X^T)/2`` of a square matrix expression."""

    def __new__(cls, x):
        return sp.Basic.__new__(cls, x)

    @property
    def shape(self):
        return self.args[0].shape

    def explicit(self) -> sp.ImmutableMatrix:
        x = sp.Matrix(self.args[0].doit())
        return sp.ImmutableMatrix((x - x.T) / 2)

    def _latex(self, printer) -> str:
        return r"\left(" + printer._print(self.args[0]) + r"\right)_A"


class Vee(sp.MatrixExpr):
    r"""``\mathrm{vee}(X)``: the vector of a skew 3x3 matrix expression (inverse of hat)."""

    def __new__(cls, x):
        return sp.Basic.__new__(cls, x)

    @property
    def shape(self):
        return (3, 1)

    def explicit(self) -> sp.ImmutableMatrix:
        m = sp.Matrix(self.args[0].doit())
        return sp.ImmutableMatrix([m[2, 1], m[0, 2], m[1, 0]])

    def _latex(self, printer) -> str:
        return r"\mathrm{vee}\left(" + printer._print(self.args[0]) + r"\right)"


def _wrap(printer, x) -> str:
    body = printer._print(x)
    return body if isinstance(x, sp.MatrixSymbol) else r"\left(" + body + r"\right)"


class Cross(sp.MatrixExpr):
    r"""``a \times b`` of two 3-vector expressions (value: the cross product)."""

    def __new__(cls, a, b):
        return sp.Basic.__new__(cls, a, b)

    @property
    def shape(self):
        return (3, 1)

    def explicit(self) -> sp.ImmutableMatrix:
        a, b = (sp.Matrix(x.doit()) for x in self.args)
        return sp.ImmutableMatrix(a.cross(b))

    def _latex(self, printer) -> str:
        return _wrap(printer, self.args[0]) + r" \times " + _wrap(printer, self.args[1])


class Hat(sp.MatrixExpr):
    r"""``\hat x`` (``\widehat{...}`` for a compound x): the skew matrix of a 3-vector
    expression, :func:`~f2bp_sym.definitions.so3.hat`."""

    def __new__(cls, x):
        return sp.Basic.__new__(cls, x)

    @property
    def shape(self):
        return (3, 3)

    def explicit(self) -> sp.ImmutableMatrix:
        return sp.ImmutableMatrix(hat(sp.Matrix(self.args[0].doit())))

    def _latex(self, printer) -> str:
        x = self.args[0]
        short = isinstance(x, sp.MatrixSymbol) and not isinstance(x, Named)
        cmd = r"\hat" if short else r"\widehat"
        return cmd + "{" + printer._print(x) + "}"


class SqNorm(sp.Function):
    r"""``|x|^2`` of a column-vector expression (value: ``x^T x``)."""

    nargs = 1
    is_commutative = True

    def _latex(self, printer, exp=None) -> str:
        out = r"\left|" + printer._print(self.args[0]) + r"\right|^{2}"
        return out if exp is None else r"\left(" + out + r"\right)^{" + str(exp) + "}"

    def explicit(self) -> sp.Expr:
        x = sp.Matrix(self.args[0].doit())
        return (x.T * x)[0, 0]


class Dot(sp.Function):
    r"""``a \cdot b`` of two column-vector expressions (value: ``a^T b``)."""

    nargs = 2
    is_commutative = True

    def _latex(self, printer) -> str:
        return _wrap(printer, self.args[0]) + r" \cdot " + _wrap(printer, self.args[1])

    def explicit(self) -> sp.Expr:
        a, b = (sp.Matrix(x.doit()) for x in self.args)
        return (a.T * b)[0, 0]


#: the nodes that :func:`explicit_value` evaluates (each has an ``explicit()`` method)
_EXPLICIT = (Scalar, Pairing, Antisym, Vee, Cross, Hat, SqNorm, Dot)


@dataclass(frozen=True)
class Form:
    """A column of the errata printed from SymPy expressions: ``lhs = e_1 = e_2 = ...`` (or
    several such equations), every ``e_k`` proved equal to the expression its check uses by
    :func:`printed_form`; ``where`` says where ("identically", "on SO(3)")."""

    equations: tuple[tuple[sp.Basic | None, tuple[sp.Basic, ...]], ...]
    where: str
    note: str = ""  # a short LaTeX remark printed after the formula (e.g. "R^t = R^{-1}")

    @property
    def latex(self) -> str:
        eqs = []
        for lhs, chain in self.equations:
            sides = ([tex(lhs)] if lhs is not None else []) + [tex(e) for e in chain]
            eqs.append(" = ".join(sides))
        out = r",\quad ".join(eqs)
        return out + (r"\quad\left(" + self.note + r"\right)" if self.note else "")

    def __add__(self, other: Form) -> Form:
        where = self.where if self.where == other.where else "on SO(3)"
        note = "; ".join(n for n in (self.note, other.note) if n)
        return Form(self.equations + other.equations, where, note)


@dataclass(frozen=True)
class Prose:
    """A column that is wording or notation, not a formula (``why`` says which and is printed
    in the report); ``text`` is LaTeX text."""

    text: str
    why: str

    @property
    def latex(self) -> str:
        return self.text


def _zero_in(res: list[sp.Expr], so3: bool) -> str | None:
    res = [expand(r) for r in res]
    if all(zero_identically(r) for r in res):
        return "identically"
    if so3 and all(zero_identically(r) or zero_on_so3(r) for r in res):
        return "on SO(3)"
    return None


def printed_form(lhs: sp.Basic | None, chain, explicit: dict, so3: bool, what: str,
                 scalars: dict | None = None, zero=None, note: str = "") -> Form:
    """A :class:`Form` ``lhs = e_1 = e_2 ...`` after proving, for every ``(e_k, target_k)`` of
    ``chain``, that ``e_k`` with its symbols replaced by ``explicit`` (and ``scalars``) equals
    ``target_k`` (identically, or on SO(3) when ``so3``; ``zero``, if given, is the exact zero
    test of the residual instead, e.g. in a free algebra). Raises ``ValueError`` naming
    ``what`` otherwise, so a column can only show an expression that was checked."""
    where = {"identically"}
    for e, target in chain:
        value = explicit_value(e, explicit, scalars)
        want = sp.Matrix(target) if isinstance(target, sp.MatrixBase) else sp.Matrix([target])
        if value.shape != want.shape:
            raise ValueError(f"{what}: the printed column has shape {value.shape}, its "
                             f"target {want.shape}")
        res = [a - b for a, b in zip(value, want, strict=True)]
        w = ("identically" if all(zero(r) for r in res) else None) if zero else \
            _zero_in(res, so3)
        if w is None:
            raise ValueError(f"{what}: the printed column is not the expression it stands for")
        where.add(w)
    return Form(((lhs, tuple(e for e, _ in chain)),),
                "on SO(3)" if "on SO(3)" in where else "identically", note)
