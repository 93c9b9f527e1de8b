"""Kinetic impacts and impulsive velocity changes of body 2 (the DART experiment).

The jump of the reduced state is the generated function ``impact`` (derived in
:mod:`f2bp_sym.derivation.impact` from the reduced Legendre map): an impulse ``dp`` on body 2
at the point ``r_imp`` of body 2 changes ``P`` by ``m1/(m1+m2) R1^T dp``, ``Pi1`` by
``Gamma x dP`` and ``Pi2`` by ``r_imp x (R^T R1^T dp)``; R and Gamma are unchanged.

The momentum transferred by an impactor of momentum ``q = m_sc U`` with momentum enhancement
``beta`` (Cheng et al. 2023, Nature 616, 457, eq. 1) is

    dp = q + (beta - 1) (E . q) E,

``E`` the unit ejecta direction (default ``-q / |q|``, which gives ``dp = beta q``). A plain
velocity change ``dv`` of body 2's centre of mass is the impulse ``dp = m2 dv``.

With ``add_impactor_mass=True`` the impactor (mass ``m_sc``, momentum ``q = m_sc U`` with
``U`` its velocity relative to body 2's centre of mass) stays in body 2 at ``r_imp``: body 2
becomes body 2 plus a point mass, a new rigid body (:func:`add_mass`).  Its mass is
``m2' = m2 + m_sc``, its centre of mass moves to ``c = m_sc r_imp / m2'`` (body-2 axes, which
keep their orientation; body-fixed coordinates become ``x' = x - c``), its inertia integrals
about the new centre are the exact binomial shift ``T'_ijk = sum_abc C(i,a) C(j,b) C(k,c)
(-c_x)^(i-a) (-c_y)^(j-b) (-c_z)^(k-c) T_abc + m_sc d_x^i d_y^j d_z^k`` (``d = r_imp - c``;
degree 0 the mass, 1 zero, 2 ``J = tr(I)/2 Id - I``, so ``I2' = tr(J') Id - J'``: the
parallel-axis theorem), at every order.  The state follows from the definitions
(docs/architecture.md): ``Gamma' = Gamma + R c``; body 2's new centre moves at
``v2 + dp / m2'`` (momentum of body 2 and impactor ``m2' v2 + dp``), body 1 is unchanged, so
``P' = m' (P / m + R1^T dp / m2')`` with the new reduced mass ``m'``; body 2's angular momentum
about its new centre (balance about the impact point, where the impulsive forces act) is
``R2 Pi2 + (m2 / m2') (R2 r_imp) x dp``, so ``Pi2' = Pi2 + (m2 / m2') r_imp x (R^T R1^T dp)``;
body 1's spin is unchanged: ``Pi1' = (Pi1 - Gamma x P) + Gamma' x P'``.  For ``m_sc -> 0``
this is the generated impulsive map.
"""

from __future__ import annotations

from math import comb
from typing import Any

import numpy as np

from ... import contract
from .backends import evaluate, resolve_params
from .errors import F2BPInputError
from .params import Params

__all__ = ["FRAMES", "add_mass", "impulse_frame", "kinetic_impact", "momentum_transfer",
           "shifted_integrals"]

#: frames in which ``dv``, ``momentum`` and ``ejecta_direction`` may be given
FRAMES: tuple[str, ...] = ("body1", "inertial", "orbit")


def _vector(name: str, v: Any) -> np.ndarray:
    arr = np.asarray(v, dtype=float)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise F2BPInputError(f"{name} must be 3 finite numbers, got {v!r}")
    return arr


def impulse_frame(z: np.ndarray) -> np.ndarray:
    """The orbit frame at state ``z`` as a 3x3 matrix whose columns are the unit vectors
    (radial, along-track, normal) in body-1 axes: radial along Gamma, normal along
    Gamma x P, along-track = normal x radial."""
    gam = np.asarray(z[contract.GAMMA], dtype=float)
    h = np.cross(gam, np.asarray(z[contract.P], dtype=float))
    ng, nh = np.linalg.norm(gam), np.linalg.norm(h)
    if ng == 0.0 or nh == 0.0:
        raise F2BPInputError("frame='orbit' needs Gamma and Gamma x P nonzero "
                             f"(|Gamma| = {ng}, |Gamma x P| = {nh})")
    radial = gam / ng
    normal = h / nh
    return np.column_stack([radial, np.cross(normal, radial), normal])


def momentum_transfer(momentum: Any, beta: float = 1.0,
                      ejecta_direction: Any = None) -> np.ndarray:
    """``dp = q + (beta - 1) (E . q) E`` (Cheng et al. 2023, eq. 1) for the impactor momentum
    ``q = m_sc U`` and the ejecta direction ``E`` (normalised here; default ``-q``)."""
    q = _vector("momentum", momentum)
    if not np.isfinite(beta) or beta < 0:
        raise F2BPInputError(f"beta must be a finite number >= 0, got {beta!r}")
    if ejecta_direction is None:
        if not q.any():
            return q.copy()
        e = -q
    else:
        e = _vector("ejecta_direction", ejecta_direction)
    ne = np.linalg.norm(e)
    if ne == 0.0:
        raise F2BPInputError("ejecta_direction must be nonzero")
    e = e / ne
    return q + (float(beta) - 1.0) * float(e @ q) * e


def kinetic_impact(
    z: Any,
    p: Any,
    *,
    dv: Any = None,
    momentum: Any = None,
    beta: float = 1.0,
    point: Any = None,
    ejecta_direction: Any = None,
    frame: str = "body1",
    add_impactor_mass: bool = False,
    impactor_mass: float | None = None,
    backend: str = "c",
) -> np.ndarray | tuple[np.ndarray, Params]:
    """The state just after an impulse on body 2.

    ``z``: the reduced state (21) or ``y = [z, R1]`` (30; needed for ``frame="inertial"``);
    the result has the same length (R1 is unchanged). Exactly one of ``dv`` (a velocity change
    of body 2's centre of mass, m/s: ``dp = m2 dv``) and ``momentum`` (the impactor's momentum
    ``m_sc U``, kg m/s, enhanced by ``beta`` along ``ejecta_direction``:
    :func:`momentum_transfer`). ``point``: the impact point in body-2 axes relative to its
    centre of mass (m; default: the centre, no torque). ``frame``: the axes of ``dv``,
    ``momentum`` and ``ejecta_direction``: ``"body1"`` (those of z), ``"inertial"``, ``"orbit"``
    (columns of :func:`impulse_frame`: radial, along-track, normal, at this state).

    ``add_impactor_mass=True`` (with ``momentum=`` and ``impactor_mass=m_sc``; ``momentum``
    is then ``m_sc`` times the impactor's velocity relative to body 2's centre of mass): the
    impactor stays in body 2 (:func:`add_mass`, module docstring); returns ``(z, p)`` with the
    new state and the new :class:`Params` (body 2's mass, centre, inertia and integrals).
    """
    if frame not in FRAMES:
        raise F2BPInputError(f"frame must be one of {FRAMES}, got {frame!r}")
    if (dv is None) == (momentum is None):
        raise F2BPInputError("give exactly one of dv= and momentum=")
    _, vec = resolve_params(p)
    y = np.asarray(z, dtype=float)
    if y.shape not in ((contract.NSTATE,), (contract.NSTATE_ATTITUDE,)) \
            or not np.isfinite(y).all():
        raise F2BPInputError(f"z must be {contract.NSTATE} (z) or {contract.NSTATE_ATTITUDE} "
                             f"(y = [z, R1]) finite numbers, got shape {y.shape}")
    has_r1 = y.size == contract.NSTATE_ATTITUDE
    if frame == "inertial" and not has_r1:
        raise F2BPInputError("frame='inertial' needs body 1's attitude: pass y = [z, R1] (30)")
    R1 = y[contract.R1].reshape(3, 3) if has_r1 else np.eye(3)
    m2 = float(vec[contract.param_block("m2").start])
    if dv is not None:
        if beta != 1.0 or ejecta_direction is not None:
            raise F2BPInputError("beta and ejecta_direction apply to momentum=, not to dv=")
        dp = m2 * _vector("dv", dv)
    else:
        dp = momentum_transfer(momentum, beta, ejecta_direction)
    if add_impactor_mass:
        if dv is not None:
            raise F2BPInputError("add_impactor_mass=True needs momentum= (the impactor's), "
                                 "not dv=")
        if impactor_mass is None:
            raise F2BPInputError("add_impactor_mass=True needs impactor_mass= (m_sc > 0)")
    elif impactor_mass is not None:
        raise F2BPInputError("impactor_mass= is used with add_impactor_mass=True only")
    r_imp = np.zeros(3) if point is None else _vector("point", point)
    # dp in inertial axes, as the generated map reads it
    if frame == "orbit":
        dp = R1 @ (impulse_frame(y) @ dp)
    elif frame == "body1":
        dp = R1 @ dp
    if add_impactor_mass:
        params = p if isinstance(p, Params) else Params.from_vector(vec)
        z_new, p_new = add_mass(y[: contract.NSTATE], params, impactor_mass, dp, r_imp, R1)
        out = y.copy()
        out[: contract.NSTATE] = z_new
        return out, p_new
    x = np.empty(contract.NIN_IMPACT)
    x[: contract.NSTATE] = y[: contract.NSTATE]
    x[contract.R1] = R1.ravel()
    x[contract.DP] = dp
    x[contract.R_IMP] = r_imp
    out = y.copy()
    out[: contract.NSTATE] = evaluate("impact", x, vec, backend)
    return out


def _moment_table(p: Params, body2: bool) -> dict[tuple[int, int, int], float]:
    """All inertia integrals ``T_ijk`` of one body (degrees 0..order): the mass, zero first
    moments, ``J = tr(I)/2 Id - I`` and the integrals of degrees 3..order of ``p``."""
    mass = p.m2 if body2 else p.m1
    inertia = np.asarray(p.I2 if body2 else p.I1, dtype=float)
    J = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    table: dict[tuple[int, int, int], float] = {(0, 0, 0): mass}
    for ijk in contract.integral_indices(1):
        table[ijk] = 0.0
    for ijk in contract.integral_indices(2):
        axes = [a for a, e in enumerate(ijk) for _ in range(e)]
        table[ijk] = float(J[axes[0], axes[1]])
    T = p.T2 if body2 else p.T1
    if T is not None:
        k = 0
        for n in range(3, p.order + 1):
            for ijk in contract.integral_indices(n):
                table[ijk] = float(T[k])
                k += 1
    return table


def shifted_integrals(table: dict[tuple[int, int, int], float], shift: np.ndarray,
                      order: int) -> dict[tuple[int, int, int], float]:
    """The integrals ``int (x - c_x)^i (y - c_y)^j (z - c_z)^k dmu`` (degrees 0..order) of a
    body whose integrals about the old origin are ``table``, for the new origin ``c = shift``:
    the exact binomial expansion."""
    out: dict[tuple[int, int, int], float] = {}
    neg = -np.asarray(shift, dtype=float)
    for n in range(order + 1):
        for i, j, k in contract.integral_indices(n):
            acc = 0.0
            for a in range(i + 1):
                for b in range(j + 1):
                    for c in range(k + 1):
                        acc += (comb(i, a) * comb(j, b) * comb(k, c)
                                * neg[0] ** (i - a) * neg[1] ** (j - b) * neg[2] ** (k - c)
                                * table[(a, b, c)])
            out[(i, j, k)] = acc
    return out


def add_mass(z: np.ndarray, p: Params, m_sc: float, dp: np.ndarray, r_imp: np.ndarray,
             R1: np.ndarray) -> tuple[np.ndarray, Params]:
    """The state and parameters after a point mass ``m_sc`` with momentum ``dp`` (inertial
    axes; relative to body 2's centre of mass, ejecta included) sticks to body 2 at
    ``r_imp`` (body-2 axes): the module docstring's map, exact at every order."""
    try:
        m_sc = float(m_sc)
    except (TypeError, ValueError):
        raise F2BPInputError(f"impactor_mass must be a number > 0, got {m_sc!r}") from None
    if not (np.isfinite(m_sc) and m_sc > 0):
        raise F2BPInputError(f"impactor_mass must be finite and > 0, got {m_sc!r}")
    m1, m2 = p.m1, p.m2
    m2n = m2 + m_sc
    c = m_sc * r_imp / m2n
    d = r_imp - c
    Rm = z[contract.R].reshape(3, 3)
    gam, P = z[contract.GAMMA], z[contract.P]
    m, mn = m1 * m2 / (m1 + m2), m1 * m2n / (m1 + m2n)
    dp_b1 = R1.T @ dp
    gam_n = gam + Rm @ c
    P_n = mn * (P / m + dp_b1 / m2n)
    out = np.array(z, dtype=float)
    out[contract.PI1] = (z[contract.PI1] - np.cross(gam, P)) + np.cross(gam_n, P_n)
    out[contract.PI2] = z[contract.PI2] + (m2 / m2n) * np.cross(r_imp, Rm.T @ dp_b1)
    out[contract.GAMMA] = gam_n
    out[contract.P] = P_n
    # body 2's integrals about the new centre, the point mass at d included
    table = shifted_integrals(_moment_table(p, body2=True), c, p.order)
    for n in range(p.order + 1):
        for ijk in contract.integral_indices(n):
            table[ijk] += m_sc * float(np.prod(d ** np.array(ijk)))
    J = np.empty((3, 3))
    for ijk in contract.integral_indices(2):
        axes = [a for a, e in enumerate(ijk) for _ in range(e)]
        J[axes[0], axes[1]] = J[axes[1], axes[0]] = table[ijk]
    I2n = np.trace(J) * np.eye(3) - J
    changes: dict[str, Any] = {"m2": m2n, "I2": I2n}
    if p.order >= 3:
        changes["T2"] = [table[ijk] for n in range(3, p.order + 1)
                         for ijk in contract.integral_indices(n)]
    if p.radii is not None:  # a bounding sphere about the new centre
        changes["radii"] = (p.radii[0], max(p.radii[1] + float(np.linalg.norm(c)),
                                            float(np.linalg.norm(d))))
    return out, p.replace(**changes)
