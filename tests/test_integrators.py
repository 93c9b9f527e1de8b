"""Integrators (C and their NumPy ports) on test problems with known solutions.

The right-hand sides are small C functions compiled here with cbuild, so these tests do not
need the generated F2BP code.  For the splitting method the test problem is an F2BP with the
second-order (MacCullagh) mutual potential written by hand below, with its reduced equations
(Maciejewski 1995 form) as the reference right-hand side for DOP853.
"""

from __future__ import annotations

import math
import shutil
import subprocess

import numpy as np
import pytest
from oracles import pysteppers as PS

from f2bp_sym import contract
from f2bp_sym.runtime.core import cabi, cbuild
from f2bp_sym.runtime.core import steppers as S

# blocks of the generated outputs and of p (f2bp_sym.contract)
DV_DGAMMA = contract.output_block("potential", "dV_dGamma").slice
PI1_V = contract.output_block("potential", "Pi1_V").slice
P_I1 = contract.param_block("I1").slice
P_I1_INV = contract.param_block("I1_inv").slice
P_I2 = contract.param_block("I2").slice
P_I2_INV = contract.param_block("I2_inv").slice

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)

TEST_C = r"""
#include <math.h>

void f2bp_test_osc(const double *y, const double *p, double *out);
void f2bp_test_kepler(const double *y, const double *p, double *out);
void f2bp_test_kepler21(const double *y, const double *p, double *out);
void f2bp_test_kepler42(const double *y, const double *p, double *out);
void f2bp_test_blowup(const double *y, const double *p, double *out);
void f2bp_test_mac_potential(const double *z, const double *p, double *out);
void f2bp_test_mac_rhs(const double *z, const double *p, double *out);

/* harmonic oscillator x'' = -w^2 x, w = p[0] */
void f2bp_test_osc(const double *y, const double *p, double *out)
{
    out[0] = y[1];
    out[1] = -p[0] * p[0] * y[0];
}

/* Kepler problem in Cartesian coordinates, mu = p[0] */
void f2bp_test_kepler(const double *y, const double *p, double *out)
{
    const double r2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2], r3 = r2 * sqrt(r2);
    int i;
    for (i = 0; i < 3; ++i) {
        out[i] = y[3 + i];
        out[3 + i] = -p[0] * y[i] / r3;
    }
}

/* the Kepler problem in the Gamma (15..17) and P (18..20) slots of a 21-dim state (the other
 * entries constant): Gamma' = P, P' = -mu Gamma / |Gamma|^3, mu = p[0] */
void f2bp_test_kepler21(const double *y, const double *p, double *out)
{
    const double *G = y + 15;
    const double r2 = G[0] * G[0] + G[1] * G[1] + G[2] * G[2], r3 = r2 * sqrt(r2);
    int i;
    for (i = 0; i < 15; ++i) {
        out[i] = 0.0;
    }
    for (i = 0; i < 3; ++i) {
        out[15 + i] = y[18 + i];
        out[18 + i] = -p[0] * G[i] / r3;
    }
}

/* 42 entries: y[0..20] as f2bp_test_kepler21; y[21..41] a copy of the same system whose first
 * 14 entries are 7 fast oscillators (frequency p[1]) instead of constants */
void f2bp_test_kepler42(const double *y, const double *p, double *out)
{
    int m;
    f2bp_test_kepler21(y, p, out);
    f2bp_test_kepler21(y + 21, p, out + 21);
    for (m = 0; m < 7; ++m) {
        out[21 + 2 * m] = p[1] * y[22 + 2 * m];
        out[22 + 2 * m] = -p[1] * y[21 + 2 * m];
    }
}

/* y' = y^2: y = 1 / (1 - t) for y(0) = 1, singular at t = 1 */
void f2bp_test_blowup(const double *y, const double *p, double *out)
{
    (void)p;
    out[0] = y[0] * y[0];
}

/* MacCullagh (order 2) mutual potential in the body-1 frame:
 * V = -G m1 m2 / r - G (m2 tr I1 + m1 tr I2) / (2 r^3) + 3 G q / (2 r^5),
 * q = Gamma^T (m2 I1 + m1 R I2 R^T) Gamma.
 * out = [V, dV/dGamma, dV/dR (row-major), {Pi1,V} = sum_i alpha_i x dV/dalpha_i,
 *        {Pi2,V} = -R^T {Pi1,V}] */
void f2bp_test_mac_potential(const double *z, const double *p, double *out)
{
    const double G = p[0], m1 = p[1], m2 = p[2];
    const double *I1 = p + 3, *I2 = p + 12, *R = z, *g = z + 15;
    double S2[9], M[9], RI2[9], Mg[3], w[3], dVdR[9], pv[3];
    double r2, r, q, c0, c1, coef;
    int i, j, k;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            RI2[3 * i + j] = 0.0;
            for (k = 0; k < 3; ++k) {
                RI2[3 * i + j] += R[3 * i + k] * I2[3 * k + j];
            }
        }
    }
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            S2[3 * i + j] = 0.0;
            for (k = 0; k < 3; ++k) {
                S2[3 * i + j] += RI2[3 * i + k] * R[3 * j + k];
            }
            M[3 * i + j] = m2 * I1[3 * i + j] + m1 * S2[3 * i + j];
        }
    }
    r2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
    r = sqrt(r2);
    q = 0.0;
    for (i = 0; i < 3; ++i) {
        Mg[i] = M[3 * i] * g[0] + M[3 * i + 1] * g[1] + M[3 * i + 2] * g[2];
        q += g[i] * Mg[i];
    }
    c0 = G * m1 * m2;
    c1 = 0.5 * G * (m2 * (I1[0] + I1[4] + I1[8]) + m1 * (I2[0] + I2[4] + I2[8]));
    out[0] = -c0 / r - c1 / (r * r2) + 1.5 * G * q / (r2 * r2 * r);
    coef = c0 / (r * r2) + 3.0 * c1 / (r2 * r2 * r) - 7.5 * G * q / (r2 * r2 * r2 * r);
    for (i = 0; i < 3; ++i) {
        out[1 + i] = coef * g[i] + 3.0 * G * Mg[i] / (r2 * r2 * r);
    }
    /* w = I2 R^T g */
    for (i = 0; i < 3; ++i) {
        double t = 0.0;
        for (k = 0; k < 3; ++k) {
            t += RI2[3 * k + i] * g[k]; /* (R I2)^T g = I2 R^T g */
        }
        w[i] = t;
    }
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            dVdR[3 * i + j] = 3.0 * G * m1 / (r2 * r2 * r) * g[i] * w[j];
            out[4 + 3 * i + j] = dVdR[3 * i + j];
        }
    }
    pv[0] = pv[1] = pv[2] = 0.0;
    for (i = 0; i < 3; ++i) {
        const double a[3] = {R[i], R[3 + i], R[6 + i]};
        const double d[3] = {dVdR[i], dVdR[3 + i], dVdR[6 + i]};
        pv[0] += a[1] * d[2] - a[2] * d[1];
        pv[1] += a[2] * d[0] - a[0] * d[2];
        pv[2] += a[0] * d[1] - a[1] * d[0];
    }
    for (i = 0; i < 3; ++i) {
        out[13 + i] = pv[i];
        out[16 + i] = -(R[i] * pv[0] + R[3 + i] * pv[1] + R[6 + i] * pv[2]);
    }
}

static void cross(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

/* reduced F2BP equations in the body-1 frame:
 * Rdot = R hat(W2) - hat(W1) R, Pi1dot = Pi1 x W1 + {Pi1,V}, Pi2dot = Pi2 x W2 + {Pi2,V},
 * Gammadot = P / m + Gamma x W1, Pdot = P x W1 - dV/dGamma,
 * W1 = I1^-1 (Pi1 - Gamma x P), W2 = I2^-1 Pi2 */
void f2bp_test_mac_rhs(const double *z, const double *p, double *out)
{
    const double m = p[1] * p[2] / (p[1] + p[2]);
    const double *J1 = p + 21, *J2 = p + 30, *R = z;
    double pot[19], lam[3], gp[3], W1[3], W2[3], c[3];
    int i, j;
    f2bp_test_mac_potential(z, p, pot);
    cross(z + 15, z + 18, gp);
    for (i = 0; i < 3; ++i) {
        lam[i] = z[9 + i] - gp[i];
    }
    for (i = 0; i < 3; ++i) {
        W1[i] = J1[3 * i] * lam[0] + J1[3 * i + 1] * lam[1] + J1[3 * i + 2] * lam[2];
        W2[i] = J2[3 * i] * z[12] + J2[3 * i + 1] * z[13] + J2[3 * i + 2] * z[14];
    }
    /* (R hat(W2))_ij = (R_i x W2)_j on rows; (hat(W1) R)_:j = W1 x column j */
    for (i = 0; i < 3; ++i) {
        cross(R + 3 * i, W2, c);
        for (j = 0; j < 3; ++j) {
            out[3 * i + j] = c[j];
        }
    }
    for (j = 0; j < 3; ++j) {
        const double col[3] = {R[j], R[3 + j], R[6 + j]};
        cross(W1, col, c);
        for (i = 0; i < 3; ++i) {
            out[3 * i + j] -= c[i];
        }
    }
    cross(z + 9, W1, c);
    for (i = 0; i < 3; ++i) {
        out[9 + i] = c[i] + pot[13 + i];
    }
    cross(z + 12, W2, c);
    for (i = 0; i < 3; ++i) {
        out[12 + i] = c[i] + pot[16 + i];
    }
    cross(z + 15, W1, c);
    for (i = 0; i < 3; ++i) {
        out[15 + i] = z[18 + i] / m + c[i];
    }
    cross(z + 18, W1, c);
    for (i = 0; i < 3; ++i) {
        out[18 + i] = c[i] - pot[1 + i];
    }
}
"""


@pytest.fixture(scope="module")
def lib():
    return S.build_integrator_library("f2bp_test_problems", [("f2bp_test_problems.c", TEST_C)])


def fp(lib, name):
    return cabi.function_pointer(lib, name)


def run(stepper, t, dim=None):
    y = np.empty((t.size, dim or stepper.dim))
    status = stepper.advance(t, y)
    return status, y[: stepper.stats.nout]


# ---- exact solutions ------------------------------------------------------------------------


def kepler_exact(t, a, e, mu):
    """Planar Kepler ellipse with periapsis on +x at t = 0 (Kepler's equation by Newton)."""
    n = math.sqrt(mu / a**3)
    M = n * np.asarray(t)
    E = M.copy()
    for _ in range(50):
        E = E - (E - e * np.sin(E) - M) / (1 - e * np.cos(E))
    x = a * (np.cos(E) - e)
    y = a * math.sqrt(1 - e * e) * np.sin(E)
    Edot = n / (1 - e * np.cos(E))
    vx = -a * np.sin(E) * Edot
    vy = a * math.sqrt(1 - e * e) * np.cos(E) * Edot
    z = np.zeros_like(x)
    return np.stack([x, y, z, vx, vy, z], axis=-1)


def kepler_y0(a, e, mu):
    return np.array([a * (1 - e), 0, 0, 0, math.sqrt(mu / a * (1 + e) / (1 - e)), 0])


# ---- DOP853 ---------------------------------------------------------------------------------


def test_dop853_harmonic_oscillator(lib):
    w = 2.0
    t = np.linspace(0.0, 10.0, 101)
    st = S.Dop853(lib, fp(lib, "f2bp_test_osc"), [w], [1.0, 0.0], 0.0, rtol=1e-13, atol=1e-13,
                   t_end=t[-1])
    status, y = run(st, t)
    assert status == cabi.SUCCESS
    exact = np.c_[np.cos(w * t), -w * np.sin(w * t)]
    err = np.abs(y - exact).max()
    assert err < 2e-12, err


@pytest.mark.parametrize("e,bound", [(0.0, 2e-13), (0.5, 5e-12), (0.8, 5e-11)])
def test_dop853_kepler_ellipse(lib, e, bound):
    """One orbit at rtol = atol = 1e-14, all 257 (dense) outputs against Kepler's equation."""
    a, mu = 1.0, 1.0
    T = 2 * math.pi
    t = np.linspace(0.0, T, 257)
    st = S.Dop853(lib, fp(lib, "f2bp_test_kepler"), [mu], kepler_y0(a, e, mu), 0.0,
                   rtol=1e-14, atol=1e-14, t_end=t[-1])
    status, y = run(st, t)
    assert status == cabi.SUCCESS
    err = np.abs(y - kepler_exact(t, a, e, mu)).max()
    assert err < bound, err
    s = st.stats
    assert s.nsteps == s.naccept + s.nreject
    assert s.nout == t.size
    # energy -mu / (2a)
    r = np.linalg.norm(y[:, :3], axis=1)
    energy = 0.5 * np.sum(y[:, 3:] ** 2, axis=1) - mu / r
    assert np.abs(energy + 0.5).max() < 1e-12


def test_dop853_as_accurate_as_scipy(lib):
    """Same method as scipy's DOP853: the errors at equal tolerances are comparable."""
    solve_ivp = pytest.importorskip("scipy.integrate").solve_ivp
    a, e, mu = 1.0, 0.6, 1.0
    T = 2 * math.pi
    t = np.linspace(0, T, 65)
    y0 = kepler_y0(a, e, mu)
    ex = kepler_exact(t, a, e, mu)
    for tol in (1e-8, 1e-11, 1e-13):
        st = S.Dop853(lib, fp(lib, "f2bp_test_kepler"), [mu], y0, 0.0, rtol=tol, atol=tol,
                       t_end=T)
        _, y = run(st, t)
        def f(_t, u):
            return np.concatenate([u[3:], -mu * u[:3] / np.linalg.norm(u[:3]) ** 3])

        sol = solve_ivp(f, (0, T), y0, method="DOP853", rtol=tol, atol=tol, t_eval=t)
        ours, theirs = np.abs(y - ex).max(), np.abs(sol.y.T - ex).max()
        assert ours < 3 * theirs + 1e-14, (tol, ours, theirs)


def test_dop853_error_scales_with_tolerance(lib):
    a, e, mu = 1.0, 0.6, 1.0
    t = np.array([0.0, 2 * math.pi])
    errs = []
    for tol in (1e-6, 1e-8, 1e-10, 1e-12):
        st = S.Dop853(lib, fp(lib, "f2bp_test_kepler"), [mu], kepler_y0(a, e, mu), 0.0,
                       rtol=tol, atol=tol, t_end=t[-1])
        _, y = run(st, t)
        errs.append(np.abs(y[-1] - kepler_exact(t[-1], a, e, mu)).max())
    errs = np.array(errs)
    assert np.all(np.diff(np.log10(errs)) < -1.0), errs  # at least 10x per 100x in tolerance
    assert errs[-1] < 1e-9


def test_dop853_dense_output_off_step(lib):
    """Dense output at many times inside steps is as accurate as the step endpoints, and the
    steps do not depend on the output times (no clipping)."""
    a, e, mu = 1.0, 0.7, 1.0
    T = 2 * math.pi
    ptr = fp(lib, "f2bp_test_kepler")
    y0 = kepler_y0(a, e, mu)
    few = np.array([0.0, T])
    rng = np.random.default_rng(1)
    many = np.sort(np.concatenate([few, rng.uniform(0, T, 2000)]))
    st1 = S.Dop853(lib, ptr, [mu], y0, 0.0, rtol=1e-12, atol=1e-12, t_end=T)
    _, y1 = run(st1, few)
    st2 = S.Dop853(lib, ptr, [mu], y0, 0.0, rtol=1e-12, atol=1e-12, t_end=T)
    _, y2 = run(st2, many)
    assert st1.stats.nsteps == st2.stats.nsteps
    assert st1.stats.naccept == st2.stats.naccept
    np.testing.assert_array_equal(y1[-1], y2[-1])  # bit-identical trajectory
    err = np.abs(y2 - kepler_exact(many, a, e, mu)).max()
    # the interpolation error is negligible against the global error, which grows along the
    # orbit: the worst output is no worse than the (step-end) error at t = T
    err_end = np.abs(y1[-1] - kepler_exact(T, a, e, mu)).max()
    assert err < 1.5 * err_end, (err, err_end)
    assert err < 1e-9


def test_dop853_stats_sanity(lib):
    a, e, mu = 1.0, 0.5, 1.0
    T = 2 * math.pi
    st = S.Dop853(lib, fp(lib, "f2bp_test_kepler"), [mu], kepler_y0(a, e, mu), 0.0,
                   rtol=1e-10, atol=1e-10, t_end=T)
    run(st, np.array([T]))
    s = st.stats
    assert s.nsteps == s.naccept + s.nreject
    # f(y0), the initial-step probe, 11 stages per attempt, f(y_new) per accepted step and the
    # 3 dense-output stages of the one step that contains an output (the last)
    assert s.nfev == 2 + 11 * s.nsteps + s.naccept + 3
    assert s.t == T
    assert s.status == cabi.SUCCESS


def test_dop853_chunks_and_step_budgets_equal_one_call(lib):
    a, e, mu = 1.0, 0.6, 1.0
    T = 4 * math.pi
    ptr = fp(lib, "f2bp_test_kepler")
    y0 = kepler_y0(a, e, mu)
    t = np.linspace(0, T, 41)
    ref = S.Dop853(lib, ptr, [mu], y0, 0.0, rtol=1e-11, atol=1e-11, t_end=T)
    _, yref = run(ref, t)
    st = S.Dop853(lib, ptr, [mu], y0, 0.0, rtol=1e-11, atol=1e-11, t_end=T)
    y = np.empty((t.size, 6))
    ncalls = 0
    while st.stats.nout < t.size:
        k = st.stats.nout
        status = st.advance(t[k:k + 3], y[k:k + 3], step_limit=st.stats.nsteps + 7)
        assert status in (cabi.SUCCESS, cabi.MAX_STEPS)
        ncalls += 1
    assert ncalls > 20
    np.testing.assert_array_equal(y, yref)
    assert st.stats.nfev == ref.stats.nfev


def test_dop853_c_matches_numpy_port(lib):
    a, e, mu = 1.0, 0.6, 1.0
    T = 2 * math.pi
    y0 = kepler_y0(a, e, mu)
    t = np.linspace(0, T, 33)

    def f(y):
        r3 = np.linalg.norm(y[:3]) ** 3
        return np.concatenate([y[3:], -mu * y[:3] / r3])

    st = S.Dop853(lib, fp(lib, "f2bp_test_kepler"), [mu], y0, 0.0, rtol=1e-10, atol=1e-10,
                   t_end=T)
    _, yc = run(st, t)
    py = PS.PyDop853(f, y0, 0.0, rtol=1e-10, atol=1e-10, t_end=T)
    _, yp = run(py, t, dim=6)
    assert (st.stats.nfev, st.stats.nsteps, st.stats.nreject) == (
        py.stats.nfev, py.stats.nsteps, py.stats.nreject)
    assert np.abs(yc - yp).max() < 1e-12


def test_dop853_coefficients_match_scipy():
    scipy_coef = pytest.importorskip("scipy.integrate._ivp.dop853_coefficients")
    np.testing.assert_array_equal(PS.DOP853_A[:12], scipy_coef.A[:12])
    np.testing.assert_array_equal(PS.DOP853_A[13:], scipy_coef.A[13:])
    np.testing.assert_array_equal(PS.DOP853_B, scipy_coef.B)
    np.testing.assert_array_equal(PS.DOP853_ER, scipy_coef.E5[:12])
    np.testing.assert_array_equal(PS.DOP853_DD, scipy_coef.D)
    e3 = np.zeros(13)
    e3[:12] = PS.DOP853_B
    e3[[0, 8, 11]] -= PS.DOP853_BHH
    np.testing.assert_array_equal(e3, scipy_coef.E3)


def kepler21(y6):
    """A 6-dim Kepler state [r, v] in the Gamma, P slots of a 21-dim state."""
    y = np.zeros(contract.NSTATE)
    y[15:21] = y6
    return y


def floor_event(r_min):
    """The old min_sep stop: a terminal separation event, falling."""
    return S.EventSpec("separation", r_min, direction=-1, terminal=True)


def test_dop853_collision_keeps_partial_output(lib):
    """Radial infall from rest (r0 = 1, mu = 1), a terminal separation event at r = 0.05: the
    run stops at the analytic time of r = 0.05 (cycloid x = (1 + cos eta) / 2,
    t = (eta + sin eta) / (2 sqrt 2)), the outputs before it are kept and accurate."""
    t_coll = math.pi / (2 * math.sqrt(2))
    t = np.linspace(0, 2.0, 201)
    min_sep = 0.05
    eta = math.acos(2 * min_sep - 1)
    t_hit = (eta + math.sin(eta)) / (2 * math.sqrt(2))
    st = S.Dop853(lib, fp(lib, "f2bp_test_kepler21"), [1.0], kepler21([1.0, 0, 0, 0, 0, 0]),
                  0.0, rtol=1e-12, atol=1e-12, t_end=t[-1], events=[floor_event(min_sep)])
    status, y = run(st, t)
    assert status == cabi.EVENT
    n = st.stats.nout
    assert 0 < n < t.size
    assert t[n - 1] <= t_hit < t[n]
    r = np.linalg.norm(y[:, contract.GAMMA], axis=1)
    assert np.all(r >= min_sep)
    (hit,) = st.take_events()
    assert hit.index == 0 and hit.direction == -1
    assert abs(hit.t - t_hit) < 1e-9 * t_hit and t_hit < t_coll
    t_now, y_now = st.current()
    assert t_now == hit.t == st.stats.t
    np.testing.assert_array_equal(y_now, hit.y)
    assert abs(np.linalg.norm(y_now[contract.GAMMA]) - min_sep) < 1e-9
    # outputs are accurate: radial infall x(t) from the cycloid parametrisation
    eta = np.linspace(0, math.pi * 0.999, 20001)
    tt = (eta + np.sin(eta)) / (2 * math.sqrt(2))
    xx = 0.5 * (1 + np.cos(eta))
    np.testing.assert_allclose(y[:, 15], np.interp(t[:n], tt, xx), atol=1e-6)


@pytest.mark.parametrize("method,tol", [("dop853", 1e-10), ("dop853", 1e-14), ("gbs", 1e-12)])
def test_error_mask_restricts_the_error_norm(lib, method, tol):
    """A 42-dim state, z plus a copy with fast oscillators: with the error norm on the first
    21 components the steps (and the first 21 outputs) are those of the 21-dim run, bit for
    bit; without the mask the fast copy forces many more steps."""
    t = np.linspace(0.0, 3.0, 31)
    y21 = kepler21(kepler_y0(1.0, 0.4, 1.0))
    osc = np.zeros(contract.NSTATE)
    osc[:14] = np.tile([1.0, 0.0], 7)
    y42 = np.concatenate([y21, y21 + osc])
    p = [1.0, 30.0]
    cls = S.Dop853 if method == "dop853" else S.Gbs

    def go(y0, ptr, mask=None):
        st = cls(lib, fp(lib, ptr), p, y0, 0.0, rtol=tol, atol=tol, t_end=t[-1],
                 error_mask=mask)
        status, y = run(st, t)
        assert status == cabi.SUCCESS
        return y, st.stats

    ya, sa = go(y21, "f2bp_test_kepler21")
    mask = np.zeros(42, dtype=bool)
    mask[:21] = True
    yb, sb = go(y42, "f2bp_test_kepler42", mask)
    np.testing.assert_array_equal(yb[:, :21], ya)
    assert (sb.nsteps, sb.naccept, sb.nreject, sb.nfev) == (sa.nsteps, sa.naccept, sa.nreject,
                                                            sa.nfev)
    _, sc = go(y42, "f2bp_test_kepler42")
    assert sc.nsteps > 2 * sa.nsteps
    # a mask selecting nothing is rejected
    with pytest.raises(ValueError, match="error_mask"):
        cls(lib, fp(lib, "f2bp_test_kepler42"), p, y42, 0.0, rtol=tol, atol=tol,
            error_mask=np.zeros(42, dtype=bool))


def test_dop853_singularity_stops(lib):
    t = np.linspace(0, 2.0, 21)
    st = S.Dop853(lib, fp(lib, "f2bp_test_blowup"), [0.0], [1.0], 0.0, rtol=1e-10,
                   atol=1e-10, t_end=t[-1])
    status, y = run(st, t)
    assert status in (cabi.NONFINITE, cabi.STEP_TOO_SMALL)
    n = st.stats.nout
    assert 10 <= n <= 11  # t = 0, 0.1, ..., 0.9 lie before the singularity at t = 1
    np.testing.assert_allclose(y[:10, 0], 1 / (1 - t[:10]), rtol=1e-8)
    assert abs(st.stats.t - 1.0) < 1e-8  # stuck at the pole


def test_dop853_max_steps(lib):
    st = S.Dop853(lib, fp(lib, "f2bp_test_osc"), [1.0], [1.0, 0.0], 0.0, rtol=1e-12,
                   atol=1e-12, t_end=100.0)
    y = np.empty((2, 2))
    status = st.advance(np.array([0.0, 100.0]), y, step_limit=10)
    assert status == cabi.MAX_STEPS
    assert st.stats.nsteps == 10
    assert st.stats.nout == 1


# ---- RK4 ------------------------------------------------------------------------------------


def test_rk4_convergence_order(lib):
    a, e, mu = 1.0, 0.3, 1.0
    T = 2 * math.pi
    t = np.array([0.0, T / 2, T])
    errs = []
    for h in (T / 800, T / 1600, T / 3200):
        st = S.Rk4(lib, fp(lib, "f2bp_test_kepler"), [mu], kepler_y0(a, e, mu), 0.0, h=h)
        _, y = run(st, t)
        errs.append(np.abs(y - kepler_exact(t, a, e, mu)).max())
        assert st.stats.nsteps == round(T / h)
        assert st.stats.nfev == 4 * st.stats.nsteps
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(np.abs(np.log2(ratios) - 4) < 0.1), ratios


def test_rk4_output_rule(lib):
    """Outputs off the h grid: each interval gets ceil(dt / h) equal steps."""
    w = 1.0
    t = np.array([0.0, 0.25, 0.3, 1.0, 1.0, 2.05])
    h = 0.1
    st = S.Rk4(lib, fp(lib, "f2bp_test_osc"), [w], [1.0, 0.0], 0.0, h=h)
    _, y = run(st, t)
    expected = sum(max(1, math.ceil(d / h - 1e-9)) for d in np.diff(t) if d > 0)
    assert st.stats.nsteps == expected
    np.testing.assert_allclose(y[:, 0], np.cos(t), atol=1e-5)
    np.testing.assert_array_equal(y[3], y[4])
    # on-grid outputs: steps are exactly h
    st = S.Rk4(lib, fp(lib, "f2bp_test_osc"), [w], [1.0, 0.0], 0.0, h=0.01)
    run(st, np.arange(0, 101) * 0.01)
    assert st.stats.nsteps == 100


def test_rk4_c_matches_numpy_port_and_collision(lib):
    ptr = fp(lib, "f2bp_test_kepler21")
    t = np.linspace(0, 2.0, 41)

    def f(y):
        r3 = np.linalg.norm(y[contract.GAMMA]) ** 3
        return np.concatenate([np.zeros(15), y[contract.P], -y[contract.GAMMA] / r3])

    y0 = kepler21([1.0, 0, 0, 0, 0, 0])
    st = S.Rk4(lib, ptr, [1.0], y0, 0.0, h=1e-3, events=[floor_event(0.05)])
    sc, yc = run(st, t)
    py = PS.PyRK4(f, y0, 0.0, h=1e-3, events=[floor_event(0.05)])
    sp, yp = run(py, t, dim=21)
    assert sc == sp == cabi.EVENT
    assert st.stats.nout == py.stats.nout and st.stats.nsteps == py.stats.nsteps
    assert np.abs(yc - yp).max() < 1e-12
    assert np.all(np.linalg.norm(yc[:, contract.GAMMA], axis=1) >= 0.05)


# ---- splitting ------------------------------------------------------------------------------


def rotation(v):
    v = np.asarray(v, dtype=float)
    th = np.linalg.norm(v)
    k = v / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K


def mac_params(I1, I2, G=1.0, m1=1.0, m2=0.4):
    I1 = np.diag(I1) if np.ndim(I1) == 1 else np.asarray(I1, float)
    I2 = np.diag(I2) if np.ndim(I2) == 1 else np.asarray(I2, float)
    return np.concatenate([[G, m1, m2], I1.ravel(), I2.ravel(), np.linalg.inv(I1).ravel(),
                           np.linalg.inv(I2).ravel()])


def mac_state(p):
    """A bound, spin-orbit coupled state: |Gamma| stays within ~[2.5, 7] for t <= 5000."""
    R = rotation([0.3, -0.5, 0.8])
    G = np.array([4.0, 0.4, 0.2])
    m = p[1] * p[2] / (p[1] + p[2])
    d = np.cross([0.0, -0.15, 1.0], G)
    v = math.sqrt(p[0] * (p[1] + p[2]) / np.linalg.norm(G))  # circular speed
    P = m * v * d / np.linalg.norm(d)
    I1 = p[P_I1].reshape(3, 3)
    I2 = p[P_I2].reshape(3, 3)
    W1 = np.array([0.05, -0.1, 0.15])
    W2 = np.array([-0.15, 0.1, 0.2])
    Pi1 = I1 @ W1 + np.cross(G, P)
    Pi2 = I2 @ W2
    return np.concatenate([R.ravel(), Pi1, Pi2, G, P])


def mac_energy(z, p, lib_pot):
    m = p[1] * p[2] / (p[1] + p[2])
    J1 = p[P_I1_INV].reshape(3, 3)
    J2 = p[P_I2_INV].reshape(3, 3)
    lam = z[..., contract.PI1] - np.cross(z[..., contract.GAMMA], z[..., contract.P])
    T = (0.5 * np.einsum("...i,...i", z[..., contract.P], z[..., contract.P]) / m
         + 0.5 * np.einsum("...i,ij,...j", lam, J1, lam)
         + 0.5 * np.einsum("...i,ij,...j", z[..., contract.PI2], J2, z[..., contract.PI2]))
    V = np.array([lib_pot(zz)[0] for zz in np.atleast_2d(z)])
    return T + V


def casimir(z):
    R = z[..., contract.R].reshape(z.shape[:-1] + (3, 3))
    tot = z[..., contract.PI1] + np.einsum("...ij,...j->...i", R, z[..., contract.PI2])
    return np.einsum("...i,...i", tot, tot)


@pytest.fixture(scope="module")
def mac(lib):
    import ctypes

    pot_c = lib.f2bp_test_mac_potential
    pot_c.argtypes = [ctypes.c_void_p] * 3
    pot_c.restype = None

    def pot(z, p):
        z = np.ascontiguousarray(z, dtype=float)
        out = np.empty(19)
        pot_c(z.ctypes.data, p.ctypes.data, out.ctypes.data)
        return out

    return pot


def test_mac_potential_derivatives(lib, mac):
    """Hand-written test potential: gradients by central differences, and the bracket terms
    are the torques of the inertial formulation (left-invariance)."""
    p = mac_params((0.3, 0.4, 0.5), (0.2, 0.25, 0.33))
    z = mac_state(p)
    out = mac(z, p)
    eps = 1e-6
    for idx, k in [(15 + i, 1 + i) for i in range(3)] + [(i, 4 + i) for i in range(9)]:
        zp, zm = z.copy(), z.copy()
        zp[idx] += eps
        zm[idx] -= eps
        num = (mac(zp, p)[0] - mac(zm, p)[0]) / (2 * eps)
        # measured: <= 8.2e-12 (central differences, eps = 1e-6)
        assert abs(num - out[k]) < 5e-11 * max(1, abs(out[k]))
    # {Pi1,V} = -d/de V(exp(-e xi) Gamma, exp(-e xi) R) ... i.e. xi . (torque) identity:
    # d/de V(Q(e)^T Gamma, Q(e)^T R) at e = 0 with Q = exp(e hat(xi)) equals
    # -xi . (Gamma x dV/dGamma + {Pi1,V})
    R = z[contract.R].reshape(3, 3)
    for xi in np.eye(3):
        def V_at(e, xi=xi):
            Q = rotation(xi * e) if e != 0 else np.eye(3)
            zz = z.copy()
            zz[contract.R] = (Q.T @ R).ravel()
            zz[contract.GAMMA] = Q.T @ z[contract.GAMMA]
            return mac(zz, p)[0]
        num = (V_at(eps) - V_at(-eps)) / (2 * eps)
        ana = -xi @ (np.cross(z[contract.GAMMA], out[DV_DGAMMA]) + out[PI1_V])
        assert abs(num - ana) < 5e-12  # measured <= 1.4e-12 (|ana| 9e-6 .. 1.8e-4)


def _splitting(lib, p, z0, h, order, t, **kw):
    st = S.Splitting(lib, fp(lib, "f2bp_test_mac_potential"), p, z0, 0.0, h=h, order=order, **kw)
    status, y = run(st, t)
    assert status == cabi.SUCCESS
    return st, y


def _reference(lib, p, z0, t):
    st = S.Dop853(lib, fp(lib, "f2bp_test_mac_rhs"), p, z0, 0.0, rtol=1e-13, atol=1e-13,
                   t_end=t[-1])
    status, y = run(st, t)
    assert status == cabi.SUCCESS
    return y


@pytest.mark.parametrize("I1", [(0.3, 0.4, 0.5), "full"])
@pytest.mark.parametrize("order,hs,ratio", [(2, (0.2, 0.1, 0.05), 4.0),
                                            (4, (0.4, 0.2, 0.1), 16.0)])
def test_splitting_convergence_order(lib, I1, order, hs, ratio):
    if I1 == "full":
        Q = rotation([0.4, 0.1, -0.7])
        I1 = Q @ np.diag([0.3, 0.4, 0.5]) @ Q.T
    p = mac_params(I1, (0.2, 0.25, 0.33))
    z0 = mac_state(p)
    t = np.array([0.0, 4.0])
    ref = _reference(lib, p, z0, t)[-1]
    errs = []
    for h in hs:
        _, y = _splitting(lib, p, z0, h, order, t)
        errs.append(np.abs(y[-1, :21] - ref).max())
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(np.abs(np.log2(ratios) - math.log2(ratio)) < 0.25), (errs, ratios)


def test_splitting_structure_long_run(lib, mac):
    """Long run: R stays on SO(3) to round-off, the Casimir (total angular momentum) is
    conserved to round-off, the energy error stays bounded (no drift).  Smaller bodies than in
    the other tests: weak spin-orbit coupling keeps this 5000-time-unit run regular (with the
    larger bodies the motion is chaotic, with close approaches)."""
    p = mac_params((0.1, 0.13, 0.17), (0.06, 0.075, 0.1))
    z0 = mac_state(p)
    h = 0.05
    t = np.arange(0, 20001) * 0.25  # 100000 steps
    st, y = _splitting(lib, p, z0, h, 2, t)
    assert st.stats.nsteps == 100000
    assert st.stats.nfev == 100001  # one potential evaluation per step (cached force)
    z = y[:, :21]
    R = z[:, contract.R].reshape(-1, 3, 3)
    orth = np.abs(np.einsum("nki,nkj->nij", R, R) - np.eye(3)).max()
    assert orth < 2e-15, orth
    R1 = y[:, 21:].reshape(-1, 3, 3)
    assert np.abs(np.einsum("nki,nkj->nij", R1, R1) - np.eye(3)).max() < 2e-15
    C = casimir(z)
    assert np.abs(C / C[0] - 1).max() < 1e-12
    sel = slice(None, None, 50)
    E = mac_energy(z[sel], p, lambda zz: mac(zz, p))
    dE = np.abs(E / E[0] - 1)
    first, last = dE[: dE.size // 10].max(), dE[-dE.size // 10:].max()
    assert dE.max() < 3e-3  # O(h^2) energy error (h = 0.05, orbital period ~ 30)
    assert last < 3 * first  # bounded, no secular drift


def test_splitting_c_matches_numpy_port(lib, mac):
    Q = rotation([0.4, 0.1, -0.7])
    p = mac_params(Q @ np.diag([0.3, 0.4, 0.5]) @ Q.T, (0.2, 0.25, 0.33))
    z0 = mac_state(p)
    R1_0 = rotation([0.2, 0.2, 0.1])
    t = np.linspace(0, 2.0, 11)
    for order in (2, 4):
        st, yc = _splitting(lib, p, z0, 0.05, order, t, R1_0=R1_0)
        py = PS.PySplitting(lambda z: mac(z, p), p, z0, 0.0, h=0.05, order=order, R1_0=R1_0)
        status, yp = run(py, t)
        assert status == cabi.SUCCESS
        assert py.stats.nfev == st.stats.nfev
        assert np.abs(yc - yp).max() < 1e-12
        np.testing.assert_allclose(yc[0, 21:], R1_0.ravel(), atol=1e-15)
        np.testing.assert_allclose(yc[0, :21], z0, atol=1e-14)


def test_splitting_reconstructs_R1(lib):
    """R1 of the splitting agrees with the attitude integrated with DOP853 from
    dR1/dt = R1 hat(Omega1)."""
    p = mac_params((0.3, 0.4, 0.5), (0.2, 0.25, 0.33))
    z0 = mac_state(p)
    t = np.array([0.0, 2.0])
    _, y = _splitting(lib, p, z0, 0.002, 4, t)
    # integrate R1 with the numpy port of DOP853 on the augmented system
    import ctypes

    rhs_c = lib.f2bp_test_mac_rhs
    rhs_c.argtypes = [ctypes.c_void_p] * 3
    rhs_c.restype = None

    def f(yy):
        z = np.ascontiguousarray(yy[:21])
        out = np.empty(21)
        rhs_c(z.ctypes.data, p.ctypes.data, out.ctypes.data)
        lam = z[contract.PI1] - np.cross(z[contract.GAMMA], z[contract.P])
        W1 = p[P_I1_INV].reshape(3, 3) @ lam
        return np.concatenate([out, np.cross(yy[21:].reshape(3, 3), W1).ravel()])

    st = PS.PyDop853(f, np.concatenate([z0, np.eye(3).ravel()]), 0.0, rtol=1e-12, atol=1e-12,
                    t_end=2.0)
    _, yr = run(st, t, dim=30)
    assert np.abs(y[-1] - yr[-1]).max() < 1e-9


def test_splitting_collision(lib):
    p = mac_params((0.3, 0.4, 0.5), (0.2, 0.25, 0.33))
    z0 = mac_state(p)
    z0[contract.P] *= 0.05  # almost radial fall
    t = np.linspace(0, 20, 201)
    st = S.Splitting(lib, fp(lib, "f2bp_test_mac_potential"), p, z0, 0.0, h=0.01,
                     events=[floor_event(1.5)])
    status, y = run(st, t)
    assert status == cabi.EVENT
    assert 0 < st.stats.nout < t.size
    assert np.all(np.linalg.norm(y[:, contract.GAMMA], axis=1) >= 1.5)


# ---- building blocks ------------------------------------------------------------------------


def test_sym3_eigen(lib):
    rng = np.random.default_rng(3)
    for _ in range(50):
        M = rng.normal(size=(3, 3))
        A = M @ M.T + 0.1 * np.eye(3)
        d = np.empty(3)
        Q = np.empty((3, 3))
        A = np.ascontiguousarray(A)
        lib.f2bp_sym3_eigen(A.ctypes.data, d.ctypes.data, Q.ctypes.data)
        assert np.abs(Q @ np.diag(d) @ Q.T - A).max() < 1e-14 * np.abs(A).max() * 10
        assert np.abs(Q.T @ Q - np.eye(3)).max() < 1e-14
        assert np.linalg.det(Q) > 0
        np.testing.assert_allclose(np.sort(d), np.linalg.eigvalsh(A), rtol=1e-13)
        dp, Qp = PS.sym3_eigen(A)
        assert np.abs(dp - d).max() < 1e-14 and np.abs(Qp - Q).max() < 1e-14
    A = np.ascontiguousarray(np.diag([3.0, 1.0, 2.0]))
    lib.f2bp_sym3_eigen(A.ctypes.data, d.ctypes.data, Q.ctypes.data)
    np.testing.assert_array_equal(Q, np.eye(3))
    np.testing.assert_array_equal(d, [3.0, 1.0, 2.0])


def test_integrators_compile_pedantic(tmp_path):
    """Every C source of the steppers compiles with -std=c99 -pedantic -Wall -Wextra -Werror,
    and exports only f2bp_-prefixed symbols."""
    cc = cbuild.find_compiler()
    sources, headers = S.integrator_sources()
    assert {"f2bp_dop853.c", "f2bp_gbs.c", "f2bp_rk4.c", "f2bp_splitting.c"} <= {
        name for name, _ in sources}
    for name, text in [*headers, S.contract_header()]:
        (tmp_path / name).write_text(text)
    names = []
    for name, _ in sources:
        obj = tmp_path / (name + ".o")
        res = subprocess.run(
            [*cc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2",
             "-I", str(tmp_path), "-c", str(S.CSRC / name), "-o", str(obj)],
            capture_output=True, text=True,
        )
        assert res.returncode == 0, (name, res.stderr)
        nm = shutil.which("nm")
        if nm:
            out = subprocess.run([nm, "-g", "--defined-only", str(obj)],
                                 capture_output=True, text=True).stdout
            names += [line.split()[-1] for line in out.splitlines() if line.strip()]
    if shutil.which("nm"):
        assert names and all(n.lstrip("_").startswith("f2bp_") for n in names), names


def test_cbuild_cache_and_errors(tmp_path, monkeypatch):
    monkeypatch.setenv("F2BP_SYM_CACHE", str(tmp_path / "cache"))
    src = [("ok.c", "int f2bp_cbuild_probe(void);\nint f2bp_cbuild_probe(void) { return 42; }\n")]
    p1 = cbuild.build_shared_library("probe", src)
    mtime = p1.stat().st_mtime_ns
    p2 = cbuild.build_shared_library("probe", src)
    assert p1 == p2 and p2.stat().st_mtime_ns == mtime
    assert p1.parent == tmp_path / "cache"
    assert cbuild.load_library(p1).f2bp_cbuild_probe() == 42
    # a change in the source or the flags gives a new library
    src2 = [("ok.c", src[0][1].replace("42", "43"))]
    assert cbuild.build_shared_library("probe", src2) != p1
    assert cbuild.build_shared_library("probe", src, extra_flags=["-DX=1"]) != p1
    assert not list((tmp_path / "cache").glob(".probe-*"))  # temporary dirs removed
    # compiler errors are raised with the compiler's output
    with pytest.raises(cbuild.CompilerError) as exc:
        cbuild.build_shared_library("bad", [("bad.c", "int f(void) { return undeclared_x; }\n")])
    assert "undeclared_x" in str(exc.value) and "bad.c" in str(exc.value)
    # no compiler
    monkeypatch.setenv("CC", "/nonexistent/cc-f2bp")
    with pytest.raises(cbuild.CompilerNotFoundError):
        cbuild.build_shared_library("probe", src)


# ---- chunked runs (step budgets) --------------------------------------------------------------


def _chunked(make, t, budget):
    """Run a fresh stepper over t as simulate does: repeated calls with the outputs not yet
    written and a step budget of `budget` steps per call.  Returns (outputs, stats, number of
    calls that ended between two output times)."""
    st = make()
    y = np.empty((t.size, st.dim))
    inside = 0
    while st.stats.nout < t.size:
        k = st.stats.nout
        status = st.advance(t[k:], y[k:], step_limit=st.stats.nsteps + budget)
        assert status in (cabi.SUCCESS, cabi.MAX_STEPS)
        if status == cabi.MAX_STEPS and st.stats.t not in t:
            inside += 1
    return y, st.stats, inside


@pytest.mark.parametrize("method", ["rk4", "splitting2", "splitting4", "dop853_plain",
                                    "dop853_compensated"])
def test_chunk_boundaries_do_not_change_results(lib, method):
    """The same run in one call, in budgets of 7 steps and of 1000 steps: bit-identical
    outputs and statistics (the fixed-step grid of an output interval is kept across calls)."""
    t = np.arange(0, 31) * 0.137  # 14 (rk4, splitting) steps per output interval at h = 0.01
    if method == "rk4":
        y0 = kepler_y0(1.0, 0.5, 1.0)

        def make():
            return S.Rk4(lib, fp(lib, "f2bp_test_kepler"), [1.0], y0, 0.0, h=0.01)
    elif method.startswith("splitting"):
        Q = rotation([0.4, 0.1, -0.7])
        p = mac_params(Q @ np.diag([0.3, 0.4, 0.5]) @ Q.T, (0.2, 0.25, 0.33))
        z0 = mac_state(p)
        order = int(method[-1])

        def make():
            return S.Splitting(lib, fp(lib, "f2bp_test_mac_potential"), p, z0, 0.0, h=0.01,
                                order=order)
    else:
        y0 = kepler_y0(1.0, 0.5, 1.0)
        mode = method.split("_")[1]

        def make():
            return S.Dop853(lib, fp(lib, "f2bp_test_kepler"), [1.0], y0, 0.0, rtol=1e-14,
                            atol=1e-14, t_end=t[-1], precision=mode)

    y1, s1, _ = _chunked(make, t, 10**9)
    for budget in (7, 1000):
        y, s, inside = _chunked(make, t, budget)
        np.testing.assert_array_equal(y, y1)
        assert (s.nfev, s.nsteps, s.naccept, s.nreject, s.t) == (
            s1.nfev, s1.nsteps, s1.naccept, s1.nreject, s1.t)
        if budget == 7:
            assert inside >= 5  # calls that ended in the middle of an output interval

