"""Kinetic impacts: the generated impulsive map against the unreduced Newton-Euler oracle,
momentum bookkeeping, the frames, and an impulse against a trajectory restarted by hand."""

from __future__ import annotations

import numpy as np
import pytest
from oracles import newton_euler as ne

import f2bp_sym as f2
from f2bp_sym import contract
from f2bp_sym.runtime.core.errors import F2BPInputError
from f2bp_sym.runtime.core.impact import impulse_frame, momentum_transfer


@pytest.fixture(scope="module")
def bodies() -> ne.Bodies:
    return ne.example_bodies()


@pytest.fixture(scope="module")
def params(bodies):
    return f2.Params(G=bodies.G, m1=bodies.m1, m2=bodies.m2, I1=bodies.I1, I2=bodies.I2,
                     order=2)


def _oracle_impulse(y_ne: np.ndarray, b: ne.Bodies, dp: np.ndarray, r_imp: np.ndarray):
    """The impulse in the oracle's inertial variables: body 2's centre velocity jumps by
    dp / m2 (so p = m rdot by m dp / m2), its spin angular momentum by (R2 r_imp) x dp."""
    r, p, R1, R2, L1, L2 = ne.unpack(y_ne)
    return ne.pack(r, p + b.m * dp / b.m2, R1, R2, L1, L2 + np.cross(R2 @ r_imp, dp))


def _state(bodies, seed):
    rng = np.random.default_rng(seed)
    z = ne.example_state(bodies)
    R1 = ne.rotation(rng.normal(size=3))
    return z, R1, rng


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_generated_map_matches_the_newton_euler_impulse(bodies, params, backend):
    z, R1, rng = _state(bodies, 1)
    y = np.concatenate([z, R1.ravel()])
    for _ in range(3):
        dp = rng.normal(size=3) * 0.05
        r_imp = rng.normal(size=3) * 0.3
        got = f2.kinetic_impact(y, params, momentum=dp, point=r_imp, frame="inertial",
                                backend=backend)
        want = ne.to_reduced(_oracle_impulse(ne.from_reduced(z, bodies, R1), bodies, dp, r_imp))
        np.testing.assert_allclose(got[: contract.NSTATE], want, rtol=0, atol=1e-14)
        np.testing.assert_array_equal(got[contract.R1], R1.ravel())


def test_linear_momentum_of_pair_impactor_and_ejecta_is_conserved(bodies, params):
    """Inertial velocities from the oracle's map: body 1's velocity is untouched, body 2's
    is body 1's plus rdot. Before: pair + impactor (q); after: pair + ejecta, whose momentum is
    q - dp by Cheng et al.'s definition of beta (the ejecta leave along E)."""
    z, R1, rng = _state(bodies, 2)
    y = np.concatenate([z, R1.ravel()])
    q = rng.normal(size=3) * 0.02
    E = rng.normal(size=3)
    E /= np.linalg.norm(E)
    beta = 3.6
    after = f2.kinetic_impact(y, params, momentum=q, beta=beta, ejecta_direction=E,
                              point=rng.normal(size=3) * 0.2, frame="inertial")
    v1 = rng.normal(size=3)  # any barycentre motion: body 1's velocity before and after
    M = bodies.m1 + bodies.m2

    def pair_momentum(zz):
        rdot = ne.unpack(ne.from_reduced(zz, bodies, R1))[1] / bodies.m
        return bodies.m1 * v1 + bodies.m2 * (v1 + rdot)

    ejecta = -(beta - 1.0) * (E @ q) * E  # momentum carried away by the ejecta
    np.testing.assert_allclose(pair_momentum(z) + q, pair_momentum(after[:21]) + ejecta,
                               rtol=0, atol=1e-14 * M)
    # beta = 1: no ejecta, the pair takes the impactor's momentum
    after1 = f2.kinetic_impact(y, params, momentum=q, frame="inertial")
    np.testing.assert_allclose(pair_momentum(after1[:21]) - pair_momentum(z), q, atol=1e-15)


def test_angular_momentum_about_the_barycentre_changes_by_r_cross_dp(bodies, params):
    z, R1, rng = _state(bodies, 3)
    y = np.concatenate([z, R1.ravel()])
    dp = rng.normal(size=3) * 0.03
    r_imp = rng.normal(size=3) * 0.25
    after = f2.kinetic_impact(y, params, momentum=dp, point=r_imp, frame="inertial")
    y0 = ne.from_reduced(z, bodies, R1)
    y1 = ne.from_reduced(after[:21], bodies, R1)
    r, _, _, R2, _, _ = ne.unpack(y0)
    arm = bodies.m1 / (bodies.m1 + bodies.m2) * r + R2 @ r_imp  # point rel. barycentre
    np.testing.assert_allclose(ne.angular_momentum(y1) - ne.angular_momentum(y0),
                               np.cross(arm, dp), rtol=0, atol=1e-14)


def test_frames_agree(bodies, params):
    z, R1, rng = _state(bodies, 4)
    y = np.concatenate([z, R1.ravel()])
    dv = rng.normal(size=3) * 0.01
    r_imp = rng.normal(size=3) * 0.2
    body1 = f2.kinetic_impact(z, params, dv=dv, point=r_imp)
    inertial = f2.kinetic_impact(y, params, dv=R1 @ dv, point=r_imp, frame="inertial")
    np.testing.assert_allclose(inertial[:21], body1, atol=1e-14)
    # orbit frame: radial along Gamma, normal along Gamma x P, along-track completes it
    gam, P = z[contract.GAMMA], z[contract.P]
    radial = gam / np.linalg.norm(gam)
    normal = np.cross(gam, P) / np.linalg.norm(np.cross(gam, P))
    along = np.cross(normal, radial)
    np.testing.assert_allclose(impulse_frame(z), np.column_stack([radial, along, normal]),
                               atol=1e-15)
    c = np.array([0.3, -1.2, 0.7]) * 1e-3
    orbit = f2.kinetic_impact(z, params, dv=c, frame="orbit")
    direct = f2.kinetic_impact(z, params, dv=c[0] * radial + c[1] * along + c[2] * normal)
    np.testing.assert_allclose(orbit, direct, atol=1e-15)
    # the along-track component raises the relative speed by exactly dv (centre impulse)
    after = f2.kinetic_impact(z, params, dv=[0.0, 2e-3, 0.0], frame="orbit")
    dP = (after - z)[contract.P] / (bodies.m1 * bodies.m2 / (bodies.m1 + bodies.m2))
    np.testing.assert_allclose(dP, 2e-3 * along, atol=1e-15)


def test_default_ejecta_direction_gives_beta_times_the_momentum():
    q = np.array([1.0, -2.0, 0.5])
    np.testing.assert_allclose(momentum_transfer(q, 3.61), 3.61 * q, rtol=1e-15)
    # ejecta normal to q: no enhancement
    np.testing.assert_allclose(momentum_transfer(q, 5.0, [2.0, 1.0, 0.0]), q, rtol=1e-15)


def test_impulse_against_the_trajectory_restarted_by_hand(bodies, params):
    """Integrator: run to t_imp, apply kinetic_impact, continue. By hand: simulate to t_imp,
    change body 2's inertial velocity in the oracle's variables, map back, simulate again."""
    z0 = ne.example_state(bodies)
    t_imp, t_end = 7.3, 15.0
    dv = np.array([0.004, -0.011, 0.006])
    integ = f2.Integrator(z0, params, "dop853", rtol=1e-12, atol=1e-12)
    integ.propagate_until(t_imp)
    integ.z = f2.kinetic_impact(integ.z, params, dv=dv)
    a = integ.propagate_grid(np.array([t_end])).z[-1]

    z_imp = f2.simulate(z0, params, np.array([0.0, t_imp]), rtol=1e-12, atol=1e-12).z[-1]
    r, p, R1, R2, L1, L2 = ne.unpack(ne.from_reduced(z_imp, bodies))
    z_hand = ne.to_reduced(ne.pack(r, p + bodies.m * dv, R1, R2, L1, L2))
    b = f2.simulate(z_hand, params, np.array([t_imp, t_end]), rtol=1e-12, atol=1e-12,
                    t0=t_imp).z[-1]
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(b).max())
    # and the impulse mattered
    c = f2.simulate(z0, params, np.array([0.0, t_end]), rtol=1e-12, atol=1e-12).z[-1]
    assert np.abs(c - b).max() > 1e-4 * np.abs(b).max()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({}, "exactly one of dv= and momentum="),
        ({"dv": [1, 0, 0], "momentum": [1, 0, 0]}, "exactly one"),
        ({"dv": [1, 0]}, "dv must be 3 finite"),
        ({"dv": [1, 0, 0], "frame": "galactic"}, "frame must be one of"),
        ({"dv": [1, 0, 0], "frame": "inertial"}, "needs body 1's attitude"),
        ({"dv": [1, 0, 0], "beta": 2.0}, "beta and ejecta_direction apply to momentum="),
        ({"momentum": [1, 0, 0], "beta": -1.0}, "beta must be"),
        ({"momentum": [1, 0, 0], "ejecta_direction": [0, 0, 0]}, "ejecta_direction must be"),
        ({"dv": [1, 0, 0], "point": [np.nan, 0, 0]}, "point must be"),
        ({"dv": [1, 0, 0], "add_impactor_mass": True}, "add_impactor_mass"),
    ],
)
def test_bad_arguments_are_named(bodies, params, kwargs, match):
    z = ne.example_state(bodies)
    with pytest.raises(F2BPInputError, match=match):
        f2.kinetic_impact(z, params, **kwargs)


# -- [[impact]] tables and runs with impacts -----------------------------------------------

_SCEN = """
name = "imp"
[body1]
semi_axes = [400.0, 380.0, 300.0]
density = 2000.0
period_hours = 2.26
[body2]
semi_axes = [90.0, 80.0, 60.0]
density = 2000.0
spin = "synchronous"
[attitude]
locked = true
[orbit]
type = "circular"
separation = 1200.0
[time]
duration = 3.0
unit = "orbits"
outputs_per_orbit = 20
[output]
reconstruct = true
"""


def _scenario(impact_toml: str):
    from f2bp_sym.runtime.app.scenario import loads_scenario

    return loads_scenario(_SCEN + impact_toml, source="imp.toml")


def test_time_triggered_impact_equals_the_integrator_route():
    from f2bp_sym.runtime.app.impacts import run_with_impacts

    scen = _scenario('[[impact]]\nafter_orbits = 1.3\nframe = "orbit"\n'
                     'dv = [1e-3, -2e-3, 5e-4]\npoint = [0.0, 80.0, 0.0]\n')
    z0, params, t_eval, kw = scen.build()
    sol, applied = run_with_impacts(z0, params, t_eval, scen.impacts, **kw)
    assert sol.status == "success" and len(applied) == 1 and sol.t.size == t_eval.size
    t_imp = 1.3 * scen.period
    np.testing.assert_allclose(applied[0].t, t_imp, rtol=1e-15)
    integ = f2.Integrator(z0, params, "dop853", rtol=scen.rtol, atol=kw["atol"], attitude=True)
    integ.propagate_until(t_imp)
    y = np.concatenate([integ.z, integ.R1.ravel()])
    integ.z = f2.kinetic_impact(y, params, dv=[1e-3, -2e-3, 5e-4], frame="orbit",
                                point=[0.0, 80.0, 0.0])[:21]
    want = integ.propagate_grid(t_eval[t_eval > t_imp]).z
    np.testing.assert_allclose(sol.z[t_eval > t_imp], want, rtol=0,
                               atol=1e-12 * np.abs(want).max())
    # before the impact: the run without it
    plain = f2.simulate(z0, params, t_eval[t_eval <= t_imp], **kw)
    np.testing.assert_array_equal(sol.z[t_eval <= t_imp], plain.z)


def test_event_triggered_impact_fires_at_the_first_apoapsis_after_its_time():
    from f2bp_sym.runtime.app.impacts import run_with_impacts

    scen = _scenario('[[impact]]\ntime = 20000.0\nat = "apoapsis"\ndv = [0.0, 0.0, 1e-3]\n'
                     '[[impact]]\ntime = 1000.0\ndv = [0.0, -1e-3, 0.0]\n')
    z0, params, t_eval, kw = scen.build()
    sol, applied = run_with_impacts(z0, params, t_eval, scen.impacts, **kw)
    assert [a.spec.time for a in applied] == [1000.0, 20000.0]
    ev = applied[1]
    assert ev.t >= 20000.0
    z = ev.before[:21]
    # an apoapsis: radial velocity Gamma . P = 0 there, and between 20000 and it the outputs
    # show no falling sign change of Gamma . P (no earlier apoapsis), and it is positive just
    # before (the separation grows up to it)
    assert abs(z[contract.GAMMA] @ z[contract.P]) < 1e-8 * np.linalg.norm(
        z[contract.GAMMA]) * np.linalg.norm(z[contract.P])
    mid = (sol.t > 20000.0) & (sol.t < ev.t)
    g = np.einsum("ni,ni->n", sol.z[mid][:, contract.GAMMA], sol.z[mid][:, contract.P])
    assert not np.any((g[:-1] > 0) & (g[1:] <= 0))
    assert g[-1] > 0
    assert sol.status == "success" and sol.t.size == t_eval.size


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ("[[impact]]\ndv = [0, 1e-3, 0]\n", "exactly one of time and after_orbits"),
        ("[[impact]]\ntime = 1.0\n", "either dv or mass and velocity"),
        ("[[impact]]\ntime = 1.0\nmass = 5.0\n", "mass and velocity go together"),
        ("[[impact]]\ntime = 1.0\ndv = [0, 1, 0]\nbeta = 2.0\n", "impact\\[0\\].beta applies"),
        ("[[impact]]\ntime = 1.0\ndv = [0, 1, 0]\nat = \"noon\"\n", "impact\\[0\\].at"),
        ("[[impact]]\ntime = 1.0\ndv = [0, 1, 0]\nframe = \"x\"\n", "impact\\[0\\].frame"),
        ("[[impact]]\ntime = -1.0\ndv = [0, 1, 0]\n", "impact\\[0\\].time must be >= 0"),
        ("[[impact]]\ntime = 1.0\ndv = [0, 1]\n", "impact\\[0\\].dv must be a list of 3"),
        ("[[impact]]\ntime = 1.0\ndv = [0, 1, 0]\nwhen = 3\n", "unknown field impact\\[0\\].when"),
    ],
)
def test_impact_table_errors_name_the_field(table, match):
    with pytest.raises(F2BPInputError, match=match):
        _scenario(table)


# -- add_impactor_mass=True: the impactor stays in body 2 ------------------------------------

def _cloud(rng, n, scale):
    """A point cloud (masses, positions about its own centre of mass) and its integrals."""
    w = rng.uniform(0.5, 1.5, size=n)
    x = rng.normal(size=(n, 3)) * scale
    x -= (w[:, None] * x).sum(axis=0) / w.sum()
    return w, x


def _cloud_inertia(w, x):
    r2 = np.einsum("ni,ni->n", x, x)
    return (w[:, None, None] * (r2[:, None, None] * np.eye(3)
                                - x[:, :, None] * x[:, None, :])).sum(axis=0)


def _cloud_integrals(w, x, order):
    return [float((w * x[:, 0] ** i * x[:, 1] ** j * x[:, 2] ** k).sum())
            for n in range(3, order + 1) for i, j, k in contract.integral_indices(n)]


def _cloud_params(rng, order, radii=None):
    """Order-``order`` Params of two point-cloud bodies (body 2's cloud returned too)."""
    w1, x1 = _cloud(rng, 40, 1.0)
    w2, x2 = _cloud(rng, 30, 0.3)
    w2 *= 0.3 / w2.sum()
    w1 *= 1.0 / w1.sum()
    kw = {}
    if order >= 3:
        kw = {"T1": _cloud_integrals(w1, x1, order), "T2": _cloud_integrals(w2, x2, order)}
    p = f2.Params(G=1.0, m1=w1.sum(), m2=w2.sum(), I1=_cloud_inertia(w1, x1),
                  I2=_cloud_inertia(w2, x2), order=order, radii=radii, **kw)
    return p, w2, x2


def _mass_state(p, rng):
    b = ne.Bodies.make(G=p.G, m1=p.m1, m2=p.m2, I1=p.I1, I2=p.I2)
    return ne.example_state(b)


def _inertial(z, p):
    """Barycentric positions and inertial velocities of the bodies' centres (R1 = I)."""
    m = p.m1 * p.m2 / (p.m1 + p.m2)
    gam, vrel = z[contract.GAMMA], z[contract.P] / m
    r1 = -p.m2 / (p.m1 + p.m2) * gam
    v1 = -p.m2 / (p.m1 + p.m2) * vrel
    return r1, v1, r1 + gam, v1 + vrel


@pytest.mark.parametrize("order", [2, 3, 4])
def test_added_mass_inertia_against_the_point_cloud(order):
    rng = np.random.default_rng(11)
    p, w2, x2 = _cloud_params(rng, order)
    z = _mass_state(p, rng)
    m_sc, point = 0.01, np.array([0.35, -0.2, 0.1])
    z_new, p_new = f2.kinetic_impact(z, p, momentum=[0.0, 1e-3, 2e-4], point=point,
                                     add_impactor_mass=True, impactor_mass=m_sc)
    # the combined cloud about its own centre of mass, computed directly
    w = np.append(w2, m_sc)
    x = np.vstack([x2, point])
    com = (w[:, None] * x).sum(axis=0) / w.sum()
    x = x - com
    assert p_new.m2 == pytest.approx(w.sum(), rel=1e-15)
    assert p_new.m1 == p.m1
    np.testing.assert_allclose(p_new.I2, _cloud_inertia(w, x), rtol=0,
                               atol=1e-14 * np.abs(p.I2).max())
    np.testing.assert_array_equal(p_new.I1, p.I1)
    if order >= 3:
        want = _cloud_integrals(w, x, order)
        np.testing.assert_allclose(p_new.T2, want, rtol=0, atol=1e-14 * max(map(abs, want)))
        np.testing.assert_array_equal(p_new.T1, p.T1)
    # the separation moves to the new centre: Gamma' = Gamma + R com
    R = z[contract.R].reshape(3, 3)
    np.testing.assert_allclose(z_new[contract.GAMMA], z[contract.GAMMA] + R @ com, atol=1e-15)


@pytest.mark.parametrize("beta", [1.0, 2.5])
def test_added_mass_conserves_momentum_and_angular_momentum(beta):
    """Pair + impactor before; pair (body 2 with the impactor) + ejecta after, from the
    inertial reconstruction of the states (R1 = I); the ejecta leave the impact point with
    the momentum q - dp (Cheng et al.'s beta)."""
    rng = np.random.default_rng(5)
    p, _, _ = _cloud_params(rng, 2)
    z = _mass_state(p, rng)
    m_sc, point = 0.02, np.array([0.1, 0.3, -0.15])
    q = np.array([3e-3, -1e-3, 2e-3])  # m_sc times the velocity relative to body 2's centre
    E = np.array([0.2, 0.9, -0.3])
    z_new, p_new = f2.kinetic_impact(z, p, momentum=q, beta=beta, ejecta_direction=E,
                                     point=point, add_impactor_mass=True, impactor_mass=m_sc)
    dp = momentum_transfer(q, beta, E)
    ejecta = q - dp
    r1, v1, r2, v2 = _inertial(z, p)
    r1n, v1n, r2n, v2n = _inertial(z_new, p_new)
    R = z[contract.R].reshape(3, 3)
    q_pos = r2 + R @ point
    u_sc = v2 + q / m_sc
    # positions after, from the fixed barycentre of the pair before: body 1 does not move
    shift = r1 - r1n
    r1n, r2n = r1n + shift, r2n + shift
    np.testing.assert_allclose(r2n, (p.m2 * r2 + m_sc * q_pos) / (p.m2 + m_sc), atol=1e-15)
    # body 1 untouched; the velocity frame: barycentric before, body 1's velocity unchanged
    vshift = v1 - v1n
    v1n, v2n = v1n + vshift, v2n + vshift
    before = p.m1 * v1 + p.m2 * v2 + m_sc * u_sc
    after = p.m1 * v1n + p_new.m2 * v2n + ejecta
    np.testing.assert_allclose(after, before, rtol=0, atol=1e-16)

    def spins(zz):
        Rz = zz[contract.R].reshape(3, 3)
        gp = np.cross(zz[contract.GAMMA], zz[contract.P])
        return zz[contract.PI1] - gp + Rz @ zz[contract.PI2]

    L_before = (spins(z) + p.m1 * np.cross(r1, v1) + p.m2 * np.cross(r2, v2)
                + m_sc * np.cross(q_pos, u_sc))
    L_after = (spins(z_new) + p.m1 * np.cross(r1n, v1n) + p_new.m2 * np.cross(r2n, v2n)
               + np.cross(q_pos, ejecta))
    np.testing.assert_allclose(L_after, L_before, rtol=0, atol=1e-15)
    # body 1's spin is unchanged
    np.testing.assert_allclose(f2.velocities(z_new, p_new)[:3], f2.velocities(z, p)[:3],
                               atol=1e-13)


def test_added_mass_tends_to_the_plain_impact():
    rng = np.random.default_rng(9)
    p, _, _ = _cloud_params(rng, 3, radii=(1.5, 0.6))
    z = _mass_state(p, rng)
    point, q = np.array([0.2, -0.1, 0.25]), np.array([1e-3, 2e-3, -5e-4])
    plain = f2.kinetic_impact(z, p, momentum=q, beta=1.8, point=point)
    for m_sc in (1e-6, 1e-9):
        z_new, p_new = f2.kinetic_impact(z, p, momentum=q, beta=1.8, point=point,
                                         add_impactor_mass=True, impactor_mass=m_sc)
        scale = np.abs(plain).max()
        np.testing.assert_allclose(z_new, plain, rtol=0, atol=50 * m_sc * scale)
        assert abs(p_new.m2 - p.m2) == pytest.approx(m_sc, rel=1e-6)
        assert p_new.radii[1] >= p.radii[1]
    # and a finite mass changes the result beyond that
    z_big, _ = f2.kinetic_impact(z, p, momentum=q, beta=1.8, point=point,
                                 add_impactor_mass=True, impactor_mass=1e-2)
    assert np.abs(z_big - plain).max() > 1e-4 * np.abs(plain).max()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"momentum": [1e-3, 0, 0], "add_impactor_mass": True}, "needs impactor_mass="),
    ({"momentum": [1e-3, 0, 0], "impactor_mass": 1.0}, "with add_impactor_mass=True only"),
    ({"momentum": [1e-3, 0, 0], "add_impactor_mass": True, "impactor_mass": -1.0},
     "impactor_mass must be finite and > 0"),
    ({"dv": [1e-3, 0, 0], "add_impactor_mass": True, "impactor_mass": 1.0},
     "add_impactor_mass=True needs momentum="),
])
def test_added_mass_bad_arguments_are_named(bodies, params, kwargs, match):
    z = ne.example_state(bodies)
    with pytest.raises(F2BPInputError, match=match):
        f2.kinetic_impact(z, params, **kwargs)
