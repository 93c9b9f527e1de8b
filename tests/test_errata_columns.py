"""The errata's printed and derived columns are printed from the SymPy expressions their
checks use (issue 16, item 6), and a column that is not its expression is refused.

Fast: the section-2 entries that need no derived system are recomputed here and must match
the committed report exactly; the slow variant walks every recomputed entry.
"""

from __future__ import annotations

import ast
import inspect

import pytest
import sympy as sp
from errata_report import COMMITTED, committed_rows

from f2bp_sym.definitions import state as s
from f2bp_sym.definitions.so3 import gradient, hat
from f2bp_sym.verification import errata as E
from f2bp_sym.verification.structured import (
    Cross,
    Form,
    Hat,
    NamedScalar,
    Prose,
    Scalar,
)

#: the columns that are wording or notation, not formulas (read from the note: the ill-typed
#: [hat a, hat b] = a x b, the unreduced H with dual metrics, the "third order" wording)
PROSE = {("section 2, 'For further reference'", "printed"), ("Ham_2_B", "printed"),
         ("appendix, 'truncated to the third order'", "printed"),
         ("appendix, 'truncated to the third order'", "derived")}


@pytest.fixture(scope="session")
def algebra_entries():
    """The entries of section 2 that need no derived system, recomputed (a few seconds)."""
    return [fn() for fn in E.entries(None)]


def _columns_are_forms(errata):
    for e in errata:
        for side in ("printed", "derived"):
            col = getattr(e, side)
            if (e.label, side) in PROSE:
                assert isinstance(col, Prose) and col.why, (e.label, side)
            else:
                assert isinstance(col, Form), (e.label, side, col)
                # every piece of the LaTeX is printed from a SymPy expression
                assert all(isinstance(x, sp.Basic) for _, chain in col.equations for x in chain)
                assert col.where in ("identically", "on SO(3)")


def test_algebra_entries_columns_are_forms(algebra_entries):
    assert len(algebra_entries) == E.N_ALGEBRA
    _columns_are_forms(algebra_entries)


@pytest.mark.slow
def test_every_entrys_columns_are_forms():
    from f2bp_sym.derivation.system import derive

    _columns_are_forms(E.build(derive(2)))


def test_no_column_is_a_literal_latex_string():
    """Static walk of every ``Erratum(...)`` in errata.py: its printed and derived arguments
    are never string literals, f-strings or concatenations with strings (the columns typed
    by hand that could drift from the check)."""
    tree = ast.parse(inspect.getsource(E))
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
             and isinstance(n.func, ast.Name) and n.func.id == "Erratum"]
    assert len(calls) >= 30, len(calls)  # one per entry function (the legs share one)

    def stringy(node):
        if isinstance(node, ast.Constant | ast.JoinedStr):
            return True
        return isinstance(node, ast.BinOp) and (stringy(node.left) or stringy(node.right))

    for c in calls:
        if len(c.args) < 5:
            continue  # the rebuild in build() passes a dict
        for arg in c.args[3:5]:
            assert not stringy(arg), ast.unparse(c)[:200]


def test_the_committed_report_prints_the_same_columns(algebra_entries):
    """The recomputed section-2 entries and the committed report agree field by field (so
    the committed report is current for them); the prose columns are exactly :data:`PROSE`."""
    committed = committed_rows(COMMITTED.read_text())
    for e in algebra_entries:
        c = committed[e.label]
        assert (c.verdict, c.check, c.witness) == (e.verdict, e.check, e.witness), e.label
        assert (c.printed, c.derived) == (e.printed.latex, e.derived.latex), e.label
    prose = {(lab, side) for lab, r in committed.items()
             for side, flag in (("printed", r.printed_prose), ("derived", r.derived_prose))
             if flag}
    assert prose == PROSE


def test_a_wrong_column_is_refused():
    """A form that is not its target raises, naming the column: a wrong coefficient, a wrong
    member of a chain, a wrong shape, and a wrong non-commuting form."""
    g = sp.MatrixSymbol("g", 3, 1)
    assert E.printed_form(2 * g, {g: s.Gamma}, 2 * s.Gamma, False, "ok").latex == "2 g"
    with pytest.raises(ValueError, match="wrong one"):
        E.printed_form(2 * g, {g: s.Gamma}, 3 * s.Gamma, False, "wrong one")
    with pytest.raises(ValueError, match="second member"):
        E.chain_form(None, [(2 * g, 2 * s.Gamma), (Cross(g, g), 2 * s.Gamma)], {g: s.Gamma},
                     False, "second member")
    with pytest.raises(ValueError, match="shape"):
        E.printed_form(Hat(g), {g: s.Gamma}, s.Gamma, False, "hat for a vector")
    a, b = (NamedScalar(n, commutative=False) for n in "AB")
    with pytest.raises(ValueError, match="non-commuting"):  # AB is not BA
        E.printed_form(a * b, {}, b * a, False, "non-commuting", zero=lambda e: sp.expand(e) == 0)


def test_the_alpha1_form_with_the_extra_factor_is_refused():
    """Issue 16's drift: the general alpha_1 x dV/dalpha_1 once printed an extra factor
    (Gamma . alpha_1); printed from the checked expression that form cannot appear."""
    from f2bp_sym.definitions.algebra import Norm3
    from f2bp_sym.verification import paper

    a1 = s.R[:, 0]
    target = a1.cross(gradient(paper.potential_corrected(), a1))
    Gm, Rm, I2m = sp.MatrixSymbol("G", 3, 1), sp.MatrixSymbol("R", 3, 3), \
        sp.MatrixSymbol("I", 3, 3)
    e1, ha1, a1m = sp.MatrixSymbol("e", 3, 1), sp.MatrixSymbol("h", 3, 3), \
        sp.MatrixSymbol("a", 3, 1)
    ex = {Gm: s.Gamma, Rm: s.R, I2m: s.I2, e1: sp.Matrix([1, 0, 0]), ha1: hat(a1), a1m: a1}
    right = 3 * s.G * s.m1 / Norm3(*s.Gamma)**5 * Scalar(e1.T * I2m * Rm.T * Gm) * (ha1 * Gm)
    assert E.printed_form(right, ex, target, False, "right").where == "identically"
    wrong = right * Scalar(Gm.T * a1m)
    with pytest.raises(ValueError, match="extra factor"):
        E.printed_form(wrong, ex, target, False, "extra factor")
    # and the refusal is right on SO(3) too: an exact point on SO(3) where they differ
    from f2bp_sym.verification.structured import explicit_value
    from f2bp_sym.verification.witness import find_witness

    res = list(explicit_value(wrong, ex) - target)
    assert find_witness(res, so3=True) is not None
