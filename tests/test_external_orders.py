"""Tides and solar gravity at every generated order of the mutual potential.

The tidal torques (derivation/tides.py) read only the spins, the separation and the orbit
normal, and the Sun's Hill and MacCullagh quadrupoles (derivation/solar.py) only the reduced
mass, the inertia tensors and the attitudes: none depends on the order N of the mutual
potential.  So at every order, the generated ``rhs_tidal`` / ``rhs_solar`` minus the isolated
pair's generated ``rhs`` (and ``rhs_attitude`` for R1) must be the same vector, a check that
fails if any order's generated external terms are wrong or missing.  One tidal run per order
then checks energy decay and the conservation of the total angular momentum.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import f2bp_sym as f2
from f2bp_sym import contract
from f2bp_sym.runtime.app.scenario import load_scenario
from f2bp_sym.runtime.core.backends import evaluate

ROOT = Path(__file__).resolve().parents[1]
ORDERS = tuple(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["f2bp-sym"]["orders"])


def _didymos(order: int):
    scen = load_scenario("didymos", overrides={"order": order})
    return scen.z0.copy(), scen.params()


def _states(z0: np.ndarray, n: int, seed: int) -> np.ndarray:
    """Perturbed copies of z0 (R kept a rotation): spins, orbit and momenta moved by ~10 %."""
    rng = np.random.default_rng(seed)
    Z = np.repeat(z0[None, :], n, axis=0)
    for k in range(n):
        for blk in (contract.PI1, contract.PI2, contract.GAMMA, contract.P):
            scale = np.linalg.norm(z0[blk])
            Z[k, blk] += 0.1 * scale * rng.normal(size=3)
    return Z


TIDES = f2.Tides(k2=(1e-3, 2e-3), lag=(0.01, 0.02), radius=(390.0, 85.0))


def test_every_order_is_shipped():
    assert ORDERS == (2, 3, 4, 5, 6)


def test_tidal_terms_are_the_same_at_every_order():
    z0, _ = _didymos(2)
    Z = _states(z0, 4, seed=11)
    parts = []
    for order in ORDERS:
        _, p = _didymos(order)
        tidal = f2.tidal_rhs(Z, p, TIDES)
        parts.append(tidal - f2.rhs(Z, p))
    ref = parts[0]
    scale = np.max(np.abs(ref), axis=0) + 1e-300
    assert np.max(np.abs(ref)) > 0.0  # the tides act at these states
    for order, part in zip(ORDERS[1:], parts[1:], strict=True):
        # the same terms evaluated in different generated units: agreement to round-off of
        # the (much larger) conservative rhs they are added to
        full = np.max(np.abs(f2.rhs(Z, _didymos(order)[1])), axis=0)
        bound = 1e-13 * full + 1e-12 * scale
        worst = np.max(np.abs(part - ref) / bound)
        assert worst < 1.0, f"order {order}: tidal terms differ by {worst:.3g} x the bound"


def test_solar_terms_are_the_same_at_every_order():
    z0, _ = _didymos(2)
    Z = _states(z0, 3, seed=12)
    rng = np.random.default_rng(5)
    R1s = [np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(len(Z))]
    R1s = [q * np.sign(np.linalg.det(q)) for q in R1s]
    au = 1.495978707e11
    rb = np.array([1.2 * au, 0.5 * au, 0.03 * au])
    vb = np.array([-8e3, 2.4e4, 300.0])
    gm = 1.32712440018e20
    parts = []
    for order in ORDERS:
        _, p = _didymos(order)
        rows = []
        for z, R1 in zip(Z, R1s, strict=True):
            y = np.concatenate([z, R1.ravel(), rb, vb, [gm]])
            yd = evaluate("rhs_solar", y, p)
            ya = evaluate("rhs_attitude", np.concatenate([z, R1.ravel()]), p)
            rows.append(np.concatenate([yd[: contract.NSTATE_ATTITUDE] - ya,
                                        yd[contract.NSTATE_ATTITUDE:]]))
        parts.append(np.array(rows))
    ref = parts[0]
    # the Sun acts on the pair (P, Pi1, Pi2) and moves the barycentre (rb, vb)
    assert np.max(np.abs(ref[:, contract.P])) > 0.0
    assert np.max(np.abs(ref[:, contract.PI2])) > 0.0
    # Kepler: vbdot = -GM rb / |rb|^3, written here independently
    acc = -gm * rb / np.linalg.norm(rb) ** 3
    np.testing.assert_allclose(ref[:, contract.VB], np.repeat(acc[None], len(Z), 0), rtol=1e-14)
    for order, part in zip(ORDERS[1:], parts[1:], strict=True):
        full = np.max(np.abs(f2.rhs(Z, _didymos(order)[1])), axis=0)
        scale = np.max(np.abs(ref), axis=0)
        bound = 1e-13 * full + 1e-12 * scale[: contract.NSTATE] + 1e-300
        diff = np.abs(part[:, : contract.NSTATE] - ref[:, : contract.NSTATE])
        worst = np.max(diff / bound)
        assert worst < 1.0, f"order {order}: solar terms differ by {worst:.3g} x the bound"
        np.testing.assert_array_equal(part[:, contract.NSTATE_ATTITUDE:],
                                      ref[:, contract.NSTATE_ATTITUDE:])


@pytest.mark.parametrize("order", ORDERS)
def test_tidal_run_dissipates_and_conserves_angular_momentum(order):
    """Ten orbits of Didymos with tides strong enough to see: energy never rises (sampled) and
    falls in total; |Pi1 + R Pi2| (the total angular momentum, body-1 axes) stays constant."""
    z0, p = _didymos(order)
    d = np.linalg.norm(z0[contract.GAMMA])
    period = 2 * math.pi * math.sqrt(d**3 / (p.G * (p.m1 + p.m2)))
    t = np.linspace(0.0, 10 * period, 201)
    strong = f2.Tides(k2=(0.05, 0.05), lag=(0.05, 0.05), radius=(390.0, 85.0))
    sol = f2.simulate(z0, p, t, method="dop853", rtol=1e-12, tides=strong)
    assert sol.status == "success"
    E = f2.energy(sol.z, p)
    assert E[-1] - E[0] < 0.0
    assert np.all(np.diff(E) < 1e-12 * abs(E[0]))
    R = sol.z[:, contract.R].reshape(-1, 3, 3)
    L = sol.z[:, contract.PI1] + np.einsum("nij,nj->ni", R, sol.z[:, contract.PI2])
    Ln = np.linalg.norm(L, axis=1)
    np.testing.assert_allclose(Ln, Ln[0], rtol=1e-11)
