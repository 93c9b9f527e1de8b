"""Energy and potential of every shipped order against an independent value, and an integration
of every shipped order.

Two irregular point clouds (random masses, so every inertia integral is non-zero and the
tensors are non-diagonal).  The test computes everything it compares with by itself, from the
points: the inertia integrals ``T_ijk = sum_p m_p x^i y^j z^k`` about the centre of mass (the
raw moments of docs/architecture.md), the exact mutual potential and its gradient as the
pairwise sum ``V = -G sum_ab m_a m_b / |Gamma + R y_b - x_a|`` and the kinetic energy
``|P|^2 / (2m) + (Pi1 - Gamma x P).Omega1 / 2 + Pi2.Omega2 / 2`` with ``Omega_i`` solved from
the tensors.  The order-N expansion error falls like ``(r_max / |Gamma|)^(N+1)`` (Legendre far
field); the bounds below are that law times a small constant, fitted to the measurements quoted.

Mutation caught (tools/mutations.toml): ``order5_energy_off_by_0.1_percent`` (a relative
drift check cannot see a constant factor; the comparison with the pairwise sum does).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

import f2bp_sym
from f2bp_sym import contract

# blocks of the generated outputs and of p (f2bp_sym.contract)
DV_DGAMMA = contract.output_block("potential", "dV_dGamma").slice

ROOT = Path(__file__).resolve().parents[1]
ORDERS = tuple(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["f2bp-sym"]["orders"])
G = 0.8


def rotation(w) -> np.ndarray:
    w = np.asarray(w, float)
    th = np.linalg.norm(w)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / th
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def cloud(seed: int, scale, n: int = 25) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, size=(n, 3)) * np.asarray(scale)
    m = rng.uniform(0.2, 1.8, size=n) / n
    return x - (m @ x) / m.sum(), m


X1, W1 = cloud(101, (1.0, 0.7, 0.5))
X2, W2 = cloud(202, (0.5, 0.35, 0.3))
R_MAX = max(np.linalg.norm(X1, axis=1).max(), np.linalg.norm(X2, axis=1).max())


def raw_moments(x: np.ndarray, w: np.ndarray, n: int) -> np.ndarray:
    """Degree-n integrals in the contract order (contract.integral_indices)."""
    return np.array([w @ (x[:, 0] ** i * x[:, 1] ** j * x[:, 2] ** k)
                     for i, j, k in contract.integral_indices(n)])


def tensor(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    J = (x * w[:, None]).T @ x
    return np.trace(J) * np.eye(3) - J


I1, I2 = tensor(X1, W1), tensor(X2, W2)


def params(order: int) -> f2bp_sym.Params:
    T = {}
    if order >= 3:
        for name, (x, w) in (("T1", (X1, W1)), ("T2", (X2, W2))):
            T[name] = np.concatenate([raw_moments(x, w, n) for n in range(3, order + 1)])
    return f2bp_sym.Params(G=G, m1=W1.sum(), m2=W2.sum(), I1=I1, I2=I2, order=order, **T)


def exact_potential(Gamma, R) -> tuple[float, np.ndarray]:
    """Pairwise sum V and dV/dGamma."""
    d = (X2 @ R.T)[None, :, :] + Gamma - X1[:, None, :]
    s = np.linalg.norm(d, axis=2)
    mm = W1[:, None] * W2[None, :]
    V = -G * np.sum(mm / s)
    dV = G * np.einsum("ab,abk->k", mm / s**3, d)
    return float(V), dV


def exact_energy(z) -> float:
    R = z[contract.R].reshape(3, 3)
    Pi1, Pi2, Gam, P = (z[contract.block(b).slice] for b in ("Pi1", "Pi2", "Gamma", "P"))
    m = W1.sum() * W2.sum() / (W1.sum() + W2.sum())
    L1 = Pi1 - np.cross(Gam, P)
    kin = (P @ P / (2 * m) + 0.5 * L1 @ np.linalg.solve(I1, L1)
           + 0.5 * Pi2 @ np.linalg.solve(I2, Pi2))
    return kin + exact_potential(Gam, R)[0]


def state(dist: float, seed: int = 3) -> np.ndarray:
    """A bound state at separation ``dist`` (speed 0.8 of circular, spins ~ orbital rate)."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    Gam = dist * u
    t = np.cross(u, rng.normal(size=3))
    t /= np.linalg.norm(t)
    M = W1.sum() + W2.sum()
    m = W1.sum() * W2.sum() / M
    P = m * 0.8 * np.sqrt(G * M / dist) * t
    n = np.sqrt(G * M / dist**3)
    R = rotation(rng.normal(size=3))
    Pi1 = I1 @ (n * rng.normal(size=3)) + np.cross(Gam, P)
    Pi2 = I2 @ (n * rng.normal(size=3))
    return np.concatenate([R.ravel(), Pi1, Pi2, Gam, P])


DIST = 5.0 * R_MAX


def expansion_errors(backend: str) -> dict[int, tuple[float, float, float]]:
    """(rel. error of V, of dV/dGamma, of H) per order at |Gamma| = 5 r_max."""
    z = state(DIST)
    V, dV = exact_potential(z[contract.GAMMA], z[contract.R].reshape(3, 3))
    H = exact_energy(z)
    out = {}
    for N in ORDERS:
        p = params(N)
        pot = np.asarray(f2bp_sym.potential(z, p, backend=backend))
        EN = float(f2bp_sym.energy(z, p, backend=backend))
        eF = float(np.linalg.norm(pot[DV_DGAMMA] - dV) / np.linalg.norm(dV))
        out[N] = (abs(pot[0] - V) / abs(V), eF, abs(EN - H) / abs(H))
    return out


def test_shipped_orders_are_two_to_six():
    assert ORDERS == (2, 3, 4, 5, 6)


#: measured relative errors (V, dV/dGamma, H) at |Gamma| = 5 r_max, both backends alike
MEASURED_5 = {2: (3.15e-4, 1.44e-3, 5.30e-4), 3: (4.21e-5, 2.94e-4, 7.09e-5),
              4: (8.31e-6, 6.46e-5, 1.40e-5), 5: (9.52e-7, 7.53e-6, 1.60e-6),
              6: (2.22e-7, 2.97e-6, 3.74e-7)}


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_potential_and_energy_match_pairwise_sum_at_every_order(backend):
    """At |Gamma| = 5 r_max (rho = r_max / |Gamma| = 0.2), every order N = 2..6: the errors of
    V, dV/dGamma and H against the pairwise sum are below the far-field law (3 rho^(N+1) for V
    and H, 10 rho^N for the force) and below 3x the measured values (MEASURED_5), and they fall
    at every order (measured ratios >= 2.5).  A 0.1 % error of H at any order fails: at order
    5 the bound on H is 4.8e-6."""
    err = expansion_errors(backend)
    rho = R_MAX / DIST
    for N, (eV, eF, eH) in err.items():
        assert eV < 3 * rho ** (N + 1), (N, err)
        assert eH < 3 * rho ** (N + 1), (N, err)
        assert eF < 10 * rho**N, (N, err)
        for got, measured in zip((eV, eF, eH), MEASURED_5[N], strict=True):
            assert got < 3 * measured, (N, err)
    for N in ORDERS[:-1]:
        for k in range(3):
            assert err[N + 1][k] < err[N][k] / 2, (N, k, err)


def test_order2_energy_is_exact_for_maccullagh():
    """Order 2 at any separation equals the MacCullagh potential written out here
    (V = -G m1 m2/s - G/(2 s^3) (m2 tr I1' + m1 tr I2') + 3G/(2 s^5) (m2 r.I1 r + m1 r.I2' r),
    I2' = R I2 R^T); measured rel. error 1e-16."""
    z = state(2.2 * R_MAX, seed=8)
    p = params(2)
    R = z[contract.R].reshape(3, 3)
    r = z[contract.GAMMA]
    s = np.linalg.norm(r)
    m1, m2 = W1.sum(), W2.sum()
    A2 = R @ I2 @ R.T
    V = (-G * m1 * m2 / s - G / (2 * s**3) * (m2 * np.trace(I1) + m1 * np.trace(A2))
         + 3 * G / (2 * s**5) * (m2 * r @ I1 @ r + m1 * r @ A2 @ r))
    assert float(np.asarray(f2bp_sym.potential(z, p))[0]) == pytest.approx(V, rel=1e-14)
    H = exact_energy(z) - exact_potential(r, R)[0] + V
    assert float(f2bp_sym.energy(z, p)) == pytest.approx(H, rel=1e-14)


#: measured |H(t0) - H_exact| / |H_exact| at |Gamma| = 3 r_max (rho = 1/3)
MEASURED_3 = {2: 9.5e-5, 3: 2.3e-4, 4: 4.3e-5, 5: 2.3e-5, 6: 1.1e-5}


@pytest.mark.parametrize("order", ORDERS)
def test_every_order_integrates_and_conserves_energy(order):
    """Every shipped order integrated over 1.5 orbits at |Gamma| ~ 3 r_max with dop853 at
    1e-12 (~290 steps): H(t0) equals the independent energy within 3x the measured expansion
    error (MEASURED_3), and H and the Casimir are conserved (measured drifts: H 0.8..2.9e-11,
    C 0.6..1.2e-12, over all orders)."""
    z0 = state(3.0 * R_MAX, seed=21)
    p = params(order)
    M = W1.sum() + W2.sum()
    T = 2 * np.pi * np.sqrt((3.0 * R_MAX) ** 3 / (G * M))
    sol = f2bp_sym.simulate(z0, p, np.linspace(0.0, 1.5 * T, 31), method="dop853",
                            rtol=1e-12, atol=1e-12)
    assert sol.status == "success", sol.message
    assert sol.diagnostics["energy_rel_drift"] < 1e-10, sol.diagnostics
    assert sol.diagnostics["casimir_rel_drift"] < 4e-12, sol.diagnostics
    H_exact = exact_energy(z0)
    assert abs(float(sol.energy[0]) - H_exact) < 3 * MEASURED_3[order] * abs(H_exact)
    # the orbit moved: a non-trivial run, not a few steps near t0 (measured 4.5..4.9 r_max)
    assert np.linalg.norm(sol.z[-1, contract.GAMMA] - z0[contract.GAMMA]) > 2.0 * R_MAX
