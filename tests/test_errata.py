"""The errata report finds the misprints known from reading the note by hand.

Every expectation below comes from reading the note (not from the code). Each test runs twice
through the ``errata`` fixture: locally against the committed ``generated/errata.md`` (the
artifact a reader sees; ``make test`` regenerates it first when the manifest says it may be
stale), and, marked slow (CI, ``--slow``), against the report recomputed from the code by
:func:`~f2bp_sym.verification.errata.build` (about ten minutes). The section-2 entries that
need no derived system are also recomputed locally, in ``tests/test_errata_columns.py``.
"""

from __future__ import annotations

import pytest
from errata_report import COMMITTED, committed_rows, rows_of

from f2bp_sym.verification.errata import AGREES, DIFFERS, NOTATION, isolate_fixes


@pytest.fixture(scope="session")
def built_errata():
    """The full report recomputed from the code (slow: only the slow tests request it)."""
    from f2bp_sym.derivation.system import derive
    from f2bp_sym.verification.errata import build

    return build(derive(2))


@pytest.fixture(scope="session",
                params=["committed", pytest.param("built", marks=pytest.mark.slow)])
def errata(request):
    """label -> row (verdict, check, witness, printed and derived LaTeX) of the committed
    report, or (slow) of the report recomputed once per session."""
    if request.param == "committed":
        return committed_rows(COMMITTED.read_text())
    return rows_of(request.getfixturevalue("built_errata"))


@pytest.mark.parametrize("label", [
    "left_star", "right_star", "section 3, reduced Hamiltonian", "Poisson_bra_1",
    "EL_full_two (statement: Gamma(t) = R_1(t) r(t))", "section 3, the Poisson map lambda",
    "appendix, 'truncated to the third order'", "appendix, alpha_1 x dV/dalpha_1",
    "Ham-eq_1", "Ham-eq_2", "Ham-eq_3", "Ham-eq_4", "appendix, V(R, Gamma)",
    "appendix, dV/dLambda", "appendix, Lambda x dV/dLambda", "ELeq-vector", "EL-eq-here",
    "proof of Theorem 2.1, last line of the variation of Omega_i",
    "section 2, vector representation of T_1, T_2",
])
def test_known_errata_are_found(errata, label):
    assert errata[label].verdict == DIFFERS


@pytest.mark.parametrize("label", [
    "in_tens", "red-lag / red-l-vector", "R-dot-eq", "dot-O-and-G (and rel_R)",
    "Remark 1 (Pi_1 = I_1 Omega_1 + Gamma x P)", "EL_full_two (iii): variations",
    "Casimir (and LP-eq, the momentum-map norm chain)", "Ham_2_B",
    "ELequations (Theorem 2.1 (iv))", "Remark 2, Hamiltonian in (R, Lambda_1, Lambda_2, Gamma, P)",
])
def test_correct_results_agree(errata, label):
    assert errata[label].verdict == AGREES


@pytest.mark.parametrize("label", ["leg_1", "leg_2", "leg_3",
                                   "section 2, 'For further reference'"])
def test_notation_only(errata, label):
    """Misprints of notation: the mathematics behind them is confirmed by the computation."""
    e = errata[label]
    assert e.verdict == NOTATION
    assert "holds" in e.check and "fails" not in e.check


def test_every_difference_has_an_exact_witness(errata):
    import sympy as sp

    for e in errata.values():
        if e.verdict == DIFFERS:
            assert e.witness.startswith("witness: at "), e.label
            value = e.witness.rsplit(" = ", 1)[1]
            assert sp.Rational(value) != 0, e.label  # an exact non-zero rational
        else:
            assert e.witness == "", e.label


def test_the_named_causes_are_isolated(errata):
    """Each single fix alone fails; only the combination the row names makes it hold."""
    h = errata["section 3, reduced Hamiltonian"].check
    assert ("no fix fails, sign of Gamma x P fails, 1/m for m fails, sign of Gamma x P + 1/m "
            "for m holds; minimal: sign of Gamma x P + 1/m for m") in h
    v = errata["appendix, V(R, Gamma)"].check
    assert "minimal: masses exchanged + R^t Gamma for R Gamma" in v
    g = errata["appendix, dV/dLambda"].check
    assert "minimal: sign of the |Gamma|^-4 term + masses exchanged + R^t for R" in g
    ev = errata["ELeq-vector"].check
    assert ("eq. 1 fixes applied one combination at a time: no fix fails, sign of the sum holds"
            in ev)
    assert "eq. 2 fixes" in ev and ev.endswith("minimal: sign of the sum + R^t before the sum")
    tv = errata["section 2, vector representation of T_1, T_2"].check
    assert "T1 fixes applied" in tv and "minimal: sign of the sum; T2" in tv
    assert "T2 (on SO(3)) fixes" in tv and "minimal: sign of the sum + R^t before the sum" in tv
    # the alpha_1 row's named causes (prefactor, I21 - I21) are tried and shown insufficient
    a = errata["appendix, alpha_1 x dV/dalpha_1"].check
    assert ("factor 3 G m1/(2|Gamma|^5) + I22 - I21 for I21 - I21 fails; minimal: none: they "
            "do not account for the difference") in a


def test_isolate_fixes_finds_minimal_combinations():
    # holds with {a, b} or with {c}: both minimal, {a, b, c} is not
    out = isolate_fixes(["a", "b", "c"], lambda c: {"a", "b"} <= c or "c" in c)
    assert out.endswith("minimal: c; a + b")
    assert "no fix fails" in out and "a fails" in out and "a + b holds" in out


def test_pairing_decided_with_the_notes_definition(errata):
    """With <A, B> = 1/2 tr(A^t B) (the note's definition) {R, H} is half of R-dot-eq; the
    Frobenius reading reproduces it."""
    c = errata["Poisson_bra_1"].check
    assert "with the note's pairing 1/2 tr(A^t B) fails" in c
    assert "with tr(A^t B) holds" in c


def test_corrections_hold(errata):
    """For the equations of motion the corrected form is verified equal to the derivation."""
    for lab in ("Ham-eq_1", "Ham-eq_2", "Ham-eq_3", "Ham-eq_4"):
        assert "corrected holds" in errata[lab].check
        assert "this equation alone" in errata[lab].check
    assert "corrected (masses exchanged, R^t Gamma) holds" in errata["appendix, V(R, Gamma)"].check
    assert "dC/dt = 0 fails" in errata["Ham-eq_2"].check


def test_every_labelled_result_is_covered(errata):
    import re

    from conftest import SHARED, require_shared

    tex = require_shared(SHARED / "paper")
    files = sorted(tex.glob("*"))
    assert files, f"no paper source in {tex}"
    labels = set(re.findall(r"\\label\{([^}]+)\}", files[0].read_text()))
    # an empty label list would make the check below pass vacuously
    assert len(labels) >= 10, (files[0], sorted(labels))
    covered = " ".join(errata)
    # definitions and the action are not results; everything else must appear by label
    skip = {"action", "inf_so(3)", "calc_1", "R-dynamics", "Lagrangian", "rel_R"}
    missing = [lab for lab in labels - skip if lab not in covered]
    assert not missing, missing


def test_lambda_decided_bracket_by_bracket(errata):
    """The printed lambda preserves every bracket but is not invariant; the invariant map
    needs the shift Pi1 = M1 + Gamma x P, without which exactly the {Pi1, Gamma}, {Pi1, P}
    brackets (off-diagonal components: 12) fail."""
    c = errata["section 3, the Poisson map lambda"].check
    assert "printed map: all 210 brackets hold" in c
    assert "with Pi_1 = M_1: 12 of 210 brackets fail: {Pi1_x, Gamma_y}" in c
    assert "with Pi_1 = M_1 + Gamma x P: all 210 brackets hold" in c
    assert "printed (r unchanged) fails" in c


def test_hamiltonian_columns_are_printed_from_expressions(errata):
    """The two columns differ exactly where the fixes are: the sign of hat(Gamma) P and m
    against 1/(2m) (both printed from the matrix expressions checked against the verdict's)."""
    e = errata["section 3, reduced Hamiltonian"]
    assert r"\left(\Pi_{1} + \hat\Gamma P\right)" in e.printed
    assert r"\left(\Pi_{1} - \hat\Gamma P\right)" in e.derived
    assert r"\frac{m \left(P^{T} P\right)}{2}" in e.printed
    assert r"\frac{\left(P^{T} P\right)}{2 m}" in e.derived


def test_appendix_columns_are_printed_from_expressions(errata):
    """The appendix V and Gamma x dV/dGamma columns are matrix expressions (checked equal to
    the verdict's expressions): the masses exchanged and R I2 R^t for R^t I2 R."""
    v = errata["appendix, V(R, Gamma)"]
    assert r"m_{2} \left(\Gamma^{T} R^{T} \mathbb{I}_2 R \Gamma\right)" in v.printed
    assert r"m_{1} \left(\Gamma^{T} R \mathbb{I}_2 R^{T} \Gamma\right)" in v.derived
    c = errata["appendix, Lambda x dV/dLambda"]
    assert r"m_{2} \hat\Gamma R^{T} \mathbb{I}_2 R \Gamma" in c.printed
    assert r"m_{1} \hat\Gamma R \mathbb{I}_2 R^{T} \Gamma" in c.derived


def test_a_column_that_is_not_its_expression_is_refused():
    """printed_form refuses to print a form whose explicit value is not the target."""
    import sympy as sp

    from f2bp_sym.definitions import state as s
    from f2bp_sym.verification.errata import printed_form

    g = sp.MatrixSymbol("g", 3, 1)
    assert printed_form(2 * g, {g: s.Gamma}, 2 * s.Gamma, False, "ok").latex == "2 g"
    with pytest.raises(ValueError, match="wrong one"):
        printed_form(2 * g, {g: s.Gamma}, 3 * s.Gamma, False, "wrong one")
