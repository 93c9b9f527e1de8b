"""Shapes, inertia integrals and the exact mutual potential (runtime layer)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from f2bp_sym.runtime.bodies import mesh as M
from f2bp_sym.runtime.bodies import quadrature as Q
from f2bp_sym.runtime.bodies import shapes as S
from f2bp_sym.runtime.bodies.exact_potential import (
    ExactPotential,
    body_cloud,
    converged_potential,
    maccullagh_potential,
    mutual_potential,
    vee,
)
from f2bp_sym.runtime.bodies.shapes import CentreOfMassShiftWarning, inertia_integrals
from f2bp_sym.runtime.core.errors import F2BPInputError

# Naidu et al. 2020, Icarus 348, 113777 (radar model of Didymos): volume-equivalent diameter
# 780 +- 30 m, extents 832 x 838 x 786 m; bulk density 2170 +- 350 kg/m^3.
DIDYMOS_DEQ, DIDYMOS_DEQ_SIG = 780.0, 30.0
DIDYMOS_DENSITY = 2170.0


def all_monomials(order):
    return [m for n in range(order + 1) for m in S.monomials(n)]


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def box_mesh(lx, ly, lz, origin=(0.0, 0.0, 0.0)):
    """Box [-l/2, l/2]^3 (+ origin) as 12 outward triangles."""
    v = np.array(
        [[x, y, z] for x in (-lx / 2, lx / 2) for y in (-ly / 2, ly / 2) for z in (-lz / 2, lz / 2)]
    ) + np.asarray(origin)

    def i(x, y, z):
        return 4 * x + 2 * y + z

    quads = [
        [i(0, 0, 0), i(0, 1, 0), i(1, 1, 0), i(1, 0, 0)],
        [i(0, 0, 1), i(1, 0, 1), i(1, 1, 1), i(0, 1, 1)],
        [i(0, 0, 0), i(1, 0, 0), i(1, 0, 1), i(0, 0, 1)],
        [i(0, 1, 0), i(0, 1, 1), i(1, 1, 1), i(1, 1, 0)],
        [i(0, 0, 0), i(0, 0, 1), i(0, 1, 1), i(0, 1, 0)],
        [i(1, 0, 0), i(1, 1, 0), i(1, 1, 1), i(1, 0, 1)],
    ]
    f = [t for q in quads for t in ([q[0], q[1], q[2]], [q[0], q[2], q[3]])]
    return v, np.array(f)


def box_moment(i, j, k, lx, ly, lz, rho=1.0):
    def one(e, length):
        return 0.0 if e % 2 else length ** (e + 1) / ((e + 1) * 2**e)

    return rho * one(i, lx) * one(j, ly) * one(k, lz)


# ---------------------------------------------------------------------------------------------
# ordering and container
# ---------------------------------------------------------------------------------------------


def test_monomial_order_matches_contract():
    assert S.monomials(3) == (
        (3, 0, 0), (2, 1, 0), (2, 0, 1), (1, 2, 0), (1, 1, 1),
        (1, 0, 2), (0, 3, 0), (0, 2, 1), (0, 1, 2), (0, 0, 3),
    )  # fmt: skip
    for n in range(9):
        assert len(S.monomials(n)) == (n + 1) * (n + 2) // 2 == len(set(S.monomials(n)))
    T = inertia_integrals(ellipsoid=(3.0, 2.0, 1.0), mass=2.0, order=6)
    vec = T.vector()
    assert vec.shape == (sum((n + 1) * (n + 2) // 2 for n in range(3, 7)),)
    assert np.array_equal(vec[:10], T.degree(3))
    assert vec[10] == T[(4, 0, 0)] and vec[11] == T[(3, 1, 0)]
    assert T.vector(3).shape == (10,) and T.vector([4]).shape == (15,)
    assert T.vector(2).size == 0
    with pytest.raises(F2BPInputError):
        T.vector(7)


def test_point_cloud_direct_sums_and_com_shift():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(7, 3))
    m = rng.uniform(0.5, 2.0, size=7)
    with pytest.warns(CentreOfMassShiftWarning, match="centre of mass is at"):
        T = inertia_integrals(points=x, masses=m, order=4)
    com = m @ x / m.sum()
    assert np.allclose(T.com, com)
    xc = x - com
    for i, j, k in all_monomials(4):
        want = np.sum(m * xc[:, 0] ** i * xc[:, 1] ** j * xc[:, 2] ** k)
        assert T[(i, j, k)] == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert np.allclose(T.J, (m[:, None] * xc).T @ xc)
    assert np.allclose(T.I, np.trace(T.J) * np.eye(3) - T.J)
    # a centred cloud: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inertia_integrals(points=xc, masses=m, order=2)
    for bad in ([1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0], [1.0] * 6):
        with pytest.raises(F2BPInputError, match="mass"):
            inertia_integrals(points=x, masses=bad, order=2)


def test_exactly_one_source():
    with pytest.raises(F2BPInputError, match="exactly one source"):
        inertia_integrals(order=2)
    with pytest.raises(F2BPInputError, match="exactly one source"):
        inertia_integrals(ellipsoid=(1, 1, 1), points=np.zeros((1, 3)), mass=1.0, order=2)
    with pytest.raises(F2BPInputError, match="exactly one of mass and density"):
        inertia_integrals(ellipsoid=(1, 1, 1), mass=1.0, density=1.0, order=2)
    with pytest.raises(F2BPInputError, match="order"):
        inertia_integrals(ellipsoid=(1, 1, 1), mass=1.0, order=1)


# ---------------------------------------------------------------------------------------------
# ellipsoid
# ---------------------------------------------------------------------------------------------


def test_ellipsoid_closed_form_known_values():
    a, b, c, m = 3.0, 2.0, 1.5, 7.0
    T = inertia_integrals(ellipsoid=(a, b, c), mass=m, order=6)
    J = m / 5 * np.diag([a * a, b * b, c * c])
    assert np.allclose(T.J, J, rtol=1e-15, atol=1e-15 * np.abs(J).max())  # atol at the scale
    assert T[(4, 0, 0)] == pytest.approx(3 * m * a**4 / 35)  # x^4: 3*3/(7!!) = 3/35
    assert T[(2, 2, 0)] == pytest.approx(m * a**2 * b**2 / 35)
    assert all(T[mn] == 0.0 for mn in all_monomials(6) if any(e % 2 for e in mn))
    rho = 2.5
    Td = inertia_integrals(ellipsoid=(a, b, c), density=rho, order=2)
    assert Td.mass == pytest.approx(rho * 4 / 3 * math.pi * a * b * c)


def test_ellipsoid_closed_form_vs_monte_carlo():
    a, b, c = 3.0, 2.0, 1.0
    T = inertia_integrals(ellipsoid=(a, b, c), mass=1.0, order=4)
    rng = np.random.default_rng(12345)
    u = rng.uniform(-1.0, 1.0, size=(600_000, 3))
    u = u[np.einsum("ij,ij->i", u, u) <= 1.0]
    x = u * np.array([a, b, c])
    assert u.shape[0] / 600_000 == pytest.approx(math.pi / 6, abs=3e-3)
    for i, j, k in all_monomials(4):
        f = x[:, 0] ** i * x[:, 1] ** j * x[:, 2] ** k
        est, sig = f.mean(), f.std() / math.sqrt(f.size)
        assert abs(est - T[(i, j, k)]) < 5 * sig + 1e-12, (i, j, k, est, T[(i, j, k)], sig)


def test_faceted_ellipsoid_converges_to_closed_form():
    a, b, c = 3.0, 2.0, 1.0
    exact = inertia_integrals(ellipsoid=(a, b, c), density=1.0, order=4)
    keys = [mn for mn in all_monomials(4) if exact[mn] != 0.0]
    errs, vals = [], []
    for n_lat, n_lon in ((8, 16), (16, 32), (32, 64)):
        v, f = M.faceted_ellipsoid(a, b, c, n_lat, n_lon)
        T = inertia_integrals(vertices=v, facets=f, density=1.0, order=4)
        errs.append(max(abs(T[k] / exact[k] - 1) for k in keys))
        vals.append(np.array([T[k] for k in keys]))
        odd = max(abs(T[k]) for k in all_monomials(4) if exact[k] == 0.0)
        assert odd < 1e-12 * exact[(0, 0, 0)] * a**4
    # inscribed polyhedron: O(h^2), so halving h divides the error by ~4
    assert errs[1] < errs[0] / 3.5 and errs[2] < errs[1] / 3.5, errs
    assert errs[2] < 0.011, errs
    # Richardson extrapolation of the O(h^2) error lands on the closed form
    extrap = (4 * vals[2] - vals[1]) / 3
    want = np.array([exact[k] for k in keys])
    assert np.max(np.abs(extrap / want - 1)) < 1e-3


@pytest.mark.parametrize("n", [2, 4, 6])
def test_ellipsoid_quadrature_exact_to_degree_2n_minus_3(n):
    a, b, c = 3.0, 2.0, 1.0
    pts, w = Q.ellipsoid_quadrature(a, b, c, n=n, mass=1.5)
    assert pts.shape == (2 * n**3, 3) and np.all(w > 0)
    assert np.all((pts / [a, b, c]) ** 2 @ np.ones(3) < 1.0)
    deg = 2 * n - 3
    order = max(deg, 2) + 1
    exact = inertia_integrals(ellipsoid=(a, b, c), mass=1.5, order=order)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CentreOfMassShiftWarning)
        quad = inertia_integrals(points=pts, masses=w, order=order)
    for mn in all_monomials(deg):
        assert quad[mn] == pytest.approx(exact[mn], rel=1e-11, abs=1e-13 * a ** sum(mn))
    # one degree further is no longer exact (the rule is sharp)
    top = [abs(quad[mn] - exact[mn]) / exact[(0, 0, 0)] for mn in all_monomials(order)]
    assert max(top) > 1e-6 or deg + 1 < 2


# ---------------------------------------------------------------------------------------------
# polyhedra
# ---------------------------------------------------------------------------------------------


def test_box_polyhedron_vs_analytic_moments():
    lx, ly, lz, rho = 1.0, 2.0, 3.0, 1.7
    v, f = box_mesh(lx, ly, lz)
    assert M.mesh_volume(v, f) == pytest.approx(lx * ly * lz)
    T = inertia_integrals(vertices=v, facets=f, density=rho, order=7)
    for mn in all_monomials(7):
        assert T[mn] == pytest.approx(box_moment(*mn, lx, ly, lz, rho), rel=1e-12, abs=1e-12)
    Tm = inertia_integrals(vertices=v, facets=f, mass=10.0, order=2)
    assert Tm.mass == 10.0 and Tm[(2, 0, 0)] == pytest.approx(10.0 * lx**2 / 12)
    # unit cube: I = m/6 Id
    vc, fc = box_mesh(1, 1, 1)
    assert np.allclose(
        inertia_integrals(vertices=vc, facets=fc, mass=1.0, order=2).I, np.eye(3) / 6
    )


def test_translated_mesh_is_shifted_with_warning():
    lx, ly, lz = 1.0, 2.0, 3.0
    off = np.array([0.5, 1.0, 1.5])  # box corner at the origin
    v, f = box_mesh(lx, ly, lz, origin=off)
    with pytest.warns(CentreOfMassShiftWarning, match=r"\(0\.5, 1, 1\.5\).*1\.87083"):
        T = inertia_integrals(vertices=v, facets=f, density=1.0, order=5)
    assert np.allclose(T.com, off)
    for mn in all_monomials(5):
        assert T[mn] == pytest.approx(box_moment(*mn, lx, ly, lz), rel=1e-11, abs=1e-11)
    assert np.allclose(T.rotation, np.eye(3))


def test_rotate_matches_rotated_mesh_and_principal_axes():
    rng = np.random.default_rng(7)
    v, f = M.top_shape(3.0, 2.0, 1.5, 1.7, 8, 12)
    v = v + 0.01 * rng.normal(size=v.shape)  # break the symmetry
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CentreOfMassShiftWarning)
        T = inertia_integrals(vertices=v, facets=f, density=1.0, order=5)
        Q = random_rotation(rng)
        # new coordinates x' = Q^T x  <=>  vertex rows v @ Q
        Tq = inertia_integrals(vertices=v @ Q, facets=f, density=1.0, order=5)
    Tr = S.rotate(T, Q)
    scale = {n: max(abs(T[mn]) for mn in S.monomials(n)) for n in range(6)}
    for n in range(6):
        for mn in S.monomials(n):
            assert abs(Tr[mn] - Tq[mn]) < 1e-11 * max(scale[n], 1e-300), mn
    assert np.allclose(Tr.rotation, Q)
    back = S.rotate(Tr, Q.T)
    assert max(abs(back[mn] - T[mn]) for mn in all_monomials(5)) < 1e-11 * scale[4]
    Qp, moments = S.principal_axes(T)
    assert np.allclose(Qp.T @ Qp, np.eye(3)) and np.linalg.det(Qp) == pytest.approx(1.0)
    assert np.all(np.diff(moments) >= 0)
    Ip = S.rotate(T, Qp).I
    assert np.allclose(Ip, np.diag(moments), atol=1e-12 * moments.max())
    assert np.allclose(np.linalg.eigvalsh(T.I), moments)
    with pytest.raises(F2BPInputError, match="proper rotation"):
        S.rotate(T, np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(F2BPInputError, match="proper rotation"):
        S.rotate(T, 1.1 * np.eye(3))


def test_polyhedron_quadrature_is_exact_to_degree_2n_minus_1():
    v, f = M.top_shape(3.0, 2.0, 1.5, 1.6, 6, 10)
    v = v + np.array([0.3, -0.2, 0.1])
    for n in (1, 2, 3):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CentreOfMassShiftWarning)
            pts, w = Q.polyhedron_quadrature(v, f, n=n, density=2.0)
            exact = inertia_integrals(vertices=v, facets=f, density=2.0, order=2 * n)
            quad = inertia_integrals(points=pts, masses=w, order=2 * n)
        assert pts.shape == (f.shape[0] * n**3, 3)
        assert w.sum() == pytest.approx(exact.mass, rel=1e-13)
        for mn in all_monomials(max(2 * n - 1, 2)):
            if sum(mn) <= 2 * n - 1:
                assert quad[mn] == pytest.approx(exact[mn], rel=1e-10, abs=1e-10 * exact.mass)


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------


def test_validation_errors_name_the_problem_and_facet():
    v, f = box_mesh(1, 2, 3)
    M.validate_mesh(v, f)
    with pytest.raises(F2BPInputError, match=r"not closed: edge .* of facet \d+"):
        M.validate_mesh(v, np.delete(f, 4, axis=0))
    g = f.copy()
    g[5] = g[5, [0, 2, 1]]
    with pytest.raises(F2BPInputError, match=r"not consistently oriented.*: facet\(s\) 5 \("):
        M.validate_mesh(v, g)
    vt, ft = M.faceted_ellipsoid(2, 1, 1, 6, 8)
    ft[[7, 20]] = ft[[7, 20]][:, ::-1]
    with pytest.raises(F2BPInputError, match=r"2 facet\(s\) .*: facet\(s\) 7, 20 \("):
        M.validate_mesh(vt, ft)
    with pytest.raises(F2BPInputError, match=r"inside-out.*flip"):
        M.validate_mesh(v, M.flip_facets(f))
    with pytest.raises(F2BPInputError, match=r"inside-out"):
        inertia_integrals(vertices=v, facets=f[:, ::-1], density=1.0, order=2)
    g = f.copy()
    g[3, 2] = g[3, 0]
    with pytest.raises(F2BPInputError, match=r"degenerate facet 3: repeated vertex"):
        M.validate_mesh(v, g)
    vv = np.vstack([v, (v[0] + v[1]) / 2])  # a collinear triangle
    g = np.vstack([f, [[0, 1, 8]]])
    with pytest.raises(F2BPInputError, match=r"degenerate facet 12 .*zero area"):
        M.validate_mesh(vv, g)
    g = f.copy()
    g[2, 1] = 99
    with pytest.raises(F2BPInputError, match=r"facet 2 .*outside"):
        M.validate_mesh(v, g)
    with pytest.raises(F2BPInputError, match=r"non-manifold"):
        M.validate_mesh(v, np.vstack([f, f[:2]]))
    for kw in ({"density": 0.0}, {"density": -1.0}, {"mass": -2.0}, {"mass": float("nan")}):
        with pytest.raises(F2BPInputError, match="must be > 0"):
            inertia_integrals(vertices=v, facets=f, order=2, **kw)


# ---------------------------------------------------------------------------------------------
# readers, writer, shipped files
# ---------------------------------------------------------------------------------------------


def test_obj_reader(tmp_path):
    v, f = box_mesh(1, 2, 3)
    lines = ["# a box", "o box", "mtllib x.mtl"]
    lines += [f"v {x} {y} {z}" for x, y, z in v] + ["vt 0 0", "vn 0 0 1", "s off"]
    for i, (a, b, c) in enumerate(f):
        if i % 3 == 0:  # relative indices
            lines.append(f"f {a - len(v)} {b - len(v)} {c - len(v)}")
        elif i % 3 == 1:
            lines.append(f"f {a + 1}/1 {b + 1}/1/1 {c + 1}//1")
        else:
            lines.append(f"f {a + 1} {b + 1} \\\n  {c + 1}")
    p = tmp_path / "box.obj"
    p.write_text("\r\n".join(lines) + "\r\n")
    v2, f2 = M.read_obj(p)
    assert np.array_equal(v2, v) and np.array_equal(f2, f)
    T = inertia_integrals(obj=p, density=1.0, order=2)
    assert T.mass == pytest.approx(6.0)
    # quads: error by default, fan on request
    q = tmp_path / "quad.obj"
    q.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    with pytest.raises(F2BPInputError, match=r"quad\.obj:5: face with 4 vertices"):
        M.read_obj(q)
    assert M.read_obj(q, polygons="fan")[1].tolist() == [[0, 1, 2], [0, 2, 3]]
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n")
    with pytest.raises(F2BPInputError, match="index 0"):
        M.read_obj(bad)
    bad.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 4\n")
    with pytest.raises(F2BPInputError, match="refers to no vertex"):
        M.read_obj(bad)
    # writer round trip (lossless repr by default)
    rng = np.random.default_rng(3)
    vr = v + rng.normal(size=v.shape) * 1e-3
    out = M.write_obj(tmp_path / "rt.obj", vr, f, header="round trip\nsecond line")
    assert out.read_text().startswith("# round trip\n# second line\nv ")
    v3, f3 = M.read_obj(out)
    assert np.array_equal(v3, vr) and np.array_equal(f3, f)


def test_csv_reader(tmp_path):
    v, f = box_mesh(1, 1, 1)
    vp, fp = tmp_path / "v.csv", tmp_path / "f.csv"
    vp.write_text("".join(f"0,{x},{y},{z}\r\n" for x, y, z in v))
    fp.write_text("".join(f"{a + 1},{b + 1},{c + 1},,\r\n" for a, b, c in f))
    v2, f2 = M.read_vertex_facet_csv(vp, fp)
    assert np.array_equal(v2, v) and np.array_equal(f2, f)
    fp.write_text("1,2,9,,\n")
    with pytest.raises(F2BPInputError, match=r"f\.csv:1: facet vertex index 9 out of range"):
        M.read_vertex_facet_csv(vp, fp)


@pytest.mark.parametrize("name", sorted(M.SHIPPED_SHAPES))
def test_shipped_shape_regenerates_byte_for_byte(name):
    path = M.shipped_shape_path(name)
    assert path.is_file(), f"{path} missing: run python -m f2bp_sym.runtime.bodies.mesh --write"
    assert path.read_bytes() == M.shipped_shape_text(name).encode(), (
        f"{name} differs from its generator: python -m f2bp_sym.runtime.bodies.mesh --write"
    )
    v, f = M.load_shipped_shape(name)
    assert 500 <= f.shape[0] <= 1000


def test_shipped_top_shape_is_didymos_sized():
    v, f = M.load_shipped_shape("top_shape.obj")
    vol = M.mesh_volume(v, f)
    deq = (6 * vol / math.pi) ** (1 / 3)
    assert abs(deq - DIDYMOS_DEQ) < 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # symmetric: centred, no shift reported
        T = inertia_integrals(vertices=v, facets=f, density=DIDYMOS_DENSITY, order=4)
    A, B, C = np.diag(T.I)
    assert A < B < C  # slightly triaxial, spinning about z
    v, f = M.load_shipped_shape("ellipsoid.obj")
    assert np.ptp(v, axis=0) == pytest.approx([177.0, 174.0, 116.0])


# ---------------------------------------------------------------------------------------------
# the Didymos model (shared data)
# ---------------------------------------------------------------------------------------------


def test_didymos_model(didymos_dir):
    v, f = M.read_didymos(didymos_dir)
    assert v.shape == (1000, 3) and f.shape == (1996, 3)
    M.validate_mesh(v, f, name="Didymos")  # closed, consistently and outward oriented
    vol = M.mesh_volume(v, f)
    deq = (6 * vol / math.pi) ** (1 / 3)
    assert vol == pytest.approx(2.48548e8, rel=1e-5)
    # Naidu et al. 2020: D_eq = 780 +- 30 m, extents 832 x 838 x 786 m
    assert abs(deq - DIDYMOS_DEQ) < 0.1 * DIDYMOS_DEQ_SIG
    assert np.ptp(v, axis=0) == pytest.approx([832.4, 837.5, 786.2], abs=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the model is centred: no shift to report
        T = inertia_integrals(vertices=v, facets=f, density=DIDYMOS_DENSITY, order=4)
    assert np.linalg.norm(T.com) < 1e-6  # metres
    assert T.mass == pytest.approx(DIDYMOS_DENSITY * vol, rel=1e-12)
    Q, moments = S.principal_axes(T)
    # already in principal axes (products of inertia ~1e-15 of the moments)
    assert np.allclose(Q, np.eye(3), atol=1e-9)
    assert moments / T.mass == pytest.approx([59946.3, 61039.8, 62703.8], rel=1e-6)
    assert np.allclose(np.diag(T.I), moments)


# ---------------------------------------------------------------------------------------------
# the exact mutual potential
# ---------------------------------------------------------------------------------------------


def test_two_points_exact():
    G, m1, m2 = 6.674e-11, 3.0e11, 5.0e9
    gam = np.array([1000.0, -300.0, 250.0])
    R = random_rotation(np.random.default_rng(0))
    res = mutual_potential([[0, 0, 0]], [m1], [[0, 0, 0]], [m2], gam, R, G=G)
    r = np.linalg.norm(gam)
    assert res.V == -G * m1 * m2 / r
    F = G * m1 * m2 * gam / r**3
    assert np.allclose(res.dV_dGamma, F, rtol=1e-15, atol=1e-15 * np.abs(F).max())
    assert np.all(res.dV_dR == 0) and np.all(res.torque1 == 0) and np.all(res.torque2 == 0)


def _clouds(seed=5, n1=9, n2=6):
    rng = np.random.default_rng(seed)
    x1, m1 = rng.normal(size=(n1, 3)) * [1.0, 0.7, 0.5], rng.uniform(1, 2, n1)
    x2, m2 = rng.normal(size=(n2, 3)) * [0.6, 0.4, 0.3], rng.uniform(1, 2, n2)
    return x1 - m1 @ x1 / m1.sum(), m1, x2 - m2 @ x2 / m2.sum(), m2


def test_derivatives_vs_finite_differences_and_torque_identities():
    x1, m1, x2, m2 = _clouds()
    rng = np.random.default_rng(11)
    R = random_rotation(rng)
    gam = np.array([3.0, 1.0, -0.5])
    G = 2.0
    res = mutual_potential(x1, m1, x2, m2, gam, R, G=G)
    h = 1e-6
    fd = np.array(
        [
            (
                mutual_potential(x1, m1, x2, m2, gam + h * e, R, G=G).V
                - mutual_potential(x1, m1, x2, m2, gam - h * e, R, G=G).V
            )
            / (2 * h)
            for e in np.eye(3)
        ]
    )
    assert np.allclose(res.dV_dGamma, fd, rtol=1e-7, atol=1e-9)
    fdR = np.zeros((3, 3))
    for a in range(3):
        for b in range(3):
            E = np.zeros((3, 3))
            E[a, b] = h
            fdR[a, b] = (
                mutual_potential(x1, m1, x2, m2, gam, R + E, G=G).V
                - mutual_potential(x1, m1, x2, m2, gam, R - E, G=G).V
            ) / (2 * h)
    assert np.allclose(res.dV_dR, fdR, rtol=1e-7, atol=1e-9)
    W = res.dV_dR
    assert np.allclose(res.torque2, -vee(R.T @ W - W.T @ R), rtol=1e-12, atol=1e-14)
    total = res.torque1 + R @ res.torque2 + np.cross(gam, res.force2)
    assert np.allclose(total, 0.0, atol=1e-12 * np.abs(res.torque1).max())
    # blocking does not change the result
    small = mutual_potential(x1, m1, x2, m2, gam, R, G=G, chunk_pairs=4)
    ref = np.asarray(res.contract())
    assert np.allclose(small.contract(), ref, rtol=1e-13, atol=1e-13 * np.abs(ref).max())
    ep = ExactPotential((x1, m1), (x2, m2), G=G)
    assert ep.V(gam, R) == pytest.approx(res.V, rel=1e-15)
    assert res.contract().shape == (13,)


def test_far_field_maccullagh_error_falls_like_r4():
    x1, m1, x2, m2 = _clouds(seed=9)
    G = 1.0
    T1 = inertia_integrals(points=x1, masses=m1, order=2)
    T2 = inertia_integrals(points=x2, masses=m2, order=2)
    R = random_rotation(np.random.default_rng(4))
    u = np.array([0.6, -0.48, 0.64])
    rs = np.array([10.0, 20.0, 40.0, 80.0, 160.0])
    err, err0 = [], []
    for r in rs:
        V = mutual_potential(x1, m1, x2, m2, r * u, R, G=G).V
        V2 = maccullagh_potential(G, T1.mass, T2.mass, T1.I, T2.I, r * u, R)
        err.append(abs(V - V2))
        err0.append(abs(V + G * T1.mass * T2.mass / r))
    slope = np.polyfit(np.log(rs), np.log(err), 1)[0]
    assert slope < -3.8, (slope, err)
    assert np.polyfit(np.log(rs), np.log(err0), 1)[0] == pytest.approx(-3.0, abs=0.1)
    # centrally symmetric bodies (ellipsoids): the odd degree vanishes, error ~ r^-5
    c1 = Q.ellipsoid_quadrature(1.0, 0.8, 0.6, n=6, mass=1.0)
    c2 = Q.ellipsoid_quadrature(0.5, 0.3, 0.2, n=6, mass=0.1)
    E1 = inertia_integrals(ellipsoid=(1.0, 0.8, 0.6), mass=1.0, order=2)
    E2 = inertia_integrals(ellipsoid=(0.5, 0.3, 0.2), mass=0.1, order=2)
    err = [
        abs(
            mutual_potential(*c1, *c2, r * u, R).V
            - maccullagh_potential(1.0, 1.0, 0.1, E1.I, E2.I, r * u, R)
        )
        for r in rs[:4]
    ]
    assert np.polyfit(np.log(rs[:4]), np.log(err), 1)[0] < -4.8, err


def test_homogeneous_spheres_attract_like_points():
    # shell theorem: two homogeneous balls interact exactly as point masses
    c1 = body_cloud(ellipsoid=(1.0, 1.0, 1.0), mass=2.0, n=10)
    c2 = body_cloud(ellipsoid=(0.5, 0.5, 0.5), mass=0.3, n=10)
    R = random_rotation(np.random.default_rng(2))
    gam = np.array([2.0, 1.5, -1.0])  # |gam| = 2.69 > 1.5 (not touching)
    res = mutual_potential(*c1, *c2, gam, R)
    r = np.linalg.norm(gam)
    assert res.V == pytest.approx(-0.6 / r, rel=1e-10)
    assert np.allclose(res.dV_dGamma, 0.6 * gam / r**3, rtol=1e-8)
    assert np.allclose(res.torque2, 0.0, atol=1e-9)


def test_converged_potential_polyhedron_and_ellipsoid(tmp_path):
    v, f = M.top_shape(1.0, 0.9, 0.8, 1.7, 8, 12)
    b1 = dict(vertices=v, facets=f, density=1.0)
    b2 = dict(ellipsoid=(0.4, 0.3, 0.2), density=1.0)
    R = random_rotation(np.random.default_rng(8))
    gam = np.array([2.2, 0.4, 0.3])
    res = converged_potential(b1, b2, gam, R, n_start=1, n_max=5, rtol=1e-6)
    hist = res.info["history"]
    changes = [h[3] for h in hist[1:]]
    assert res.info["converged"], hist
    assert all(b < a for a, b in zip(changes, changes[1:], strict=False)), hist
    # the polyhedron cloud reproduces the exact mass; far field agrees with MacCullagh
    T1 = inertia_integrals(**b1, order=2)
    T2 = inertia_integrals(ellipsoid=(0.4, 0.3, 0.2), density=1.0, order=2)
    far = converged_potential(b1, b2, 40 * gam, R, n_start=2, n_max=4, rtol=1e-12)
    V2 = maccullagh_potential(1.0, T1.mass, T2.mass, T1.I, T2.I, 40 * gam, R)
    assert far.V == pytest.approx(V2, rel=1e-7)


@pytest.mark.parametrize("fn, name", [
    (lambda **kw: inertia_integrals(order=2, **kw), "inertia_integrals"),
    (body_cloud, "body_cloud")])
def test_mass_source_must_be_exactly_one(fn, name):
    with pytest.raises(F2BPInputError, match=rf"{name}: give exactly one source .*got none"):
        fn(mass=1.0)
    with pytest.raises(F2BPInputError, match=rf"{name}: .*\['points', 'ellipsoid'\]"):
        fn(points=np.zeros((1, 3)), masses=np.ones(1), ellipsoid=(1.0, 1.0, 1.0))
