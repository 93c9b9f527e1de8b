"""The package against an independent, unreduced inertial-frame Newton-Euler integration.

The oracle (``tests/oracles/newton_euler.py``) integrates r, p, R1, R2, L1, L2 in the inertial
frame with the second-order mutual potential written there, and maps the result to the reduced
variables (R, Pi1, Pi2, Gamma, P). It shares nothing with the symbolic derivation or the
generated code. The first tests check the oracle itself; the rest compare the package with it.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import newton_euler as ne

from f2bp_sym import contract

# blocks of the generated outputs and of p (f2bp_sym.contract)
DV_DGAMMA = contract.output_block("potential", "dV_dGamma").slice
GAMMADOT = contract.output_block("velocities", "Gammadot").slice
OMEGA1 = contract.output_block("velocities", "Omega1").slice
OMEGA2 = contract.output_block("velocities", "Omega2").slice

BLOCKS = {"R": slice(0, 9), "Pi1": slice(9, 12), "Pi2": slice(12, 15),
          "Gamma": slice(15, 18), "P": slice(18, 21)}

A_ORBIT = 3.5  # semi-major axis of the example orbit (nondimensional, G = 1)
NORBITS = 5


def block_errors(z, zref) -> dict:
    """Max abs deviation per block, relative to the block's scale (max abs over the run)."""
    return {k: float(np.max(np.abs(z[:, s] - zref[:, s])) / np.max(np.abs(zref[:, s])))
            for k, s in BLOCKS.items()}


def package():
    """The package's runtime; an import failure is a test failure, not a skip."""
    try:
        import f2bp_sym
        from f2bp_sym import Params, casimir, energy, rhs, simulate  # noqa: F401
    except Exception as exc:  # pragma: no cover - reported as a failure
        pytest.fail(f"f2bp_sym runtime not importable ({type(exc).__name__}: {exc})")
    return f2bp_sym


def package_params(b: ne.Bodies):
    f2 = package()
    return f2.Params(G=b.G, m1=b.m1, m2=b.m2, I1=b.I1, I2=b.I2, order=2)


def orbit_times(b: ne.Bodies, norbits=NORBITS, npts=101):
    T = 2.0 * np.pi * np.sqrt(A_ORBIT**3 / (b.G * (b.m1 + b.m2)))
    return np.linspace(0.0, norbits * T, npts)


@pytest.fixture(scope="module")
def bodies():
    return ne.example_bodies()


@pytest.fixture(scope="module")
def z0(bodies):
    return ne.example_state(bodies, a=A_ORBIT, e=0.3)


@pytest.fixture(scope="module")
def oracle_run(bodies, z0):
    t = orbit_times(bodies)
    y, z = ne.integrate_reduced(z0, bodies, t, rtol=3e-14, atol=3e-14)
    return t, y, z


# ------------------------------------------------------------------------------------------------
# the oracle on its own
# ------------------------------------------------------------------------------------------------


def configurations(n=8, seed=7):
    rng = np.random.default_rng(seed)
    return [ne.random_configuration(rng) for _ in range(n)]


def test_oracle_force_is_minus_gradient_of_potential(bodies):
    for r, R1, R2 in configurations():
        assert ne.check_force(bodies, r, R1, R2) < 1e-9


def test_oracle_torques_are_minus_rotation_derivative_of_potential(bodies):
    # tau_k = -dV/deps_k for Ri -> exp(eps hat(e_k)) Ri, by finite differences
    for r, R1, R2 in configurations():
        assert ne.check_torques(bodies, r, R1, R2) < 1e-9


def test_oracle_torques_balance_orbital_torque(bodies):
    for r, R1, R2 in configurations():
        assert ne.check_torque_balance(bodies, r, R1, R2) < 1e-13


def test_oracle_reduced_map_round_trip_and_chain_rule(bodies):
    rng = np.random.default_rng(3)
    for r, R1, R2 in configurations(4):
        y = ne.pack(r, 0.3 * rng.normal(size=3), R1, R2, 0.1 * rng.normal(size=3),
                    0.05 * rng.normal(size=3))
        assert np.max(np.abs(ne.from_reduced(ne.to_reduced(y), bodies, R1=R1) - y)) < 1e-13
        assert ne.check_reduced_rhs(bodies, y) < 1e-9


def test_oracle_conserves_energy_and_angular_momentum(bodies, oracle_run):
    _, y, z = oracle_run
    E = np.array([ne.energy(row, bodies) for row in y])
    L = np.array([ne.angular_momentum(row) for row in y])
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-12
    assert np.max(np.linalg.norm(L - L[0], axis=1)) / np.linalg.norm(L[0]) < 1e-12
    # the reduced Casimir |Pi1 + R Pi2|^2 is |L|^2 along the run
    C = np.array([np.sum((zz[contract.PI1] + zz[contract.R].reshape(3, 3) @ zz[contract.PI2]) ** 2)
                  for zz in z])
    assert np.max(np.abs(C - L[0] @ L[0])) / (L[0] @ L[0]) < 1e-12


def test_oracle_coupling_is_visible(bodies, z0, oracle_run):
    """The spin-orbit coupling moves every block far beyond the 1e-9 comparison tolerance:
    the same initial state with spherical bodies (same traces) ends up elsewhere."""
    t, _, z = oracle_run
    sph = ne.Bodies.make(bodies.G, bodies.m1, bodies.m2,
                         np.trace(bodies.I1) / 3 * np.ones(3), np.trace(bodies.I2) / 3 * np.ones(3))
    zs0 = z0.copy()  # same spins Omega_i: Pi_i rebuilt with the spherical inertia
    Om1 = np.linalg.solve(bodies.I1,
                          z0[contract.PI1] - np.cross(z0[contract.GAMMA], z0[contract.P]))
    Om2 = np.linalg.solve(bodies.I2, z0[contract.PI2])
    zs0[contract.PI1] = sph.I1 @ Om1 + np.cross(z0[contract.GAMMA], z0[contract.P])
    zs0[contract.PI2] = sph.I2 @ Om2
    _, zs = ne.integrate_reduced(zs0, sph, t, rtol=1e-12, atol=1e-12)
    err = block_errors(zs, z)
    assert min(err.values()) > 1e-3, err
    # and Pi2 (= I2 Omega2) is not merely precessing: torques change body 2's spin magnitude
    assert np.ptp(np.linalg.norm(z[:, contract.PI2], axis=1)) > 1e-3


# ------------------------------------------------------------------------------------------------
# the package against the oracle
# ------------------------------------------------------------------------------------------------


def random_states(b: ne.Bodies, n=20, seed=11):
    """Unreduced states with attitudes orthogonal to round-off (integrated states drift off
    SO(3) by ~1e-12, and the generated functions are not meant to agree off the manifold)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        r, R1, R2 = ne.random_configuration(rng)
        r *= rng.uniform(1.0, 1.6)
        w1, w2 = rng.normal(size=3), rng.normal(size=3)
        v = 0.8 * rng.normal(size=3)
        out.append(ne.pack(r, b.m * v, R1, R2, R1 @ b.I1 @ R1.T @ w1, R2 @ b.I2 @ R2.T @ w2))
    return np.array(out)


def test_package_rhs_matches_oracle_pointwise(bodies):
    """zdot from the generated code equals d/dt of the reduced map of the unreduced flow, at
    random states (no integration error involved), for both backends."""
    f2 = package()
    p = package_params(bodies)
    y = random_states(bodies)
    z = ne.to_reduced(y)
    zd_or = np.array([ne.reduced_rhs(row, bodies) for row in y])
    worst = {}
    for backend in ("c", "numpy"):
        zd_pkg = np.asarray(f2.rhs(z, p, backend=backend))
        worst[backend] = block_errors(zd_pkg, zd_or)
    assert all(v < 1e-13 for e in worst.values() for v in e.values()), worst


def test_package_energy_and_casimir_match_oracle(bodies, z0):
    f2 = package()
    p = package_params(bodies)
    y = random_states(bodies)
    z = ne.to_reduced(y)
    for row_y, row_z in zip(y, z, strict=True):
        E_or = ne.energy(row_y, bodies)
        L = ne.angular_momentum(row_y)
        assert abs(float(f2.energy(row_z, p)) - E_or) < 1e-13 * abs(E_or)
        assert abs(float(f2.casimir(row_z, p)) - L @ L) < 1e-13 * (L @ L)
    # at t0 straight from z0, too
    y0 = ne.from_reduced(z0, bodies)
    L0 = ne.angular_momentum(y0)
    assert float(f2.energy(z0, p)) == pytest.approx(ne.energy(y0, bodies), rel=1e-14)
    assert float(f2.casimir(z0, p)) == pytest.approx(L0 @ L0, rel=1e-14)


def test_package_trajectory_matches_oracle(bodies, z0, oracle_run):
    """All 21 reduced coordinates over five eccentric orbits, dop853 at rtol = atol = 1e-12.
    Measured: max block error 2.1e-10 (R), 1.6e-10 (Pi1), 3e-11 (Pi2), 1.4e-10 (Gamma, P),
    against O(1) differences from the spherical-body run (test_oracle_coupling_is_visible)."""
    f2 = package()
    p = package_params(bodies)
    t, _, z_or = oracle_run
    sol = f2.simulate(z0, p, t, method="dop853", rtol=1e-12, atol=1e-12)
    assert sol.status == "success", sol.message
    np.testing.assert_allclose(sol.t, t, rtol=0, atol=1e-12 * t[-1])
    err = block_errors(np.asarray(sol.z), z_or)
    assert max(err.values()) < 1e-9, err


def test_package_potential_and_velocities_match_oracle(bodies):
    """V, dV/dGamma and the velocities (Omega1, Omega2, Gammadot) at random states."""
    f2 = package()
    p = package_params(bodies)
    y = random_states(bodies)
    z = ne.to_reduced(y)
    for row_y, row_z in zip(y, z, strict=True):
        r, pm, R1, R2, L1, L2 = ne.unpack(row_y)
        pot = np.asarray(f2.potential(row_z, p))
        V = ne.potential(r, R1, R2, bodies)
        # first integrals and V are frame independent; dV/dGamma = R1^T dV/dr
        F = R1.T @ ne.force(r, R1, R2, bodies)
        assert abs(pot[0] - V) < 1e-14 * abs(V)
        np.testing.assert_allclose(pot[DV_DGAMMA], -F, rtol=0, atol=1e-13 * np.linalg.norm(F))
        w1, w2 = ne.spatial_omegas(R1, R2, L1, L2, bodies)
        vel = np.asarray(f2.velocities(row_z, p))
        Om1, Om2 = R1.T @ w1, R2.T @ w2
        Gdot = R1.T @ (pm / bodies.m - np.cross(w1, r))
        for got, want in ((vel[OMEGA1], Om1), (vel[OMEGA2], Om2), (vel[GAMMADOT], Gdot)):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * np.linalg.norm(want))


def test_package_converges_to_oracle(bodies, z0, oracle_run):
    """The remaining difference is integration error: it shrinks with the package's tolerance
    (measured: rtol 1e-11 -> ~2e-9, 1e-12 -> ~2e-10, 1e-13 -> ~5e-11, the oracle's own level)."""
    f2 = package()
    p = package_params(bodies)
    t, _, z_or = oracle_run
    err = {}
    for tol in (1e-11, 1e-13):
        sol = f2.simulate(z0, p, t, method="dop853", rtol=tol, atol=tol)
        assert sol.status == "success", sol.message
        err[tol] = max(block_errors(np.asarray(sol.z), z_or).values())
    assert err[1e-13] < 1e-10, err
    assert err[1e-11] > 10.0 * err[1e-13], err
