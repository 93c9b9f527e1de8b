"""The right-hand side specialised for reflection-symmetric bodies (generated ``rhs_sym``,
issue 15): its parameters ``contract.reflection_zero_params(N)`` were fixed to 0 before the
CSE. Checked against the general ``rhs`` (the reference), with the zero pattern derived here
independently from the moments of a mirrored point-mass body, the run-time choice of the
kernel (``backends.select_system``), and a trajectory through either kernel.

Round-off bound of the comparisons: for p with exact zeros at those entries, the general
kernel evaluates every term the specialised one does (the dropped terms are exact products
with 0, and adding an exact 0 changes nothing), only grouped differently by the CSE; each
output is a sum of products along chains of at most a few thousand operations, so both
differ from the exact value by at most ~1e3 eps times the largest intermediate term. The
test units are chosen so that those terms are of the order of the largest output of their
block (G = 1, unit-size bodies at separations 3-6), hence ``1e-12`` times the block's largest
output over the batch (~4500 eps).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import sympy

import f2bp_sym as fb
from f2bp_sym import contract
from f2bp_sym.codegen.specialise import fix_parameters
from f2bp_sym.runtime.core import backends

ORDERS = (2, 3, 4)
RTOL = 1e-12


def _c_backend(order: int) -> backends.CBackend:
    be = backends.get_backend(order, "c")
    if not isinstance(be, backends.CBackend):
        pytest.skip("no C compiler: the C backend fell back to NumPy")
    return be


def _states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = np.empty((n, contract.NSTATE))
    for k in range(n):
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        z[k, contract.R] = (q * np.sign(np.diag(r))).ravel()
    z[:, contract.PI1] = rng.normal(size=(n, 3))
    z[:, contract.PI2] = rng.normal(size=(n, 3)) * 0.3
    g = rng.normal(size=(n, 3))
    z[:, contract.GAMMA] = g / np.linalg.norm(g, axis=1)[:, None] * rng.uniform(3, 6, (n, 1))
    z[:, contract.P] = rng.normal(size=(n, 3)) * 0.2
    return z


def _symmetric_params(order: int, seed: int) -> fb.Params:
    """Two random homogeneous ellipsoids in their principal axes (closed-form integrals: the
    odd moments are exact zeros), both symmetric under the three reflections of their frames.
    (The runtime's point-mass sums of a mirrored point set leave ~1e-19 residues there, for
    which the general kernel is the right choice.)"""
    rng = np.random.default_rng(seed)
    t1 = fb.inertia_integrals(ellipsoid=tuple(rng.uniform(0.5, 1.2, 3)), mass=1.0, order=order)
    t2 = fb.inertia_integrals(ellipsoid=tuple(rng.uniform(0.2, 0.6, 3)), mass=0.3, order=order)
    return fb.Params.from_integrals(G=1.0, T1=t1, T2=t2, order=order)


def _ipow(x: np.ndarray, n: int) -> np.ndarray:
    """x**n by repeated products (sign-symmetric: (-x)**n = (-1)**n x**n exactly, which a
    vectorised pow need not be)."""
    out = np.ones_like(x)
    for _ in range(n):
        out = out * x
    return out


def _mirrored_moments(order: int, rng: np.random.Generator) -> dict[tuple[int, int, int], float]:
    """Moments mu[x^i y^j z^k], i + j + k <= order, of random point masses and their images
    under the three reflections (each base point with its 8 images, equal masses), summed over
    the images axis by axis (x and -x, then y and -y, ...) and then over the base points."""
    base = rng.uniform(0.1, 1.0, size=(7, 3))
    mass = rng.uniform(0.5, 1.5, size=7)
    signs = np.array([-1.0, 1.0])
    out = {}
    for n in range(order + 1):
        for i in range(n, -1, -1):
            for j in range(n - i, -1, -1):
                k = n - i - j
                # terms[p, sx, sy, sz]
                terms = (mass[:, None, None, None]
                         * _ipow(signs[None, :, None, None] * base[:, 0, None, None, None], i)
                         * _ipow(signs[None, None, :, None] * base[:, 1, None, None, None], j)
                         * _ipow(signs[None, None, None, :] * base[:, 2, None, None, None], k))
                out[(i, j, k)] = float(terms.sum(axis=1).sum(axis=1).sum(axis=1).sum())
    return out


def _params_from_moments(mu1: dict, mu2: dict, order: int) -> fb.Params:
    def inertia(mu: dict) -> np.ndarray:
        second = np.empty((3, 3))
        for a in range(3):
            for b in range(3):
                e = [0, 0, 0]
                e[a] += 1
                e[b] += 1
                second[a, b] = mu[tuple(e)]
        return np.trace(second) * np.eye(3) - second  # I = sum m (|x|^2 Id - x x^T)

    def high(mu: dict) -> dict | None:
        return {e: v for e, v in mu.items() if sum(e) >= 3} if order >= 3 else None

    return fb.Params(G=1.0, m1=mu1[(0, 0, 0)], m2=mu2[(0, 0, 0)], I1=inertia(mu1),
                     I2=inertia(mu2), order=order, T1=high(mu1), T2=high(mu2))


@pytest.mark.parametrize("order", (2, 3, 4, 5))
def test_zero_pattern_is_that_of_a_mirrored_body(order):
    """The entries of p that come out exactly 0 for two mirrored point-mass bodies (computed
    here from the points) are exactly the ones the sym kernel takes as 0, and every other
    moment entry is non-zero (so the kernel assumes no more than symmetry gives)."""
    rng = np.random.default_rng(order)
    p = _params_from_moments(_mirrored_moments(order, rng), _mirrored_moments(order, rng), order)
    v = p.vector
    moments = range(contract.param_block("I1").start, contract.nparams(order))
    zero = {k for k in moments if v[k] == 0.0}
    assert zero == set(contract.reflection_zero_params(order))
    assert all(v[k] != 0.0 for k in moments if k not in zero)


@pytest.mark.parametrize("order", ORDERS)
def test_sym_kernel_matches_general_on_symmetric_bodies(order, monkeypatch):
    be = _c_backend(order)
    z = _states(64, 100 + order)
    for seed in range(3):
        p = _symmetric_params(order, seed)
        assert backends.select_system("rhs", order, p.vector) == "rhs_sym"
        sym = be.evaluate("rhs_sym", z, p.vector)
        monkeypatch.setenv(backends.KERNEL_ENV, "general")
        gen = be.evaluate("rhs", z, p.vector)
        monkeypatch.delenv(backends.KERNEL_ENV)
        for blk in contract.STATE_BLOCKS:
            scale = np.max(np.abs(gen[:, blk.slice]))
            assert scale > 0.0
            np.testing.assert_allclose(sym[:, blk.slice], gen[:, blk.slice], rtol=0,
                                       atol=RTOL * scale, err_msg=f"block {blk.name}")
        # and the one-state entry point, and the NumPy backend's sym kernel
        np.testing.assert_allclose(be.evaluate("rhs_sym", z[0], p.vector), sym[0], rtol=0,
                                   atol=0)
        if order <= 3:
            nsym = backends.get_backend(order, "numpy").evaluate("rhs_sym", z, p.vector)
            for blk in contract.STATE_BLOCKS:
                scale = np.max(np.abs(gen[:, blk.slice]))
                np.testing.assert_allclose(nsym[:, blk.slice], gen[:, blk.slice], rtol=0,
                                           atol=RTOL * scale, err_msg=f"numpy block {blk.name}")


@pytest.mark.parametrize("order", ORDERS)
def test_dispatch_general_as_soon_as_one_entry_is_nonzero(order, monkeypatch):
    p = _symmetric_params(order, 7).vector
    assert backends.select_system("rhs", order, p) == "rhs_sym"
    assert backends.select_system("rhs", order, p, kernel="general") == "rhs"
    assert backends.select_system("rhs_attitude", order, p) == "rhs_attitude"
    for k in contract.reflection_zero_params(order):
        q = p.copy()
        q[k] = 1e-300
        assert backends.select_system("rhs", order, q) == "rhs", k
        rows = np.tile(p, (3, 1))
        rows[1, k] = -1e-3
        assert backends.select_system("rhs", order, rows) == "rhs", k
    assert backends.select_system("rhs", order, np.tile(p, (3, 1))) == "rhs_sym"
    with pytest.raises(fb.F2BPInputError, match="kernel"):
        backends.select_system("rhs", order, p, kernel="fast")
    monkeypatch.setenv(backends.KERNEL_ENV, "fastest")
    with pytest.raises(fb.F2BPInputError, match=backends.KERNEL_ENV):
        backends.select_system("rhs", order, p)


@pytest.mark.parametrize("order", ORDERS)
def test_evaluate_rhs_goes_through_the_choice(order, monkeypatch):
    """``evaluate("rhs")`` (C) is the sym kernel bit for bit for symmetric p, the general
    kernel bit for bit once a product of inertia is non-zero (a Params, a raw vector, one state
    and a batch), and the general one under ``$F2BP_SYM_KERNEL=general``; the C
    ``rhs_attitude`` and ``rhs_variational`` evaluate zdot with the same kernel."""
    be = _c_backend(order)
    z = _states(9, 3)
    sym_p = _symmetric_params(order, 1)
    I1 = np.array(sym_p.I1, dtype=float)
    I1[0, 1] = I1[1, 0] = 1e-3 * I1[0, 0]
    tilted = sym_p.replace(I1=I1)
    for p, want in ((sym_p, "rhs_sym"), (tilted, "rhs")):
        ref = be.evaluate(want, z, p.vector)
        for zz in (z, z[0]):
            want_z = be.evaluate(want, zz, p.vector)
            np.testing.assert_array_equal(fb.rhs(zz, p), want_z)
            np.testing.assert_array_equal(fb.rhs(zz, np.array(p.vector)), want_z)
        # the generated functions that evaluate the rhs first pick the same kernel in C
        y = np.concatenate([z[0], np.eye(3).ravel()])
        np.testing.assert_array_equal(
            be.evaluate("rhs_attitude", y, p.vector)[:contract.NSTATE], ref[0])
        yv = np.concatenate([z[0], np.eye(contract.NSTATE).ravel()])
        np.testing.assert_array_equal(
            be.evaluate("rhs_variational", yv, p.vector)[:contract.NSTATE], ref[0])
    # kernel="general" (the equilibrium solver's zdot): the general program whatever p allows
    general_before = backends.evaluate("rhs", z, sym_p, kernel="general")
    monkeypatch.setenv(backends.KERNEL_ENV, "general")
    np.testing.assert_array_equal(fb.rhs(z, sym_p), be.evaluate("rhs", z, np.array(sym_p.vector)))
    np.testing.assert_array_equal(general_before, fb.rhs(z, sym_p))
    assert not np.array_equal(be.evaluate("rhs_sym", z, sym_p.vector), fb.rhs(z, sym_p)), \
        "the two kernels should differ in round-off somewhere (else this test checks nothing)"


def test_trajectory_same_through_either_kernel(monkeypatch):
    """A fixed-step RK4 run (no step control, so only the rhs round-off differs) of a symmetric
    pair at order 4 through the sym kernel and through the general one: the same states to
    round-off grown over 400 steps (1e-10 of each block's size)."""
    _c_backend(4)
    p = _symmetric_params(4, 2)
    z0 = _states(1, 11)[0]
    z0[contract.GAMMA] = [4.0, 0.0, 0.3]
    z0[contract.P] = [0.0, np.sqrt(p.M / 4.0) * p.m, 0.0]  # a near-circular orbit,
    z0[contract.PI1] = np.cross(z0[contract.GAMMA], z0[contract.P])  # no spin
    z0[contract.PI2] = 0.0
    t = np.linspace(0.0, 40.0, 5)
    integ = fb.Integrator(z0, p, method="rk4", h=0.1)
    assert integ.kernel == "rhs_sym"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no close approach: the expansion converges
        a = integ.propagate_grid(t)
    monkeypatch.setenv(backends.KERNEL_ENV, "general")
    integ = fb.Integrator(z0, p, method="rk4", h=0.1)
    assert integ.kernel == "rhs"
    b = integ.propagate_grid(t)
    assert a.status == b.status == "success"
    for blk in contract.STATE_BLOCKS:
        scale = np.max(np.abs(b.z[:, blk.slice]))
        np.testing.assert_allclose(a.z[:, blk.slice], b.z[:, blk.slice], rtol=0,
                                   atol=1e-10 * scale, err_msg=blk.name)
    monkeypatch.delenv(backends.KERNEL_ENV)
    assert fb.Integrator(z0, p, method="dop853").kernel == "rhs_sym"
    assert fb.Integrator(z0, p, method="dop853", attitude=True).kernel == "rhs_attitude"


def test_fix_parameters_propagates_zeros_and_refuses_division_by_them():
    a, b, x, y = sympy.symbols("a b x y", real=True)
    s1, s2, s3 = sympy.symbols("s1 s2 s3", real=True)
    prog = [(s1, a * x), (s2, s1 + b), (s3, s2 * y + s1 * x)]
    kept, outs = fix_parameters(prog, [s3 + a, s2], {a: sympy.Integer(0)})
    assert kept == [(s3, b * y)]  # s1 = 0 and s2 = b (a copy) are substituted and dropped
    assert outs == [s3, b]
    with pytest.raises(ValueError, match="s2"):
        fix_parameters([(s1, x), (s2, x / a)], [s2], {a: sympy.Integer(0)})
