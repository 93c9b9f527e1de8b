"""Constant-lag tidal torques on both bodies and their back-reaction on the mutual orbit.

Model (Jacobson & Scheeres 2011, Icarus 214, 161, eq. 1 and Sec. 2; the "constant lag" form
of Goldreich & Sari): the tide raised on body i by body j exerts on body i the torque of
magnitude

    |T_i| = (3/2) k2_i G m_j^2 R_i^5 / r^6 * sin(2 lag_i)      (i, j = 1, 2; j != i),

with ``k2_i`` the Love number, ``lag_i`` the (constant) geometric lag angle of the tidal bulge
and ``R_i`` the body's (reference) radius; the quality factor is ``Q_i = 1 / sin(2 lag_i)``
(for a small lag ``~ 1 / (2 lag_i)``); ``r = |Gamma|`` the separation.  The torque lies along
the orbit normal and slows the spin relative to the orbit:

    T_i = - |T_i| s(x_i / w) h_hat,       x_i = omega_i . h_hat - n,

in body 1's frame, where ``h_hat = (Gamma x P) / |Gamma x P|`` (orbit normal),
``n = |Gamma x P| / (m |Gamma|^2)`` the instantaneous orbital rate (``P / m`` is the inertial
relative velocity in body-1 axes, so ``Gamma x P / (m r^2)`` is the orbital angular
velocity), ``omega_1 = Omega1`` and ``omega_2 = R Omega2`` the spins from the reduced
Legendre map (the generated ``velocities``).  The sign of ``omega_i - n`` changes at
synchronous rotation; ``s(u) = tanh(u)`` replaces it smoothly, with the width ``w``
(``sync_width``, rad/s, a tide parameter): for ``|x_i| >> w`` the torque is the constant-lag
value, within ``|x_i| ~ w`` it goes to zero linearly (a viscous-like damping of the
libration), so the right-hand side stays smooth and the step control sees no jump.

Back-reaction: the equal and opposite forces ``+F`` on body 2 and ``-F`` on body 1 with

    F = - (T x Gamma) / |Gamma|^2,        T = T_1 + T_2,

change the orbital angular momentum by ``Gamma x F = -T + Gamma (Gamma . T) / r^2 = -T``
(``T`` is along the orbit normal, normal to Gamma), so the total angular momentum is conserved
exactly.  In the reduced variables (body-1 frame for Pi1 and P, body-2 frame for Pi2)::

    dPi1/dt += T_1 + Gamma x F,     dPi2/dt += R^T T_2,     dP/dt += F,

R and Gamma are unchanged (their rates are velocities).  Checked here, symbolically:
the increment of the total angular momentum ``Pi1 + R Pi2`` vanishes (with ``R R^T = I``),
and the power of the tidal terms, ``dH/dt = Omega1 . dPi1 + Omega2 . dPi2 + Gammadot . dP``
(the gradient of the reduced Hamiltonian in the momenta is the velocity, checked too),
equals ``- sum_i |T_i| s(x_i / w) x_i <= 0``: the energy never increases.

The generated function ``rhs_tidal`` calls ``rhs`` and ``velocities`` of the same state
(call symbols ``rhs__k``, ``velocities__k``, :mod:`.attitude`) and adds the terms; it reads
the tide block appended to p (:data:`f2bp_sym.contract.TIDE_BLOCKS`).
"""

from __future__ import annotations

import sympy as sp

from .. import contract
from ..definitions import state as s
from ..definitions.algebra import expand
from .attitude import call_symbol
from .generic_potential import GenericSystem
from .legendre import DerivationError

__all__ = [
    "TIDAL_CALLS",
    "TIDE_SYMBOLS",
    "k2",
    "lag",
    "radius",
    "sync_width",
    "tidal_forcing",
    "tidal_increments",
    "tidal_rhs",
    "tide_param_index",
    "verify_tides",
]

#: the functions whose outputs ``rhs_tidal`` reads, in call order
TIDAL_CALLS: tuple[str, ...] = ("rhs", "velocities")

k2 = sp.symbols("k2_1 k2_2", positive=True)
lag = sp.symbols("lag_1 lag_2", positive=True)
radius = sp.symbols("Rtide_1 Rtide_2", positive=True)
sync_width = sp.Symbol("sync_width", positive=True)
#: the tide parameters in the contract's order (k2, lag, radius per body, then the width)
TIDE_SYMBOLS: tuple[sp.Symbol, ...] = (*k2, *lag, *radius, sync_width)


def tide_param_index(order: int) -> dict[sp.Symbol, int]:
    """Index of each tide symbol in the parameter vector ``[p, tide]`` of ``rhs_tidal``."""
    base = contract.tide_offset(order)
    out: dict[sp.Symbol, int] = {}
    for name, syms in (("k2", k2), ("lag", lag), ("radius", radius),
                       ("sync_width", (sync_width,))):
        b = contract.tide_block(name)
        for k, sym in enumerate(syms):
            out[sym] = base + b.start + k
    if len(out) != contract.NTIDE:
        raise DerivationError("tide symbols disagree with contract.TIDE_BLOCKS")
    return out


def _cross(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    return a.cross(b)


def _torque_magnitudes(r2: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """``|T_1|, |T_2|`` of the constant-lag model at squared separation ``r2``."""
    masses = (s.m2, s.m1)  # body i's tide is raised by the other body
    return tuple(sp.Rational(3, 2) * k2[i] * s.G * masses[i] ** 2 * radius[i] ** 5
                 * sp.sin(2 * lag[i]) / r2 ** 3 for i in range(2))


def tidal_forcing(omega1: sp.Matrix, omega2_b2: sp.Matrix,
                  magnitudes: tuple[sp.Expr, sp.Expr] | None = None,
                  sign: object = None) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """``(T_1, T_2, F)`` in body-1 axes for body spins ``omega1`` (body-1 frame) and
    ``omega2_b2`` (body-2 frame): the torques on the bodies and the force on the relative
    motion (module docstring).

    ``magnitudes`` replaces ``|T_i|`` and ``sign(u)`` replaces ``tanh`` (symbols for the
    checks of :func:`verify_tides`)."""
    G_, P_ = s.Gamma, s.P
    r2 = (G_.T * G_)[0, 0]
    h = _cross(G_, P_)
    hn = sp.sqrt((h.T * h)[0, 0])
    h_hat = h / hn
    n = hn / (s.m_red * r2)
    mags = _torque_magnitudes(r2) if magnitudes is None else magnitudes
    sgn = sp.tanh if sign is None else sign
    spins = (omega1, s.R * omega2_b2)
    torques = []
    for i in range(2):
        x = (spins[i].T * h_hat)[0, 0] - n
        torques.append(-mags[i] * sgn(x / sync_width) * h_hat)
    F = -_cross(torques[0] + torques[1], G_) / r2
    return torques[0], torques[1], F


def tidal_increments(omega1: sp.Matrix, omega2_b2: sp.Matrix,
                     magnitudes: tuple[sp.Expr, sp.Expr] | None = None,
                     sign: object = None) -> sp.Matrix:
    """``(dPi1, dPi2, dP)`` (9 entries) added to zdot by the tides: ``T_1 + Gamma x F``,
    ``R^T T_2``, ``F`` (:func:`tidal_forcing`, same arguments)."""
    t1, t2, F = tidal_forcing(omega1, omega2_b2, magnitudes, sign)
    return (t1 + _cross(s.Gamma, F)).col_join(s.R.T * t2).col_join(F)


def _call_spins() -> tuple[sp.Matrix, sp.Matrix]:
    w = [call_symbol("velocities", k) for k in range(6)]
    return sp.Matrix(w[0:3]), sp.Matrix(w[3:6])


def tidal_rhs() -> list[sp.Expr]:
    """The 21 outputs of ``rhs_tidal`` in call symbols: ``rhs__k`` plus the tidal increments
    at the spins ``velocities__0..5`` (contract order; R and Gamma unchanged)."""
    omega1, omega2 = _call_spins()
    inc = tidal_increments(omega1, omega2)
    zdot = [call_symbol("rhs", k) for k in range(contract.NSTATE)]
    add = [0] * contract.NSTATE
    for name, rows in (("Pi1", inc[0:3, 0]), ("Pi2", inc[3:6, 0]), ("P", inc[6:9, 0])):
        b = contract.block(name)
        for k in range(b.size):
            add[b.start + k] = rows[k]
    return [zdot[k] + add[k] for k in range(contract.NSTATE)]


def verify_tides(g: GenericSystem) -> None:
    """The identities of the module docstring; raises :class:`DerivationError` if one fails.

    1. ``dPi1 + R dPi2 = 0`` with ``R R^T = I`` (total angular momentum conserved);
    2. ``dH/dz`` in the momenta is ``(Omega1, Omega2, Gammadot)`` of the Legendre map;
    3. ``Omega1 . dPi1 + Omega2 . dPi2 + Gammadot . dP = - sum_i lambda_i x_i``
       (torques ``lambda_i sign(x_i)`` with free symbols ``lambda_i``, ``sign`` undefined).
    """
    lam = sp.symbols("lambda_1 lambda_2", real=True)
    sgn = sp.Function("sgn")
    w1 = sp.Matrix(sp.symbols("w1_x w1_y w1_z", real=True))
    w2 = sp.Matrix(sp.symbols("w2_x w2_y w2_z", real=True))
    # 1. dPi1 + R dPi2 = T1 + Gamma x F + R R^T T2 = T1 + T2 + Gamma x F on SO(3)
    t1, t2, F = tidal_forcing(w1, w2, magnitudes=lam, sign=sgn)
    total = t1 + t2 + _cross(s.Gamma, F)
    if not total.applyfunc(lambda e: expand(sp.together(e))).is_zero_matrix:
        raise DerivationError("tides: the torques and the back-reaction do not cancel: "
                              "total angular momentum not conserved")
    inc = tidal_increments(w1, w2, magnitudes=lam, sign=sgn)
    # 2. gradient of H in the momenta = velocities
    vel = g.velocity_outputs()
    for k, (blk, v0) in enumerate((("Pi1", 0), ("Pi2", 3), ("P", 6))):
        b = contract.block(blk)
        for c in range(3):
            d = sp.diff(g.H, s.Z[b.start + c]) - vel[v0 + c]
            if expand(sp.cancel(sp.together(d))) != 0:
                raise DerivationError(f"tides: dH/d{blk}[{c}] is not the velocity ({k})")
    # 3. the power of the tidal terms at velocities (w1, w2) and Gammadot = P/m - w1 x Gamma
    gdot = s.P / s.m_red - _cross(w1, s.Gamma)
    power = (w1.T * inc[0:3, 0] + w2.T * inc[3:6, 0] + gdot.T * inc[6:9, 0])[0, 0]
    h = _cross(s.Gamma, s.P)
    r2 = (s.Gamma.T * s.Gamma)[0, 0]
    hh = sp.sqrt((h.T * h)[0, 0])
    h_hat = h / hh
    n = hh / (s.m_red * r2)
    xs = [(w1.T * h_hat)[0, 0] - n, ((s.R * w2).T * h_hat)[0, 0] - n]
    want = -sum(lam[i] * sgn(xs[i] / sync_width) * xs[i] for i in range(2))
    diff = sp.expand(sp.together(sp.expand(power - want)))
    if diff != 0:
        raise DerivationError(f"tides: the tidal power is not -sum lambda_i s_i x_i: {diff}")
