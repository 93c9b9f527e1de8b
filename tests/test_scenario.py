"""Scenario files: parsing, each way of giving masses, inertia, orbits, attitudes and spins, and
the error messages."""

from __future__ import annotations

import math
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from f2bp_sym import contract
from f2bp_sym.contract import integral_indices
from f2bp_sym.runtime.app.scenario import (
    G_SI,
    elements_to_state,
    ellipsoid_inertia,
    load_scenario,
    loads_scenario,
    rotation_from_euler,
    rotation_from_quaternion,
    shipped_scenarios,
    state_to_elements,
)
from f2bp_sym.runtime.bodies.mesh import shipped_shape_path
from f2bp_sym.runtime.bodies.shapes import ellipsoid_integrals
from f2bp_sym.runtime.core.errors import F2BPInputError

# blocks of the generated outputs and of p (f2bp_sym.contract)
DV_DGAMMA = contract.output_block("potential", "dV_dGamma").slice
P_I1 = contract.param_block("I1").slice
P_I2 = contract.param_block("I2").slice

BODIES = """
[body1]
mass = 5.0e11
radius = 400.0
spin = [0.0, 0.0, 7.0e-4]

[body2]
mass = 4.0e9
radius = 75.0
spin = [0.0, 0.0, 0.0]
"""

ORBIT_CIRC = """
[orbit]
type = "circular"
separation = 1200.0
"""

TIME = """
[time]
duration = 2.0
unit = "orbits"
n_outputs = 11
"""


def scen(*parts: str, **kw):
    return loads_scenario(textwrap.dedent("\n".join(parts)), **kw)


def hat(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


# ------------------------------------------------------------------------------ state layout
def test_state_layout_and_momenta():
    s = scen(BODIES, ORBIT_CIRC, TIME)
    z = s.z0
    assert z.shape == (21,)
    R = z[contract.R].reshape(3, 3)
    Pi1, Pi2, Gam, P = z[contract.PI1], z[contract.PI2], z[contract.GAMMA], z[contract.P]
    np.testing.assert_allclose(R, np.eye(3))
    np.testing.assert_allclose(Gam, [1200.0, 0, 0])
    m = 5.0e11 * 4.0e9 / (5.0e11 + 4.0e9)
    assert s.m == pytest.approx(m, rel=1e-15)
    np.testing.assert_allclose(P, m * s.velocity)
    np.testing.assert_allclose(Pi1, s.body1.inertia @ [0, 0, 7e-4] + np.cross(Gam, P))
    np.testing.assert_allclose(Pi2, [0, 0, 0])


# ------------------------------------------------------------------------------ masses, inertia
def test_inertia_principal_matrix_and_ellipsoid():
    base = """
    [body2]
    mass = 2.0
    inertia = [1.0, 1.5, 2.0]
    spin = [0.0, 0.0, 0.0]
    [orbit]
    type = "state"
    position = [10.0, 0.0, 0.0]
    velocity = [0.0, 1.0, 0.0]
    [time]
    duration = 5.0
    [units]
    G = 1.0
    """
    full = [[3.0, 0.1, 0.0], [0.1, 2.5, 0.2], [0.0, 0.2, 2.0]]
    s = scen(f"[body1]\nmass = 3.0\ninertia = {full}\nspin = [0.0, 0.0, 1.0]", base)
    np.testing.assert_allclose(s.body1.inertia, full)
    assert s.body1.inertia_from == "matrix"
    np.testing.assert_allclose(s.body2.inertia, np.diag([1.0, 1.5, 2.0]))
    assert s.body2.inertia_from == "principal"
    assert s.G == 1.0
    # ellipsoid from semi-axes and density
    s = scen("[body1]\ndensity = 2.0\nsemi_axes = [3.0, 2.0, 1.0]\nspin = [0.0, 0.0, 1.0]", base)
    mass = 4.0 / 3.0 * math.pi * 6.0 * 2.0
    assert s.body1.mass == pytest.approx(mass)
    np.testing.assert_allclose(s.body1.inertia, mass / 5 * np.diag([4 + 1, 9 + 1, 9 + 4]))
    assert s.body1.inertia_from == "ellipsoid"
    # ellipsoid from semi-axes and mass; inertia given explicitly wins over the shape
    s = scen("[body1]\nmass = 3.0\nsemi_axes = [3.0, 2.0, 1.0]\ninertia = [1.0, 1.0, 1.5]\n"
             "spin = [0.0, 0.0, 1.0]", base)
    np.testing.assert_allclose(s.body1.inertia, np.diag([1.0, 1.0, 1.5]))
    np.testing.assert_allclose(ellipsoid_inertia(3.0, (3, 2, 1)),
                               0.6 * np.diag([5.0, 10.0, 13.0]))


@pytest.mark.parametrize("inertia, words", [
    ("[[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]", "symmetric"),
    ("[1.0, 1.0, -1.0]", "positive definite"),
    ("[1.0, 1.0, 3.0]", "A + B >= C"),
    ("\"sphere\"", "ellipsoid"),
])
def test_bad_inertia(inertia, words):
    with pytest.raises(F2BPInputError, match="body1.inertia") as ei:
        scen(f"[body1]\nmass = 1.0\ninertia = {inertia}\nspin = [0.0, 0.0, 0.0]",
             BODIES.split("[body2]")[1].join(["[body2]", ""]), ORBIT_CIRC, TIME,
             source="bad.toml")
    assert words in str(ei.value)
    assert "bad.toml" in str(ei.value)


def test_system_mass_split():
    two = """
    [system]
    mass = 1.0e12
    [body1]
    semi_axes = [400.0, 400.0, 300.0]
    spin = [0.0, 0.0, 0.0]
    [body2]
    semi_axes = [80.0, 70.0, 60.0]
    spin = [0.0, 0.0, 0.0]
    """
    s = scen(two, ORBIT_CIRC, TIME)
    v1, v2 = 400 * 400 * 300, 80 * 70 * 60
    assert s.body1.mass + s.body2.mass == pytest.approx(1e12, rel=1e-14)
    assert s.body1.mass / s.body2.mass == pytest.approx(v1 / v2, rel=1e-13)
    assert s.body1.density == pytest.approx(s.body2.density)
    one = two.replace("semi_axes = [80.0, 70.0, 60.0]", "mass = 1.0e10\nradius = 50.0")
    s = scen(one, ORBIT_CIRC, TIME)
    assert s.body1.mass == pytest.approx(1e12 - 1e10)
    with pytest.raises(F2BPInputError, match="system.mass"):
        scen(one.replace("1.0e10", "2.0e12"), ORBIT_CIRC, TIME)


def test_ellipsoid_integrals_used_by_scenarios():
    """Scenarios take a homogeneous ellipsoid's integrals from bodies.shapes: its degree-2
    integrals agree with the scenario's inertia tensor (J = tr(I)/2 Id - I), degrees 3 and 4
    with the closed forms m a^2 / 5, 3 m a^4 / 35, m a^2 b^2 / 35."""
    m, (a, b, c) = 7.0, (3.0, 2.0, 1.5)
    T = ellipsoid_integrals(a, b, c, order=4, mass=m)
    I = ellipsoid_inertia(m, (a, b, c))
    J = np.trace(I) / 2 * np.eye(3) - I
    assert T[(2, 0, 0)] == pytest.approx(J[0, 0]) == pytest.approx(m * a * a / 5)
    assert T[(0, 0, 2)] == pytest.approx(J[2, 2])
    assert T[(1, 1, 0)] == 0.0
    assert T[(4, 0, 0)] == pytest.approx(3 * m * a**4 / 35)
    assert T[(2, 2, 0)] == pytest.approx(m * a * a * b * b / 35)
    assert all(T[e] == 0 for e in integral_indices(3))
    assert T[(0, 0, 0)] == pytest.approx(m)
    # an order-4 scenario of two ellipsoids puts exactly these values into p
    sc = scen("order = 4", BODIES.replace("radius = 400.0", "semi_axes = [420.0, 410.0, 310.0]"),
              ORBIT_CIRC, TIME)
    T1, _ = sc.integrals()
    ref = ellipsoid_integrals(420.0, 410.0, 310.0, order=4, mass=sc.body1.mass)
    assert list(T1) == [e for n in (3, 4) for e in integral_indices(n)]
    assert T1 == {e: ref[e] for e in T1}


# ------------------------------------------------------------------------------ orbits
@pytest.mark.parametrize("extra", ["", "inclination_deg = 30.0\nraan_deg = 50.0\nphase_deg = 70.0"])
def test_circular_orbit_spheres(extra):
    s = scen(BODIES, ORBIT_CIRC + extra, TIME)
    Gam, P = s.z0[contract.GAMMA], s.z0[contract.P]
    assert np.linalg.norm(Gam) == pytest.approx(1200.0)
    assert abs(Gam @ P) <= 1e-12 * np.linalg.norm(Gam) * np.linalg.norm(P)
    v = math.sqrt(G_SI * (5.0e11 + 4.0e9) / 1200.0)
    assert np.linalg.norm(P) / s.m == pytest.approx(v, rel=1e-13)
    assert s.period == pytest.approx(2 * math.pi * 1200.0 / v, rel=1e-13)
    el = state_to_elements(s.mu, Gam, P / s.m)
    assert el["e"] < 1e-12
    assert el["a"] == pytest.approx(1200.0, rel=1e-12)
    if extra:
        assert el["i_deg"] == pytest.approx(30.0)
        assert el["raan_deg"] == pytest.approx(50.0)


def test_circular_orbit_order2_speed():
    """Triaxial bodies: the speed balances the radial force of the second-order potential."""
    body = """
    [body1]
    mass = 5.0e11
    semi_axes = [450.0, 400.0, 300.0]
    spin = [0.0, 0.0, 7.0e-4]
    [body2]
    mass = 4.0e9
    semi_axes = [90.0, 70.0, 55.0]
    spin = "synchronous"
    [attitude]
    locked = true
    """
    s = scen(body, ORBIT_CIRC + 'phase_deg = 20.0\nspeed = "order2"', TIME)
    Gam, P, R = s.z0[contract.GAMMA], s.z0[contract.P], s.z0[contract.R].reshape(3, 3)
    r = np.linalg.norm(Gam)
    u = Gam / r
    m1, m2 = 5.0e11, 4.0e9
    a1, b1, c1 = 450.0, 400.0, 300.0
    I1 = m1 / 5 * np.diag([b1**2 + c1**2, a1**2 + c1**2, a1**2 + b1**2])
    a2, b2, c2 = 90.0, 70.0, 55.0
    I2 = R @ (m2 / 5 * np.diag([b2**2 + c2**2, a2**2 + c2**2, a2**2 + b2**2])) @ R.T
    # MacCullagh: F = G m1 m2 / r^2 + 3 G / (2 r^4) (m2 (trI1 - 3 u.I1.u) + m1 (trI2 - 3 u.I2.u))
    F = G_SI * m1 * m2 / r**2 + 1.5 * G_SI / r**4 * (
        m2 * (np.trace(I1) - 3 * u @ I1 @ u) + m1 * (np.trace(I2) - 3 * u @ I2 @ u))
    v = np.linalg.norm(P) / s.m
    assert s.m * v * v / r == pytest.approx(F, rel=1e-12)
    assert abs(Gam @ P) <= 1e-12 * r * np.linalg.norm(P)
    # faster than the point-mass speed (oblate bodies attract more in their equators)
    assert v > math.sqrt(G_SI * (m1 + m2) / r)
    s2 = scen(body, ORBIT_CIRC + 'phase_deg = 20.0\nspeed = "point_mass"', TIME)
    assert np.linalg.norm(s2.velocity) == pytest.approx(math.sqrt(G_SI * (m1 + m2) / r))
    # default "order2_mean": body 1 (not synchronous) averaged over its spin about the normal z
    s3 = scen(body, ORBIT_CIRC + "phase_deg = 20.0", TIME)
    A, B, C = np.diag(I1)
    F3 = G_SI * m1 * m2 / r**2 + 1.5 * G_SI / r**4 * (
        m2 * (C - (A + B) / 2) + m1 * (np.trace(I2) - 3 * u @ I2 @ u))
    v3 = np.linalg.norm(s3.velocity)
    assert s3.m * v3 * v3 / r == pytest.approx(F3, rel=1e-12)
    assert s3.orbit["speed"] == "order2_mean"


def test_circular_speed_matches_generated_potential():
    """The order-2 circular speed against the generated potential's gradient (when built)."""
    from f2bp_sym import potential  # the package's own API: an ImportError is a failure
    s = scen(BODIES.replace("radius = 400.0", "semi_axes = [450.0, 400.0, 300.0]")
             .replace("radius = 75.0", "semi_axes = [90.0, 70.0, 55.0]"),
             ORBIT_CIRC + 'speed = "order2"\nphase_deg = 30.0', TIME)
    out = np.asarray(potential(s.z0, s.params(), backend="numpy"))
    dVdG = out[DV_DGAMMA]
    Gam = s.z0[contract.GAMMA]
    r = np.linalg.norm(Gam)
    v = np.linalg.norm(s.velocity)
    # the attraction -dV/dGamma points to body 1 (-u); its size is the centripetal force
    assert dVdG @ (Gam / r) == pytest.approx(s.m * v * v / r, rel=1e-10)


@pytest.mark.parametrize("el", [
    dict(a=1200.0, e=0.3, i_deg=25.0, raan_deg=40.0, argp_deg=60.0, true_anomaly_deg=100.0),
    dict(a=3000.0, e=0.05, i_deg=150.0, raan_deg=300.0, argp_deg=10.0, true_anomaly_deg=250.0),
    dict(a=2000.0, e=0.7, i_deg=90.0, raan_deg=0.0, argp_deg=270.0, true_anomaly_deg=5.0),
])
def test_keplerian_round_trip(el):
    orbit = "[orbit]\ntype = \"keplerian\"\n" + "\n".join(f"{k} = {v}" for k, v in el.items())
    s = scen(BODIES, orbit, TIME)
    Gam, v = s.z0[contract.GAMMA], s.z0[contract.P] / s.m
    mu = G_SI * (5.0e11 + 4.0e9)
    # independent checks: vis-viva and |h| = sqrt(mu p)
    r = np.linalg.norm(Gam)
    assert 0.5 * v @ v - mu / r == pytest.approx(-mu / (2 * el["a"]), rel=1e-12)
    p = el["a"] * (1 - el["e"] ** 2)
    assert np.linalg.norm(np.cross(Gam, v)) == pytest.approx(math.sqrt(mu * p), rel=1e-12)
    assert r == pytest.approx(p / (1 + el["e"] * math.cos(math.radians(el["true_anomaly_deg"]))))
    back = state_to_elements(mu, Gam, v)
    for k, val in el.items():
        if k.endswith("_deg"):
            assert (back[k] - val + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=1e-8), k
        else:
            assert back[k] == pytest.approx(val, rel=1e-9, abs=1e-12), k
    assert s.period == pytest.approx(2 * math.pi * math.sqrt(el["a"] ** 3 / mu))


def test_keplerian_orientation_by_hand():
    # i = 90, raan = 90, argp = 0, at periapsis: position along +y, velocity along +z
    r, v = elements_to_state(1.0, 2.0, 0.1, 90.0, 90.0, 0.0, 0.0)
    np.testing.assert_allclose(r, [0.0, 1.8, 0.0], atol=1e-15)
    np.testing.assert_allclose(v, [0.0, 0.0, math.sqrt(1.1 / 1.8)], atol=1e-15)


def test_state_orbit_velocity_frames():
    body = BODIES.replace("spin = [0.0, 0.0, 7.0e-4]", "spin = [1.0e-5, 2.0e-5, 7.0e-4]")
    orbit = """
    [orbit]
    type = "state"
    position = [1000.0, 200.0, -50.0]
    velocity = [0.01, 0.15, 0.02]
    """
    s_in = scen(body, orbit, TIME)
    np.testing.assert_allclose(s_in.z0[contract.P], s_in.m * np.array([0.01, 0.15, 0.02]))
    s_rot = scen(body, orbit + 'velocity_frame = "body1"', "[time]\nduration = 100.0")
    assert s_rot.period is None  # unbound: the frame velocity adds Omega1 x Gamma ~ 0.7 m/s
    w1 = np.array([1.0e-5, 2.0e-5, 7.0e-4])
    Gam = np.array([1000.0, 200.0, -50.0])
    expect = s_rot.m * (np.array([0.01, 0.15, 0.02]) + np.cross(w1, Gam))
    np.testing.assert_allclose(s_rot.z0[contract.P], expect, rtol=1e-14)
    Pi1 = s_rot.body1.inertia @ w1 + np.cross(Gam, expect)
    np.testing.assert_allclose(s_rot.z0[contract.PI1], Pi1, rtol=1e-13)


# ------------------------------------------------------------------------------ attitudes
def test_rotation_conventions():
    c = math.sqrt(0.5)
    Rz90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(rotation_from_quaternion([c, 0, 0, c]), Rz90, atol=1e-15)
    np.testing.assert_allclose(rotation_from_euler([90, 0, 0], "313"), Rz90, atol=1e-15)
    np.testing.assert_allclose(rotation_from_euler([0, 0, 90], "123"), Rz90, atol=1e-15)
    Rx90 = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    np.testing.assert_allclose(rotation_from_euler([0, 90, 0], "313"), Rx90, atol=1e-15)
    np.testing.assert_allclose(rotation_from_euler([90, 0, 0], "123"), Rx90, atol=1e-15)
    # intrinsic composition: 3-1-3 = Rz(a) Rx(b) Rz(c)
    a, b, g = 30.0, 40.0, 50.0
    expect = (rotation_from_euler([a, 0, 0], "313") @ rotation_from_euler([0, b, 0], "313")
              @ rotation_from_euler([0, 0, g], "313"))
    np.testing.assert_allclose(rotation_from_euler([a, b, g], "313"), expect, atol=1e-15)


@pytest.mark.parametrize("att", [
    "quaternion = [0.9, 0.1, -0.3, 0.2]",
    "euler313_deg = [30.0, 40.0, 50.0]",
    "euler123_deg = [10.0, -20.0, 170.0]",
    "matrix = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]",
])
def test_attitude_options_give_rotations(att):
    s = scen(BODIES, "[attitude]\n" + att, ORBIT_CIRC, TIME)
    R = s.z0[contract.R].reshape(3, 3)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0)
    if att.startswith("quaternion"):
        np.testing.assert_allclose(R, rotation_from_quaternion([0.9, 0.1, -0.3, 0.2]))
    if att.startswith("matrix"):
        np.testing.assert_allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_locked_attitude_and_synchronous_spin():
    body = BODIES.replace("spin = [0.0, 0.0, 0.0]", 'spin = "synchronous"')
    orbit = ORBIT_CIRC + "inclination_deg = 20.0\nphase_deg = 35.0"
    s = scen(body, "[attitude]\nlocked = true", orbit, TIME)
    R = s.z0[contract.R].reshape(3, 3)
    Gam, P = s.z0[contract.GAMMA], s.z0[contract.P]
    h = np.cross(Gam, P)
    np.testing.assert_allclose(R[:, 0], -Gam / np.linalg.norm(Gam), atol=1e-15)
    np.testing.assert_allclose(R[:, 2], h / np.linalg.norm(h), atol=1e-15)
    # synchronous: body 2's angular velocity (in body-1 axes) = orbital rate about the normal
    n = np.linalg.norm(s.velocity) / 1200.0
    np.testing.assert_allclose(R @ s.body2.omega, n * h / np.linalg.norm(h), rtol=1e-12,
                               atol=1e-15 * n)
    np.testing.assert_allclose(s.z0[contract.PI2], s.body2.inertia @ s.body2.omega)
    # offset: rotated about the normal by offset_deg
    s2 = scen(body, "[attitude]\nlocked = true\noffset_deg = 10.0", orbit, TIME)
    R2 = s2.z0[contract.R].reshape(3, 3)
    assert math.degrees(math.acos(R2[:, 0] @ R[:, 0])) == pytest.approx(10.0)
    np.testing.assert_allclose(R2[:, 2], R[:, 2], atol=1e-15)


def test_spin_period_and_axis():
    body = BODIES.replace("spin = [0.0, 0.0, 7.0e-4]", "period_hours = 2.26\nspin_axis = [0, 1, 1]")
    s = scen(body, ORBIT_CIRC, TIME)
    w = 2 * math.pi / (2.26 * 3600)
    np.testing.assert_allclose(s.body1.omega, w * np.array([0, 1, 1]) / math.sqrt(2))
    # the same in hours as the time unit: rad per hour
    s_h = scen(body, ORBIT_CIRC, TIME, '[units]\ntime = "h"')
    np.testing.assert_allclose(s_h.body1.omega, s.body1.omega * 3600, rtol=1e-14)


def test_units_km_equivalent_to_m():
    s_m = scen(BODIES, ORBIT_CIRC, TIME)
    km = (BODIES.replace("radius = 400.0", "radius = 0.4")
          .replace("radius = 75.0", "radius = 0.075") + '[units]\nlength = "km"\n')
    s_km = scen(km, ORBIT_CIRC.replace("1200.0", "1.2"), TIME)
    assert s_km.G == pytest.approx(G_SI * 1e-9)
    np.testing.assert_allclose(s_km.z0[contract.GAMMA] * 1e3, s_m.z0[contract.GAMMA], rtol=1e-14)
    np.testing.assert_allclose(s_km.velocity * 1e3, s_m.velocity, rtol=1e-13)
    assert s_km.period == pytest.approx(s_m.period, rel=1e-13)
    np.testing.assert_allclose(s_km.body1.inertia * 1e6, s_m.body1.inertia, rtol=1e-13)


# ------------------------------------------------------------------------------ time grid
def test_time_grids():
    s = scen(BODIES, ORBIT_CIRC, TIME)
    assert len(s.t_eval) == 11
    assert s.t_eval[-1] == pytest.approx(2 * s.period)
    s = scen(BODIES, ORBIT_CIRC,
             "[time]\nduration = 3.0\nunit = \"orbits\"\noutputs_per_orbit = 50")
    assert len(s.t_eval) == 151
    s = scen(BODIES, ORBIT_CIRC, "[time]\nduration = 2.5\nunit = \"hours\"\noutput_step = 1.0")
    np.testing.assert_allclose(s.t_eval, [0.0, 3600.0, 7200.0, 9000.0])
    s = scen(BODIES, ORBIT_CIRC, "[time]\nduration = 1.0\nunit = \"days\"")
    assert len(s.t_eval) == 1001 and s.t_eval[-1] == 86400.0
    s = scen(BODIES, ORBIT_CIRC, "[time]\nduration = 600.0\nn_outputs = 3")
    np.testing.assert_allclose(s.t_eval, [0.0, 300.0, 600.0])


# ------------------------------------------------------------------------------ errors
def write(tmp_path, text, name="case.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_unknown_field_names_field_and_file(tmp_path):
    p = write(tmp_path, BODIES.replace("mass = 4.0e9", "mas = 4.0e9") + ORBIT_CIRC + TIME)
    with pytest.raises(F2BPInputError) as ei:
        load_scenario(p)
    msg = str(ei.value)
    assert "body2.mas" in msg and str(p) in msg
    p = write(tmp_path, BODIES + ORBIT_CIRC + TIME + "\n[integrator]\nrtoll = 1e-9\n")
    with pytest.raises(F2BPInputError, match=r"integrator\.rtoll") as ei:
        load_scenario(p)
    assert str(p) in str(ei.value)
    p = write(tmp_path, "colour = 1\n" + BODIES + ORBIT_CIRC + TIME)
    with pytest.raises(F2BPInputError, match="unknown field colour"):
        load_scenario(p)
    p = write(tmp_path, BODIES + ORBIT_CIRC + "phase = 3.0\n" + TIME)
    with pytest.raises(F2BPInputError, match=r"orbit\.phase\b"):
        load_scenario(p)


@pytest.mark.parametrize("text, field", [
    (BODIES.replace("mass = 4.0e9\n", "") + ORBIT_CIRC + TIME, "body2.mass"),
    (BODIES.replace("spin = [0.0, 0.0, 0.0]\n", "") + ORBIT_CIRC + TIME, "body2.spin"),
    (BODIES + "[orbit]\nseparation = 1.0\n" + TIME, "orbit.type"),
    (BODIES + ORBIT_CIRC.replace("separation = 1200.0", "") + TIME, "orbit.separation"),
    (BODIES + ORBIT_CIRC + "[time]\nunit = \"s\"\n", "time.duration"),
    (BODIES.split("[body2]")[0] + ORBIT_CIRC + TIME, "[body2]"),
    (BODIES + TIME, "[orbit]"),
    (BODIES + "[orbit]\ntype = \"keplerian\"\na = 1000.0\n" + TIME, "orbit.e"),
])
def test_missing_field_names_field_and_file(tmp_path, text, field):
    p = write(tmp_path, text)
    with pytest.raises(F2BPInputError) as ei:
        load_scenario(p)
    msg = str(ei.value)
    assert "missing" in msg and field in msg and str(p) in msg


@pytest.mark.parametrize("change, field, value", [
    (("duration = 2.0", "duration = -2.0"), "time.duration", "-2.0"),
    (("mass = 5.0e11", "mass = 0.0"), "body1.mass", "0.0"),
    (("mass = 4.0e9", "mass = -4.0e9"), "body2.mass", "-4000000000.0"),
    (("separation = 1200.0", "separation = -5.0"), "orbit.separation", "-5.0"),
    (("n_outputs = 11", "n_outputs = 1"), "time.n_outputs", "1"),
    (("radius = 75.0", "radius = -75.0"), "body2.radius", "-75.0"),
])
def test_bad_values_named_with_value(tmp_path, change, field, value):
    p = write(tmp_path, (BODIES + ORBIT_CIRC + TIME).replace(*change))
    with pytest.raises(F2BPInputError) as ei:
        load_scenario(p)
    msg = str(ei.value)
    assert field in msg and value in msg and str(p) in msg


@pytest.mark.parametrize("integ, field", [
    ("rtol = -1e-9", "integrator.rtol"),
    ("atol = 0.0", "integrator.atol"),
    ("method = \"rk45\"", "integrator.method"),
    ("method = \"rk4\"", "integrator.h"),
    ("h = -3.0", "integrator.h"),
    ("min_separation = 2000.0", "min_separation"),
])
def test_bad_integrator(integ, field):
    with pytest.raises(F2BPInputError, match=field.replace(".", r"\.")):
        scen(BODIES, ORBIT_CIRC, TIME, "[integrator]\n" + integ)


def test_atol_forms():
    s = scen(BODIES, ORBIT_CIRC, TIME, "[integrator]\nrtol = 1e-10\natol = \"scaled\"")
    a = s.simulate_kwargs()["atol"]
    z = s.z0
    assert a.shape == (21,)
    np.testing.assert_allclose(a[contract.R], 1e-10)
    np.testing.assert_allclose(a[contract.PI1], 1e-10 * np.linalg.norm(z[contract.PI1]))
    np.testing.assert_allclose(a[contract.GAMMA], 1e-10 * 1200.0)
    np.testing.assert_allclose(a[contract.P], 1e-10 * np.linalg.norm(z[contract.P]))
    # Pi2 = 0 here (body 2 not spinning): its scale is tr(I2)/3 times the orbital rate
    n = np.linalg.norm(s.velocity) / 1200.0
    np.testing.assert_allclose(a[contract.PI2], 1e-10 * np.trace(s.body2.inertia) / 3 * n)
    vals = [float(k + 1) for k in range(contract.NSTATE)]
    s = scen(BODIES, ORBIT_CIRC, TIME, f"[integrator]\natol = {vals}")
    np.testing.assert_allclose(s.simulate_kwargs()["atol"], vals)
    with pytest.raises(F2BPInputError, match=r"integrator\.atol"):
        scen(BODIES, ORBIT_CIRC, TIME, "[integrator]\natol = \"relative\"")
    with pytest.raises(F2BPInputError, match=r"integrator\.atol must be a list of 21"):
        scen(BODIES, ORBIT_CIRC, TIME, "[integrator]\natol = [1.0, 2.0]")


def test_other_errors():
    with pytest.raises(F2BPInputError, match="invalid TOML"):
        scen("[body1\nmass = 1")
    with pytest.raises(F2BPInputError, match="order"):
        scen("order = 1", BODIES, ORBIT_CIRC, TIME)
    with pytest.raises(F2BPInputError, match=r"orbit\.e must be < 1"):
        scen(BODIES, "[orbit]\ntype = \"keplerian\"\na = 1000.0\ne = 1.2", TIME)
    with pytest.raises(F2BPInputError, match="only one of attitude"):
        scen(BODIES, "[attitude]\nquaternion = [1, 0, 0, 0]\neuler313_deg = [0, 0, 0]",
             ORBIT_CIRC, TIME)
    with pytest.raises(F2BPInputError, match=r"attitude\.matrix must be a rotation"):
        scen(BODIES, "[attitude]\nmatrix = [[1, 0, 0], [0, 1, 0], [0, 0, 2]]", ORBIT_CIRC, TIME)
    with pytest.raises(F2BPInputError, match=r"body1\.mass must be a number"):
        scen(BODIES.replace("5.0e11", "\"heavy\""), ORBIT_CIRC, TIME)
    with pytest.raises(F2BPInputError, match="not a shipped scenario"):
        load_scenario("no_such_scenario_xyz")


def test_overrides():
    s = scen(BODIES, ORBIT_CIRC, TIME,
             overrides={"order": 2, "integrator.method": "rk4", "integrator.h": 5.0,
                        "time.n_outputs": None, "time.outputs_per_orbit": 4})
    assert s.method == "rk4" and s.h == 5.0 and len(s.t_eval) == 9
    assert s.simulate_kwargs()["h"] == 5.0 and "rtol" not in s.simulate_kwargs()
    with pytest.raises(F2BPInputError, match=r"integrator\.rtol"):
        scen(BODIES, ORBIT_CIRC, TIME, overrides={"integrator.rtol": -1.0})


# ------------------------------------------------------------------------------ shipped
def test_shipped_didymos():
    assert "didymos" in shipped_scenarios()
    s = load_scenario("didymos")
    assert s.name == "didymos"
    assert np.linalg.norm(s.Gamma) == pytest.approx(1189.0)
    assert s.body1.mass + s.body2.mass == pytest.approx(5.4e11)
    assert 2.0e3 < s.body1.density < 3.0e3
    d1 = 2 * np.prod(s.body1.semi_axes) ** (1 / 3)
    d2 = 2 * np.prod(s.body2.semi_axes) ** (1 / 3)
    assert d1 == pytest.approx(761.0, rel=1e-3) and d2 == pytest.approx(151.0, rel=1e-3)
    assert 2 * math.pi / np.linalg.norm(s.body1.omega) / 3600 == pytest.approx(2.26)
    # Dimorphos synchronous and locked; orbital period near the observed 11.92 h
    assert 11.5 < s.period / 3600 < 12.1
    n = 2 * math.pi / s.period
    assert np.linalg.norm(s.body2.omega) == pytest.approx(n, rel=1e-12)
    assert s.t_eval[-1] == pytest.approx(10 * s.period) and len(s.t_eval) == 2001
    assert (s.method, s.rtol, s.atol) == ("dop853", 1e-12, 1e-12)
    for name in shipped_scenarios():
        load_scenario(name)


def test_build_with_params():
    from f2bp_sym import Params  # noqa: F401  (an ImportError is a failure, not a skip)
    s = load_scenario("didymos")
    z0, p, t_eval, kw = s.build()
    assert z0.shape == (21,)
    vec = np.asarray(p.vector)
    assert vec[0] == pytest.approx(s.G) and vec[1] == pytest.approx(s.body1.mass)
    np.testing.assert_allclose(vec[P_I1].reshape(3, 3), s.body1.inertia)
    np.testing.assert_allclose(vec[P_I2].reshape(3, 3), s.body2.inertia)
    assert kw["method"] == "dop853" and kw["rtol"] == 1e-12
    # the bounding radii (largest semi-axes) travel with the parameters, for the expansion
    # warning of the Integrator (not in the parameter vector)
    assert p.radii == (max(s.body1.semi_axes), max(s.body2.semi_axes))


# ------------------------------------------------------------------------------ polyhedral bodies
TOP_SHAPE = shipped_shape_path("top_shape.obj")


def _shape_scenario(tmp_path, body1: str, order: int = 4, extra: str = "") -> Path:
    """A scenario file in tmp_path whose body 1 is given by ``body1`` (the shipped top shape
    is copied next to it as top.obj, so relative paths resolve against the file)."""
    shutil.copy(TOP_SHAPE, tmp_path / "top.obj")
    text = textwrap.dedent(f"""
        order = {order}
        [body1]
        {body1}
        period_hours = 2.26
        [body2]
        semi_axes = [87.4, 85.9, 57.3]
        density = 2400.0
        spin = "synchronous"
        [attitude]
        locked = true
        {ORBIT_CIRC}
        {TIME}
        {extra}
    """)
    path = tmp_path / "poly.toml"
    path.write_text(text)
    return path


def test_shape_gives_polyhedron_mass_inertia_and_integrals(tmp_path):
    import f2bp_sym as fb

    sc = load_scenario(_shape_scenario(tmp_path, 'shape = "top.obj"\ndensity = 2100.0'))
    T = fb.inertia_integrals(obj=TOP_SHAPE, density=2100.0, order=4)
    assert sc.body1.inertia_from == "polyhedron"
    assert sc.body1.mass == pytest.approx(T.mass, rel=1e-12)
    np.testing.assert_allclose(sc.body1.inertia, T.I, rtol=1e-12)
    p = sc.params()
    ref = fb.Params.from_integrals(G=sc.G, T1=T, T2=fb.inertia_integrals(
        ellipsoid=(87.4, 85.9, 57.3), mass=sc.body2.mass, order=4), order=4)
    np.testing.assert_allclose(p.vector, ref.vector, rtol=1e-12, atol=1e-30)
    # the bounding sphere of the mesh sets the collision distance
    v = np.array([[float(x) for x in line.split()[1:4]] for line in TOP_SHAPE.read_text()
                  .splitlines() if line.startswith("v ")])
    r = np.max(np.linalg.norm(v - T.com, axis=1))
    assert sc.min_separation == pytest.approx(r + 87.4)
    sol = fb.simulate(*sc.build()[:3], **sc.build()[3])
    assert sol.status == "success" and sol.diagnostics["energy_rel_drift"] < 1e-10


def test_polyhedron_integrals_computed_once(tmp_path, monkeypatch):
    """Reading an order-4 scenario with a polyhedral body and building its run (Params with
    the integrals, collision distance, summary) integrates over the mesh once."""
    from f2bp_sym.runtime.bodies import shapes

    calls = []
    real = shapes.polyhedron_integrals

    def counting(*args, **kwargs):
        calls.append(kwargs.get("order"))
        return real(*args, **kwargs)

    monkeypatch.setattr(shapes, "polyhedron_integrals", counting)
    sc = load_scenario(_shape_scenario(tmp_path, 'shape = "top.obj"\ndensity = 2100.0'))
    z0, p, t, kw = sc.build()
    sc.summary()
    sc.params()
    assert calls == [4]
    assert kw["min_separation"] == sc.min_separation > 0


def test_relative_shape_paths_resolve_against_the_scenario_folder(tmp_path, monkeypatch):
    path = _shape_scenario(tmp_path, 'shape = "top.obj"\ndensity = 2100.0')
    assert load_scenario(path).folder == tmp_path
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # text: relative to the working directory unless told
    with pytest.raises(F2BPInputError, match="no such file"):
        loads_scenario(path.read_text(), source="poly")
    sc = loads_scenario(path.read_text(), source="poly", folder=tmp_path)
    assert sc.folder == tmp_path and sc.body1.shape is not None
    assert load_scenario("didymos").folder.name == "scenarios"


def test_shape_with_system_mass_splits_by_volume(tmp_path):
    path = _shape_scenario(tmp_path, 'shape = "top.obj"', extra="[system]\nmass = 5.4e11")
    text = path.read_text().replace("density = 2400.0\n", "")
    path.write_text(text)
    sc = load_scenario(path)
    assert sc.body1.mass + sc.body2.mass == pytest.approx(5.4e11)
    assert sc.body1.mass / sc.body1.volume == pytest.approx(sc.body2.mass / sc.body2.volume)


@pytest.mark.parametrize("body1, words", [
    ('shape = "top.obj"\nradius = 300.0\nmass = 5e11', ["body1.radius", "body1.shape"]),
    ('shape = "missing.obj"\nmass = 5e11', ["body1.shape", "missing.obj", "no such file"]),
    ('shape = 3\nmass = 5e11', ["body1.shape", "path"]),
    ('shape = "open.obj"\nmass = 5e11', ["body1.shape", "open.obj"]),
    ('shape = "flipped.obj"\nmass = 5e11', ["body1.shape", "flipped.obj", "facet"]),
])
def test_bad_shapes_name_the_field(tmp_path, body1, words):
    tet = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
    (tmp_path / "open.obj").write_text(tet + "f 1 3 2\nf 1 2 4\n")
    (tmp_path / "flipped.obj").write_text(tet + "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 4 3\n")
    with pytest.raises(F2BPInputError) as exc:
        load_scenario(_shape_scenario(tmp_path, body1))
    for w in words:
        assert w in str(exc.value), str(exc.value)


def test_didymos_shape_folder(tmp_path, didymos_dir):
    sc = load_scenario(_shape_scenario(tmp_path, f'shape = "{didymos_dir}"\ndensity = 2170.0',
                                       order=2))
    assert sc.body1.shape is not None and len(sc.body1.shape.facets) == 1996
    assert sc.body1.volume == pytest.approx(2.485e8, rel=2e-3)


def test_scenario_default_atol_is_a_number():
    sc = scen(BODIES, ORBIT_CIRC, TIME)
    assert sc.simulate_kwargs()["atol"] == 1e-12
