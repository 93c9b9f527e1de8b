"""The integrators against independent behaviour, not against a port of themselves.

* DOP853: the number of accepted and rejected steps equals, within a few percent, that of
  SciPy's DOP853 (``scipy.integrate.solve_ivp(method="DOP853")``, an independent implementation
  of the same Hairer-Norsett-Wanner method with the same error norm, ``err = |h| e5^2 /
  sqrt(n (e5^2 + 0.01 e3^2))`` with RMS norms) on the same problem and tolerance: an eccentric
  Kepler orbit (e = 0.5, 6 components, a C right-hand side for the package, NumPy for SciPy)
  and the F2BP itself through the public Integrator (21 components; SciPy on the generated
  NumPy right-hand side).  The two differ in the start-up step and the step-ratio bounds
  (Hairer: 1/3..6; SciPy: 0.2..10), which moves counts by a few steps only.

* GBS: the error at tolerance ``tol`` follows the tolerance (tolerance proportionality of an
  extrapolation code with order and step control, Hairer-Norsett-Wanner I, II.9): over a
  decade of tolerances the error stays within a small band of ``tol`` times a constant.

Mutation caught (tools/mutations.toml): ``dop853_error_norm_without_1_over_n`` (the step
counts grow by ~n^(1/16), 12 % for n = 6 and 21 % for n = 21).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import require_c_compiler
from oracles.kepler_c import kepler_source
from scipy.integrate import solve_ivp

import f2bp_sym
from f2bp_sym.runtime.core import cabi
from f2bp_sym.runtime.core import steppers as S

KEPLER_C = kepler_source("f2bp_behaviour_kepler")


@pytest.fixture(scope="module")
def lib():
    require_c_compiler()
    return S.build_integrator_library("f2bp_test_behaviour",
                                      [("f2bp_behaviour_kepler.c", KEPLER_C)])


def kepler_rhs(t, y):
    r = y[:3]
    return np.concatenate([y[3:], -r / (r @ r) ** 1.5])


def eccentric(e=0.5):
    rp, vp = 1.0 - e, math.sqrt((1.0 + e) / (1.0 - e))
    c, s = math.cos(0.4), math.sin(0.4)
    return np.array([rp, 0.0, 0.0, 0.0, vp * c, vp * s])


def scipy_steps(fun, y0, t_end, tol) -> tuple[int, int]:
    """(accepted, rejected) steps of SciPy's DOP853: nfev = 12 per attempted step, plus the
    start-up evaluations (2)."""
    sol = solve_ivp(fun, (0.0, t_end), y0, method="DOP853", rtol=tol, atol=tol)
    assert sol.status == 0, sol.message
    attempts = (sol.nfev - 2) // 12
    accepted = sol.t.size - 1
    return accepted, attempts - accepted


@pytest.mark.parametrize("tol", [1e-8, 1e-10, 1e-12])
def test_dop853_step_counts_match_scipy(lib, tol):
    """Kepler, e = 0.5, 3 orbits.  Measured accepted (rejected) steps package / SciPy: 1e-8:
    62 (23) / 62 (22), 1e-10: 102 (34) / 103 (36), 1e-12: 173 (25) / 172 (25): within 1 %;
    with the error norm's 1/n dropped the package takes ~12 % more."""
    y0 = eccentric()
    t_end = 3 * 2 * math.pi
    st = S.Dop853(lib, cabi.function_pointer(lib, "f2bp_behaviour_kepler"), [1.0], y0, 0.0,
                  rtol=tol, atol=tol, t_end=t_end, precision="plain")
    y = np.empty((1, 6))
    assert st.advance(np.array([t_end]), y) == cabi.SUCCESS
    acc, rej = scipy_steps(kepler_rhs, y0, t_end, tol)
    assert st.stats.naccept == pytest.approx(acc, rel=0.03), (st.stats.naccept, acc)
    assert abs(st.stats.nreject - rej) <= max(3, 0.1 * rej), (st.stats.nreject, rej)


@pytest.mark.slow
def test_dop853_step_counts_match_scipy_on_the_f2bp():
    """The F2BP (order 2, triaxial bodies, e = 0.3, 2 orbits) through the public Integrator
    against SciPy's DOP853 on the generated NumPy rhs, rtol = atol = 1e-10.  Measured accepted
    steps 350 / 350 (no rejections); with the 1/n dropped ~21 % more (n = 21).  Slow (~10 s):
    SciPy calls the NumPy rhs one state at a time."""
    from oracles import newton_euler as ne

    b = ne.example_bodies()
    z0 = ne.example_state(b, a=3.5, e=0.3)
    p = f2bp_sym.Params(G=b.G, m1=b.m1, m2=b.m2, I1=b.I1, I2=b.I2, order=2)
    t_end = 2 * 2 * math.pi * math.sqrt(3.5**3 / (b.m1 + b.m2))
    integ = f2bp_sym.Integrator(z0, p, method="dop853", rtol=1e-10, atol=1e-10)
    integ.propagate_until(t_end)
    vec = p.vector

    def fun(t, z):
        return np.asarray(f2bp_sym.rhs(z, vec, backend="numpy"))

    acc, _ = scipy_steps(fun, z0, t_end, 1e-10)
    assert integ.stats["naccept"] == pytest.approx(acc, rel=0.03), (integ.stats, acc)


def test_gbs_tolerance_proportionality(lib):
    """Kepler, e = 0.6, 3 orbits, against the exact solution: err / tol within a factor 15 band
    over tol = 1e-7..1e-11 (measured err / tol 34..228, a band of 6.8), and err falls
    monotonically with tol (measured 9.7e-6, 6.9e-7, 3.4e-8, 2.3e-8, 6.0e-10)."""
    from oracles import analytic

    y0 = eccentric(0.6)
    t_end = 3 * 2 * math.pi
    pos, _ = analytic.kepler(y0[:3], y0[3:], 1.0, np.array([t_end]))
    ratio = {}
    for tol in (1e-7, 1e-8, 1e-9, 1e-10, 1e-11):
        st = S.Gbs(lib, cabi.function_pointer(lib, "f2bp_behaviour_kepler"), [1.0], y0, 0.0,
                   rtol=tol, atol=tol, t_end=t_end, sequence="bulirsch")
        y = np.empty((1, 6))
        assert st.advance(np.array([t_end]), y) == cabi.SUCCESS
        ratio[tol] = float(np.abs(y[0, :3] - pos[0]).max()) / tol
    vals = np.array(list(ratio.values()))
    assert vals.max() / vals.min() < 15, ratio
    assert vals.max() < 1000, ratio
    errs = np.array([r * t for t, r in ratio.items()])
    assert np.all(np.diff(errs) < 0), ratio
