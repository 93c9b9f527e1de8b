"""Public runtime API: Params, input validation, simulate/Solution, backends.

``simulate`` is exercised end to end on a stand-in backend built from the hand-written
second-order (MacCullagh) F2BP of test_integrators.py (compiled with the real integrators and
a stand-in ``rhs_attitude`` = [zdot, R1 hat(Omega1)]), so these tests do not depend on the
generated code; the tests marked
``generated`` run on the generated code and skip while it is absent.
"""

from __future__ import annotations

import ctypes
import importlib.resources
import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from test_integrators import TEST_C, casimir, mac_params, mac_state, rotation

import f2bp_sym
from f2bp_sym import METHODS, F2BPInputError, Params, contract, simulate
from f2bp_sym.runtime.core import backends as B
from f2bp_sym.runtime.core import cabi, cbuild, steppers
from f2bp_sym.runtime.core.params import integral_indices, nparams
from f2bp_sym.runtime.core.solution import Solution, inertial_attitudes, inertial_positions

# blocks of the generated outputs and of p (f2bp_sym.contract)
DV_DGAMMA = contract.output_block("potential", "dV_dGamma").slice
OMEGA2 = contract.output_block("velocities", "Omega2").slice
PI1_V = contract.output_block("potential", "Pi1_V").slice
PI2_V = contract.output_block("potential", "Pi2_V").slice
P_I1 = contract.param_block("I1").slice
P_I1_INV = contract.param_block("I1_inv").slice
P_I2 = contract.param_block("I2").slice
P_I2_INV = contract.param_block("I2_inv").slice

HAS_CC = shutil.which("cc") is not None or shutil.which("gcc") is not None


def _has_generated(order: int = 2) -> bool:
    files = importlib.resources.files("f2bp_sym._generated")
    return (files / f"f2bp_o{order}.c").is_file() and (files / f"f2bp_o{order}_numpy.py").is_file()


@pytest.fixture
def require_generated() -> None:
    """The generated code is committed: its absence is a failure, never a skip."""
    if not _has_generated():
        pytest.fail("generated code for order 2 absent from f2bp_sym._generated (make derive)")


generated = pytest.mark.usefixtures("require_generated")

# ---- Params ---------------------------------------------------------------------------------


def test_params_vector_layout():
    p = Params(G=2.0, m1=3.0, m2=1.5, I1=(1.0, 2.0, 2.5), I2=(0.5, 0.6, 0.7))
    v = p.vector
    assert v.shape == (nparams(2),) == (39,)
    assert v[0] == 2.0 and v[1] == 3.0 and v[2] == 1.5
    np.testing.assert_array_equal(v[P_I1].reshape(3, 3), np.diag([1.0, 2.0, 2.5]))
    np.testing.assert_array_equal(v[P_I2].reshape(3, 3), np.diag([0.5, 0.6, 0.7]))
    np.testing.assert_array_equal(v[P_I1_INV].reshape(3, 3), np.diag([1.0, 0.5, 0.4]))
    np.testing.assert_allclose(v[P_I2_INV].reshape(3, 3) @ v[P_I2].reshape(3, 3), np.eye(3),
                               atol=1e-15)
    assert p.m == pytest.approx(1.0)
    assert not v.flags.writeable
    full = rotation([0.3, 0.2, 0.1]) @ np.diag([1.0, 2.0, 2.5]) @ rotation([0.3, 0.2, 0.1]).T
    q = Params(G=1, m1=1, m2=1, I1=full, I2=(1, 1, 1))
    np.testing.assert_array_equal(q.vector[P_I1].reshape(3, 3), 0.5 * (full + full.T))
    np.testing.assert_allclose(q.vector[P_I1_INV].reshape(3, 3) @ full, np.eye(3), atol=1e-14)


def test_params_higher_order_integrals():
    assert nparams(3) == 39 + 2 * 10 and nparams(4) == 39 + 2 * (10 + 15)
    assert integral_indices(3)[:4] == [(3, 0, 0), (2, 1, 0), (2, 0, 1), (1, 2, 0)]
    T = {(3, 0, 0): 1.0, (0, 0, 3): 2.0, (2, 2, 0): 5.0}
    p = Params(G=1, m1=1, m2=1, I1=(1, 1, 1), I2=(1, 1, 1), order=4, T1=T, T2=np.arange(25.0))
    v = p.vector
    assert v.shape == (nparams(4),)
    assert v[39] == 1.0 and v[39 + 9] == 2.0 and v[39 + 10 + 3] == 5.0
    np.testing.assert_array_equal(v[39 + 25:], np.arange(25.0))
    with pytest.raises(F2BPInputError, match="T1.*required"):
        Params(G=1, m1=1, m2=1, I1=(1, 1, 1), I2=(1, 1, 1), order=3)
    with pytest.raises(F2BPInputError, match="T2 must hold 10"):
        Params(G=1, m1=1, m2=1, I1=(1, 1, 1), I2=(1, 1, 1), order=3, T1=np.zeros(10),
               T2=np.zeros(9))
    with pytest.raises(F2BPInputError, match="T1"):
        Params(G=1, m1=1, m2=1, I1=(1, 1, 1), I2=(1, 1, 1), order=2, T1=np.zeros(10))
    with pytest.raises(F2BPInputError, match=r"T1: key \(4, 0, 0\)"):
        Params(G=1, m1=1, m2=1, I1=(1, 1, 1), I2=(1, 1, 1), order=3, T1={(4, 0, 0): 1.0},
               T2=np.zeros(10))


@pytest.mark.parametrize(
    "kwargs,field,value",
    [
        (dict(G=0.0), "G", "0.0"),
        (dict(G=-1.0), "G", "-1.0"),
        (dict(m1=float("nan")), "m1", "nan"),
        (dict(m2=-2.0), "m2", "-2.0"),
        (dict(m2="heavy"), "m2", "heavy"),
        (dict(I1=(1.0, 2.0, -3.0)), "I1", "-3.0"),
        (dict(I1=(1.0, 1.0, 3.0)), "I1", "triangle"),
        (dict(I2=[[1.0, 0.1, 0], [0.0, 1, 0], [0, 0, 1]]), "I2", "not symmetric"),
        (dict(I2=[[1.0, 2.0, 0], [2.0, 1, 0], [0, 0, 1]]), "I2", "not positive definite"),
        (dict(I1=(1.0, 2.0)), "I1", "shape"),
        (dict(I1=(1.0, np.inf, 1.0)), "I1", "non-finite"),
        (dict(order=1), "order", "1"),
    ],
)
def test_params_errors_name_the_field(kwargs, field, value):
    base = dict(G=1.0, m1=1.0, m2=1.0, I1=(1.0, 1.5, 2.0), I2=(1.0, 1.0, 1.0))
    base.update(kwargs)
    with pytest.raises(F2BPInputError) as exc:
        Params(**base)
    msg = str(exc.value)
    assert msg.startswith(field) and value in msg, msg


def test_params_triangle_tolerance_and_flat_body():
    Params(G=1, m1=1, m2=1, I1=(1.0, 2.0, 3.0), I2=(1, 1, 1))  # a plate: A + B = C exactly
    Params(G=1, m1=1, m2=1, I1=(1.0, 2.0, 3.0 * (1 + 1e-12)), I2=(1, 1, 1))
    with pytest.raises(F2BPInputError, match="triangle"):
        Params(G=1, m1=1, m2=1, I1=(1.0, 2.0, 3.0 * (1 + 1e-6)), I2=(1, 1, 1))


def test_import_does_not_load_sympy_or_jinja():
    code = ("import sys, f2bp_sym; from f2bp_sym import simulate, Params, rhs; "
            "bad = [m for m in ('sympy', 'jinja2') if m in sys.modules]; "
            "assert not bad, bad; print('ok')")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0 and "ok" in res.stdout, res.stderr


def test_public_api():
    for name in ("Params", "rhs", "energy", "casimir", "potential", "velocities", "simulate",
                 "METHODS", "Solution", "F2BPInputError"):
        assert hasattr(f2bp_sym, name), name
    assert METHODS == ("dop853", "gbs", "rk4", "splitting", "taylor")
    assert issubclass(F2BPInputError, ValueError)


# ---- stand-in backend -----------------------------------------------------------------------

O99_C = r"""
#include "f2bp_o99.h"
void f2bp_test_mac_potential(const double *z, const double *p, double *out);
void f2bp_test_mac_rhs(const double *z, const double *p, double *out);

void f2bp_o99_rhs(const double *z, const double *p, double *out)
{
    f2bp_test_mac_rhs(z, p, out);
}

void f2bp_o99_potential(const double *z, const double *p, double *out)
{
    f2bp_test_mac_potential(z, p, out);
}

void f2bp_o99_velocities(const double *z, const double *p, double *out)
{
    const double m = p[1] * p[2] / (p[1] + p[2]);
    const double *g = z + 15, *P = z + 18;
    double lam[3], gp[3];
    int i;
    gp[0] = g[1] * P[2] - g[2] * P[1];
    gp[1] = g[2] * P[0] - g[0] * P[2];
    gp[2] = g[0] * P[1] - g[1] * P[0];
    for (i = 0; i < 3; ++i) {
        lam[i] = z[9 + i] - gp[i];
    }
    for (i = 0; i < 3; ++i) {
        out[i] = p[21 + 3 * i] * lam[0] + p[22 + 3 * i] * lam[1] + p[23 + 3 * i] * lam[2];
        out[3 + i] = p[30 + 3 * i] * z[12] + p[31 + 3 * i] * z[13] + p[32 + 3 * i] * z[14];
    }
    /* Gammadot = P / m + Gamma x Omega1 */
    out[6] = P[0] / m + g[1] * out[2] - g[2] * out[1];
    out[7] = P[1] / m + g[2] * out[0] - g[0] * out[2];
    out[8] = P[2] / m + g[0] * out[1] - g[1] * out[0];
}

/* y = [z, R1]: zdot, then dR1/dt = R1 hat(Omega1), row i = r_i x Omega1 */
void f2bp_o99_rhs_attitude(const double *y, const double *p, double *out)
{
    double w[9];
    int i;
    f2bp_o99_rhs(y, p, out);
    f2bp_o99_velocities(y, p, w);
    for (i = 0; i < 3; ++i) {
        const double *r = y + 21 + 3 * i;
        out[21 + 3 * i + 0] = r[1] * w[2] - r[2] * w[1];
        out[21 + 3 * i + 1] = r[2] * w[0] - r[0] * w[2];
        out[21 + 3 * i + 2] = r[0] * w[1] - r[1] * w[0];
    }
}
"""
O99_H = """
void f2bp_o99_rhs(const double *z, const double *p, double *out);
void f2bp_o99_potential(const double *z, const double *p, double *out);
void f2bp_o99_velocities(const double *z, const double *p, double *out);
void f2bp_o99_rhs_attitude(const double *y, const double *p, double *out);
"""


def _mac_energy_np(z, p, pot):
    z = np.atleast_2d(z)
    m = p[1] * p[2] / (p[1] + p[2])
    lam = z[:, contract.PI1] - np.cross(z[:, contract.GAMMA], z[:, contract.P])
    J1, J2 = p[P_I1_INV].reshape(3, 3), p[P_I2_INV].reshape(3, 3)
    T = (0.5 * np.sum(z[:, contract.P] ** 2, axis=1) / m
         + 0.5 * np.einsum("ni,ij,nj->n", lam, J1, lam)
         + 0.5 * np.einsum("ni,ij,nj->n", z[:, contract.PI2], J2, z[:, contract.PI2]))
    return T + np.array([pot(zz)[0] for zz in z])


class _Funcs:
    """Python callables over the compiled stand-in model, shaped like the generated module."""

    def __init__(self, lib):
        self.lib = lib
        for name in ("rhs", "potential", "velocities"):
            fn = getattr(lib, f"f2bp_o99_{name}")
            fn.argtypes = [ctypes.c_void_p] * 3
            fn.restype = None

    def _call(self, name, n, z, p):
        z = np.ascontiguousarray(z, dtype=float)
        p = np.ascontiguousarray(p, dtype=float)
        fn = getattr(self.lib, f"f2bp_o99_{name}")
        if z.ndim == 1:
            out = np.empty(n)
            fn(z.ctypes.data, p.ctypes.data, out.ctypes.data)
            return out
        return np.array([self._call(name, n, zz, p) for zz in z])

    def rhs(self, z, p):
        return self._call("rhs", 21, z, p)

    def potential(self, z, p):
        return self._call("potential", 19, z, p)

    def velocities(self, z, p):
        return self._call("velocities", 9, z, p)

    def rhs_attitude(self, y, p):
        y = np.asarray(y, dtype=float)
        w = self.velocities(y[:21], p)[:3]
        return np.concatenate([self.rhs(y[:21], p), np.cross(y[21:].reshape(3, 3), w).ravel()])

    def energy(self, z, p):
        e = _mac_energy_np(z, p, lambda zz: self.potential(zz, p))
        return e if np.ndim(z) == 2 else e[0]

    def casimir(self, z, p):
        return casimir(np.asarray(z, dtype=float))


@pytest.fixture(scope="module")
def standin_lib():
    if not HAS_CC:
        pytest.skip("no C compiler")
    src, hdr = steppers.integrator_sources()
    path = cbuild.build_shared_library(
        "f2bp_test_standin",
        [("test_problems.c", TEST_C), ("o99.c", O99_C), *src],
        headers=[("f2bp_o99.h", O99_H), steppers.contract_header(), *hdr],
    )
    return cabi.declare(cbuild.load_library(path))


class StandinC(B.CBackend):
    def __init__(self, lib):  # noqa: D107 - no compilation: the library is given
        self.order, self.nparams, self.lib = 2, 39, lib
        self.funcs = _Funcs(lib)
        self.rhs_ptr = cabi.function_pointer(lib, "f2bp_o99_rhs")
        self.potential_ptr = cabi.function_pointer(lib, "f2bp_o99_potential")
        self.rhs_attitude_ptr = cabi.function_pointer(lib, "f2bp_o99_rhs_attitude")

    def system_ptr(self, name):  # the stand-in's symbols have the prefix f2bp_o99_
        return cabi.function_pointer(self.lib, f"f2bp_o99_{name}")

    def evaluate(self, name, z, p):
        return getattr(self.funcs, name)(z, p)


class StandinNumpy(B.NumpyBackend):
    def __init__(self, lib):  # noqa: D107
        self.order, self.nparams = 2, 39
        self.module = _Funcs(lib)

    def evaluate(self, name, z, p):
        return getattr(self.module, name)(z, p)


@pytest.fixture
def standin(standin_lib, monkeypatch):
    backends = {"c": StandinC(standin_lib), "numpy": StandinNumpy(standin_lib)}
    monkeypatch.setattr(B, "get_backend", lambda order, backend="c": backends[backend])
    return backends


I1_TEST, I2_TEST = (0.1, 0.13, 0.17), (0.06, 0.075, 0.1)  # weak coupling: regular motion


@pytest.fixture
def problem():
    p = mac_params(I1_TEST, I2_TEST)
    return mac_state(p), p


# ---- simulate: input validation --------------------------------------------------------------


@pytest.mark.parametrize(
    "change,match",
    [
        (dict(z0=np.zeros(20)), r"z0 must have shape \(21,\)"),
        (dict(z0="nan"), "z0"),
        (dict(method="euler"),
         r"method must be one of \('dop853', 'gbs', 'rk4', 'splitting', 'taylor'\)"),
        (dict(method="rk4"), "needs a step size h"),
        (dict(method="splitting", h=-0.1), "h must be a positive"),
        (dict(rtol=0.0), "rtol"),
        (dict(atol=-1e-9), "atol"),
        (dict(t_eval=[0.0, 2.0, 1.0]), r"sorted.*t_eval\[2\] = 1.0"),
        (dict(t_eval=[0.0, 1.0], t0=0.5), "before t0"),
        (dict(t_eval=[]), "empty"),
        (dict(t_eval=[0.0, np.nan]), "non-finite"),
        (dict(backend="fortran"), "backend"),
        (dict(min_separation=-1.0), "min_separation"),
        (dict(min_separation=10.0), r"\|Gamma\| = .* below min_separation"),
        (dict(splitting_order=3), "splitting_order"),
        (dict(max_steps=0), "max_steps"),
        (dict(R1_0=2 * np.eye(3)), r"R1_0 is not orthogonal"),
    ],
)
def test_simulate_validation(problem, change, match):
    z0, p = problem
    kw = dict(z0=z0, p=p, t_eval=[0.0, 1.0])
    kw.update(change)
    with pytest.raises(F2BPInputError, match=match):
        simulate(**kw)


def test_simulate_rejects_non_orthogonal_R(problem):
    z0, p = problem
    z = z0.copy()
    z[0] += 1e-7
    R = z[contract.R].reshape(3, 3)
    dev = np.abs(R.T @ R - np.eye(3)).max()
    with pytest.raises(F2BPInputError, match=rf"z0\[0:9\] \(R\).*max \|R\^T R - I\| = {dev:.3e}"):
        simulate(z, p, [0.0, 1.0])
    z = z0.copy()
    z[contract.R] = (-z0[contract.R].reshape(3, 3)).ravel()  # orthogonal, det = -1
    with pytest.raises(F2BPInputError, match="not a rotation"):
        simulate(z, p, [0.0, 1.0])
    z = z0.copy()
    z[18] = np.inf
    with pytest.raises(F2BPInputError, match=r"non-finite entries at indices \[18\]"):
        simulate(z, p, [0.0, 1.0])


def test_resolve_params_raw_vector():
    p = Params(G=1, m1=1, m2=1, I1=(1, 1, 1), I2=(1, 1, 1))
    order, vec = B.resolve_params(p.vector.copy())
    assert order == 2 and np.array_equal(vec, p.vector)
    with pytest.raises(F2BPInputError, match="length 40"):
        B.resolve_params(np.zeros(40))


# ---- simulate on the stand-in model ----------------------------------------------------------


def test_simulate_dop853_conservation(standin, problem):
    z0, p = problem
    t = np.linspace(0, 50, 201)
    sol = simulate(z0, p, t, rtol=1e-12, atol=1e-12)
    assert isinstance(sol, Solution) and sol.success and sol.status == "success"
    assert sol.t.shape == (201,) and sol.z.shape == (201, 21) and sol.R1 is None
    assert sol.method == "dop853" and sol.backend == "c"
    assert sol.nsteps == sol.naccept + sol.nreject and sol.nfev > 12 * sol.naccept
    d = sol.diagnostics
    assert d["energy_rel_drift"] < 1e-11, d
    assert d["casimir_rel_drift"] < 1e-11, d
    assert d["orthogonality_error"] < 5e-11, d  # dop853 does not preserve SO(3)
    np.testing.assert_array_equal(sol.z[0], z0)


def test_simulate_methods_agree(standin, problem):
    z0, p = problem
    t = np.linspace(0, 4, 11)
    ref = simulate(z0, p, t, rtol=1e-13, atol=1e-13)
    rk4 = simulate(z0, p, t, method="rk4", h=0.005)
    sp4 = simulate(z0, p, t, method="splitting", h=0.01, splitting_order=4)
    sp2 = simulate(z0, p, t, method="splitting", h=0.01)
    assert np.abs(rk4.z - ref.z).max() < 1e-8
    assert np.abs(sp4.z - ref.z).max() < 1e-7
    assert np.abs(sp2.z - ref.z).max() < 1e-3
    assert rk4.nsteps == 800 and sp4.nsteps == 400
    assert sp2.diagnostics["orthogonality_error"] < 1e-15
    assert sp2.diagnostics["casimir_rel_drift"] < 1e-13


def test_simulate_reconstruct(standin, problem):
    z0, p = problem
    t = np.linspace(0, 3, 7)
    R1_0 = rotation([0.1, -0.4, 0.2])
    a = simulate(z0, p, t, reconstruct=True, R1_0=R1_0)
    b = simulate(z0, p, t, method="splitting", h=0.002, splitting_order=4, reconstruct=True,
                 R1_0=R1_0)
    c = simulate(z0, p, t, method="rk4", h=0.002, reconstruct=True, R1_0=R1_0)
    for sol in (a, b, c):
        assert sol.R1.shape == (7, 3, 3)
        np.testing.assert_allclose(sol.R1[0], R1_0, atol=1e-15)
    assert np.abs(a.R1 - b.R1).max() < 1e-9
    assert np.abs(a.R1 - c.R1).max() < 1e-9
    assert a.diagnostics["R1_orthogonality_error"] < 1e-11
    assert b.diagnostics["R1_orthogonality_error"] < 1e-15
    # the attitude does not change the reduced trajectory
    plain = simulate(z0, p, t)
    assert np.abs(plain.z - a.z).max() < 1e-10
    # inertial positions: centre of mass at rest at the origin
    params = Params(G=p[0], m1=p[1], m2=p[2], I1=I1_TEST, I2=I2_TEST)
    r1, r2 = inertial_positions(a.R1, a.z, params)
    np.testing.assert_allclose(params.m1 * r1 + params.m2 * r2, 0.0, atol=1e-14)
    np.testing.assert_allclose(r2 - r1, np.einsum("nij,nj->ni", a.R1, a.z[:, contract.GAMMA]))
    _, R2 = inertial_attitudes(a.R1, a.z)
    assert R2.shape == (7, 3, 3)
    # the total angular momentum R1 (Pi1 + R Pi2) is fixed in the inertial frame
    for sol in (a, b):
        R = sol.z[:, contract.R].reshape(-1, 3, 3)
        L = np.einsum("nij,nj->ni", sol.R1,
                      sol.z[:, contract.PI1] + np.einsum("nij,nj->ni", R, sol.z[:, contract.PI2]))
        assert np.abs(L - L[0]).max() < 1e-10


def test_simulate_numpy_backend_matches_c(standin, problem):
    """The NumPy backend integrates with SciPy's DOP853 (the fallback): same method and
    tolerance as the C dop853, other steps, so the outputs agree to the tolerance."""
    z0, p = problem
    t = np.linspace(0, 1, 5)
    c = simulate(z0, p, t, backend="c", reconstruct=True)
    n = simulate(z0, p, t, backend="numpy", reconstruct=True)
    assert n.backend == "numpy" and c.backend == "c"
    assert np.abs(c.z - n.z).max() < 1e-10
    assert np.abs(c.R1 - n.R1).max() < 1e-10
    for kw in (dict(method="rk4", h=0.01), dict(method="splitting", h=0.01)):
        with pytest.raises(F2BPInputError, match="needs backend='c'"):
            simulate(z0, p, t, backend="numpy", **kw)


@pytest.mark.parametrize("method,h", [("dop853", None), ("rk4", 0.002), ("splitting", 0.002)])
def test_simulate_collision_keeps_partial_output(standin, problem, method, h):
    z0, p = problem
    z0 = z0.copy()
    z0[contract.P] *= 0.05  # nearly radial fall
    t = np.linspace(0, 30, 301)
    tol = {} if h else dict(rtol=1e-10, atol=1e-10)  # fixed-step methods take h only
    sol = simulate(z0, p, t, method=method, h=h, min_separation=1.5, **tol)
    assert sol.status == "collision", sol.message
    assert 0 < sol.t.size < t.size and sol.z.shape == (sol.t.size, 21)
    assert np.all(np.linalg.norm(sol.z[:, contract.GAMMA], axis=1) >= 1.5)
    assert sol.t[-1] <= sol.t_reached < t[sol.t.size]
    assert "min_separation" in sol.message
    np.testing.assert_array_equal(sol.t, t[: sol.t.size])


def test_simulate_interrupt_and_progress(standin, problem):
    z0, p = problem
    t = np.linspace(0, 200, 2001)
    seen = []

    def progress(tt, frac):
        seen.append((tt, frac))
        if len(seen) == 3:
            raise KeyboardInterrupt

    sol = simulate(z0, p, t, method="rk4", h=0.01, progress=progress)
    assert sol.status == "interrupted"
    assert 0 < sol.t.size < t.size
    assert np.all(np.diff([s[1] for s in seen]) > 0)
    # the outputs kept are those of an uninterrupted run
    ref = simulate(z0, p, t[: sol.t.size], method="rk4", h=0.01)
    np.testing.assert_array_equal(sol.z, ref.z)


def test_simulate_progress_true_prints(standin, problem, capsys):
    z0, p = problem
    simulate(z0, p, np.linspace(0, 1, 3), progress=True)
    err = capsys.readouterr().err
    assert "100.0%" in err


def test_simulate_max_steps(standin, problem):
    z0, p = problem
    t = np.linspace(0, 100, 11)
    sol = simulate(z0, p, t, max_steps=50)
    assert sol.status == "max_steps" and sol.nsteps == 50
    assert 0 < sol.t.size < t.size
    sol = simulate(z0, p, t, method="splitting", h=0.1, max_steps=250)
    assert sol.status == "max_steps" and sol.nsteps == 250 and sol.t.size == 3


def test_simulate_chunking_does_not_change_result(standin, problem, monkeypatch):
    """Step budgets (many C calls) give the same trajectory as a single call."""
    z0, p = problem
    t = np.linspace(0, 20, 41)
    a = simulate(z0, p, t)
    calls = []
    orig = steppers.Dop853.advance

    def small(self, t_eval, yout, step_limit=0):
        calls.append(1)
        return orig(self, t_eval, yout, min(step_limit, self.stats.nsteps + 3))

    monkeypatch.setattr(steppers.Dop853, "advance", small)
    b = simulate(z0, p, t)
    assert len(calls) > 10
    np.testing.assert_array_equal(a.z, b.z)
    assert a.nfev == b.nfev


def test_simulate_t0_before_first_output(standin, problem):
    z0, p = problem
    a = simulate(z0, p, [0.0, 0.5, 1.0])
    b = simulate(z0, p, [0.5, 1.0], t0=0.0)
    assert np.abs(a.z[1:] - b.z).max() < 1e-12


def test_no_compiler_falls_back_to_numpy(monkeypatch):
    monkeypatch.setenv("CC", "/nonexistent/f2bp-cc")
    B.clear_backends()
    sentinel = object()

    class FakeNumpy:
        name = "numpy"

        def __init__(self, order):
            self.order = order
            self.obj = sentinel

    monkeypatch.setattr(B, "NumpyBackend", FakeNumpy)
    with pytest.warns(RuntimeWarning, match="NumPy backend"):
        be = B.get_backend(2, "c")
    assert isinstance(be, FakeNumpy)
    B.clear_backends()


def test_missing_generated_code_message(monkeypatch):
    B.clear_backends()
    if not _has_generated(7):
        with pytest.raises(B.GeneratedCodeMissing, match="make derive"):
            B.get_backend(7, "numpy")
        if HAS_CC:
            with pytest.raises(B.GeneratedCodeMissing, match="make derive"):
                B.get_backend(7, "c")
    B.clear_backends()


# ---- the generated code ----------------------------------------------------------------------


def _triaxial():
    p = Params(G=1.0, m1=1.0, m2=0.3, I1=(0.35, 0.42, 0.55), I2=(0.06, 0.075, 0.09))
    R = rotation([0.2, -0.7, 0.4])
    G = np.array([2.6, 0.5, -0.3])
    m = p.m
    v = math.sqrt(p.G * (p.m1 + p.m2) / np.linalg.norm(G))
    P = m * v * np.array([-0.15, 0.95, 0.2]) / np.linalg.norm([-0.15, 0.95, 0.2])
    W1, W2 = np.array([0.2, -0.1, 0.5]), np.array([-0.3, 0.4, 0.6])
    Pi1 = p.I1 @ W1 + np.cross(G, P)
    Pi2 = p.I2 @ W2
    return np.concatenate([R.ravel(), Pi1, Pi2, G, P]), p


@generated
def test_generated_c_matches_numpy():
    z, p = _triaxial()
    rng = np.random.default_rng(0)
    zs = z + 0.01 * rng.normal(size=(7, 21))
    for name in ("rhs", "jacobian", "energy", "casimir", "potential", "velocities"):
        fn = getattr(f2bp_sym, name)
        c, n = fn(z, p, backend="c"), fn(z, p, backend="numpy")
        assert np.shape(c) == np.shape(n), name
        np.testing.assert_allclose(c, n, rtol=1e-12, atol=1e-12 * np.abs(n).max(), err_msg=name)
        cb, nb = fn(zs, p, backend="c"), fn(zs, p, backend="numpy")
        assert cb.shape[0] == 7 and np.shape(cb) == np.shape(nb), name
        np.testing.assert_allclose(cb, nb, rtol=1e-12, atol=1e-12 * np.abs(nb).max(),
                                   err_msg=name)
        np.testing.assert_allclose(cb[3], fn(zs[3], p, backend="c"), rtol=1e-15, atol=0)
    assert f2bp_sym.rhs(z, p).shape == (21,)
    assert f2bp_sym.jacobian(zs, p).shape == (7, 21, 21)
    assert np.shape(f2bp_sym.energy(z, p)) == ()


@generated
def test_generated_potential_consistent_with_rhs():
    """With all momenta zero only V acts: Pi1dot = {Pi1,V}, Pi2dot = {Pi2,V}, Pdot = -dV/dGamma,
    and {Pi1,V} + R {Pi2,V} = 0 (the Casimir); dV/dGamma by central differences."""
    z, p = _triaxial()
    z0 = z.copy()
    z0[contract.PI1.start:contract.PI2.stop] = 0.0
    z0[contract.P] = 0.0
    dz = f2bp_sym.rhs(z0, p)
    pot = f2bp_sym.potential(z0, p)
    scale = np.abs(pot[1:]).max()
    # measured: 1.0e-17 * scale (the same expressions, rounded differently); bound 2e-16
    np.testing.assert_allclose(dz[contract.PI1], pot[PI1_V], rtol=0, atol=2e-16 * scale)
    np.testing.assert_allclose(dz[contract.PI2], pot[PI2_V], rtol=0, atol=2e-16 * scale)
    np.testing.assert_allclose(dz[contract.P], -pot[DV_DGAMMA], rtol=0, atol=2e-16 * scale)
    R = z[contract.R].reshape(3, 3)
    # measured: 3.8e-18 * scale
    np.testing.assert_allclose(pot[PI1_V] + R @ pot[PI2_V], 0.0, atol=1e-16 * scale)
    eps = 1e-6
    for i in range(3):
        zp, zm = z.copy(), z.copy()
        zp[15 + i] += eps
        zm[15 + i] -= eps
        num = (f2bp_sym.potential(zp, p)[0] - f2bp_sym.potential(zm, p)[0]) / (2 * eps)
        assert abs(num - pot[1 + i]) < 1e-9 * scale  # measured 2.3e-10 (eps = 1e-6)


@generated
def test_generated_dop853_conserves_energy_and_casimir():
    z, p = _triaxial()
    t = np.linspace(0, 60, 301)
    sol = simulate(z, p, t, rtol=1e-12, atol=1e-12)
    assert sol.success, sol.message
    d = sol.diagnostics
    # measured: energy 3.8e-13, Casimir 1.3e-12, orthogonality 3.7e-11
    assert d["energy_rel_drift"] < 1.5e-12, d
    assert d["casimir_rel_drift"] < 5e-12, d
    assert d["orthogonality_error"] < 1e-10, d  # dop853 does not preserve SO(3)


@generated
def test_generated_splitting_structure():
    z, p = _triaxial()
    t = np.arange(0, 2001) * 0.1
    sol = simulate(z, p, t, method="splitting", h=0.02, reconstruct=True)
    assert sol.success, sol.message
    d = sol.diagnostics
    assert d["orthogonality_error"] < 2e-15, d
    assert d["R1_orthogonality_error"] < 2e-15, d
    assert d["casimir_rel_drift"] < 1e-12, d
    assert d["energy_rel_drift"] < 1e-3, d
    ref = simulate(z, p, t[:51], rtol=1e-12, atol=1e-12)
    sp4 = simulate(z, p, t[:51], method="splitting", h=0.01, splitting_order=4)
    assert np.abs(sp4.z - ref.z).max() < 1e-6


@generated
def test_generated_velocities_and_attitude():
    z, p = _triaxial()
    w = f2bp_sym.velocities(z, p)
    lam = z[contract.PI1] - np.cross(z[contract.GAMMA], z[contract.P])
    np.testing.assert_allclose(w[:3], np.linalg.solve(p.I1, lam), rtol=1e-13)
    np.testing.assert_allclose(w[OMEGA2], np.linalg.solve(p.I2, z[contract.PI2]), rtol=1e-13)
    t = np.linspace(0, 5, 6)
    a = simulate(z, p, t, reconstruct=True)
    b = simulate(z, p, t, method="splitting", h=0.002, splitting_order=4, reconstruct=True)
    assert np.abs(a.R1 - b.R1).max() < 1e-8


@generated
def test_generated_numpy_backend_simulate():
    z, p = _triaxial()
    t = np.linspace(0, 1, 3)
    c = simulate(z, p, t, backend="c")
    n = simulate(z, p, t, backend="numpy")
    assert np.abs(c.z - n.z).max() < 1e-10


def test_simulate_vector_atol(standin, problem):
    z0, p = problem
    t = np.linspace(0, 5, 6)
    a = simulate(z0, p, t, rtol=1e-10, atol=1e-10)
    b = simulate(z0, p, t, rtol=1e-10, atol=np.full(21, 1e-10))
    np.testing.assert_array_equal(a.z, b.z)
    assert a.nsteps == b.nsteps
    ar = simulate(z0, p, t, rtol=1e-10, atol=1e-10, reconstruct=True)
    br = simulate(z0, p, t, rtol=1e-10, atol=np.full(21, 1e-10), reconstruct=True)
    np.testing.assert_array_equal(ar.R1, br.R1)
    loose = np.full(21, 1e-10)
    loose[contract.PI1.start:contract.PI2.stop] = 1.0  # angular momenta barely controlled by atol
    c = simulate(z0, p, t, rtol=1e-10, atol=loose)
    assert c.nsteps <= a.nsteps
    n = simulate(z0, p, t, rtol=1e-10, atol=loose, backend="numpy")
    assert np.abs(n.z - c.z).max() < 1e-8
    with pytest.raises(F2BPInputError, match=r"atol\[3\] = 0.0"):
        simulate(z0, p, t, atol=np.r_[np.ones(3), 0.0, np.ones(17)])
    with pytest.raises(F2BPInputError, match="atol must be a scalar or have 21 entries"):
        simulate(z0, p, t, atol=np.ones(20))


def test_params_from_integrals_matches_direct_params():
    """Params.from_integrals(ellipsoid integrals) equals Params built from m and I = m/5 (...)."""
    import f2bp_sym as fb

    a, b, c, m = 3.0, 2.0, 1.5, 7.0
    T1 = fb.inertia_integrals(ellipsoid=(a, b, c), mass=m, order=2)
    T2 = fb.inertia_integrals(ellipsoid=(1.0, 0.8, 0.5), mass=0.3, order=2)
    p = fb.Params.from_integrals(G=1.0, T1=T1, T2=T2, order=2)
    I1 = m / 5 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    # np.allclose's default atol (1e-8) would hide the rtol: atol matched to the scale
    assert np.allclose(np.diag(p.I1), I1, rtol=1e-13, atol=1e-13 * np.abs(I1).max())
    assert p.m1 == pytest.approx(m)
    assert p.m2 == pytest.approx(0.3)


def test_params_from_integrals_rejects_off_centre_bodies():
    import f2bp_sym as fb
    from f2bp_sym.runtime.core.errors import F2BPInputError

    T = fb.inertia_integrals(ellipsoid=(1.0, 0.8, 0.5), mass=2.0, order=2)

    class OffCentre:  # duck-typed integrals whose centre of mass is off the origin
        mass, I = T.mass, T.I

        def __getitem__(self, k):
            return 0.5 if k == (1, 0, 0) else T[k]

    with pytest.raises(F2BPInputError, match="T1: centre of mass"):
        fb.Params.from_integrals(G=1.0, T1=OffCentre(), T2=T, order=2)


# ---- fast paths: scalar calls, lazy imports, the compiler-free library cache ----------------

_ALL_FUNCS = ("rhs", "jacobian", "energy", "casimir", "potential", "velocities")


@generated
def test_scalar_fast_path_bitwise_equals_batch():
    """One state through the scalar path (any input form) gives bit for bit the batch row."""
    z, p = _triaxial()
    zs = z + 0.01 * np.random.default_rng(3).normal(size=(4, 21))
    wide = np.zeros((4, 42))
    wide[:, ::2] = zs
    readonly = zs.copy()
    readonly.setflags(write=False)
    for name in _ALL_FUNCS:
        fn = getattr(f2bp_sym, name)
        batch = fn(zs, p)
        for k in range(4):
            forms = [zs[k], list(zs[k]), tuple(zs[k]), wide[k, ::2], readonly[k],
                     zs[k].astype(">f8"), zs[k].astype(np.longdouble)]
            for zk in forms:
                for pk in (p, p.vector, p.vector.copy(), list(p.vector)):
                    got = fn(zk, pk)
                    assert np.shape(got) == np.shape(batch[k]), name
                    assert np.array_equal(got, batch[k]), (name, k, type(zk), type(pk))
        assert type(fn(z, p)) is (np.float64 if name in ("energy", "casimir") else np.ndarray)
    out = f2bp_sym.rhs(z, p)
    assert out.dtype == np.float64 and out.flags.writeable and out.flags.c_contiguous
    assert f2bp_sym.jacobian(z, p).shape == (contract.NSTATE, contract.NSTATE)
    out[:] = 0.0  # results are fresh arrays: the next call is not affected
    assert np.array_equal(f2bp_sym.rhs(z, p), f2bp_sym.rhs(zs[:1] * 0 + z, p)[0])


@generated
def test_scalar_path_sees_current_parameter_values():
    """The cached parameter pointer is only used for read-only vectors (Params); a writable
    raw vector is read afresh on every call, and switching Params objects switches p."""
    z, p = _triaxial()
    q = Params(G=2.0, m1=1.0, m2=0.3, I1=(0.35, 0.42, 0.55), I2=(0.06, 0.075, 0.09))
    raw = p.vector.copy()
    a = f2bp_sym.rhs(z, raw)
    raw[0] = 2.0  # G: now the same as q
    b = f2bp_sym.rhs(z, raw)
    assert not np.array_equal(a, b) and np.array_equal(b, f2bp_sym.rhs(z, q))
    for _ in range(2):
        assert np.array_equal(f2bp_sym.rhs(z, p), a)
        assert np.array_equal(f2bp_sym.rhs(z, q), b)
    be = B.get_backend(2, "c")
    assert np.array_equal(be.evaluate("rhs", z, p.vector), a)


@generated
@pytest.mark.parametrize(
    "z,match",
    [
        (np.zeros(20), r"z must have shape \(21,\) or \(n, 21\), got shape \(20,\)"),
        (np.zeros((21, 1)), r"got shape \(21, 1\)"),
        (np.zeros((2, 20)), r"got shape \(2, 20\)"),
        (np.zeros(()), r"z must have shape \(21,\) or \(n, 21\)"),
        ("abc", r"z must be an array of shape \(21,\) or \(n, 21\), got 'abc'"),
        ([1.0] * 20 + ["x"], "z must be an array"),
    ],
)
def test_scalar_path_validation(z, match):
    _, p = _triaxial()
    for name in ("rhs", "energy"):
        with pytest.raises(F2BPInputError, match=match):
            getattr(f2bp_sym, name)(z, p)


@generated
def test_parameter_validation_on_the_fast_path():
    z, p = _triaxial()
    with pytest.raises(F2BPInputError, match="length 40"):
        f2bp_sym.rhs(z, np.zeros(40))
    bad = p.vector.copy()
    bad[5] = np.nan
    with pytest.raises(F2BPInputError, match=r"p\[3:12\] \(I1\) has non-finite entries"):
        f2bp_sym.rhs(z, bad)
    with pytest.raises(F2BPInputError, match="1-D parameter vector"):
        f2bp_sym.rhs(z, p.vector.reshape(3, 13))
    with pytest.raises(F2BPInputError, match="p must be a Params or a parameter vector"):
        f2bp_sym.rhs(z, "p")
    with pytest.raises(F2BPInputError, match="backend must be one of"):
        f2bp_sym.rhs(z, p, backend="fortran")
    with pytest.raises(F2BPInputError, match=r"p must have length 39, got shape \(40,\)"):
        B.get_backend(2, "c").evaluate("rhs", z, np.zeros(40))


def test_import_is_lazy():
    """``import f2bp_sym`` loads Params and the errors only; integrators, backends, shapes and
    the compiler machinery come on first use, and the public names all resolve."""
    code = (
        "import sys, f2bp_sym; "
        "heavy = [m for m in ('f2bp_sym.runtime.core.integrator', "
        "'f2bp_sym.runtime.core.backends', "
        "'f2bp_sym.runtime.core.cbuild', 'f2bp_sym.runtime.bodies.shapes', "
        "'f2bp_sym.runtime.bodies.mesh', "
        "'f2bp_sym.runtime.app.scenario', 'sympy', 'jinja2', 'matplotlib') if m in sys.modules]; "
        "assert not heavy, heavy; "
        "from f2bp_sym import (Params, rhs, jacobian, energy, casimir, potential, velocities, "
        "simulate, METHODS, Solution, F2BPInputError, InertiaIntegrals, inertia_integrals); "
        "assert METHODS == ('dop853', 'gbs', 'rk4', 'splitting', 'taylor'); "
        "assert set(f2bp_sym.__all__) <= set(dir(f2bp_sym)); "
        "from f2bp_sym.runtime.core import backends as B; "
        "assert 'f2bp_sym.runtime.core.fallback' not in sys.modules; "
        "assert 'scipy' not in sys.modules; "
        "ns = {}; exec('from f2bp_sym import *', ns); assert 'simulate' in ns; print('ok')"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0 and "ok" in res.stdout, res.stderr
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        f2bp_sym.nonexistent  # noqa: B018
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        B.nonexistent  # noqa: B018


@generated
@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
def test_cached_backend_loads_without_compiler_probe(tmp_path):
    """With the library in the cache, a fresh process neither runs the compiler nor loads
    subprocess/hashlib (the *.key fingerprint maps straight to the library)."""
    import os

    env = dict(os.environ)
    cache = os.environ.get("F2BP_SYM_CACHE")
    code = ("import sys, f2bp_sym; from f2bp_sym.runtime.core import backends as B; "
            "be = B.get_backend(2, 'c'); assert be.name == 'c'; "
            "bad = [m for m in ('subprocess', 'hashlib', 'tempfile', 'importlib.resources') "
            "if m in sys.modules]; print(bad)")
    B.get_backend(2, "c")  # the library (and its key file) is in this cache now
    if cache is not None:
        env["F2BP_SYM_CACHE"] = cache
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]", res.stdout


@pytest.mark.skipif(not HAS_CC, reason="no C compiler")
def test_cbuild_fast_path_key_covers_compiler_and_sources(tmp_path, monkeypatch):
    monkeypatch.setenv("F2BP_SYM_CACHE", str(tmp_path / "cache"))
    calls = []
    real_version = cbuild._compiler_version

    def counting(argv):
        calls.append(argv)
        return real_version(argv)

    monkeypatch.setattr(cbuild, "_compiler_version", counting)
    src = [("ok.c", "int f2bp_fast_probe(void);\nint f2bp_fast_probe(void) { return 7; }\n")]
    p1 = cbuild.build_shared_library("fastprobe", src)
    assert len(calls) == 1 and len(list((tmp_path / "cache").glob("fastprobe-*.key"))) == 1
    # cached: no compiler probe, same library
    assert cbuild.build_shared_library("fastprobe", src) == p1 and len(calls) == 1
    # a new source or new flags: the full key again (and a new library)
    src2 = [("ok.c", src[0][1].replace("7", "8"))]
    assert cbuild.build_shared_library("fastprobe", src2) != p1 and len(calls) == 2
    assert cbuild.build_shared_library("fastprobe", src, extra_flags=["-DY=1"]) != p1
    assert len(calls) == 3
    # another compiler binary (identity) takes the full path; its version text decides
    ident = cbuild._compiler_identity(cbuild.find_compiler())
    assert ident is not None
    monkeypatch.setattr(cbuild, "_compiler_identity", lambda argv: ident + "-upgraded")
    assert cbuild.build_shared_library("fastprobe", src) == p1 and len(calls) == 4
    monkeypatch.undo()
    # a compiler script (e.g. a wrapper) never takes the fast path
    monkeypatch.setenv("F2BP_SYM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(cbuild, "_compiler_version", counting)
    wrapper = tmp_path / "cc-wrapper"
    wrapper.write_text(f'#!/bin/sh\nexec {cbuild.find_compiler()[0]} "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("CC", str(wrapper))
    assert cbuild._compiler_identity([str(wrapper)]) is None
    pw = cbuild.build_shared_library("fastprobe", src)
    assert cbuild.build_shared_library("fastprobe", src) == pw and len(calls) == 6
    assert cbuild.load_library(pw).f2bp_fast_probe() == 7
