"""The generic-potential and potential-program verification rows: they pass on the derived
equations and fail on wrong ones (mutations of the program, the bracket form or the field)."""

from __future__ import annotations

import dataclasses

import pytest
import sympy as sp

from f2bp_sym.definitions import state as s
from f2bp_sym.definitions.so3 import hat
from f2bp_sym.derivation import potential_program as pp
from f2bp_sym.derivation.attitude import attitude_rhs
from f2bp_sym.derivation.generic_potential import derive_generic
from f2bp_sym.derivation.system import derive
from f2bp_sym.verification import program_checks as pc
from f2bp_sym.verification.identities import run_row
from f2bp_sym.verification.zero import FAILS, IDENTICALLY, ON_SO3, classify


@pytest.fixture(scope="module")
def d2():
    return derive(2)


@pytest.mark.parametrize("k", range(8))
def test_generic_rows(d2, k):
    row = run_row(*pc.generic_checks(d2)[k])
    assert row.ok, (row.key, row.status, row.expected)


@pytest.mark.parametrize("order", [2, 3])
def test_order_rows(order):
    for c in pc.order_checks(order):
        row = pc.run_order_row(*c)
        assert row.ok, (row.key, row.status)


def _mutated_program(order: int, name: str, change):
    """A copy of the program with one statement changed (``change(expr) -> expr``)."""
    prog = pp.potential_program(order)
    stmts = tuple((sym, change(e) if sym.name == name else e) for sym, e in prog.statements)
    assert stmts != prog.statements
    return dataclasses.replace(prog, statements=stmts)


def test_value_row_fails_when_a_field_sum_loses_a_term(monkeypatch):
    bad = _mutated_program(3, "ef_0_0_0_0_0_0", lambda e: e - e.args[0])
    monkeypatch.setattr(pc, "potential_program", lambda order: bad)
    assert any(v != 0 for v in pc.program_value(3, points=1))


def test_derivative_row_fails_for_a_wrong_hessian_entry(monkeypatch):
    bad = _mutated_program(2, "Vzz_15_16", lambda e: sp.Rational(1001, 1000) * e)
    monkeypatch.setattr(pc, "potential_program", lambda order: bad)
    assert any(v != 0 for v in pc.program_derivatives(2, points=1, directions=1))


def test_recurrence_row_fails_for_a_wrong_recurrence(monkeypatch):
    bad = _mutated_program(2, "dr_1_1_0", lambda e: e * sp.Rational(11, 10))
    monkeypatch.setattr(pc, "potential_program", lambda order: bad)
    assert any(v != 0 for v in pc.program_recurrences(2))


def test_generic_energy_fails_for_a_wrong_bracket_entry(monkeypatch):
    g = derive_generic()
    B = g.B.copy()
    B[9, 15] = B[9, 15] + s.P[0]  # a spurious coupling Pi1_x <- dH/dGamma_x
    rhs = sp.Matrix([sp.Add(*[B[k, l] * sp.Symbol(f"Hz_{l}", real=True)
                              for l in range(21) if B[k, l] != 0]) for k in range(21)])
    bad = dataclasses.replace(g, B=B, rhs=rhs)
    monkeypatch.setattr(pc, "derive_generic", lambda: bad)
    from f2bp_sym.verification.zero import FAILS, classify

    assert classify(pc.generic_energy()) == FAILS


def test_energy_along_the_field_fails_with_a_wrong_gradient(monkeypatch):
    """Energy at order 2 fails at the rational points when one partial of V is off."""
    import f2bp_sym.derivation.export as ex

    bad = _mutated_program(2, "Vz_16", lambda e: sp.Rational(101, 100) * e)
    real = ex.program_statements

    def statements(order):
        g = derive_generic()
        return list(bad.statements) + list(g.gradient_statements)

    monkeypatch.setattr(pc, "program_statements", statements)
    assert real is ex.program_statements
    assert any(v != 0 for v in pc.flow_conservation(2, "energy", points=1))


def test_attitude_rows_need_the_right_attitude_equation():
    W = sp.Matrix(sp.symbols("velocities__0:3", real=True))
    # the right form passes; hat(Omega1) R1 (inertial-frame form) breaks dR2/dt = R2 hat(Omega2)
    assert classify(pc.attitude_body2(attitude_rhs())) == IDENTICALLY
    wrong = attitude_rhs(hat(W) * s.R1)
    assert classify(pc.attitude_body2(wrong)) == FAILS
    # a non-skew factor (R1 diag(Omega1)) leaves SO(3)
    assert classify(pc.attitude_orthogonality(attitude_rhs())) == ON_SO3
    assert classify(pc.attitude_orthogonality(attitude_rhs(s.R1 * sp.diag(*W)))) == FAILS
    # body 2's equation needs Omega1 itself, not another vector (Omega2 in its place)
    W2 = sp.Matrix(sp.symbols("velocities__3:6", real=True))
    assert classify(pc.attitude_body2(attitude_rhs(s.R1 * hat(W2)))) == FAILS
