"""The package in limits with closed-form solutions (``tests/oracles/analytic.py``).

(a) Kepler: spherical bodies (I = k Id) feel no torque and the second-order terms of the mutual
    potential cancel, so the relative orbit is Keplerian with mu = G (m1 + m2). Body 1 is given
    no spin (Pi1 = Gamma x P), so its frame stays inertial and Gamma, P / m are the inertial
    relative position and velocity. Body 2 spins freely: as a spherical top its spatial angular
    velocity w = R(0) Omega2(0) is constant and R(t) = exp(t hat(w)) R(0).
(b) Euler top: with G -> 0 the bodies do not interact; each is a torque-free triaxial top whose
    body-frame angular velocity is the Jacobi elliptic-function solution (Landau & Lifshitz,
    Mechanics, §37). With body 1 not spinning its frame is inertial, so the spatial angular
    momentum of body 2, R Pi2, is constant and the orbit is a straight line. ``Params`` requires
    G > 0, so G = 1e-20 is used: the residual coupling is bounded (``coupling_bound``) far below
    the tolerances, which are the same as for G = 0.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import analytic
from oracles.newton_euler import rotation

from f2bp_sym import contract


def package():
    """The package's runtime; an import failure is a test failure, not a skip."""
    try:
        import f2bp_sym
        from f2bp_sym import Params, simulate  # noqa: F401
    except Exception as exc:  # pragma: no cover - reported as a failure
        pytest.fail(f"f2bp_sym runtime not importable ({type(exc).__name__}: {exc})")
    return f2bp_sym


def cross_rows(a, b):
    return np.cross(a, b)


M1, M2 = 1.0, 0.6
MRED = M1 * M2 / (M1 + M2)


# ------------------------------------------------------------------------------------------------
# the oracles on their own (against direct numerical integration)
# ------------------------------------------------------------------------------------------------


def test_kepler_oracle_against_numerical_integration():
    from scipy.integrate import solve_ivp

    mu = 1.6
    r0 = np.array([2.45, 0.3, -0.2])
    v0 = np.array([0.1, 0.95, 0.3])

    def f(t, y):
        return np.concatenate([y[3:], -mu * y[:3] / np.linalg.norm(y[:3]) ** 3])

    t = np.linspace(0.0, 120.0, 241)
    s = solve_ivp(f, (0, t[-1]), np.concatenate([r0, v0]), method="DOP853",
                  rtol=3e-14, atol=3e-14, t_eval=t)
    pos, vel = analytic.kepler(r0, v0, mu, t)
    assert np.max(np.abs(pos - s.y[:3].T)) < 1e-10
    assert np.max(np.abs(vel - s.y[3:].T)) < 1e-10
    # Kepler's equation itself
    M = np.linspace(-20, 20, 1001)
    for e in (0.0, 0.3, 0.9):
        E = analytic.solve_kepler(M, e)
        assert np.max(np.abs(E - e * np.sin(E) - M)) < 1e-13


@pytest.mark.parametrize("seed", range(6))
def test_euler_top_oracle_against_numerical_integration(seed):
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(seed)
    I = rng.uniform(0.5, 2.0, 3)
    Om0 = rng.normal(size=3)

    def f(t, w):
        return np.cross(I * w, w) / I

    t = np.linspace(0.0, 30.0, 301)
    s = solve_ivp(f, (0, t[-1]), Om0, method="DOP853", rtol=1e-13, atol=1e-13, t_eval=t)
    Om = analytic.euler_top(I, Om0, t)
    assert np.max(np.abs(Om - s.y.T)) < 1e-10 * np.max(np.abs(Om0))


# ------------------------------------------------------------------------------------------------
# (a) Kepler limit
# ------------------------------------------------------------------------------------------------


KEPLER_RTOL = 3e-14


def kepler_setup():
    mu = 1.0 * (M1 + M2)
    a, e = 3.5, 0.3
    rp = a * (1 - e)
    vp = np.sqrt(mu * (1 + e) / rp)
    Q = rotation(np.array([0.35, -0.2, 0.15]))
    Gam = Q @ np.array([rp, 0.0, 0.0])
    P = MRED * (Q @ np.array([0.0, vp, 0.0]))
    I1 = 0.15 * np.ones(3)
    I2 = 0.08 * np.ones(3)
    R0 = rotation(np.array([0.4, 0.9, -0.3]))
    Om2 = np.array([-0.3, 0.45, 0.7])
    z0 = np.concatenate([R0.ravel(), np.cross(Gam, P), I2 * Om2, Gam, P])
    T = 2 * np.pi * np.sqrt(a**3 / mu)
    return mu, I1, I2, z0, T


def test_kepler_limit_spherical_bodies():
    f2 = package()
    mu, I1, I2, z0, T = kepler_setup()
    p = f2.Params(G=1.0, m1=M1, m2=M2, I1=I1, I2=I2, order=2)
    t = np.linspace(0.0, 5 * T, 201)
    # rtol = 1e-12 gives ~7e-10 here, 1e-13 ~1e-10, 3e-14 ~2e-11 (pure integration error: it
    # scales with the tolerance); the tight setting isolates the equations from the integrator
    sol = f2.simulate(z0, p, t, method="dop853", rtol=KEPLER_RTOL, atol=KEPLER_RTOL)
    assert sol.status == "success", sol.message
    z = np.asarray(sol.z)
    Gam, P = z[:, contract.GAMMA], z[:, contract.P]
    pos, vel = analytic.kepler(z0[contract.GAMMA], z0[contract.P] / MRED, mu, t)
    err_r = np.max(np.abs(Gam - pos)) / np.max(np.abs(pos))
    err_v = np.max(np.abs(P / MRED - vel)) / np.max(np.abs(vel))
    assert err_r < 1e-10 and err_v < 1e-10, (err_r, err_v)
    # body 1 keeps zero spin, body 2 spins uniformly: Pi2 constant, R(t) = exp(t hat(w)) R(0)
    Pi1, Pi2 = z[:, contract.PI1], z[:, contract.PI2]
    L = np.linalg.norm(z0[contract.PI1])
    assert np.max(np.abs(Pi1 - cross_rows(Gam, P))) < 1e-12 * L
    assert np.max(np.abs(Pi2 - z0[contract.PI2])) < 1e-12 * np.linalg.norm(z0[contract.PI2])
    R0 = z0[contract.R].reshape(3, 3)
    w = R0 @ (z0[contract.PI2] / I2)
    Rex = np.array([rotation(ti * w) @ R0 for ti in t])
    assert np.max(np.abs(z[:, contract.R].reshape(-1, 3, 3) - Rex)) < 1e-10


# ------------------------------------------------------------------------------------------------
# (b) torque-free triaxial tops (G = 0)
# ------------------------------------------------------------------------------------------------

I1_TOP = 0.12 * np.array([1.0, 1.3, 1.7])
I2_TOP = 0.054 * np.array([1.1, 1.5, 2.0])


G_TINY = 1e-20


def free_params(f2):
    return f2.Params(G=G_TINY, m1=M1, m2=M2, I1=I1_TOP, I2=I2_TOP, order=2)


def coupling_bound(t_max, s_min):
    """Generous bound on what the residual G = G_TINY coupling can do over ``t_max``, relative:
    torques |tau_i| <= 3 G m_j |r|^2 I_max / |r|^5, force <= 2 G m1 m2 / |r|^2; their effect on
    Omega (relative to 1) and on the orbit (relative to |Gamma|), with a t^2 allowance for the
    growth of perturbations."""
    Imax = max(I1_TOP.max(), I2_TOP.max())
    Imin = min(I1_TOP.min(), I2_TOP.min())
    tau = 3.0 * G_TINY * max(M1, M2) * Imax / s_min**3
    force = 2.0 * G_TINY * M1 * M2 / s_min**2
    grow = t_max * (1.0 + t_max)
    return max(tau / Imin, force / MRED / s_min) * grow


def regime(I, Om):
    """'long' (M^2 > 2 E I_mid: about the largest axis) or 'short'."""
    twoE, M2sq = np.sum(I * Om**2), np.sum((I * Om) ** 2)
    return "long" if M2sq > twoE * np.sort(I)[1] else "short"


def test_free_top_body2_non_spinning_body1():
    """Measured (dop853, rtol 1e-13): Omega2 error 4e-14 of |Omega2|, R Pi2 constant to 8e-14."""
    f2 = package()
    p = free_params(f2)
    Om2 = np.array([0.3, -0.25, 0.9])
    assert regime(I2_TOP, Om2) == "long"  # the L&L case 2 E I2 < M^2 < 2 E I3
    R0 = rotation(np.array([0.4, 0.9, -0.3]))
    Gam0 = np.array([3.0, 0.5, -0.2])
    P0 = MRED * np.array([0.01, 0.05, -0.02])
    z0 = np.concatenate([R0.ravel(), np.cross(Gam0, P0), I2_TOP * Om2, Gam0, P0])
    _, info = analytic.euler_top(I2_TOP, Om2, [0.0], return_info=True)
    t = np.linspace(0.0, 8 * info["period"], 401)
    assert coupling_bound(t[-1], 2.5) < 1e-14
    sol = f2.simulate(z0, p, t, method="dop853", rtol=1e-13, atol=1e-13)
    assert sol.status == "success", sol.message
    z = np.asarray(sol.z)
    assert np.min(np.linalg.norm(z[:, contract.GAMMA], axis=1)) > 2.5
    Om2_ex = analytic.euler_top(I2_TOP, Om2, t)
    err = np.max(np.abs(z[:, contract.PI2] / I2_TOP - Om2_ex)) / np.max(np.abs(Om2))
    assert err < 1e-11, err
    # dop853 keeps R orthogonal to its integration error (the splitting test below: round-off)
    R = z[:, contract.R].reshape(-1, 3, 3)
    orth = np.max(np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)))
    assert orth < 1e-10, orth
    # body-1 frame inertial: spatial angular momentum R Pi2 of body 2 is constant
    L2 = np.einsum("nij,nj->ni", R, z[:, contract.PI2])
    assert np.max(np.abs(L2 - R0 @ z0[contract.PI2])) < 1e-10 * np.linalg.norm(z0[contract.PI2])
    # free relative motion along a straight line
    Gam_ex = Gam0 + t[:, None] * P0 / MRED
    assert np.max(np.abs(z[:, contract.GAMMA] - Gam_ex)) < 1e-11 * np.max(np.abs(Gam_ex))
    assert np.max(np.abs(z[:, contract.P] - P0)) < 1e-13
    orbital = cross_rows(z[:, contract.GAMMA], z[:, contract.P])
    assert np.max(np.abs(z[:, contract.PI1] - orbital)) < 1e-12


def test_free_tops_both_bodies_spinning():
    """Measured (dop853, rtol 1e-13): Omega1 error 9e-14, Omega2 3e-14 (relative)."""
    f2 = package()
    p = free_params(f2)
    Om1 = np.array([0.8, 0.35, -0.2])  # mostly about the smallest axis
    Om2 = np.array([-0.3, 0.45, 0.7])
    assert regime(I1_TOP, Om1) == "short"
    assert regime(I2_TOP, Om2) == "long"
    R0 = rotation(np.array([-0.7, 0.2, 0.5]))
    Gam0 = np.array([2.5, -1.0, 0.4])
    P0 = MRED * np.array([-0.02, 0.04, 0.01])
    z0 = np.concatenate([R0.ravel(), I1_TOP * Om1 + np.cross(Gam0, P0), I2_TOP * Om2, Gam0, P0])
    periods = [analytic.euler_top(I, Om, [0.0], return_info=True)[1]["period"]
               for I, Om in ((I1_TOP, Om1), (I2_TOP, Om2))]
    t = np.linspace(0.0, 6 * max(periods), 401)
    assert coupling_bound(t[-1], 1.5) < 1e-14
    sol = f2.simulate(z0, p, t, method="dop853", rtol=1e-13, atol=1e-13)
    assert sol.status == "success", sol.message
    z = np.asarray(sol.z)
    assert np.min(np.linalg.norm(z[:, contract.GAMMA], axis=1)) > 1.5
    Om1_num = (z[:, contract.PI1] - cross_rows(z[:, contract.GAMMA], z[:, contract.P])) / I1_TOP
    Om2_num = z[:, contract.PI2] / I2_TOP
    e1 = np.max(np.abs(Om1_num - analytic.euler_top(I1_TOP, Om1, t))) / np.max(np.abs(Om1))
    e2 = np.max(np.abs(Om2_num - analytic.euler_top(I2_TOP, Om2, t))) / np.max(np.abs(Om2))
    assert e1 < 1e-11 and e2 < 1e-11, (e1, e2)
    R = z[:, contract.R].reshape(-1, 3, 3)
    assert np.max(np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3))) < 1e-10


def test_free_top_splitting_second_order_and_orthogonal():
    """The Lie-group splitting method on the free top: R on SO(3) to round-off, the Casimir kept
    to round-off, and second-order convergence to the Jacobi solution (measured errors
    5.8e-3, 1.4e-3, 3.6e-4 for 200, 400, 800 steps per period over 8 periods)."""
    f2 = package()
    p = free_params(f2)
    Om2 = np.array([0.3, -0.25, 0.9])
    R0 = rotation(np.array([0.4, 0.9, -0.3]))
    Gam0 = np.array([3.0, 0.5, -0.2])
    P0 = MRED * np.array([0.01, 0.05, -0.02])
    z0 = np.concatenate([R0.ravel(), np.cross(Gam0, P0), I2_TOP * Om2, Gam0, P0])
    period = analytic.euler_top(I2_TOP, Om2, [0.0], return_info=True)[1]["period"]
    errs = []
    for nper in (200, 400, 800):
        h = period / nper
        t = np.arange(0, 8 * nper + 1, nper // 40) * h
        sol = f2.simulate(z0, p, t, method="splitting", h=h)
        assert sol.status == "success", sol.message
        z = np.asarray(sol.z)
        R = z[:, contract.R].reshape(-1, 3, 3)
        assert np.max(np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3))) < 1e-14
        total = z[:, contract.PI1] + np.einsum("nij,nj->ni", R, z[:, contract.PI2])
        C = np.sum(total**2, axis=1)
        assert np.max(np.abs(C - C[0])) < 1e-12 * C[0]
        Om_ex = analytic.euler_top(I2_TOP, Om2, t)
        errs.append(np.max(np.abs(z[:, contract.PI2] / I2_TOP - Om_ex)) / np.max(np.abs(Om2)))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert errs[-1] < 1e-3, errs
    assert all(3.5 < q < 4.5 for q in ratios), (errs, ratios)
