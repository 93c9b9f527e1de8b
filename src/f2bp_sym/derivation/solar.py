"""Solar gravity on the pair in the Hill approximation: an external potential and its equations.

Setting (issue 13, section 3). The pair's barycentre moves on a heliocentric Keplerian orbit:
``rb`` (inertial frame, from the Sun to the barycentre) and ``vb = rbdot`` obey
``vbdot = -GMsun rb / abs(rb)^3`` (the binary's back-reaction on that orbit is neglected: Hill
approximation, Sun's mass >> the pair's). The Sun seen from the barycentre is at ``S = -rb``;
in body-1 axes ``s1 = R1^T S``, in body-2 axes ``s2 = R^T s1``, with ``d^2 = rb . rb``.

Potential. The Sun's point-mass potential ``-GMsun dm / abs(S - x)`` on every mass element at
``x`` (from the barycentre), expanded to second order in ``abs(x) / d``,
``1/abs(S - x) = 1/d + S.x/d^3 + (3 (S.x)^2 - d^2 x.x) / (2 d^5) + O(abs(x)^3/d^4)``:
the monopole moves the barycentre (above), the dipole vanishes (barycentre), and the quadrupole
splits, with ``x = x_i + R_i rho`` (body i's centre plus a point of it) and
``sum m_i x_i x_i^T = m r r^T`` (``m = m1 m2/(m1 + m2)``, ``r = r2 - r1 = R1 Gamma``), into

    V_orb = -GMsun m (3 (s1.Gamma)^2 - d^2 Gamma.Gamma) / (2 d^5)      (Hill tidal term)
    V_i   =  GMsun (3 s_i^T I_i s_i - d^2 tr I_i) / (2 d^5)             (MacCullagh, body i)

(``int rho rho^T dm = J = tr(I)/2 Id - I``, so ``3 s^T J s - d^2 tr J = d^2 tr I - 3 s^T I s``);
``V_ext = V_orb + V_1 + V_2`` is a function of ``(R, Gamma, R1, rb)``.

Bracket on ``y = [z, R1]``. The reduced bracket of z (eq. Poisson_bra_1) is extended by the
left-trivialised pairing of T*SO(3): ``{R1_ij, Pi1_k} = (R1 hat(e_k))_ij``, ``{R1, R1} = 0``,
``{R1, z_k} = 0`` for the other k. It gives the reconstruction equation
``R1dot = {R1, H} = R1 hat(dH/dPi1) = R1 hat(Omega1)`` (:mod:`.attitude`) and, by
antisymmetry, the R1-dependence of a Hamiltonian enters the Pi1 equation as
``{Pi1_k, V} = -(R1 hat(e_k)) : dV/dR1``: the derivative of V when body 1's frame (and with it
z's whole configuration) turns by ``R1 -> R1 exp(hat(eta))``. Since V reads R1 only through
``s1 = R1^T S`` (``ds1 = s1 x eta``), this is the torque ``s1 x dV/ds1`` (checked here
symbolically). So, with ``B`` the reduced structure matrix,

    zdot = zdot_mutual + B grad_z V_ext + e_Pi1 (s1 x dV_ext/ds1),

``dV_ext/dz`` taken at fixed s1 (only the R and Gamma slots). The checks
:func:`angular_momentum_defect` and :func:`energy_defect` (run by :func:`solar_system`) prove
that the total angular momentum ``L = R1 (Pi1 + R Pi2)`` changes at the rate of the external
torque ``R1 (s1 x dV_ext/ds1)`` and that ``H + V_ext`` changes only through the Sun's motion,
``d(H + V_ext)/dt = dV_ext/drb . vb``, for every mutual potential (its partials kept as the
generic symbols ``Hz_l``). ``H + V_ext`` is therefore *not* conserved.

Generated functions (:data:`f2bp_sym.contract.FUNCTIONS`): ``rhs_solar`` on
``y = [z, R1, rb, vb, GMsun]`` (:data:`f2bp_sym.contract.SOLAR_BLOCKS`; the Sun's GM is carried
as a constant entry of the state, ``GMsun dot = 0``, so the parameter vector and the steppers'
autonomous ``f(y, p, out)`` stay as they are): ``[zdot, R1 hat(Omega1), vb, vbdot, 0]``; it
reads the generated ``rhs`` and ``velocities`` of the same state (call symbols, as
``rhs_attitude``), so with ``GMsun = 0`` its z-rate is ``rhs``'s bit for bit. ``energy_solar``:
``H + V_ext`` (reads the generated ``energy``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .. import contract
from ..definitions import state as s
from ..definitions.algebra import expand
from ..definitions.orthogonality import normal_form
from ..definitions.so3 import hat
from .attitude import call_symbol
from .generic_potential import derive_generic, hamiltonian_gradient_symbol
from .legendre import DerivationError

__all__ = [
    "ENERGY_SOLAR_CALLS",
    "GM_SUN",
    "RB",
    "SOLAR_CALLS",
    "SOLAR_INPUTS",
    "VB",
    "SolarSystem",
    "angular_momentum_defect",
    "energy_defect",
    "energy_solar_outputs",
    "external_potential",
    "solar_rhs",
    "solar_system",
    "sun_symbols",
]

#: heliocentric position (Sun -> barycentre) and velocity of the barycentre, inertial frame
RB = sp.Matrix(sp.symbols("rb_x rb_y rb_z", real=True))
VB = sp.Matrix(sp.symbols("vb_x vb_y vb_z", real=True))
#: the Sun's gravitational parameter G M_sun, a constant entry of the solar state
GM_SUN = sp.Symbol("GMsun", real=True)
#: the inputs of ``rhs_solar`` and ``energy_solar``: y = [z, R1, rb, vb, GMsun]
SOLAR_INPUTS: list[sp.Symbol] = s.Y + list(RB) + list(VB) + [GM_SUN]
#: the functions whose outputs ``rhs_solar`` / ``energy_solar`` read, in call order
SOLAR_CALLS: tuple[str, ...] = ("rhs", "velocities")
ENERGY_SOLAR_CALLS: tuple[str, ...] = ("energy",)

_GAMMA_SLOTS = tuple(range(contract.GAMMA.start, contract.GAMMA.stop))
_R_SLOTS = tuple(range(contract.R.start, contract.R.stop))
_PI1_SLOTS = tuple(range(contract.PI1.start, contract.PI1.stop))


def sun_direction_body1() -> sp.Matrix:
    """``s1 = R1^T S`` with ``S = -rb`` the Sun's position from the barycentre."""
    return s.R1.T * (-RB)


def external_potential(s1: sp.Matrix | None = None) -> sp.Expr:
    """``V_ext = V_orb + V_1 + V_2`` (module docstring) in Gamma, R, the inertia tensors, the
    masses, ``d^2 = rb . rb`` and the Sun's direction ``s1`` in body-1 axes (default
    :func:`sun_direction_body1`; a free 3-vector for the partials at fixed s1)."""
    s1 = sun_direction_body1() if s1 is None else s1
    d2 = (RB.T * RB)[0]
    inv5 = d2 ** sp.Rational(-5, 2)
    s2 = s.R.T * s1
    sg = (s1.T * s.Gamma)[0]
    gg = (s.Gamma.T * s.Gamma)[0]
    v_orb = -GM_SUN * s.m_red * (3 * sg**2 - d2 * gg) * inv5 / 2
    v_1 = GM_SUN * (3 * (s1.T * s.I1 * s1)[0] - d2 * s.I1.trace()) * inv5 / 2
    v_2 = GM_SUN * (3 * (s2.T * s.I2 * s2)[0] - d2 * s.I2.trace()) * inv5 / 2
    return v_orb + v_1 + v_2


@dataclass(frozen=True)
class SolarSystem:
    """The external terms of the equations (module docstring)."""

    #: B grad_z V_ext + e_Pi1 (s1 x dV_ext/ds1): the 21 external terms of zdot
    zdot_external: sp.Matrix
    #: the external torque about the barycentre in body-1 axes, s1 x dV_ext/ds1
    torque_body1: sp.Matrix
    #: the Kepler acceleration of the barycentre
    kepler: sp.Matrix
    #: V_ext in y's symbols
    V: sp.Expr
    #: zdot_external and torque_body1 with s1 a free vector (:func:`sun_symbols`)
    zdot_external_free: sp.Matrix
    torque_free: sp.Matrix


def sun_symbols() -> sp.Matrix:
    """The Sun's position in body-1 axes as a free vector ``sun1`` (for partials at fixed
    s1; the equations read R1 only through s1)."""
    return sp.Matrix(sp.symbols("sun1_x sun1_y sun1_z", real=True))


def _r1_coupling(V: sp.Expr) -> sp.Matrix:
    """``{Pi1_k, V}`` through R1: ``-(R1 hat(e_k)) : dV/dR1`` (module docstring)."""
    dVdR1 = s.R1.applyfunc(lambda x: sp.diff(V, x))
    out = []
    for k in range(3):
        e = sp.zeros(3, 1)
        e[k] = 1
        M = s.R1 * hat(e)
        out.append(-sum(M[i, j] * dVdR1[i, j] for i in range(3) for j in range(3)))
    return sp.Matrix(out)


@cache
def solar_system() -> SolarSystem:
    """Derive the external terms, check the bracket's R1 term against ``s1 x dV/ds1`` and run
    the angular-momentum and energy checks (:class:`DerivationError` if one fails)."""
    g = derive_generic()
    w = sun_symbols()
    Vw = external_potential(w)
    at_s1 = dict(zip(w, sun_direction_body1(), strict=True))
    grad = sp.zeros(contract.NSTATE, 1)
    for a in _R_SLOTS + _GAMMA_SLOTS:
        grad[a] = sp.diff(Vw, s.Z[a])
    torque_w = w.cross(sp.Matrix([sp.diff(Vw, x) for x in w]))
    torque = torque_w.xreplace(at_s1)
    # the bracket's R1 term equals the torque s1 x dV/ds1
    coupling = _r1_coupling(external_potential())
    if not (coupling - torque).applyfunc(expand).is_zero_matrix:
        raise DerivationError("{Pi1, V_ext} through R1 differs from s1 x dV_ext/ds1")
    zdot_w = g.B * grad
    for i, a in enumerate(_PI1_SLOTS):
        zdot_w[a] += torque_w[i]
    d2 = (RB.T * RB)[0]
    kepler = -GM_SUN * RB * d2 ** sp.Rational(-3, 2)
    sysm = SolarSystem(zdot_external=zdot_w.xreplace(at_s1), torque_body1=torque, kepler=kepler,
                       V=external_potential(), zdot_external_free=zdot_w, torque_free=torque_w)
    for name, defect in (("angular momentum", angular_momentum_defect(sysm)),
                         ("energy", energy_defect(sysm).applyfunc(expand))):
        if not defect.is_zero_matrix:
            raise DerivationError(f"solar gravity: the {name} check fails")
    return sysm


def _generic_flow(sysm: SolarSystem, free: bool = False) -> tuple[sp.Matrix, sp.Matrix]:
    """(zdot, R1dot) with the mutual part ``B Hz`` in the generic gradient symbols ``Hz_l``
    (any mutual potential) plus the external terms (``free``: with s1 free);
    ``Omega1 = Hz_9..11``."""
    g = derive_generic()
    n = contract.NSTATE
    hz = sp.Matrix([hamiltonian_gradient_symbol(l) for l in range(n)])
    zdot = g.B * hz + (sysm.zdot_external_free if free else sysm.zdot_external)
    omega1 = hz[contract.PI1.start:contract.PI1.stop, 0]
    return zdot, s.R1 * hat(omega1)


def angular_momentum_defect(sysm: SolarSystem) -> sp.Matrix:
    """``R1^T (dL/dt - R1 (s1 x dV_ext/ds1))`` along the flow, ``L = R1 (Pi1 + R Pi2)``, as
    ``Omega1 x L1 + dL1/dt - s1 x dV_ext/ds1`` with ``L1 = Pi1 + R Pi2`` (``R1dot = R1
    hat(Omega1)``), s1 free and the mutual potential generic; reduced to its normal form on
    SO(3) in R (:func:`f2bp_sym.definitions.orthogonality.normal_form`), since the bracket's
    Noether identity holds on SO(3). Zero."""
    zdot, _ = _generic_flow(sysm, free=True)
    omega1 = sp.Matrix([hamiltonian_gradient_symbol(l) for l in _PI1_SLOTS])
    Rdot = sp.Matrix(3, 3, list(zdot[contract.R.start:contract.R.stop, 0]))
    pi1dot = zdot[contract.PI1.start:contract.PI1.stop, 0]
    pi2dot = zdot[contract.PI2.start:contract.PI2.stop, 0]
    inner = s.Pi1 + s.R * s.Pi2
    inner_dot = pi1dot + Rdot * s.Pi2 + s.R * pi2dot
    defect = omega1.cross(inner) + inner_dot - sysm.torque_free
    return defect.applyfunc(normal_form)


def energy_defect(sysm: SolarSystem) -> sp.Matrix:
    """``d(H + V_ext)/dt - dV_ext/drb . vb`` along the flow (zero; a 1x1 matrix): the rate
    through z and R1 (``sum_l dE/dz_l zdot_l + dV_ext/dR1 : R1dot``) plus the Sun's part,
    minus the Sun's part. The partials of H are the generic ``Hz_l`` (H = H_kin + any mutual
    V); the identity holds without orthogonality (antisymmetry of the bracket)."""
    zdot, r1dot = _generic_flow(sysm)
    n = contract.NSTATE
    V = sysm.V
    rate = sum((hamiltonian_gradient_symbol(l) + sp.diff(V, s.Z[l])) * zdot[l] for l in range(n))
    rate += sum(sp.diff(V, x) * r1dot[k] for k, x in enumerate(s.R1))
    sun = sum(sp.diff(V, x) * v for x, v in zip(RB, VB, strict=True))  # rbdot = vb
    return sp.Matrix([(rate + sun) - sun])


def solar_rhs() -> list[sp.Expr]:
    """The outputs of ``rhs_solar`` (contract order ``[z, R1, rb, vb, GMsun]``) in the call
    symbols of ``rhs`` and ``velocities``: ``rhs__k + zdot_external_k``, ``R1 hat(Omega1)``
    (``Omega1 = velocities__0..2``), ``vb``, the Kepler acceleration, 0."""
    sysm = solar_system()
    W = sp.Matrix([call_symbol("velocities", k) for k in range(3)])
    zdot = [call_symbol("rhs", k) + sysm.zdot_external[k] for k in range(contract.NSTATE)]
    return zdot + list(s.R1 * hat(W)) + list(VB) + list(sysm.kepler) + [sp.Integer(0)]


def energy_solar_outputs() -> list[sp.Expr]:
    """The output of ``energy_solar``: ``H + V_ext`` (H = the generated ``energy``)."""
    return [call_symbol("energy", 0) + solar_system().V]
