"""Constant-lag tidal torques (generated ``rhs_tidal``): the torque against the closed form of
Jacobson & Scheeres (2011), energy decay, conservation of the total angular momentum, the
spin-down rate of a sphere, k2 = 0 against the conservative run, and the refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scenario_texts import SMALL

import f2bp_sym as f2
from f2bp_sym import contract
from f2bp_sym.runtime.app.scenario import loads_scenario
from f2bp_sym.runtime.core.errors import F2BPInputError
from f2bp_sym.runtime.core.tides import orbital_rate, tidal_parameters

G = 1.0
M1, M2 = 1.0, 0.2


def _params(I1=(0.4, 0.4, 0.4), I2=(0.02, 0.02, 0.02)) -> f2.Params:
    return f2.Params(G=G, m1=M1, m2=M2, I1=I1, I2=I2)


def _rotz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _circular_state(p: f2.Params, a: float, w1: float, w2: float, R=None) -> np.ndarray:
    """Planar circular orbit of radius a in body 1's xy plane, spins along z (rad/time)."""
    m = M1 * M2 / (M1 + M2)
    v = math.sqrt(G * (M1 + M2) / a)
    R = np.eye(3) if R is None else R
    z = np.zeros(contract.NSTATE)
    z[contract.R] = R.ravel()
    gam = np.array([a, 0.0, 0.0])
    P = m * np.array([0.0, v, 0.0])
    z[contract.GAMMA], z[contract.P] = gam, P
    z[contract.PI1] = np.asarray(p.I1) @ np.array([0.0, 0.0, w1]) + np.cross(gam, P)
    z[contract.PI2] = np.asarray(p.I2) @ (R.T @ np.array([0.0, 0.0, w2]))
    return z


def _inclined_state(p: f2.Params) -> np.ndarray:
    """An eccentric orbit inclined to body 1's axes, spins off the orbit normal."""
    rng = np.random.default_rng(7)
    m = M1 * M2 / (M1 + M2)
    a, e = 4.0, 0.15
    rp = a * (1 - e)
    vp = math.sqrt(G * (M1 + M2) * (1 + e) / rp)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    R *= np.sign(np.linalg.det(R))
    gam = Q @ np.array([rp, 0.0, 0.0])
    P = m * (Q @ np.array([0.0, vp, 0.0]))
    z = np.zeros(contract.NSTATE)
    z[contract.R] = R.ravel()
    z[contract.GAMMA], z[contract.P] = gam, P
    z[contract.PI1] = np.asarray(p.I1) @ np.array([0.05, -0.1, 1.2]) + np.cross(gam, P)
    z[contract.PI2] = np.asarray(p.I2) @ np.array([0.2, 0.1, 0.9])
    return z


#: strong tides, so that their effect is far above the integration error in a short run
STRONG = f2.Tides(k2=(0.3, 0.2), lag=(0.05, 0.08), radius=(0.5, 0.3), sync_width=1e-3)


def _total_angular_momentum(z: np.ndarray) -> np.ndarray:
    """Body-1 axes: I1 Omega1 + R I2 Omega2 + Gamma x P from the definitions of the state
    (docs/architecture.md), summed here independently of the generated casimir."""
    z = np.atleast_2d(z)
    R = z[:, contract.R].reshape(-1, 3, 3)
    gp = np.cross(z[:, contract.GAMMA], z[:, contract.P])
    spin1 = z[:, contract.PI1] - gp
    spin2 = np.einsum("nij,nj->ni", R, z[:, contract.PI2])
    return spin1 + spin2 + gp


def test_torque_against_the_closed_form_at_a_planar_configuration():
    p = _params()
    a, w1, w2 = 3.0, 1.5, -0.4  # body 1 faster than the orbit, body 2 retrograde
    z = _circular_state(p, a, w1, w2, R=_rotz(0.3))
    tides = f2.Tides(k2=(1e-2, 3e-2), lag=(0.02, 0.1), radius=(0.6, 0.25), sync_width=0.05)
    d = f2.tidal_rhs(z, p, tides) - f2.rhs(z, p)
    R = z[contract.R].reshape(3, 3)
    gam = z[contract.GAMMA]
    F = d[contract.P]
    T2 = R @ d[contract.PI2]
    T1 = d[contract.PI1] - np.cross(gam, F)
    n = math.sqrt(G * (M1 + M2) / a**3)
    for T, k2, lag, Rb, mj, w in ((T1, 1e-2, 0.02, 0.6, M2, w1), (T2, 3e-2, 0.1, 0.25, M1, w2)):
        mag = 1.5 * k2 * G * mj**2 * Rb**5 / a**6 * math.sin(2 * lag)
        want = -mag * math.tanh((w - n) / 0.05) * np.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose(T, want, rtol=1e-12, atol=1e-15 * mag)
    # the back-reaction: F = -(T x Gamma)/r^2, along-track, removing T1 + T2 from the orbit
    Tsum = T1 + T2
    np.testing.assert_allclose(F, -np.cross(Tsum, gam) / a**2, rtol=1e-12, atol=1e-18)
    assert F[0] == 0.0 and F[2] == 0.0 and abs(F[1]) > 0
    # R and Gamma are not forced
    assert not d[contract.R].any() and not d[contract.GAMMA].any()


def test_synchronous_rotation_is_smooth_and_torque_free():
    """At omega = n the torque vanishes; at omega - n = w/2 it is tanh(1/2) of the full value."""
    p = _params()
    a = 3.0
    n = math.sqrt(G * (M1 + M2) / a**3)
    tides = f2.Tides(k2=(1e-2, 0.0), lag=(0.05, 0.05), radius=(0.5, 0.2), sync_width=1e-3)
    mag = 1.5 * 1e-2 * G * M2**2 * 0.5**5 / a**6 * math.sin(0.1)
    for x, factor in ((0.0, 0.0), (5e-4, math.tanh(0.5)), (-5e-4, -math.tanh(0.5))):
        z = _circular_state(p, a, n + x, n)
        d = f2.tidal_rhs(z, p, tides) - f2.rhs(z, p)
        T1 = d[contract.PI1] - np.cross(z[contract.GAMMA], d[contract.P])
        assert T1[2] == pytest.approx(-mag * factor, rel=1e-9, abs=1e-12 * mag)


def test_angular_momentum_increment_vanishes_at_random_states():
    """d/dt (Pi1 + R Pi2) of the tidal terms alone is zero to round-off (exact in the model)."""
    p = _params(I1=(0.3, 0.4, 0.5), I2=(0.01, 0.02, 0.025))
    z = _inclined_state(p)
    rng = np.random.default_rng(3)
    for _ in range(5):
        zz = z.copy()
        zz[contract.PI2] += rng.normal(size=3) * 0.01
        zz[contract.PI1] += rng.normal(size=3) * 0.1
        base = f2.rhs(zz, p)
        d = f2.tidal_rhs(zz, p, STRONG) - base
        R = zz[contract.R].reshape(3, 3)
        scale = np.abs(d).max()
        assert scale > 1e-9
        # round-off: of the tidal terms, and of subtracting rhs from rhs + tides
        eps = np.finfo(float).eps
        np.testing.assert_allclose(d[contract.PI1] + R @ d[contract.PI2], 0.0,
                                   atol=8 * eps * (scale + np.abs(base).max()))
        assert np.abs(d[contract.PI1]).max() > 1e3 * 8 * eps * np.abs(base).max()


@pytest.mark.parametrize("method,kw", [("dop853", {"rtol": 1e-12, "atol": 1e-14}),
                                       ("gbs", {"rtol": 1e-12, "atol": 1e-14}),
                                       ("rk4", {"h": 0.01})])
def test_energy_decreases_and_angular_momentum_is_conserved(method, kw):
    p = _params(I1=(0.3, 0.4, 0.5), I2=(0.01, 0.02, 0.025))
    z0 = _inclined_state(p)
    period = 2 * math.pi * math.sqrt(4.0**3 / (G * (M1 + M2)))
    t = np.linspace(0.0, 3 * period, 301)
    sol = f2.simulate(z0, p, t, method=method, tides=STRONG, **kw)
    assert sol.status == "success"
    E = f2.energy(sol.z, p)
    dE = np.diff(E)
    assert E[-1] - E[0] < -1e-6 * abs(E[0])  # the tides dissipate, visibly
    assert np.all(dE < 1e-12 * abs(E[0]))  # never increasing (sampled), up to the run error
    L = _total_angular_momentum(sol.z)
    Lnorm = np.linalg.norm(L, axis=1)
    tol = 1e-11 if method != "rk4" else 1e-9
    np.testing.assert_allclose(Lnorm, Lnorm[0], rtol=tol)
    # the same quantity as the generated Casimir |Pi1 + R Pi2|^2
    np.testing.assert_allclose(f2.casimir(sol.z, p), Lnorm**2, rtol=1e-12)
    # the spin part of L changes (angular momentum moves between spins and orbit)
    spin1 = sol.z[:, contract.PI1] - np.cross(sol.z[:, contract.GAMMA], sol.z[:, contract.P])
    assert np.linalg.norm(spin1[-1] - spin1[0]) > 1e3 * tol * Lnorm[0]


def test_spin_down_rate_of_a_sphere_against_the_analytic_rate():
    """Two spheres (no mutual-potential torque), circular orbit: d omega1/dt = -T1 / C1 with
    the constant-lag T1, over a short run (omega1 >> n, the orbit barely changes)."""
    C1 = 0.4
    p = _params(I1=(C1, C1, C1))
    a, w1 = 3.0, 2.0
    tides = f2.Tides(k2=(0.1, 0.0), lag=(0.05, 0.05), radius=(0.6, 0.2), sync_width=1e-4)
    z0 = _circular_state(p, a, w1, 0.0)
    T1 = 1.5 * 0.1 * G * M2**2 * 0.6**5 / a**6 * math.sin(0.1)
    t_end = 2.0
    sol = f2.simulate(z0, p, [0.0, t_end], rtol=1e-13, atol=1e-15, tides=tides)
    z1 = sol.z[-1]
    spin = (z1[contract.PI1] - np.cross(z1[contract.GAMMA], z1[contract.P])) / C1
    rate = (spin[2] - w1) / t_end
    assert rate == pytest.approx(-T1 / C1, rel=1e-6)
    np.testing.assert_allclose(spin[:2], 0.0, atol=1e-15)


def test_k2_zero_reproduces_the_conservative_trajectory():
    p = _params(I1=(0.3, 0.4, 0.5), I2=(0.01, 0.02, 0.025))
    z0 = _inclined_state(p)
    t = np.linspace(0.0, 20.0, 41)
    none = f2.Tides(k2=0.0, lag=0.005, radius=(0.5, 0.3), sync_width=1e-3)
    for method, kw in (("dop853", {"rtol": 1e-11}), ("rk4", {"h": 0.1})):
        a = f2.simulate(z0, p, t, method=method, **kw)
        b = f2.simulate(z0, p, t, method=method, tides=none, **kw)
        np.testing.assert_array_equal(a.z, b.z)


def test_numpy_and_c_backends_agree():
    p = _params(I1=(0.3, 0.4, 0.5), I2=(0.01, 0.02, 0.025))
    z = _inclined_state(p)
    zs = np.stack([z, z * 1.01])
    c = f2.tidal_rhs(zs, p, STRONG, backend="c")
    n = f2.tidal_rhs(zs, p, STRONG, backend="numpy")
    np.testing.assert_allclose(c, n, rtol=1e-13, atol=1e-16)
    assert c.shape == (2, contract.NSTATE)


def test_scipy_fallback_integrates_the_tides():
    pytest.importorskip("scipy")
    p = _params(I1=(0.3, 0.4, 0.5), I2=(0.01, 0.02, 0.025))
    z0 = _inclined_state(p)
    t = np.linspace(0.0, 10.0, 11)
    a = f2.simulate(z0, p, t, rtol=1e-12, atol=1e-14, tides=STRONG)
    b = f2.simulate(z0, p, t, rtol=1e-12, atol=1e-14, tides=STRONG, backend="numpy")
    np.testing.assert_allclose(b.z, a.z, rtol=0, atol=1e-8)
    plain = f2.simulate(z0, p, t, rtol=1e-12, atol=1e-14, backend="numpy")
    assert np.abs(plain.z[-1] - b.z[-1]).max() > 1e-5  # the tides act in the fallback too


def test_default_sync_width_and_parameter_vector_layout():
    p = _params()
    z = _circular_state(p, 3.0, 1.0, 0.2)
    tides = f2.Tides(k2=(1e-5, 2e-5), lag=0.005, radius=(0.5, 0.2))
    vec = tidal_parameters(p, tides, z)
    off = contract.tide_offset(p.order)
    assert vec.size == p.nparams + contract.NTIDE
    np.testing.assert_array_equal(vec[: p.nparams], p.vector)
    tide = vec[off:]
    assert tide[contract.tide_block("k2").slice].tolist() == [1e-5, 2e-5]
    assert tide[contract.tide_block("lag").slice].tolist() == [0.005, 0.005]
    n = math.sqrt(G * (M1 + M2) / 27.0)
    assert orbital_rate(z, p) == pytest.approx(n, rel=1e-14)
    assert tide[contract.tide_block("sync_width").start] == pytest.approx(1e-3 * n, rel=1e-14)
    assert tides.quality_factors()[0] == pytest.approx(1 / math.sin(0.01), rel=1e-15)


@pytest.mark.parametrize("kw,match", [
    ({"k2": (-1e-5, 1e-5)}, r"tides\.k2\[0\] \(body 1\)"),
    ({"lag": (0.005, 1.0)}, r"tides\.lag\[1\] \(body 2\)"),
    ({"radius": (0.0, 1.0)}, r"tides\.radius\[0\]"),
    ({"radius": (1.0, 2.0, 3.0)}, r"tides\.radius must be two numbers"),
    ({"sync_width": -1.0}, r"tides\.sync_width"),
    ({"k2": "x"}, r"tides\.k2"),
])
def test_bad_tide_parameters_are_named(kw, match):
    args = {"k2": 1e-5, "lag": 0.005, "radius": (1.0, 0.5)} | kw
    with pytest.raises(F2BPInputError, match=match):
        f2.Tides(**args)


def test_methods_that_cannot_integrate_tides_refuse():
    p = _params()
    z0 = _circular_state(p, 3.0, 1.0, 0.2)
    with pytest.raises(F2BPInputError, match=r"tides.*'splitting'"):
        f2.Integrator(z0, p, "splitting", h=0.1, tides=STRONG)
    with pytest.raises(F2BPInputError, match=r"tides.*variational=True"):
        f2.Integrator(z0, p, "dop853", variational=True, tides=STRONG)
    with pytest.raises(F2BPInputError, match=r"tides.*attitude=True"):
        f2.Integrator(z0, p, "dop853", attitude=True, tides=STRONG)
    with pytest.raises(F2BPInputError, match=r"tides must be an f2bp_sym.Tides"):
        f2.Integrator(z0, p, "dop853", tides={"k2": 1e-5})


_TIDES = """
[tides]
body1 = { k2 = 1e-5, lag = 0.005, radius = 400.0 }
body2 = { k2 = 2e-5, lag = 0.01, radius = 75.0 }
"""


def test_scenario_tides_table():
    scen = loads_scenario(SMALL + _TIDES)
    assert scen.tides == f2.Tides(k2=(1e-5, 2e-5), lag=(0.005, 0.01), radius=(400.0, 75.0))
    z0, params, t_eval, kw = scen.build()
    assert kw["tides"] is scen.tides
    sol = f2.simulate(z0, params, t_eval[:5], **kw)
    assert sol.status == "success"
    assert "tides" not in loads_scenario(SMALL).simulate_kwargs()
    assert "tides       k2 = 1e-05, 2e-05; lag = 0.005, 0.01 rad" in scen.summary()
    assert "tides " not in loads_scenario(SMALL).summary()


@pytest.mark.parametrize("text,match", [
    ("[tides]\nbody1 = { k2 = 1e-5, lag = 0.005, radius = 400.0 }\n",
     r"missing field tides\.body2"),
    (_TIDES.replace("k2 = 2e-5", "k2 = -2e-5"), r"tides\.body2\.k2 must be >= 0"),
    (_TIDES.replace("radius = 75.0", "radius = 0.0"), r"tides\.body2\.radius must be > 0"),
    (_TIDES.replace("lag = 0.005", "lag = 1.0"), r"tides\.body1\.lag must be <= pi/4"),
    (_TIDES.replace("lag = 0.005,", "lag = 0.005, q = 3,"), r"unknown field tides\.body1\.q"),
    (_TIDES + "extra = 1\n", r"unknown field tides\.extra"),
    (_TIDES.replace("body2 = {", "body2 = 3 #"), r"tides\.body2 must be a table"),
])
def test_scenario_tides_errors_name_the_field(text, match):
    text = SMALL + text
    with pytest.raises(F2BPInputError, match=match):
        loads_scenario(text)


def test_scenario_tides_refuse_splitting():
    text = SMALL.replace('rtol = 1e-11\natol = 1e-6',
                         'method = "splitting"\nsteps_per_orbit = 100') + _TIDES
    with pytest.raises(F2BPInputError, match=r"\[tides\].*splitting"):
        loads_scenario(text)


def test_scenario_tides_refuse_reconstruct():
    """Without [output] the tidal run integrates z only; reconstruct = true is refused."""
    assert loads_scenario(SMALL + _TIDES).reconstruct is False
    assert loads_scenario(SMALL).reconstruct is True
    with pytest.raises(F2BPInputError, match=r"\[tides\] cannot be combined with \[output\] "
                                             r"reconstruct = true"):
        loads_scenario(SMALL + "[output]\nreconstruct = true\n" + _TIDES)
