"""The Hairer-Ostermann dense output of GBS with the ``"odex"`` step-number sequence
(n_j = 4j - 2; Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.9, "Dense output"): its error
estimate enters the step-size control, so the steps do not depend on the output times; checked
against independent references (exact Kepler solutions, dop853 at 1e-15 on the Didymos
scenario) and by the order of the interpolant (error against the exact solution vs H)."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from oracles import analytic
from oracles.kepler_c import kepler_source

import f2bp_sym
from f2bp_sym import contract
from f2bp_sym.runtime.app.scenario import load_scenario
from f2bp_sym.runtime.core import cabi
from f2bp_sym.runtime.core import steppers as S

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)

KEPLER_C = kepler_source("f2bp_gbsd_test_kepler")


@pytest.fixture(scope="module")
def kep():
    lib = S.build_integrator_library("f2bp_test_gbsd", [("f2bp_gbsd_test_kepler.c", KEPLER_C)])
    return lib, cabi.function_pointer(lib, "f2bp_gbsd_test_kepler")


def eccentric_y0(e: float) -> np.ndarray:
    # periapsis at r = 1 - e on the x axis, a = 1, mu = 1, inclined
    rp, vp = 1.0 - e, math.sqrt((1.0 + e) / (1.0 - e))
    c, s = math.cos(0.4), math.sin(0.4)
    return np.array([rp, 0.0, 0.0, 0.0, vp * c, vp * s])


def circular(phase: float) -> np.ndarray:
    return np.array([math.cos(phase), math.sin(phase), 0.0, -math.sin(phase), math.cos(phase),
                     0.0])


def stepper(kep, y0, t_end, tol):
    lib, fn = kep
    return S.Gbs(lib, fn, [1.0], y0, 0.0, rtol=tol, atol=tol, t_end=t_end, sequence="odex")


@pytest.mark.parametrize("tol", [1e-9, 1e-13])
def test_steps_do_not_depend_on_the_output_grid(kep, tol):
    """e = 0.6, 5 orbits: the same steps, rejections, evaluations and the bitwise same final
    state with no output inside the run, one, and 2001 outputs (romberg: 238 steps with the
    2001 outputs instead of 59 at 1e-9)."""
    y0, t_end = eccentric_y0(0.6), 5 * 2 * math.pi
    runs = []
    for t in (np.array([t_end]), np.array([1.234, t_end]), np.linspace(0.0, t_end, 2001)):
        st = stepper(kep, y0, t_end, tol)
        y = np.empty((t.size, 6))
        assert st.advance(t, y) == cabi.SUCCESS
        s = st.stats
        runs.append(((s.nsteps, s.nreject, s.nfev), y[-1].copy()))
    for stats, yend in runs[1:]:
        assert stats == runs[0][0]
        np.testing.assert_array_equal(yend, runs[0][1])
    assert runs[0][0][0] < 2001 / 5  # few, long steps


def didymos(orbits: float, outputs_per_orbit: int):
    sc = load_scenario("didymos", overrides={"time.duration": float(orbits),
                                             "time.outputs_per_orbit": int(outputs_per_orbit)})
    z0, params, t_eval, _ = sc.build()
    return np.asarray(z0, float), params, np.asarray(t_eval, float)


def block_rel_err(z, ref):
    """max over the state blocks of |z_b - ref_b| / |ref_b| (2-norms), per row."""
    out = np.zeros(z.shape[0])
    for sl in (contract.R, contract.PI1, contract.PI2, contract.GAMMA, contract.P):
        out = np.maximum(out, np.linalg.norm(z[:, sl] - ref[:, sl], axis=1)
                         / np.linalg.norm(ref[:, sl], axis=1))
    return out


def test_didymos_steps_independent_and_dense_output_against_dop853():
    """Didymos, 2 orbits: the same steps with 2 and 401 output times (bitwise final state), and
    the dense output at the 401 times against dop853 at rtol = atol = 1e-15: the largest
    block-relative difference falls with the tolerance and is within 100 x tol (the global
    error of 2 orbits included; measured 3.5e-8, 1.8e-10, 6.1e-13 at 1e-9, 1e-11, 1e-13 with
    46, 50, 63 steps; romberg cuts its steps at the outputs: 131, 253, 412 steps)."""
    z0, P, t_eval = didymos(2, 200)
    ref = f2bp_sym.simulate(z0, P, t_eval, method="dop853", rtol=1e-15, atol=1e-15).z
    errs = []
    for tol in (1e-9, 1e-11, 1e-13):
        dense = f2bp_sym.simulate(z0, P, t_eval, method="gbs", rtol=tol, atol=tol,
                                  sequence="odex")
        ends = f2bp_sym.simulate(z0, P, t_eval[[0, -1]], method="gbs", rtol=tol, atol=tol,
                                 sequence="odex")
        assert (dense.nsteps, dense.nfev) == (ends.nsteps, ends.nfev)
        np.testing.assert_array_equal(dense.z[-1], ends.z[-1])
        assert dense.nsteps < t_eval.size / 4
        errs.append(block_rel_err(np.asarray(dense.z), np.asarray(ref)).max())
    assert errs[0] < 100 * 1e-9 and errs[1] < 100 * 1e-11 and errs[2] < 100 * 1e-13, errs
    assert errs[0] > 30 * errs[1] > 30 * 30 * errs[2], errs


def local_dense_error(kep, tol, e=0.6, orbits=3):
    """Largest error of the dense output between step ends, against the exact solution from the
    step's start, in the step control's norm (RMS of err / (atol + rtol max(|y0|, |y1|)))."""
    y0 = eccentric_y0(e)
    t_end = orbits * 2 * math.pi
    st = stepper(kep, y0, t_end, tol)
    y = np.empty((1, 6))
    tp, yp = st.current()
    theta = np.array([0.1, 0.25, 0.4, 0.5, 0.6, 0.75, 0.9])
    worst = 0.0
    while True:
        status = st.advance(np.array([t_end]), y, step_limit=st.stats.nsteps + 1)
        t, yc = st.current()
        if t != tp:
            ti = tp + theta * (t - tp)
            yd = np.empty((ti.size, 6))
            # outputs inside the last step: interpolation only, no step
            nsteps = st.stats.nsteps
            assert st.advance(ti, yd, step_limit=nsteps) == cabi.SUCCESS
            assert st.stats.nsteps == nsteps
            pos, vel = analytic.kepler(yp[:3], yp[3:], 1.0, ti - tp)
            ex = np.concatenate([pos, vel], axis=1)
            sk = tol + tol * np.maximum(np.abs(yp), np.abs(yc))
            worst = max(worst, float(np.sqrt(np.mean(((yd - ex) / sk) ** 2, axis=1)).max()))
        tp, yp = t, yc
        if status == cabi.SUCCESS:
            return worst
        assert status == cabi.MAX_STEPS
        assert st.stats.nsteps < 400  # measured <= 164 (tol 1e-15): long steps


@pytest.mark.parametrize("tol", [1e-8, 1e-11, 1e-14])
def test_dense_output_local_error_within_tolerance(kep, tol):
    """Between the step ends the interpolant's error is of the size of the tolerance: <= 4 in
    the step control's norm (measured 0.30, 1.6, 1.4 at 1e-8, 1e-11, 1e-14; with the
    interpolant of degree 2k + 1 (mu = 2k - 3) and its estimate: 4 .. 29)."""
    assert local_dense_error(kep, tol) < 4.0


def test_dense_output_error_scales_with_tolerance(kep):
    """Circular orbit, 2 orbits, 997 outputs against the exact rotation: the largest error
    falls with the tolerance and stays within 30 x tol (the global error of 12 .. 19 steps
    included; measured 1.0e-7, 7.7e-10, 5.2e-12, 1.9e-13 at 1e-8, 1e-10, 1e-12, 1e-14)."""
    t_end = 2 * 2 * math.pi
    t = np.linspace(0.0, t_end, 997)
    exact = np.array([circular(ti) for ti in t])
    errs = []
    for tol in (1e-8, 1e-10, 1e-12, 1e-14):
        st = stepper(kep, circular(0.0), t_end, tol)
        y = np.empty((t.size, 6))
        assert st.advance(t, y) == cabi.SUCCESS
        errs.append(float(np.abs(y - exact).max()))
        assert errs[-1] < 30 * tol, (tol, errs)
    assert all(a > 10 * b for a, b in zip(errs, errs[1:], strict=False)), errs


@pytest.mark.parametrize("k", [2, 3, 4])
def test_interpolant_has_order_2k_minus_1(kep, k):
    """One odex step of column k from an e = 0.3 Kepler state: the interpolant's error at
    theta = 0.3, 0.7 against the exact solution falls like H^(2k) (local error of an
    interpolant of order 2k - 1: Hairer & Ostermann's result for mu >= 2k - 4); measured slopes
    4.0, 6.0, 8.2 in log2 per halving of H."""
    lib, fn = kep
    y0 = eccentric_y0(0.3)
    Hs = [0.4, 0.2, 0.1] if k == 4 else [0.4, 0.2, 0.1, 0.05]
    errs = []
    for H in Hs:
        e = 0.0
        for th in (0.3, 0.7):
            yd, nfev = S.gbs_dense_step(lib, fn, [1.0], y0, H, k, th)
            pos, vel = analytic.kepler(y0[:3], y0[3:], 1.0, np.array([th * H]))
            e = max(e, float(np.abs(np.concatenate([yd[:3] - pos[0], yd[3:] - vel[0]])).max()))
        errs.append(e)
    assert nfev == 1 + sum(4 * j - 3 for j in range(1, k + 1)) + 1
    slopes = [math.log2(a / b) for a, b in zip(errs, errs[1:], strict=False)]
    assert min(slopes[1:]) > 2 * k - 0.3, slopes
    assert max(slopes) < 2 * k + 1.0, slopes  # not of the step's order 2k + 1


def test_dense_step_refuses_bad_input(kep):
    lib, fn = kep
    with pytest.raises(ValueError, match="theta"):
        S.gbs_dense_step(lib, fn, [1.0], eccentric_y0(0.3), 0.1, 3, 1.5)
    with pytest.raises(ValueError, match="k = 11"):
        S.gbs_dense_step(lib, fn, [1.0], eccentric_y0(0.3), 0.1, 11, 0.5)
