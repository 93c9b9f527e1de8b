"""The generated code of every configured order (issue 5).

Independent references: the symbolic layer's fully expanded series (lambdified), the exact
mutual potential of two point clouds (pairwise sums), central finite differences, and the
conservation laws along integrated trajectories. Fixed seeds throughout.
"""

from __future__ import annotations

import tomllib
from functools import cache
from pathlib import Path

import numpy as np
import pytest

import f2bp_sym as fb
from f2bp_sym import contract
from f2bp_sym.runtime.bodies import exact_potential as ep

# blocks of the generated outputs and of p (f2bp_sym.contract)
DV_DGAMMA = contract.output_block("potential", "dV_dGamma").slice
DV_DR = contract.output_block("potential", "dV_dR").slice
PI2_V = contract.output_block("potential", "Pi2_V").slice

ROOT = Path(__file__).resolve().parents[1]
ORDERS = tuple(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["f2bp-sym"]["orders"])
HIGH = tuple(o for o in ORDERS if o >= 3)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


@cache
def _clouds():
    """Two irregular point clouds about their centres of mass (fixed seed)."""
    rng = np.random.default_rng(20261214)
    out = []
    for scale in ((1.0, 0.7, 0.5), (0.6, 0.45, 0.3)):
        x = rng.uniform(-1, 1, size=(25, 3)) * np.array(scale)
        m = rng.uniform(0.2, 1.8, size=25)
        out.append((x - (m @ x) / m.sum(), m))
    return out


@cache
def _params(order: int) -> fb.Params:
    (x1, m1), (x2, m2) = _clouds()
    T1 = fb.inertia_integrals(points=x1, masses=m1, order=order)
    T2 = fb.inertia_integrals(points=x2, masses=m2, order=order)
    return fb.Params.from_integrals(G=1.0, T1=T1, T2=T2, order=order)


def _states(n: int, seed: int, dist: tuple[float, float] = (3.0, 6.0)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = np.empty((n, 21))
    for k in range(n):
        z[k, contract.R] = _rotation(rng).ravel()
    z[:, contract.PI1.start:contract.PI2.stop] = rng.normal(scale=0.5, size=(n, 6))
    g = rng.normal(size=(n, 3))
    z[:, contract.GAMMA] = g / np.linalg.norm(g, axis=1)[:, None] * rng.uniform(*dist, size=(n, 1))
    z[:, contract.P] = rng.normal(scale=0.5, size=(n, 3))
    return z


FUNCS = ("rhs", "energy", "casimir", "potential", "velocities", "jacobian")


def test_configured_orders_cover_two_to_six():
    assert set(range(2, 7)) <= set(ORDERS)


@pytest.mark.parametrize("order", HIGH)
def test_c_matches_numpy_batches_0_to_9(order):
    p = _params(order)
    for n in range(10):
        z = _states(n, seed=300 + 10 * order + n)
        for name in FUNCS:
            f = getattr(fb, name)
            c, npy = f(z, p, backend="c"), f(z, p, backend="numpy")
            assert c.shape == npy.shape, (order, name)
            if n == 0:
                continue
            scale = np.abs(npy).reshape(n, -1).max(axis=0)
            err = np.abs(c - npy).reshape(n, -1) / np.maximum(scale, 1e-300)
            assert err.max() < 1e-12, (order, name, err.max())
    z = _states(5, seed=1)
    for k in range(5):
        np.testing.assert_array_equal(fb.rhs(z[k], p), fb.rhs(z, p)[k])


@pytest.mark.parametrize("order", HIGH)
def test_jacobian_matches_central_differences(order):
    p = _params(order)
    z = _states(2, seed=41 + order)
    J = fb.jacobian(z, p, backend="c")
    h = 1e-6
    for k in range(2):
        fd = np.empty((contract.NSTATE, contract.NSTATE))
        for j in range(contract.NSTATE):
            e = np.zeros(contract.NSTATE)
            e[j] = h
            fd[:, j] = (fb.rhs(z[k] + e, p) - fb.rhs(z[k] - e, p)) / (2 * h)
        np.testing.assert_allclose(J[k], fd, atol=1e-7 * max(1.0, np.abs(fd).max()))


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


@pytest.mark.parametrize("order", ORDERS)
def test_partials_match_finite_differences_of_V(order):
    """dV/dGamma and dV/dR of the generated potential = central differences of its own V."""
    p = _params(order)
    z = _states(1, seed=7 + order)[0]
    pot = fb.potential(z, p)
    h = 1e-5
    slots = list(range(contract.GAMMA.start, contract.GAMMA.stop))
    slots += list(range(contract.R.start, contract.R.stop))
    for k, slot in enumerate(slots):
        e = np.zeros(contract.NSTATE)
        e[slot] = h
        fd = (fb.potential(z + e, p)[0] - fb.potential(z - e, p)[0]) / (2 * h)
        scale = np.abs(pot[DV_DGAMMA.start:DV_DR.stop]).max()
        assert abs(pot[DV_DGAMMA.start + k] - fd) <= 1e-8 * scale, (order, slot)


def _exact(Gamma: np.ndarray, R: np.ndarray):
    (x1, m1), (x2, m2) = _clouds()
    return ep.mutual_potential(x1, m1, x2, m2, Gamma, R)


def test_generated_potential_converges_to_the_pairwise_sum():
    """V, force and body-2 torque errors against the exact point-cloud potential fall with N
    at |Gamma| = 4 (clouds of radius ~1.2 and ~0.75)."""
    rng = np.random.default_rng(5)
    R = _rotation(rng)
    u = rng.normal(size=3)
    Gamma = 4.0 * u / np.linalg.norm(u)
    ex = _exact(Gamma, R)
    z = np.zeros(contract.NSTATE)
    z[contract.R] = R.ravel()
    z[contract.GAMMA] = Gamma
    eV, eF, eT = [], [], []
    for order in ORDERS:
        pot = fb.potential(z, _params(order))
        eV.append(abs(pot[0] - ex.V) / abs(ex.V))
        eF.append(np.linalg.norm(pot[DV_DGAMMA] - ex.dV_dGamma) / np.linalg.norm(ex.dV_dGamma))
        tq = pot[PI2_V]  # {Pi2, V}: torque on body 2 in its frame
        eT.append(np.linalg.norm(tq - ex.torque2) / np.linalg.norm(ex.torque2))
    # two orders up, the error must have dropped (odd/even steps can stall individually)
    for k in range(len(ORDERS) - 2):
        assert eV[k + 2] < eV[k], eV
        assert eF[k + 2] < eF[k], eF
    # far-field size: error ~ (r_max/|Gamma|)^(N+1); at order 6 below 1e-4
    assert eV[-1] < 1e-4 and eF[-1] < 1e-3, (eV, eF)
    for k in range(len(ORDERS) - 2):
        assert eT[k + 2] < eT[k], eT


def test_torque_on_body2_from_rhs_matches_rotations_of_exact_V():
    """The Pi2 equation's potential part at order 6 vs the torque from central differences of
    the exact pairwise potential along body-2 rotations R exp(eps hat(e_k))."""
    order = max(ORDERS)
    rng = np.random.default_rng(9)
    R = _rotation(rng)
    Gamma = np.array([3.0, -2.5, 1.5])
    z = np.zeros(contract.NSTATE)
    z[contract.R] = R.ravel()
    z[contract.GAMMA] = Gamma
    tq = fb.potential(z, _params(order))[PI2_V]
    h = 1e-5
    ref = np.zeros(3)
    for k in range(3):
        w = np.zeros(3)
        w[k] = h
        Rp = R @ (np.eye(3) + _hat(w) + _hat(w) @ _hat(w) / 2)
        Rm = R @ (np.eye(3) - _hat(w) + _hat(w) @ _hat(w) / 2)
        ref[k] = -(_exact(Gamma, Rp).V - _exact(Gamma, Rm).V) / (2 * h)
    assert np.linalg.norm(tq - ref) < 2e-3 * np.linalg.norm(ref), (tq, ref)


@pytest.mark.parametrize("order", [3, 4, 6])
def test_energy_and_casimir_conserved_along_integration(order):
    p = _params(order)
    z0 = np.zeros(contract.NSTATE)
    z0[contract.R] = _rotation(np.random.default_rng(3)).ravel()
    z0[contract.PI1] = [0.05, -0.02, 0.4]
    z0[contract.PI2] = [0.01, 0.02, 0.1]
    r = 4.0
    z0[contract.GAMMA] = [r, 0.0, 0.0]
    m = p.m
    v = np.sqrt(p.G * (p.m1 + p.m2) / r)
    z0[contract.P] = [0.0, m * v, 0.0]
    # body-1 spin correction: Pi1 includes Gamma x P
    z0[contract.PI1] += np.cross(z0[contract.GAMMA], z0[contract.P])
    T = 2 * np.pi * np.sqrt(r**3 / (p.G * (p.m1 + p.m2)))
    sol = fb.simulate(z0, p, np.linspace(0.0, 5 * T, 51), method="dop853", rtol=1e-12,
                      atol=1e-12)
    assert sol.status == "success"
    assert sol.diagnostics["energy_rel_drift"] < 1e-10
    assert sol.diagnostics["casimir_rel_drift"] < 1e-10


def test_order_selects_different_dynamics():
    """Orders 2 and 6 give different trajectories for close bodies, and order-N results
    converge: |z_6 - z_5| < |z_4 - z_2| over one orbit at |Gamma| = 3."""
    z0 = np.zeros(contract.NSTATE)
    z0[contract.R] = np.eye(3).ravel()
    r = 3.0
    z0[contract.GAMMA] = [r, 0.0, 0.0]
    p2 = _params(2)
    v = np.sqrt(p2.G * (p2.m1 + p2.m2) / r)
    z0[contract.P] = [0.0, p2.m * v, 0.0]
    z0[contract.PI1] = np.cross(z0[contract.GAMMA], z0[contract.P])
    T = 2 * np.pi * np.sqrt(r**3 / (p2.G * (p2.m1 + p2.m2)))
    t = np.linspace(0.0, T, 11)
    fin = {}
    for order in ORDERS:
        sol = fb.simulate(z0, _params(order), t, rtol=1e-12, atol=1e-12)
        assert sol.status == "success"
        fin[order] = sol.z[-1]
    d42 = np.linalg.norm(fin[4] - fin[2])
    d65 = np.linalg.norm(fin[6] - fin[5])
    assert d42 > 1e-6
    assert d65 < d42, (d65, d42)


def test_params_length_and_missing_integrals():
    for order in ORDERS:
        p = _params(order)
        assert p.vector.shape == (39 + 2 * sum((n + 1) * (n + 2) // 2
                                               for n in range(3, order + 1)),)
    with pytest.raises(fb.F2BPInputError, match="T1"):
        fb.Params(G=1.0, m1=1.0, m2=1.0, I1=(1, 1, 1), I2=(1, 1, 1), order=4)


def test_order2_generated_equals_the_expanded_derivation():
    """The generated order-2 code (potential program + B grad H) against the derivation's fully
    expanded Hamilton equations and Hamiltonian, lambdified independently of the code generator."""
    import sympy as sp

    from f2bp_sym.definitions import state as s
    from f2bp_sym.definitions.algebra import norm_to_sqrt
    from f2bp_sym.derivation.system import derive

    d = derive(2)
    p = fb.Params(G=1.3, m1=2.0, m2=0.7, I1=[[1.1, 0.1, -0.05], [0.1, 1.3, 0.02],
                                           [-0.05, 0.02, 1.6]], I2=(0.2, 0.25, 0.31))
    layout = s.param_layout(2)
    params = sorted(layout.index, key=layout.index.__getitem__)
    f = sp.lambdify([s.Z, params], [norm_to_sqrt(e) for e in list(d.rhs) + [d.H]],
                    modules="numpy")
    z = _states(5, seed=77)
    pv = [p.vector[layout.index[x]] for x in params]
    got_rhs, got_H = fb.rhs(z, p), fb.energy(z, p)
    for k in range(5):
        want = np.array(f(z[k], pv), dtype=float)
        scale = np.abs(want[:21]).max()
        assert np.abs(got_rhs[k] - want[:21]).max() < 1e-13 * scale
        assert abs(got_H[k] - want[21]) < 1e-13 * abs(want[21])
