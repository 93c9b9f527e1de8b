"""GBS extrapolation (method "gbs", C stepper f2bp_gbs_run) against independent references:
Kepler orbits (exact solutions), dop853 at tight tolerance on the triaxial_eccentric scenario,
conservation of energy and Casimir, chunk independence, input errors and collisions."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from oracles import analytic
from oracles.kepler_c import kepler_source

from f2bp_sym import contract
from f2bp_sym.runtime.core import cabi
from f2bp_sym.runtime.core import steppers as S
from f2bp_sym.runtime.core.errors import F2BPInputError

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)

KEPLER_C = kepler_source("f2bp_gbs_test_kepler")
SEQS = ("bulirsch", "harmonic", "romberg")


@pytest.fixture(scope="module")
def lib():
    return S.build_integrator_library("f2bp_test_gbs", [("f2bp_gbs_test_kepler.c", KEPLER_C)])


def gbs(lib, y0, t_end, tol, seq="bulirsch"):
    return S.Gbs(lib, cabi.function_pointer(lib, "f2bp_gbs_test_kepler"), [1.0], y0, 0.0,
                 rtol=tol, atol=tol, t_end=t_end, sequence=seq)


def circular(a, phase):
    v = math.sqrt(1.0 / a)
    return np.array([a * math.cos(phase), a * math.sin(phase), 0.0,
                     -v * math.sin(phase), v * math.cos(phase), 0.0])


def eccentric_y0(e=0.6):
    # periapsis at r = 1 - e on the x axis, a = 1, mu = 1, inclined
    rp, vp = 1.0 - e, math.sqrt((1.0 + e) / (1.0 - e))
    c, s = math.cos(0.4), math.sin(0.4)
    return np.array([rp, 0.0, 0.0, 0.0, vp * c, vp * s])


@pytest.mark.parametrize("seq", [
    "bulirsch", "romberg",
    pytest.param("harmonic", marks=pytest.mark.xfail(
        strict=True, reason="measured 1.7e-11: round-off amplified by the extrapolation")),
])
def test_circular_kepler_final_state(lib, seq):
    """20 circular orbits (exact solution: a rotation) at rtol = 1e-15 (harmonic: 1e-14, whose
    extrapolation amplifies round-off most): the final state (a step end) against the exact
    solution, with few long steps."""
    tol = 1e-14 if seq == "harmonic" else 1e-15
    a, ph = 1.3, 0.7
    n = a ** -1.5
    t_end = 20 * 2 * math.pi / n
    st = gbs(lib, circular(a, ph), t_end, tol, seq)
    y = np.empty((2, 6))
    assert st.advance(np.array([0.0, t_end]), y) == cabi.SUCCESS
    err = np.abs(y[-1, :3] - circular(a, ph + n * t_end)[:3]).max() / a
    assert err < 1e-11, (seq, err)
    assert st.stats.nsteps < 20 * 12  # few, long steps


def dense_error(lib, seq, hmax):
    t_end = 2 * 2 * math.pi
    t = np.linspace(0.0, t_end, 997)
    st = gbs(lib, circular(1.0, 0.0), t_end, 1e-15, seq)
    st.hmax = hmax
    y = np.empty((t.size, 6))
    assert st.advance(t, y) == cabi.SUCCESS
    exact = np.array([circular(1.0, ti) for ti in t])
    return np.abs(y[:, :3] - exact[:, :3]).max()


@pytest.mark.parametrize("seq,bound", [("bulirsch", 1e-11), ("romberg", 1e-11),
                                       ("harmonic", 3e-10)])
def test_dense_output_accuracy(lib, seq, bound):
    """The dense output on a circular orbit, steps capped at 0.25 rad (measured before the
    dense-output step limit: 5e-13 bulirsch, 9e-14 romberg, 7e-11 harmonic)."""
    assert dense_error(lib, seq, 0.25) < bound


@pytest.mark.parametrize("seq", SEQS)
def test_dense_output_between_long_steps(lib, seq):
    """Outputs between step ends with long steps (circular orbit, rtol = atol = 1e-13, 4 orbits,
    100 outputs per orbit; without outputs the steps are ~0.7 rad): the dense output is kept
    accurate by its error estimate (shorter steps or landing on the output when the estimate
    is above the tolerance).  Before: ~1e-8 between step ends.  Bound: 100 x rtol x orbits
    against the exact solution (measured 1.8e-12 bulirsch, 7e-14 romberg, 7e-12 harmonic; the
    step ends alone: 8e-12, 2e-12, 2e-12)."""
    tol, t_end = 1e-13, 4 * 2 * math.pi
    t = np.linspace(0.0, t_end, 401)
    st = gbs(lib, circular(1.0, 0.0), t_end, tol, seq)
    y = np.empty((t.size, 6))
    assert st.advance(t, y) == cabi.SUCCESS
    exact = np.array([circular(1.0, ti) for ti in t])
    assert np.abs(y - exact).max() < 100 * tol * 4
    assert st.stats.nsteps < t.size  # not one step per output


@pytest.mark.parametrize("seq", SEQS)
def test_eccentric_kepler_against_analytic(lib, seq):
    """e = 0.6: 5 orbits at rtol 1e-13 against the analytic solution (Kepler's equation) at
    the orbit ends (periapsis passages, inside steps: dense output).

    Bound 1e-9: the tolerance is per step (local error <= rtol |y|, checked in
    test_local_errors_within_tolerance), and on a Kepler orbit a local energy error made near
    periapsis grows linearly into an along-track error: at the end it is amplified by
    ~ 3 n (T - t_i) v_p^2 ~ 400 (position) to ~1000 (velocity, at periapsis), so ~90 steps at
    the tolerance allow ~1e-8; with local extrapolation the local errors are ~0.01 of it.
    Measured 1.1e-10 bulirsch, 2.2e-11 romberg, 2.8e-10 harmonic (dop853: 4e-11).  Before the
    fix (estimate of the last column, dense output from long steps): 2.7e-8, 3.6e-5, 3.3e-9.
    100 x rtol x orbits = 5e-11 is met by romberg only."""
    y0 = eccentric_y0()
    t_end = 5 * 2 * math.pi
    t = np.linspace(0.0, t_end, 6)
    st = gbs(lib, y0, t_end, 1e-13, seq)
    y = np.empty((t.size, 6))
    assert st.advance(t, y) == cabi.SUCCESS
    pos, vel = analytic.kepler(y0[:3], y0[3:], 1.0, t)
    assert np.abs(y[:, :3] - pos).max() < 1e-9
    assert np.abs(y[:, 3:] - vel).max() < 1e-9


@pytest.mark.parametrize("tol", [1e-11, 1e-13])
@pytest.mark.parametrize("seq", SEQS)
def test_local_errors_within_tolerance(lib, seq, tol):
    """The step control itself: every step of 5 orbits at e = 0.6, against the analytic
    solution started from the step's initial state, in the step control's norm (RMS of the
    error / (atol + rtol max(|y0|, |y1|))) is <= 1.5 (the error estimate is an estimate:
    measured max 1.17 harmonic at 1e-11, 0.63 bulirsch, 0.22 romberg).  Before the fix 2.9
    (bulirsch, 1e-13): the estimate ||T_kk - T_k,k-1|| of the last column was taken outside
    the asymptotic regime of the extrapolation, where T_kk is no better than T_k,k-1."""
    y0 = eccentric_y0()
    t_end = 5 * 2 * math.pi
    st = gbs(lib, y0, t_end, tol, seq)
    y = np.empty((1, 6))
    tp, yp = st.current()
    worst = 0.0
    while True:
        status = st.advance(np.array([t_end]), y, step_limit=st.stats.nsteps + 1)
        t, yc = st.current()
        if t != tp:
            pos, vel = analytic.kepler(yp[:3], yp[3:], 1.0, np.array([t - tp]))
            ex = np.concatenate([pos[0], vel[0]])
            sk = tol + tol * np.maximum(np.abs(yp), np.abs(ex))
            worst = max(worst, math.sqrt(np.mean(((yc - ex) / sk) ** 2)))
        tp, yp = t, yc
        if status == cabi.SUCCESS:
            break
        assert status == cabi.MAX_STEPS
    assert worst < 1.5, worst


def test_error_falls_with_tolerance(lib):
    """Tolerance proportionality: each 100x tighter rtol gives a clearly smaller error."""
    y0 = eccentric_y0()
    t_end = 3 * 2 * math.pi
    pos, _ = analytic.kepler(y0[:3], y0[3:], 1.0, np.array([t_end]))
    errs = []
    for tol in (1e-7, 1e-9, 1e-11):
        st = gbs(lib, y0, t_end, tol)
        y = np.empty((1, 6))
        assert st.advance(np.array([t_end]), y) == cabi.SUCCESS
        errs.append(np.abs(y[0, :3] - pos[0]).max())
    assert errs[0] > 10 * errs[1] > 100 * errs[2], errs


def _chunked(make, t, budget):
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


@pytest.mark.parametrize("seq", SEQS)
def test_chunk_boundaries_do_not_change_results(lib, seq):
    """One call vs step budgets of 1 and 7 steps: bit-identical outputs and statistics."""
    y0 = eccentric_y0()
    t = np.linspace(0.0, 4 * 2 * math.pi, 23) ** 1.3 / (4 * 2 * math.pi) ** 0.3

    def make():
        return gbs(lib, y0, t[-1], 1e-12, seq)

    y1, s1, _ = _chunked(make, t, 10**9)
    for budget in (1, 7):
        y, s, inside = _chunked(make, t, budget)
        np.testing.assert_array_equal(y, y1)
        assert (s.nfev, s.nsteps, s.naccept, s.nreject, s.t) == (
            s1.nfev, s1.nsteps, s1.naccept, s1.nreject, s1.t)
        if budget == 1:
            assert inside >= 5


def test_outputs_keep_the_trajectory(lib):
    """Dense output: 2 vs 500 outputs.  Outputs inside a step may shorten it (when the dense
    output's error estimate is above the tolerance), so the steps may differ; the final
    states agree at the tolerance level and with the analytic solution."""
    y0 = eccentric_y0()
    t_end = 2 * 2 * math.pi
    pos, vel = analytic.kepler(y0[:3], y0[3:], 1.0, np.array([t_end]))
    ex = np.concatenate([pos[0], vel[0]])
    finals = []
    for t in (np.array([0.0, t_end]), np.linspace(0.0, t_end, 500)):
        st = gbs(lib, y0, t_end, 1e-12)
        y = np.empty((t.size, 6))
        assert st.advance(t, y) == cabi.SUCCESS
        finals.append(y[-1])
        assert np.abs(y[-1] - ex).max() < 2e-9
    assert np.abs(finals[0] - finals[1]).max() < 2e-9


# ---- the F2BP through simulate --------------------------------------------------------------


@pytest.fixture(scope="module")
def triaxial():
    from f2bp_sym.runtime.app.scenario import load_scenario

    z0, params, t_eval, _ = load_scenario("triaxial_eccentric").build()
    return np.asarray(z0, float), params, np.asarray(t_eval, float)


def test_triaxial_eccentric_agrees_with_dop853(triaxial):
    import f2bp_sym

    z0, p, t = triaxial
    t = t[[0, t.size // 2, -1]]  # step ends of gbs only (the first and the last)
    a = f2bp_sym.simulate(z0, p, t[[0, -1]], method="gbs", rtol=1e-14, atol=1e-14)
    b = f2bp_sym.simulate(z0, p, t[[0, -1]], method="dop853", rtol=1e-14, atol=1e-14)
    assert a.status == b.status == "success"
    for sl in (slice(0, 9), slice(9, 12), slice(12, 15), slice(15, 18), slice(18, 21)):
        scale = np.abs(b.z[-1, sl]).max()
        assert np.abs(a.z[-1, sl] - b.z[-1, sl]).max() < 1e-10 * scale, sl
    # conservation at the tolerance level
    assert a.diagnostics["energy_rel_drift"] < 1e-12
    assert a.diagnostics["casimir_rel_drift"] < 1e-12
    assert a.nsteps < b.nsteps / 3


def test_reconstruct_and_tolerance_vector(triaxial):
    import f2bp_sym

    z0, p, t = triaxial
    atol = np.concatenate([np.full(9, 1e-12), np.full(12, 1e-3)])
    sol = f2bp_sym.simulate(z0, p, t[[0, 49]], method="gbs", rtol=1e-12, atol=atol,
                            reconstruct=True)
    assert sol.status == "success" and sol.R1.shape == (2, 3, 3)
    assert sol.diagnostics["R1_orthogonality_error"] < 1e-10


@pytest.mark.parametrize("kw,field", [
    (dict(rtol=0.0), "rtol"), (dict(rtol=-1e-12), "rtol"), (dict(rtol=math.nan), "rtol"),
    (dict(rtol="tight"), "rtol"), (dict(atol=-1.0), "atol"), (dict(atol=np.ones(5)), "atol"),
    (dict(atol=math.inf), "atol"), (dict(h=-1.0), "h"), (dict(backend="numpy"), "backend"),
])
def test_bad_input(triaxial, kw, field):
    import f2bp_sym

    z0, p, t = triaxial
    with pytest.raises(F2BPInputError, match=field):
        f2bp_sym.simulate(z0, p, t, method="gbs", **kw)


def test_collision_and_max_steps():
    """Radial infall of two spheres (P = 0): status "collision" at min_separation, outputs up
    to it kept and above the floor; and max_steps."""
    import f2bp_sym

    p = f2bp_sym.Params(G=1.0, m1=1.0, m2=0.5, I1=(0.1, 0.1, 0.1), I2=(0.05, 0.05, 0.05))
    z0 = np.concatenate([np.eye(3).ravel(), np.zeros(6), [1.0, 0.0, 0.0], np.zeros(3)])
    t_fall = math.pi / 2 / math.sqrt(2 * 1.5)  # free-fall time from r = 1, mu = 1.5
    t = np.linspace(0.0, 2 * t_fall, 101)
    sol = f2bp_sym.simulate(z0, p, t, method="gbs", rtol=1e-12, atol=1e-12,
                            min_separation=0.1)
    assert sol.status == "collision", sol.message
    assert 0 < sol.t.size < t.size and sol.t_reached < t_fall
    assert np.all(np.linalg.norm(sol.z[:, 15:18], axis=1) >= 0.1)
    sol = f2bp_sym.simulate(z0, p, t[:50], method="gbs", rtol=1e-12, atol=1e-12, max_steps=3)
    assert sol.status == "max_steps" and sol.nsteps == 3


def test_scenario_methods_match_simulate():
    from f2bp_sym.runtime.app import scenario

    assert tuple(scenario.METHODS) == tuple(contract.METHODS)


def test_scenario_with_gbs_runs():
    """The shipped didymos scenario with integrator.method = gbs (scenario validation accepts
    it), 0.5 orbits: runs, conserves energy at the tolerance level and agrees with dop853."""
    import f2bp_sym
    from f2bp_sym.runtime.app.scenario import load_scenario

    runs = {}
    for method in ("gbs", "dop853"):
        sc = load_scenario("didymos", {"integrator.method": method, "time.duration": 0.5})
        z0, p, t, kw = sc.build()
        assert kw["method"] == method
        runs[method] = f2bp_sym.simulate(z0, p, t, **kw)
    a, b = runs["gbs"], runs["dop853"]
    assert a.status == "success", a.message
    # measured: energy drift 1.2e-15, |Gamma_gbs - Gamma_dop853| 1.25e-11 * max |Gamma|
    assert a.diagnostics["energy_rel_drift"] < 5e-15
    scale = np.abs(b.z[:, 15:18]).max()
    assert np.abs(a.z[:, 15:18] - b.z[:, 15:18]).max() < 5e-11 * scale


@pytest.mark.parametrize("seq", SEQS)
@pytest.mark.parametrize("k", [2, 3, 4])
def test_extrapolated_midpoint_has_order_2k(lib, seq, k):
    """The published order of the GBS tableau: T_kk of the extrapolated midpoint rule is of
    order 2k (Hairer, Norsett & Wanner, Solving ODEs I, Thm. II.9.1), so halving the step of a
    fixed-step integration divides the global error by 2^(2k).  One Kepler orbit (e = 0.3)
    against Kepler's equation with N = 32, 64, 128 steps of ``f2bp_gbs_step`` (the same
    midpoint chain and tableau as f2bp_gbs_run, no error control).  Measured orders:
    3.96-3.99 (k = 2), 5.90-5.98 (k = 3), 8.12-8.43 (k = 4), every sequence; a tableau with a
    wrong weight (r - 1 for r^2 - 1) or a midpoint chain with a wrong step drops to order 2."""
    fn = cabi.function_pointer(lib, "f2bp_gbs_test_kepler")
    y0 = eccentric_y0(0.3)
    period = 2 * math.pi
    pos, vel = analytic.kepler(y0[:3], y0[3:], 1.0, np.array([period]))
    errs = []
    for n in (32, 64, 128):
        y = y0.copy()
        nfev = 0
        for _ in range(n):
            y, used = S.gbs_step(lib, fn, [1.0], y, period / n, k, seq)
            nfev += used
        # rows 1..k with n_j substeps each: 1 + sum (n_j - 1) evaluations per step
        seq_n = {"harmonic": [2, 4, 6, 8], "bulirsch": [2, 4, 6, 8],
                 "romberg": [2, 4, 8, 16]}[seq][:k]
        assert nfev == n * (1 + sum(nj - 1 for nj in seq_n))
        errs.append(max(np.abs(y[:3] - pos[0]).max(), np.abs(y[3:] - vel[0]).max()))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 2 * k - 0.2) and np.all(orders < 2 * k + 0.5), orders


def test_extrapolated_step_refuses_bad_rows(lib):
    fn = cabi.function_pointer(lib, "f2bp_gbs_test_kepler")
    with pytest.raises(ValueError, match="k = 11"):
        S.gbs_step(lib, fn, [1.0], circular(1.0, 0.0), 0.1, 11, "romberg")
    with pytest.raises(ValueError, match="sequence"):
        S.gbs_step(lib, fn, [1.0], circular(1.0, 0.0), 0.1, 2, "fibonacci")
