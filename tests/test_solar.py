"""Solar gravity (issue 13, section 3): the generated ``rhs_solar`` against the Sun's exact
point-mass forces and torques, the plain run at GM_sun = 0, the heliocentric Kepler motion and
the angular-momentum balance along a run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from oracles import newton_euler as ne
from scenario_texts import SMALL

import f2bp_sym as f2
from f2bp_sym import contract
from f2bp_sym.runtime.app.scenario.loader import loads_scenario
from f2bp_sym.runtime.core.backends import evaluate
from f2bp_sym.runtime.core.errors import F2BPInputError
from f2bp_sym.runtime.core.sun import AU, Sun, kepler_anomaly

GM = 1.0e6  # nondimensional: with d = 1000 the tide is about 2 % of the mutual force


@pytest.fixture(scope="module")
def bodies() -> ne.Bodies:
    return ne.example_bodies()


@pytest.fixture(scope="module")
def params(bodies):
    return f2.Params(G=bodies.G, m1=bodies.m1, m2=bodies.m2, I1=bodies.I1, I2=bodies.I2,
                     order=2)


def _solar_state(z, R1, rb, vb, gm):
    return np.concatenate([z, R1.ravel(), rb, vb, [gm]])


def _external(y, p):
    """The Sun's part of rhs_solar: ydot at y minus ydot with GM_sun = 0."""
    y0 = y.copy()
    y0[contract.GM_SUN] = 0.0
    return evaluate("rhs_solar", y, p) - evaluate("rhs_solar", y0, p)


def _point_acc(x, S, gm):
    d = S - x
    return gm * d / np.linalg.norm(d) ** 3


def test_tidal_force_on_the_orbit_is_the_point_mass_difference(bodies, params):
    """m (a_Sun(x2) - a_Sun(x1)) for point masses at the bodies' centres; the relative error is
    O(r/d) (the octupole), so it drops tenfold when d grows tenfold."""
    z = ne.example_state(bodies)
    R1 = ne.rotation(np.array([0.3, -0.7, 0.2]))
    r = R1 @ z[contract.GAMMA]
    M = bodies.m1 + bodies.m2
    x1, x2 = -bodies.m2 / M * r, bodies.m1 / M * r
    u = np.array([0.6, -0.3, 0.74])
    u /= np.linalg.norm(u)
    errs = []
    for d in (300.0, 3000.0):
        rb = -d * u  # the Sun at S = d u from the barycentre
        y = _solar_state(z, R1, rb, np.zeros(3), GM)
        dP = _external(y, params)[contract.P]
        exact = bodies.m * (_point_acc(x2, -rb, GM) - _point_acc(x1, -rb, GM))
        err = np.linalg.norm(R1 @ dP - exact) / np.linalg.norm(exact)
        assert err < 3.0 * np.linalg.norm(r) / d
        errs.append(err)
    assert 5.0 < errs[0] / errs[1] < 20.0


def _cloud(rng, mass, n=40, scale=(0.5, 0.35, 0.25)):
    """n point masses (total ``mass``) with their centre of mass at the origin, and their
    inertia tensor sum m_k (|rho_k|^2 Id - rho_k rho_k^T)."""
    pts = rng.normal(size=(n, 3)) * np.asarray(scale)
    w = rng.uniform(0.5, 1.5, size=n)
    w *= mass / w.sum()
    pts -= (w[:, None] * pts).sum(axis=0) / mass
    inertia = sum(wk * (pk @ pk * np.eye(3) - np.outer(pk, pk))
                  for wk, pk in zip(w, pts, strict=True))
    return pts, w, inertia


def test_solar_torques_match_a_point_cloud_sum(bodies):
    """Each body a cloud of point masses: the Sun's exact torque about the body's centre
    (sum over the points) against the model's Pi2dot (body 2) and Pi1dot - Gamma x Pdot
    (body 1, without the orbital part); quadrupole accuracy O(size/d)."""
    rng = np.random.default_rng(7)
    pts1, w1, I1 = _cloud(rng, bodies.m1, scale=(0.6, 0.45, 0.3))
    pts2, w2, I2 = _cloud(rng, bodies.m2)
    p = f2.Params(G=bodies.G, m1=bodies.m1, m2=bodies.m2, I1=I1, I2=I2, order=2)
    z = ne.example_state(ne.Bodies.make(bodies.G, bodies.m1, bodies.m2, I1, I2))
    R1 = ne.rotation(np.array([-0.5, 0.4, 1.1]))
    R = z[contract.R].reshape(3, 3)
    R2 = R1 @ R
    r = R1 @ z[contract.GAMMA]
    M = bodies.m1 + bodies.m2
    centres = (-bodies.m2 / M * r, bodies.m1 / M * r)
    u = np.array([-0.2, 0.9, 0.4])
    u /= np.linalg.norm(u)
    errs = []
    for d in (200.0, 2000.0):
        S = d * u
        ext = _external(_solar_state(z, R1, -S, np.zeros(3), GM), p)
        model = (ext[contract.PI1] - np.cross(z[contract.GAMMA], ext[contract.P]),
                 ext[contract.PI2])
        err = []
        for k, (Rk, pts, w) in enumerate(((R1, pts1, w1), (R2, pts2, w2))):
            arms = pts @ Rk.T
            forces = w[:, None] * np.array([_point_acc(centres[k] + a, S, GM) for a in arms])
            exact = Rk.T @ np.cross(arms, forces).sum(axis=0)
            err.append(np.linalg.norm(model[k] - exact) / np.linalg.norm(exact))
        errs.append(max(err))
        assert max(err) < 10.0 * 2.0 / d
    assert errs[0] / errs[1] > 5.0


def test_without_solar_gm_the_run_is_the_plain_run(bodies, params):
    """GM_sun = 0: rk4 (same steps) on rhs_solar gives the attitude-augmented plain run."""
    z0 = ne.example_state(bodies)
    R1_0 = ne.rotation(np.array([0.1, 0.2, -0.3]))
    t = np.linspace(0.0, 40.0, 9)
    plain = f2.simulate(z0, params, t, method="rk4", h=0.05, reconstruct=True, R1_0=R1_0)
    sun = Sun(a=1000.0, e=0.2, GM=0.0)
    solar = f2.simulate(z0, params, t, method="rk4", h=0.05, R1_0=R1_0, sun=sun)
    assert solar.status == plain.status == "success"
    scale = np.abs(plain.z).max(axis=0)
    assert np.max(np.abs(solar.z - plain.z) / scale) < 1e-13
    assert np.max(np.abs(solar.R1 - plain.R1)) < 1e-13
    rb, vb = solar.heliocentric
    np.testing.assert_array_equal(rb, np.broadcast_to(sun.state(0.0)[0], rb.shape))
    np.testing.assert_array_equal(vb, 0.0)


def test_kepler_state_of_the_elements():
    """Sun.state against closed-form properties of the ellipse: periapsis distance and speed
    at M = 0, the vis-viva energy and the angular momentum everywhere, return after a period."""
    s = Sun(a=1000.0, e=0.4, i=0.3, Omega=1.1, omega=-0.7, M0=0.0, GM=GM)
    r, v = s.state(0.0)
    assert np.linalg.norm(r) == pytest.approx(600.0, rel=1e-14)
    assert np.linalg.norm(v) == pytest.approx(math.sqrt(GM * 1.4 / 600.0), rel=1e-14)
    for t in np.linspace(0.0, s.period, 7)[1:]:
        r, v = s.state(t)
        assert v @ v / 2 - GM / np.linalg.norm(r) == pytest.approx(-GM / 2000.0, rel=1e-12)
        h = np.cross(r, v)
        assert np.linalg.norm(h) == pytest.approx(math.sqrt(GM * 1000.0 * 0.84), rel=1e-12)
        assert h[2] / np.linalg.norm(h) == pytest.approx(math.cos(0.3), rel=1e-12)
    np.testing.assert_allclose(s.state(s.period)[0], s.state(0.0)[0], rtol=0, atol=1e-9)
    E = kepler_anomaly(2.0, 0.9)
    assert E - 0.9 * math.sin(E) == pytest.approx(2.0, abs=1e-15)


def test_heliocentric_state_follows_the_analytic_orbit(bodies, params):
    """The integrated barycentre (Kepler part of rhs_solar) after a quarter period against the
    closed-form orbit of the elements."""
    z0 = ne.example_state(bodies)
    sun = Sun(a=1000.0, e=0.3, i=0.2, Omega=0.5, omega=1.0, M0=0.3, GM=GM)
    integ = f2.Integrator(z0, params, "dop853", rtol=1e-12, atol=1e-12, sun=sun)
    t1 = 0.25 * sun.period
    assert integ.propagate_until(t1) == "success"
    rb, vb = integ.heliocentric
    r_ref, v_ref = sun.state(t1)
    assert np.linalg.norm(rb - r_ref) / np.linalg.norm(r_ref) < 1e-10
    assert np.linalg.norm(vb - v_ref) / np.linalg.norm(v_ref) < 1e-10


def test_total_angular_momentum_changes_at_the_external_torque(bodies, params):
    """dL/dt by central differences along a gbs run, L = R1 (Pi1 + R Pi2), against the Sun's
    torque from the quadrupole formulas written here: gravity-gradient torques 3 GM/d^5
    S x (I_i S) (inertial tensors) plus r x F, F = GM m (3 (S.r) S - d^2 r) / d^5."""
    z0 = ne.example_state(bodies)
    sun = Sun(a=1000.0, e=0.1, i=0.4, Omega=0.3, omega=0.2, M0=1.0, GM=GM)
    h = 1e-3
    centres = np.linspace(2.0, 20.0, 5)
    t = np.sort(np.concatenate([centres - h, centres + h, centres]))
    sol = f2.simulate(z0, params, t, method="gbs", rtol=1e-14, atol=1e-14, sun=sun, t0=0.0)
    assert sol.status == "success"
    R = sol.z[:, contract.R].reshape(-1, 3, 3)
    L = np.einsum("nij,nj->ni", sol.R1, sol.z[:, contract.PI1]
                  + np.einsum("nij,nj->ni", R, sol.z[:, contract.PI2]))
    rb, _ = sol.heliocentric
    for k in range(1, len(t), 3):  # t[k] = a centre, t[k -+ 1] = centre -+ h
        dL = (L[k + 1] - L[k - 1]) / (2 * h)
        R1, R2 = sol.R1[k], sol.R1[k] @ R[k]
        S = -rb[k]
        d = np.linalg.norm(S)
        r = R1 @ sol.z[k, contract.GAMMA]
        tau = sum(3 * GM / d**5 * np.cross(S, Q @ I @ Q.T @ S)
                  for Q, I in ((R1, bodies.I1), (R2, bodies.I2)))
        F = GM * bodies.m * (3 * (S @ r) * S - d * d * r) / d**5
        tau = tau + np.cross(r, F)
        assert np.linalg.norm(dL - tau) < 1e-5 * np.linalg.norm(tau)
    assert "energy_solar_rel_change" in sol.diagnostics
    assert sol.energy_solar.shape == sol.t.shape


def test_splitting_and_variational_refuse_the_sun(bodies, params):
    z0 = ne.example_state(bodies)
    sun = Sun(a=1000.0, GM=GM)
    with pytest.raises(F2BPInputError, match="splitting"):
        f2.Integrator(z0, params, "splitting", h=0.01, sun=sun)
    with pytest.raises(F2BPInputError, match="variational"):
        f2.Integrator(z0, params, "dop853", variational=True, sun=sun)
    with pytest.raises(F2BPInputError, match="sun must be"):
        f2.Integrator(z0, params, "dop853", sun={"a": 1.0})


@pytest.mark.parametrize(("field", "value", "match"), [
    ("a", -1.0, "a must be > 0"), ("e", 1.0, "e must be < 1"), ("i", 4.0, "i must be <="),
    ("GM", -1.0, "GM must be >= 0"), ("M0", float("nan"), "M0 must be finite"),
])
def test_sun_refuses_bad_elements(field, value, match):
    kw = {"a": 1000.0, field: value}
    with pytest.raises(F2BPInputError, match=match):
        Sun(**kw)


def test_scenario_sun_table():
    """[sun] in au and degrees becomes a Sun in the scenario's units; bad fields are named."""
    text = SMALL + "\n[sun]\na = 1.6427\ne = 0.3840\ni = 3.41\n"
    scen = loads_scenario(text, source="s.toml")
    assert scen.sun.a == pytest.approx(1.6427 * AU)
    assert scen.sun.i == pytest.approx(math.radians(3.41))
    assert scen.build()[3]["sun"] is scen.sun
    with pytest.raises(F2BPInputError, match="unknown field sun.q"):
        loads_scenario(text + "q = 1\n", source="s.toml")
    with pytest.raises(F2BPInputError, match="sun.e must be < 1"):
        loads_scenario(SMALL + "\n[sun]\na = 1.0\ne = 1.2\n", source="s.toml")
    with pytest.raises(F2BPInputError, match="missing field sun.a|sun.a"):
        loads_scenario(SMALL + "\n[sun]\ne = 0.2\n", source="s.toml")


def test_c_and_numpy_rhs_solar_agree_and_the_header_has_the_solar_blocks(bodies, params):
    z = ne.example_state(bodies)
    y = _solar_state(z, ne.rotation(np.array([0.2, 0.1, -0.4])), np.array([700.0, -300.0, 50.0]),
                     np.array([1.0, 30.0, -2.0]), GM)
    for name in ("rhs_solar", "energy_solar"):
        c = evaluate(name, y, params, "c")
        npy = evaluate(name, y, params, "numpy")
        np.testing.assert_allclose(c, npy, rtol=1e-13, atol=1e-13 * np.max(np.abs(npy)))
    header = (Path(__file__).resolve().parents[1] / "generated" / "f2bp_contract.h").read_text()
    assert f"#define F2BP_NSTATE_SOLAR {contract.NSTATE_SOLAR}" in header
    for b in contract.SOLAR_BLOCKS:
        assert f"#define F2BP_{b.name.upper()}_OFFSET {b.start}" in header


def test_cli_runs_a_sun_scenario_and_says_what_the_energy_measures(tmp_path, capsys):
    from f2bp_sym.runtime.app import cli  # noqa: PLC0415 - the CLI only here

    path = tmp_path / "sun.toml"
    path.write_text(SMALL + "\n[sun]\na = 1.6427\ne = 0.3840\ni = 3.41\n")
    code = cli.main(["simulate", str(path), "-o", str(tmp_path / "run.npz")])
    captured = capsys.readouterr()
    assert code == 0
    assert "H and C are not conserved" in captured.out + captured.err
    code = cli.main(["simulate", str(path), "--method", "splitting", "--h", "10",
                     "-o", str(tmp_path / "run2.npz")])
    captured = capsys.readouterr()
    assert code != 0
    assert 'integrator.method = "splitting" cannot take the Sun' in captured.err
    assert not (tmp_path / "run2.npz").exists()
