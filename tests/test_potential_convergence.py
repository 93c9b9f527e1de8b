"""The order-N mutual potential converges to the exact potential of two point clouds (issue 5).

Fast version of ``benchmarks/potential_convergence.py`` (orders <= 4, V and dV/dGamma only; the
torque on body 2 from central differences of V along body-2 rotations).  Two irregular clouds of
30 random point masses; exact = pairwise sum.  The series itself is checked to rounding against
the independent Legendre partial sums of the pairwise kernel.  Thresholds from the far-field
theory: with ``rho = (r1 + r2) / |Gamma|`` the Legendre bound gives ``|V_N - V| / |V| <=
rho^(N+1) (1 + rho) / (1 - rho)``; in practice the error is ~ ``(r_max / |Gamma|)^(N+1)`` or
smaller, ``r_max`` the larger circumscribing radius.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import sympy as sp

from f2bp_sym import contract
from f2bp_sym.definitions import state as s
from f2bp_sym.definitions.algebra import norm_to_sqrt
from f2bp_sym.derivation.potential import mutual_potential as series_potential
from f2bp_sym.derivation.system import bodies
from f2bp_sym.runtime.bodies import exact_potential as ep
from f2bp_sym.runtime.bodies.shapes import inertia_integrals

# blocks of the generated outputs and of p (f2bp_sym.contract)
DV_DGAMMA = contract.output_block("potential", "dV_dGamma").slice

ORDERS = (2, 3, 4)


def _args(order: int) -> list[sp.Symbol]:
    args = list(s.R) + list(s.Gamma) + [s.G, s.m1, s.m2]
    for I in (s.I1, s.I2):
        args += [I[i, j] for i in range(3) for j in range(i, 3)]
    for body in (1, 2):
        for n in range(3, order + 1):
            args += [s.integral_symbol(body, e) for e in s.integral_exponents(n)]
    return args


@cache
def _series(order: int):
    """Lambdified [V_N, dV_N/dGamma] of the symbolic layer."""
    b1, b2 = bodies()
    V = series_potential(order, b1, b2, s.G, sp.eye(3), s.R, s.Gamma)
    outs = [norm_to_sqrt(e) for e in [V] + [sp.diff(V, g) for g in s.Gamma]]
    return sp.lambdify(_args(order), outs, modules="numpy", cse=True)


def _evaluate(order: int, T1, T2, Gamma, R, G: float = 1.0) -> tuple[float, np.ndarray]:
    vals = list(np.asarray(R, float).reshape(-1)) + list(Gamma) + [G, T1.mass, T2.mass]
    for T in (T1, T2):
        vals += [T.I[i, j] for i in range(3) for j in range(i, 3)]
    for T in (T1, T2):
        vals += list(T.vector(order))
    out = _series(order)(*[float(v) for v in vals])
    return float(out[0]), np.array([float(x) for x in out[DV_DGAMMA]])


def _hat(w) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _expm_hat(w) -> np.ndarray:
    th = float(np.linalg.norm(w))
    K = _hat(np.asarray(w) / th)
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def _torque2(Vfun, R, h: float = 1e-4) -> np.ndarray:
    """Torque on body 2 (body-2 frame): -dV/d eps along R exp(eps hat(e_k)), central
    differences (O(h^2) ~ 1e-8 relative)."""
    out = np.zeros(3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        out[k] = -(Vfun(R @ _expm_hat(e)) - Vfun(R @ _expm_hat(-e))) / (2 * h)
    return out


@pytest.fixture(scope="module")
def clouds():
    """Two irregular clouds about their centres of mass, a random attitude and direction."""
    rng = np.random.default_rng(20240605)
    out = []
    for scale in ((1.0, 0.7, 0.5), (0.5, 0.4, 0.3)):
        x = rng.uniform(-1, 1, size=(30, 3)) * np.array(scale)
        m = rng.uniform(0.2, 1.8, size=30)
        out.append((x - (m @ x) / m.sum(), m))
    (x1, m1), (x2, m2) = out
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    R = q * np.sign(np.diag(r))
    if np.linalg.det(R) < 0:
        R[:, 0] = -R[:, 0]
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    T1 = inertia_integrals(points=x1, masses=m1, order=max(ORDERS))
    T2 = inertia_integrals(points=x2, masses=m2, order=max(ORDERS))
    r1 = float(np.max(np.linalg.norm(x1, axis=1)))
    r2 = float(np.max(np.linalg.norm(x2, axis=1)))
    return dict(x1=x1, m1=m1, x2=x2, m2=m2, T1=T1, T2=T2, R=R, u=u, r1=r1, r2=r2)


def _errors(c, factor: float):
    """Relative errors of V and of the force for each order at |Gamma| = factor (r1 + r2)."""
    Gamma = factor * (c["r1"] + c["r2"]) * c["u"]
    ex = ep.mutual_potential(c["x1"], c["m1"], c["x2"], c["m2"], Gamma, c["R"])
    eV, eF = [], []
    for N in ORDERS:
        V, dG = _evaluate(N, c["T1"], c["T2"], Gamma, c["R"])
        eV.append(abs(V - ex.V) / abs(ex.V))
        eF.append(np.linalg.norm(dG - ex.dV_dGamma) / np.linalg.norm(ex.dV_dGamma))
    return np.array(eV), np.array(eF), Gamma


def test_order2_is_maccullagh(clouds):
    c = clouds
    for factor in (1.5, 3.0, 10.0):
        Gamma = factor * (c["r1"] + c["r2"]) * c["u"]
        V2, _ = _evaluate(2, c["T1"], c["T2"], Gamma, c["R"], G=0.7)
        ref = ep.maccullagh_potential(
            0.7, c["T1"].mass, c["T2"].mass, c["T1"].I, c["T2"].I, Gamma, c["R"]
        )
        assert V2 == pytest.approx(ref, rel=1e-12)


def _legendre_partial_sums(c, Gamma, order: int):
    """[V_N, dV_N/dGamma] for N = 0..order from 1/|Gamma + d| = sum_n |d|^n P_n(cos) /
    |Gamma|^(n+1), d = R y - x (independent of the symbolic layer)."""
    d = (c["x2"] @ c["R"].T)[None, :, :] - c["x1"][:, None, :]
    w = -c["m1"][:, None] * c["m2"][None, :]
    g = float(np.linalg.norm(Gamma))
    rho = np.linalg.norm(d, axis=2)
    cs = -(d @ Gamma) / (g * rho)
    dc = -d / (g * rho)[..., None] - (cs[..., None] * Gamma) / g**2
    P, Pm, dP, dPm = np.ones_like(cs), np.zeros_like(cs), np.zeros_like(cs), np.zeros_like(cs)
    V, dG, out = 0.0, np.zeros(3), []
    for n in range(order + 1):
        scale = rho**n / g ** (n + 1)
        V += float(np.sum(w * scale * P))
        dG += np.einsum("ij,k->k", w * -(n + 1) * scale * P, Gamma / g**2)
        dG += np.einsum("ij,ijk->k", w * scale * dP, dc)
        out.append((V, dG.copy()))
        P, Pm, dP, dPm = ((2 * n + 1) * cs * P - n * Pm) / (n + 1), P, dPm + (2 * n + 1) * P, dP
    return out


def test_series_equals_legendre_partial_sums(clouds):
    """V_N and dV_N/dGamma are exactly (to rounding) the degree <= N multipole sums; the
    partial sums converge to the pairwise sum."""
    c = clouds
    for factor in (1.2, 4.0):
        Gamma = factor * (c["r1"] + c["r2"]) * c["u"]
        ex = ep.mutual_potential(c["x1"], c["m1"], c["x2"], c["m2"], Gamma, c["R"])
        leg = _legendre_partial_sums(c, Gamma, 40 if factor > 2 else 4)
        if factor > 2:
            assert leg[40][0] == pytest.approx(ex.V, rel=1e-13)
            np.testing.assert_allclose(leg[40][1], ex.dV_dGamma, rtol=1e-11, atol=0)
        fscale = np.linalg.norm(ex.dV_dGamma)
        for N in ORDERS:
            V, dG = _evaluate(N, c["T1"], c["T2"], Gamma, c["R"])
            assert V == pytest.approx(leg[N][0], rel=1e-13, abs=0)
            assert np.max(np.abs(dG - leg[N][1])) < 1e-12 * fscale, (N, dG, leg[N][1])


def test_errors_fall_with_order_at_three_radii(clouds):
    c = clouds
    eV, eF, Gamma = _errors(c, 3.0)
    # the series must improve at every order (a dropped or wrong degree-3 or 4 term fails here)
    assert np.all(np.diff(eV) < 0), eV
    assert np.all(np.diff(eF) < 0), eF
    rho = (c["r1"] + c["r2"]) / np.linalg.norm(Gamma)
    rmax = max(c["r1"], c["r2"]) / np.linalg.norm(Gamma)
    for j, N in enumerate(ORDERS):
        assert eV[j] <= rho ** (N + 1) * (1 + rho) / (1 - rho)  # Legendre bound
        assert eV[j] <= rmax ** (N + 1)
        assert eF[j] <= rmax ** (N + 1) * (N + 1)
    # N = 4: measured ~2e-6 (V) and ~1e-4 (force); (r_max/|Gamma|)^5 ~ 4e-4
    assert eV[-1] < 1e-3 and eF[-1] < 1e-3
    assert eV[-1] < rmax**5 and eF[-1] < rmax**5


def test_errors_shrink_with_distance(clouds):
    """At fixed N the error falls like |Gamma|^-(N+1) (V) from 3 to 6 radii: the ratio of the
    errors is at least (6/3)^(N+1) / 4 (a factor 4 of slack for the direction dependence)."""
    e3, _, _ = _errors(clouds, 3.0)
    e6, _, _ = _errors(clouds, 6.0)
    for j, N in enumerate(ORDERS):
        assert e3[j] / e6[j] > 2.0 ** (N + 1) / 4, (N, e3[j], e6[j])


def test_torque_on_body2_converges(clouds):
    """Torque on body 2 from rotational central differences of V_N and of the exact V: the
    differences reproduce exact_potential's torque2, and N = 4 beats N = 2 at 3 and 5 radii."""
    c = clouds
    for factor in (3.0, 5.0):
        Gamma = factor * (c["r1"] + c["r2"]) * c["u"]

        def exact(Rm, Gamma=Gamma):
            return ep.mutual_potential(c["x1"], c["m1"], c["x2"], c["m2"], Gamma, Rm).V

        tau = _torque2(exact, c["R"])
        ref = ep.mutual_potential(c["x1"], c["m1"], c["x2"], c["m2"], Gamma, c["R"]).torque2
        np.testing.assert_allclose(tau, ref, rtol=1e-6, atol=1e-7 * np.linalg.norm(ref))
        err = {}
        for N in (2, 4):

            def series(Rm, N=N, Gamma=Gamma):
                return _evaluate(N, c["T1"], c["T2"], Gamma, Rm)[0]

            err[N] = np.linalg.norm(_torque2(series, c["R"]) - tau) / np.linalg.norm(tau)
        assert err[4] < err[2] / 3, (factor, err)
        rho = (c["r1"] + c["r2"]) / np.linalg.norm(Gamma)
        assert err[4] < rho**3, (factor, err)
