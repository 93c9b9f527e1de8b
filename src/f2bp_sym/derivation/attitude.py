"""The attitude-augmented system: the reduced flow together with body 1's attitude R1.

The reduced state z does not contain the inertial attitudes; body 1's attitude obeys the
reconstruction equation ``dR1/dt = R1 hat(Omega1)`` with the body-frame angular velocity
``Omega1(z)`` of the reduced Legendre map (:mod:`.legendre`, ``velocities[0:3]``). The
augmented system on ``y = [z, R1 (9, row-major)]`` (:data:`f2bp_sym.contract.NSTATE_ATTITUDE`
entries) is

    ydot = [zdot(z), R1 hat(Omega1(z))].

Body 2's attitude follows as ``R2 = R1 R`` (R = R1^T R2); the verification rows
``attitude_orthogonality`` and ``attitude_body2`` (:mod:`f2bp_sym.verification.program_checks`)
check that this flow keeps R1 on SO(3) and that R2 obeys ``dR2/dt = R2 hat(Omega2)``.

The generated function ``rhs_attitude`` reads the outputs of the generated ``rhs`` and
``velocities`` of the same state (it *calls* them), so its zdot and Omega1 are those functions'
values, bit for bit; only the 9 products of ``R1 hat(Omega1)`` are its own arithmetic. Its
expressions are written in the call symbols :func:`call_symbol` (``rhs__k``,
``velocities__k``: output k of that function); :func:`explicit_attitude_rhs` substitutes the
derived expressions for them.
"""

from __future__ import annotations

import sympy as sp

from .. import contract
from ..definitions import state as s
from ..definitions.so3 import hat
from .generic_potential import GenericSystem

__all__ = [
    "ATTITUDE_CALLS",
    "attitude_rhs",
    "call_symbol",
    "call_values",
    "explicit_attitude_rhs",
]

#: the functions whose outputs ``rhs_attitude`` reads, in call order
ATTITUDE_CALLS: tuple[str, ...] = ("rhs", "velocities")


def call_symbol(function: str, k: int) -> sp.Symbol:
    """Output ``k`` (flat, row-major) of the generated ``function`` of the same state, as a
    symbol ``<function>__<k>`` (the code generator evaluates the function once and reads it)."""
    return sp.Symbol(f"{function}__{k}", real=True)


def attitude_rhs(rhs_R1: sp.Matrix | None = None) -> list[sp.Expr]:
    """The 30 outputs of ``rhs_attitude`` in call symbols: ``[rhs__0..20, (R1 hat(W))
    row-major]`` with ``W = (velocities__0, __1, __2) = Omega1``.

    ``rhs_R1`` replaces ``R1 hat(W)`` (a 3x3 matrix in ``s.R1`` and ``W``), for tests of the
    verification rows with a wrong attitude equation.
    """
    W = sp.Matrix([call_symbol("velocities", k) for k in range(3)])
    R1dot = s.R1 * hat(W) if rhs_R1 is None else rhs_R1
    zdot = [call_symbol("rhs", k) for k in range(contract.NSTATE)]
    return zdot + list(R1dot)


def call_values(g: GenericSystem) -> dict[sp.Symbol, sp.Expr]:
    """The call symbols of :func:`attitude_rhs` as derived expressions: ``rhs__k`` = the
    right-hand side ``B grad H`` with V's partials as symbols, ``velocities__k`` = the
    Legendre map's ``[Omega1, Omega2, Gammadot]``."""
    f = g.rhs_explicit()
    out = {call_symbol("rhs", k): f[k] for k in range(contract.NSTATE)}
    out.update({call_symbol("velocities", k): v for k, v in enumerate(g.velocity_outputs())})
    return out


def explicit_attitude_rhs(g: GenericSystem, outputs: list[sp.Expr] | None = None
                          ) -> list[sp.Expr]:
    """``ydot`` (30 expressions in y, the parameters and V's partials): the outputs of
    :func:`attitude_rhs` (or ``outputs``) with the call symbols replaced by
    :func:`call_values`."""
    vals = call_values(g)
    return [sp.sympify(e).xreplace(vals) for e in (outputs or attitude_rhs())]
