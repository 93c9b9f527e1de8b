"""Solution: the derived series against independent computations (the Kepler problem of two
spheres, analytic; the inertial Newton-Euler oracle for attitudes and positions) and the
caching (each generated series evaluated once)."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest
from oracles import newton_euler as ne

from f2bp_sym import contract
from f2bp_sym.runtime.core import backends
from f2bp_sym.runtime.core.integrator import simulate
from f2bp_sym.runtime.core.params import Params
from f2bp_sym.runtime.core.solution import Solution

# two homogeneous spheres (G = 1): the mutual potential is exactly -G m1 m2 / r, the spins are
# constant, the relative orbit is a Kepler ellipse
G, M1, M2, RAD1, RAD2 = 1.0, 1.0, 0.5, 0.3, 0.2
A, E = 3.0, 0.4
W1 = np.array([0.0, 0.1, 0.7])  # body-1 axes
W2 = np.array([0.2, -0.1, 0.4])  # body-2 axes


def spheres() -> tuple[Params, np.ndarray, float, float]:
    """(params, z0 at periapsis with R = Id, reduced mass, sphere inertias (I1, I2))."""
    i1, i2 = 0.4 * M1 * RAD1**2, 0.4 * M2 * RAD2**2
    p = Params(G=G, m1=M1, m2=M2, I1=(i1, i1, i1), I2=(i2, i2, i2))
    m = M1 * M2 / (M1 + M2)
    mu = G * (M1 + M2)
    rp = A * (1.0 - E)
    vp = math.sqrt(mu * (1.0 + E) / rp)
    Gam = np.array([rp, 0.0, 0.0])
    P = m * np.array([0.0, vp, 0.0])
    z0 = np.concatenate([np.eye(3).ravel(), i1 * W1 + np.cross(Gam, P), i2 * W2, Gam, P])
    return p, z0, i1, i2


def kepler_radius(t: np.ndarray) -> np.ndarray:
    """|r(t)| of the Kepler ellipse (a, e) from periapsis at t = 0: Kepler's equation
    E - e sin E = n t solved by Newton's method, r = a (1 - e cos E)."""
    n = math.sqrt(G * (M1 + M2) / A**3)
    Mn = n * t
    Ecc = Mn + E * np.sin(Mn)
    for _ in range(50):
        Ecc = Ecc - (Ecc - E * np.sin(Ecc) - Mn) / (1.0 - E * np.cos(Ecc))
    return A * (1.0 - E * np.cos(Ecc))


@pytest.fixture(scope="module")
def kepler():
    p, z0, i1, i2 = spheres()
    period = 2.0 * math.pi * math.sqrt(A**3 / (G * (M1 + M2)))
    t = np.linspace(0.0, 1.5 * period, 61)
    sol = simulate(z0, p, t, rtol=1e-13, atol=1e-13, reconstruct=True)
    assert sol.success, sol.message
    return sol, p, z0, i1, i2


def test_kepler_spheres_series_are_analytic(kepler):
    sol, p, z0, i1, i2 = kepler
    m = M1 * M2 / (M1 + M2)
    # H = -G m1 m2 / (2a) + the spin energies I W^2 / 2
    H = -G * M1 * M2 / (2.0 * A) + 0.5 * i1 * W1 @ W1 + 0.5 * i2 * W2 @ W2
    np.testing.assert_allclose(sol.energy, H, rtol=1e-12)
    assert sol.energy0 == pytest.approx(H, rel=1e-14)
    np.testing.assert_allclose(sol.separation, kepler_radius(sol.t), rtol=1e-9)
    # Omega1, Omega2 constant (torque-free spheres); Gammadot = P/m - Omega1 x Gamma
    np.testing.assert_allclose(sol.omega1, np.broadcast_to(W1, sol.omega1.shape), atol=1e-12)
    np.testing.assert_allclose(sol.omega2, np.broadcast_to(W2, sol.omega2.shape), atol=1e-12)
    Gam, P = sol.z[:, contract.GAMMA], sol.z[:, contract.P]
    np.testing.assert_allclose(sol.gammadot, P / m - np.cross(W1, Gam), atol=1e-10)
    # Casimir: |Pi1 + R Pi2|^2 = |R1^T L|^2, L the conserved total angular momentum; at t0
    # (R = R1 = Id) L = Gamma x P + I1 W1 + I2 W2
    h = np.cross(z0[contract.GAMMA], z0[contract.P])
    L0 = h + i1 * W1 + i2 * W2
    np.testing.assert_allclose(sol.casimir, L0 @ L0, rtol=1e-12)
    # relative errors and diagnostics from them
    np.testing.assert_allclose(sol.energy_rel_error, (sol.energy - H) / abs(H), atol=1e-12)
    d = sol.diagnostics
    assert d["energy_rel_drift"] == np.max(np.abs(sol.energy - sol.energy0)) / abs(sol.energy0)
    assert d["energy_rel_drift"] < 1e-12 and d["casimir_rel_drift"] < 1e-12
    assert d["orthogonality_error"] == np.max(sol.orthogonality) < 1e-12
    assert d["R1_orthogonality_error"] == np.max(sol.R1_orthogonality) < 1e-10


def test_kepler_inertial_positions(kepler):
    """The barycentric positions: r2 - r1 = R1 Gamma, m1 r1 + m2 r2 = 0, and r = R1 Gamma
    traces the fixed inertial ellipse (periapsis on x, |r| from Kepler's equation)."""
    sol, p, z0, *_ = kepler
    r1, r2 = sol.inertial_positions
    r = sol.relative_position
    np.testing.assert_allclose(r2 - r1, r, atol=1e-13)
    np.testing.assert_allclose(M1 * r1 + M2 * r2, 0.0, atol=1e-13)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), kepler_radius(sol.t), rtol=1e-9)
    np.testing.assert_allclose(r[:, 2], 0.0, atol=1e-10)  # orbit plane = inertial x-y
    x_p = A * (1.0 - E)
    at_peri = np.isclose(np.linalg.norm(r, axis=1), x_p, rtol=1e-9)
    np.testing.assert_allclose(r[at_peri, 0], x_p, rtol=1e-8)


@pytest.fixture(scope="module")
def oracle_run():
    b = ne.example_bodies()
    z0 = ne.example_state(b)
    R1_0 = ne.rotation(np.array([0.3, -0.5, 0.2]))
    t = np.linspace(0.0, 12.0, 25)
    y = ne.integrate(ne.from_reduced(z0, b, R1=R1_0), b, t)
    p = Params(G=b.G, m1=b.m1, m2=b.m2, I1=b.I1, I2=b.I2)
    sol = simulate(z0, p, t, rtol=1e-13, atol=1e-13, reconstruct=True, R1_0=R1_0)
    assert sol.success, sol.message
    return sol, b, y


def test_attitudes_and_positions_match_the_inertial_oracle(oracle_run):
    sol, b, y = oracle_run
    parts = [ne.unpack(row) for row in y]
    r_o = np.array([q[0] for q in parts])
    R1_o = np.array([q[2] for q in parts])
    R2_o = np.array([q[3] for q in parts])
    np.testing.assert_allclose(sol.R1, R1_o, atol=1e-9)
    np.testing.assert_allclose(sol.R2, R2_o, atol=1e-9)
    np.testing.assert_allclose(sol.relative_position, r_o, atol=1e-9)
    r1, r2 = sol.inertial_positions
    M = b.m1 + b.m2
    np.testing.assert_allclose(r1, -b.m2 / M * r_o, atol=1e-9)
    np.testing.assert_allclose(r2, b.m1 / M * r_o, atol=1e-9)
    # the comparison can fail: body 2's attitude composed the wrong way round (R R1 instead of
    # R1 R) is far from the oracle on this run
    R = sol.z[:, contract.R].reshape(-1, 3, 3)
    assert np.max(np.abs(R @ sol.R1 - R2_o)) > 0.1


def test_each_series_is_computed_once(monkeypatch, kepler):
    sol0 = kepler[0]
    calls: Counter[str] = Counter()
    real = backends.evaluate

    def counting(name, z, p, backend="c"):
        calls[name] += 1
        return real(name, z, p, backend)

    monkeypatch.setattr(backends, "evaluate", counting)
    sol = Solution(t=sol0.t, z=sol0.z, status=sol0.status, message=sol0.message,
                   method=sol0.method, backend=sol0.backend, nfev=sol0.nfev,
                   nsteps=sol0.nsteps, naccept=sol0.naccept, nreject=sol0.nreject,
                   t_reached=sol0.t_reached, params=sol0.params, z0=sol0.z0, R1=sol0.R1)
    assert not calls  # nothing is evaluated before it is asked for
    for _ in range(3):
        first = sol.diagnostics
        sol.energy, sol.casimir, sol.energy0, sol.casimir0  # noqa: B018
        sol.energy_rel_error, sol.casimir_rel_error  # noqa: B018
        sol.omega1, sol.omega2, sol.gammadot, sol.velocities  # noqa: B018
        repr(sol)
    assert calls == Counter({"energy": 1, "casimir": 1, "velocities": 1})
    assert sol.diagnostics is first
    for name in ("separation", "orthogonality", "R2", "relative_position",
                 "inertial_positions", "R1_orthogonality", "velocities", "energy_rel_error"):
        assert getattr(sol, name) is getattr(sol, name), name
    # the cached values are those of a fresh evaluation
    np.testing.assert_array_equal(sol.energy, real("energy", sol.z, sol.params, sol.backend))
    assert sol.energy0 == float(real("energy", sol.z0, sol.params, sol.backend))


def test_without_attitude_and_without_outputs():
    p, z0, *_ = spheres()
    sol = simulate(z0, p, np.linspace(0.0, 1.0, 3))
    assert sol.R1 is None and sol.R2 is None and sol.inertial_positions is None
    assert "R1_orthogonality_error" not in sol.diagnostics
    empty = Solution(t=np.empty(0), z=np.empty((0, 21)), status="interrupted", message="",
                     method="dop853", backend="numpy", nfev=0, nsteps=0, naccept=0,
                     nreject=0, t_reached=0.0, params=p, z0=z0)
    assert empty.energy.shape == (0,) and empty.velocities.shape == (0, 9)
    assert all(math.isnan(v) for v in empty.diagnostics.values())
