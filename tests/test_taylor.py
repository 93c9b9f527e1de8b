"""The generated Taylor-coefficient functions (``f2bp_oN_taylor``, ``_taylor_sym``) and the
Taylor-series method (``method="taylor"``, csrc/f2bp_taylor.c).

Oracles: the jets of tests/oracles/jets.py run through the generated NumPy right-hand side
(power-series arithmetic written independently of the recurrences), finite differences of
the C rhs, the Kepler orbit of two spheres (tests/oracles/analytic.py), the conserved energy
and Casimir, and DOP853 at a tight tolerance."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from conftest import generated_numpy_module

import f2bp_sym as fb
from f2bp_sym import contract
from f2bp_sym.runtime.core import backends, steppers
from f2bp_sym.runtime.core.errors import F2BPInputError
from tests.oracles import analytic
from tests.oracles.jets import taylor_coefficients

K = 20  # coefficient orders checked against the oracle
NZ = contract.NSTATE




def _rotation(w: np.ndarray) -> np.ndarray:
    """exp(hat(w)) by Rodrigues' formula."""
    th = float(np.linalg.norm(w))
    k = w / th
    K_ = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * K_ + (1 - np.cos(th)) * K_ @ K_


def _params(order: int, seed: int = 0) -> fb.Params:
    """Full (non-principal) inertia tensors and, from order 3, random higher integrals."""
    rng = np.random.default_rng(seed)
    I1 = np.array([[0.40, 0.02, -0.01], [0.02, 0.47, 0.03], [-0.01, 0.03, 0.55]])
    I2 = np.array([[0.06, 0.004, 0.0], [0.004, 0.075, -0.002], [0.0, -0.002, 0.09]])
    T1 = T2 = None
    if order >= 3:
        T1 = {e: 0.01 * rng.normal() for n in range(3, order + 1)
              for e in contract.integral_indices(n)}
        T2 = {e: 0.002 * rng.normal() for n in range(3, order + 1)
              for e in contract.integral_indices(n)}
    return fb.Params(G=1.0, m1=1.0, m2=0.3, I1=I1, I2=I2, order=order, T1=T1, T2=T2)


def _state(seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    R = _rotation(rng.normal(size=3))
    g = rng.normal(size=3)
    return np.concatenate([R.ravel(), rng.normal(scale=0.3, size=6),
                           3.0 * g / np.linalg.norm(g), rng.normal(scale=0.3, size=3)])


def _coefficients(be: backends.CBackend, name: str, order: int, z: np.ndarray,
                  p: np.ndarray) -> np.ndarray:
    fn = getattr(be.lib, f"f2bp_o{be.order}_{name}")
    fn.restype = None
    fn.argtypes = [ctypes.c_int] + [ctypes.c_void_p] * 4
    work = np.zeros(be.taylor_nwork(name) * (order + 1))
    coef = np.zeros((order + 1) * NZ)
    z = np.ascontiguousarray(z, dtype=np.float64)
    p = np.ascontiguousarray(p, dtype=np.float64)
    fn(order, z.ctypes.data, p.ctypes.data, work.ctypes.data, coef.ctypes.data)
    return coef.reshape(order + 1, NZ)


@pytest.mark.parametrize("order", (2, 4))
@pytest.mark.parametrize("name,rhs", [("taylor", "rhs"), ("taylor_sym", "rhs_sym")])
def test_coefficients_match_the_jet_oracle(order, name, rhs):
    be = backends.get_backend(order, "c")
    p = _params(order).vector
    z = _state()
    c = _coefficients(be, name, K, z, p)
    ref = taylor_coefficients(getattr(generated_numpy_module(order), rhs), list(z),
                              [float(x) for x in p], K).astype(float)
    scale = np.abs(ref).max(axis=1)
    err = np.abs(c - ref).max(axis=1) / scale
    assert np.all(err < 1e-12), err
    assert np.all(scale > 0)  # the comparison is not vacuous
    assert np.array_equal(c[0], z)


@pytest.mark.parametrize("order", (2, 4))
def test_first_coefficients_are_rhs_and_half_its_time_derivative(order):
    """c1 = f(z), c2 = J(z) f(z) / 2 (generated jacobian) = (f(z + e f) - f(z - e f)) / (4 e)."""
    be = backends.get_backend(order, "c")
    p = _params(order).vector
    z = _state(5)
    c = _coefficients(be, "taylor", 4, z, p)
    f = be.evaluate("rhs", z, p)
    J = be.evaluate("jacobian", z, p).reshape(NZ, NZ)
    np.testing.assert_allclose(c[1], f, rtol=0, atol=1e-14 * np.abs(f).max())
    np.testing.assert_allclose(c[2], J @ f / 2, rtol=0, atol=1e-13 * np.abs(J @ f).max())
    e = 1e-5
    fd = (be.evaluate("rhs", z + e * f, p) - be.evaluate("rhs", z - e * f, p)) / (4 * e)
    np.testing.assert_allclose(c[2], fd, rtol=0, atol=1e-8 * np.abs(fd).max())


def test_bad_coefficient_order_gives_nan():
    be = backends.get_backend(2, "c")
    fn = be.lib.f2bp_o2_taylor
    fn.restype = None
    fn.argtypes = [ctypes.c_int] + [ctypes.c_void_p] * 4
    coef = np.zeros(NZ)
    z, p = _state(), _params(2).vector
    fn(contract.TAYLOR_MAX_ORDER + 1, z.ctypes.data, p.ctypes.data, None, coef.ctypes.data)
    assert np.all(np.isnan(coef))


# -- the integrator ---------------------------------------------------------------------------

M1, M2 = 1.0, 0.3
MRED = M1 * M2 / (M1 + M2)


def _kepler_setup():
    """Two spheres: Gamma follows a Kepler ellipse (a = 3.5, e = 0.3), body 1 does not spin."""
    mu = M1 + M2
    a, e = 3.5, 0.3
    rp = a * (1 - e)
    vp = np.sqrt(mu * (1 + e) / rp)
    Q = _rotation(np.array([0.35, -0.2, 0.15]))
    Gam = Q @ np.array([rp, 0.0, 0.0])
    P = MRED * (Q @ np.array([0.0, vp, 0.0]))
    I2 = 0.08 * np.ones(3)
    R0 = _rotation(np.array([0.4, 0.9, -0.3]))
    z0 = np.concatenate([R0.ravel(), np.cross(Gam, P), I2 * np.array([-0.3, 0.45, 0.7]),
                         Gam, P])
    p = fb.Params(G=1.0, m1=M1, m2=M2, I1=0.15 * np.ones(3), I2=I2, order=2)
    return mu, p, z0, 2 * np.pi * np.sqrt(a**3 / mu)


def test_kepler_orbit_error_falls_with_the_tolerance():
    mu, p, z0, T = _kepler_setup()
    t = np.linspace(0.0, 5 * T, 101)
    pos, _ = analytic.kepler(z0[contract.GAMMA], z0[contract.P] / MRED, mu, t)
    errs, steps = [], []
    for tol in (1e-8, 1e-11, 1e-14):
        sol = fb.simulate(z0, p, t, method="taylor", rtol=tol, atol=tol)
        assert sol.status == "success", sol.message
        errs.append(np.max(np.abs(sol.z[:, contract.GAMMA] - pos)) / np.max(np.abs(pos)))
        steps.append(sol.naccept)
    assert errs[0] > 10 * errs[1] and errs[1] > 10 * errs[2], errs
    assert errs[2] < 1e-12, errs
    assert sol.nreject == 0 and sol.nfev == sol.nsteps


def test_non_principal_run_agrees_with_dop853_and_conserves_energy():
    p = _params(4, seed=1)
    z0 = _state(7)
    t = np.linspace(0.0, 30.0, 31)
    ref = fb.simulate(z0, p, t, method="dop853", rtol=1e-15, atol=1e-15)
    sol = fb.simulate(z0, p, t, method="taylor", rtol=1e-14, atol=1e-14)
    assert sol.status == ref.status == "success"
    assert np.max(np.abs(sol.z - ref.z)) < 1e-10
    e = sol.energy
    assert np.max(np.abs(e - e[0])) < 1e-13 * abs(e[0])
    c = sol.casimir
    assert np.max(np.abs(c - c[0])) < 1e-13 * abs(c[0])


def _stepper(tol: float, t_end: float, order: int = 2, name: str = "taylor"):
    be = backends.get_backend(order, "c")
    return steppers.Taylor(be.lib, be.taylor_ptr(name), _params(order).vector, _state(), 0.0,
                           rtol=tol, atol=tol, nwork=be.taylor_nwork(name), t_end=t_end)


def test_outputs_never_change_the_steps():
    T = 20.0
    a, b = _stepper(1e-13, T), _stepper(1e-13, T)
    ya, yb = np.zeros((2, NZ)), np.zeros((2000, NZ))
    a.advance([0.5, T], ya)
    b.advance(np.linspace(0.0, T, 2000), yb)
    assert np.array_equal(ya[-1], yb[-1])
    assert a.stats.naccept == b.stats.naccept


def test_dense_output_at_a_step_end_is_the_steps_value_and_inside_is_accurate():
    T = 20.0
    a = _stepper(1e-13, T)
    a.advance([T], np.zeros((1, NZ)), step_limit=1)  # one step: stops at its end
    t1, y1 = a.current()
    assert 0.0 < t1 < T
    b = _stepper(1e-13, T)
    yb = np.zeros((3, NZ))
    b.advance([0.5 * t1, t1, T], yb)
    assert np.array_equal(yb[1], y1)
    c = _stepper(1e-13, 0.5 * t1)  # a run that ends at the midpoint (its own last step)
    yc = np.zeros((1, NZ))
    c.advance([0.5 * t1], yc)
    assert np.max(np.abs(yc[0] - yb[0])) < 1e-12


def test_resumed_runs_equal_one_run():
    T = 20.0
    a, b = _stepper(1e-12, T), _stepper(1e-12, T)
    ya = np.zeros((2, NZ))
    a.advance([7.0, T], ya)
    y1, y2 = np.zeros((1, NZ)), np.zeros((1, NZ))
    assert b.advance([7.0], y1) == 0
    assert b.advance([T], y2, step_limit=b.stats.nsteps + 3) == contract.STATUS_CODES[
        "max_steps"]
    assert b.advance([T], y2) == 0
    assert np.array_equal(ya[0], y1[0]) and np.array_equal(ya[1], y2[0])
    assert a.stats.naccept == b.stats.naccept


def test_order_follows_jorba_zou():
    assert steppers.taylor_order(1e-15) == 19
    assert steppers.taylor_order(1e-12) == 15
    assert steppers.taylor_order(1e-300) == contract.TAYLOR_MAX_ORDER


def test_nonfinite_and_bad_input():
    be = backends.get_backend(2, "c")
    z = _state()
    z[contract.GAMMA] = 0.0  # 1/|Gamma|: infinite coefficients
    s = steppers.Taylor(be.lib, be.taylor_ptr("taylor"), _params(2).vector, z, 0.0,
                        rtol=1e-10, atol=1e-10, nwork=be.taylor_nwork("taylor"), t_end=1.0)
    assert s.advance([1.0], np.zeros((1, NZ))) == contract.STATUS_CODES["nonfinite"]
    for bad in (1, contract.TAYLOR_MAX_ORDER + 1, 2.5):
        with pytest.raises(F2BPInputError, match="order must be an integer"):
            steppers.Taylor(be.lib, be.taylor_ptr("taylor"), _params(2).vector, _state(), 0.0,
                            rtol=1e-10, atol=1e-10, nwork=be.taylor_nwork("taylor"),
                            order=bad)


@pytest.mark.parametrize("kwargs,match", [
    ({"attitude": True}, "attitude=True"),
    ({"min_separation": 1.0}, "min_separation"),
    ({"events": [fb.Event.separation(1.0)]}, "events"),
    ({"variational": True}, "variational"),
    ({"h": 0.1, "rtol": None}, None),
])
def test_refusals_name_the_method(kwargs, match):
    p, z0 = _params(2), _state()
    if match is None:  # h is the first step of the adaptive methods: accepted
        fb.Integrator(z0, p, method="taylor", **kwargs)
        return
    with pytest.raises(F2BPInputError, match=match) as err:
        fb.Integrator(z0, p, method="taylor", **kwargs)
    assert "taylor" in str(err.value)
    with pytest.raises(F2BPInputError, match="needs backend='c'"):
        fb.Integrator(z0, p, method="taylor", backend="numpy")


def test_sym_kernel_is_chosen_for_symmetric_bodies():
    p = fb.Params(G=1.0, m1=1.0, m2=0.3, I1=(0.4, 0.47, 0.55), I2=(0.06, 0.075, 0.09))
    it = fb.Integrator(_state(), p, method="taylor", rtol=1e-12, atol=1e-12)
    assert it.kernel == "rhs_sym"
    ref = fb.Integrator(_state(), p, method="dop853", rtol=1e-15, atol=1e-15)
    it.propagate_until(10.0)
    ref.propagate_until(10.0)
    assert np.max(np.abs(it.z - ref.z)) < 1e-9


def test_orders_without_taylor_functions_are_refused():
    order = max(o for o in (5, 6) if o not in contract.TAYLOR_MODEL_ORDERS)
    with pytest.raises(F2BPInputError, match=f"order {order} has no Taylor-coefficient"):
        fb.Integrator(_state(), _params(order), method="taylor")


def test_jet_oracle_against_known_series():
    """sqrt(1 + h), 1/(1 - h), (1 + h)^(-3/2) and exp-free products: binomial coefficients."""
    from math import comb

    from tests.oracles.jets import Jet

    n = 12
    one_plus_h = Jet([1.0, 1.0] + [0.0] * (n - 2))
    s = one_plus_h.sqrt().c
    binom = [1.0]
    for k in range(1, n):  # binomial(1/2, k)
        binom.append(binom[-1] * (0.5 - (k - 1)) / k)
    np.testing.assert_allclose(s, binom, rtol=1e-14)
    g = (1 / Jet([1.0, -1.0] + [0.0] * (n - 2))).c
    np.testing.assert_allclose(g, np.ones(n), rtol=1e-15)
    q = (one_plus_h ** -1.5).c
    ref = [1.0]
    for k in range(1, n):
        ref.append(ref[-1] * (-1.5 - (k - 1)) / k)
    np.testing.assert_allclose(q, ref, rtol=1e-13)
    c = (one_plus_h * one_plus_h * one_plus_h).c
    np.testing.assert_allclose(c, [comb(3, k) for k in range(n)], rtol=0)
