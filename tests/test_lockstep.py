"""The lockstep dop853 for batches (csrc/f2bp_dop853_lockstep.c, issue 15) and its kernel, the
vectorised rhs with one parameter row per state (generated ``f2bp_oN_rhs_vecp``).

References: the kernel against the scalar generated ``f2bp_oN_rhs`` called state by state with
that state's own parameters (bit for bit: the same operations per lane), for n = 0..9 and
p_stride 0; each state of a lockstep batch against ``simulate`` of that state alone (the
scalar dop853 with the scalar rhs) and against the per-state batch path: the same bytes,
steps and status, for batch sizes 0..9 with distinct parameters and initial states, at orders
2 and 4, in the plain and the compensated precision, with events; failing states (a
collision, a plunge to non-finite values or the step limit) among good ones; the cases that
fall back to the per-state path.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from f2bp_sym import (
    BatchSolution,
    F2BPInputError,
    Params,
    contract,
    inertia_integrals,
    simulate,
    simulate_batch,
)
from f2bp_sym.runtime.core import backends
from f2bp_sym.runtime.core.batchstep import BatchStepper

T_EVAL = np.linspace(0.0, 40.0, 23)
TOL = {"rtol": 1e-11, "atol": 1e-11}


def c_backend(order: int) -> backends.CBackend:
    be = backends.get_backend(order, "c")
    if not isinstance(be, backends.CBackend):
        pytest.skip("no C compiler: the C backend fell back to NumPy")
    if be.rhs_vecp_ptr is None:
        pytest.fail("the generated code has no f2bp_oN_rhs_vecp: run `make derive`")
    return be


def params(k: int, order: int = 2) -> Params:
    """Two triaxial ellipsoids of order ``order``; masses and shapes change with ``k``."""
    s = 1.0 + 0.07 * k
    T1 = inertia_integrals(ellipsoid=(0.8 * s, 0.7, 0.6), mass=3.0, order=order)
    T2 = inertia_integrals(ellipsoid=(0.4, 0.35 * s, 0.3), mass=1.0 * s, order=order)
    return Params.from_integrals(G=1.0, T1=T1, T2=T2, order=order)


def state(k: int, p: Params, speed: float = 0.9) -> np.ndarray:
    """A bound, inclined, spinning state (different for each ``k``)."""
    m = p.m1 * p.m2 / (p.m1 + p.m2)
    z = np.zeros(contract.NSTATE)
    q, r = np.linalg.qr(np.random.default_rng(k).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    z[contract.R] = q.ravel()
    gam = np.array([4.0 + 0.13 * k, 0.0, 0.1])
    P = m * np.array([0.0, speed - 0.01 * k, 0.05])
    z[contract.GAMMA] = gam
    z[contract.P] = P
    z[contract.PI1] = np.array([0.0, 0.02 * k, 0.3]) + np.cross(gam, P)
    z[contract.PI2] = np.array([0.0, 0.01, 0.2 + 0.01 * k])
    return z


def call_vecp(fn, z: np.ndarray, P: np.ndarray, p_stride: int) -> np.ndarray:
    z = np.ascontiguousarray(z)
    out = np.full((z.shape[0], contract.NSTATE), -1.0)
    fn(ctypes.c_long(z.shape[0]), ctypes.c_void_p(z.ctypes.data), ctypes.c_void_p(P.ctypes.data),
       ctypes.c_long(p_stride), ctypes.c_void_p(out.ctypes.data))
    return out


def scalar_rhs(be: backends.CBackend, z: np.ndarray, P: np.ndarray) -> np.ndarray:
    """The scalar generated rhs, one call per state with its own row of ``P`` (M, np)."""
    fn = getattr(be.lib, f"f2bp_o{be.order}_rhs")
    out = np.empty((z.shape[0], contract.NSTATE))
    for k in range(z.shape[0]):
        zk, pk, ok = (np.ascontiguousarray(z[k]), np.ascontiguousarray(P[k]),
                      np.empty(contract.NSTATE))
        fn(ctypes.c_void_p(zk.ctypes.data), ctypes.c_void_p(pk.ctypes.data),
           ctypes.c_void_p(ok.ctypes.data))
        out[k] = ok
    return out


@pytest.mark.parametrize("order", [2, 4])
def test_vecp_kernel_is_the_scalar_rhs_with_each_states_parameters(order):
    be = c_backend(order)
    lib = be.lib
    entries = {"vecp": getattr(lib, f"f2bp_o{order}_rhs_vecp"),
               "vecp_baseline": getattr(lib, f"f2bp_o{order}_rhs_vecp_baseline")}
    rows = np.stack([params(k, order).vector for k in range(9)])
    for n in range(10):
        ps = [params(k, order) for k in range(n)]
        z = np.stack([state(k, p) for k, p in enumerate(ps)]) if n else np.zeros((0, 21))
        P = np.ascontiguousarray(rows[:max(n, 1)])
        ref = scalar_rhs(be, z, P)
        assert np.all(np.isfinite(ref))
        shared = scalar_rhs(be, z, np.repeat(P[:1], n, axis=0))
        if n > 1:  # the parameters matter: per-state rows differ from the shared row
            assert not np.array_equal(ref, shared)
        for name, fn in entries.items():
            got = call_vecp(fn, z, P, P.shape[1])
            assert np.array_equal(got, ref), (order, n, name)
            got0 = call_vecp(fn, z, P, 0)  # p_stride 0: the first row for every state
            assert np.array_equal(got0, shared), (order, n, name)
    # a padded stride (rows of np + 3 doubles) reads each state's row at k * p_stride
    z = np.stack([state(k, params(k, order)) for k in range(6)])
    wide = np.zeros((6, rows.shape[1] + 3))
    wide[:, :rows.shape[1]] = rows[:6]
    got = call_vecp(entries["vecp"], z, np.ascontiguousarray(wide), wide.shape[1])
    assert np.array_equal(got, scalar_rhs(be, z, rows[:6]))


def assert_bitwise(b: BatchSolution, ref: BatchSolution) -> None:
    assert b.status.tolist() == ref.status.tolist()
    assert np.array_equal(b.n_out, ref.n_out)
    np.testing.assert_array_equal(b.y, ref.y)
    for key in ("nfev", "nsteps", "naccept", "nreject", "t_reached"):
        np.testing.assert_array_equal(b.stats[key], ref.stats[key], err_msg=key)


def assert_is_simulate(b: BatchSolution, Z, Ps, **kw) -> None:
    for i in range(len(Z)):
        s = simulate(Z[i], Ps[i], T_EVAL, method="dop853", **kw)
        n = int(b.n_out[i])
        assert b.status[i] == s.status, i
        assert n == s.t.size, i
        np.testing.assert_array_equal(b.z[i, :n], s.z, err_msg=f"state {i}")
        for key in ("nfev", "nsteps", "naccept", "nreject"):
            assert int(b.stats[key][i]) == getattr(s, key), (i, key)
        assert float(b.stats["t_reached"][i]) == s.t_reached


@pytest.mark.parametrize("M", range(10))
def test_lockstep_batch_sizes_0_to_9_are_bitwise_simulate(M):
    c_backend(2)
    Ps = [params(k) for k in range(M)]
    Z = np.stack([state(k, p) for k, p in enumerate(Ps)]) if M else np.zeros((0, 21))
    b = simulate_batch(Z, Ps, T_EVAL, **TOL)
    assert b.path == "lockstep"
    assert b.status.tolist() == ["success"] * M
    assert_bitwise(b, simulate_batch(Z, Ps, T_EVAL, lockstep=False, **TOL))
    assert_is_simulate(b, Z, Ps, **TOL)
    if M > 1:  # the states took different steps (each its own error control)
        assert len(set(b.stats["nsteps"].tolist())) > 1


@pytest.mark.parametrize(("order", "kw"), [
    (4, {"rtol": 1e-10, "atol": 1e-12}),
    (2, {"rtol": 1e-14, "atol": 1e-14, "precision": "compensated"}),
])
def test_lockstep_higher_order_and_compensated_are_bitwise_simulate(order, kw):
    c_backend(order)
    Ps = [params(k, order) for k in range(6)]
    Z = np.stack([state(k, p) for k, p in enumerate(Ps)])
    b = simulate_batch(Z, Ps, T_EVAL, **kw)
    assert b.path == "lockstep"
    assert_bitwise(b, simulate_batch(Z, Ps, T_EVAL, lockstep=False, **kw))
    assert_is_simulate(b, Z, Ps, **kw)
    # one shared parameter row (p_stride 0 in the kernel)
    s = simulate_batch(Z, Ps[1], T_EVAL, **kw)
    assert_is_simulate(s, Z, [Ps[1]] * len(Z), **kw)


def test_failing_lanes_do_not_disturb_the_others():
    c_backend(2)
    Ps = [params(k) for k in range(7)]
    Z = np.stack([state(k, p) for k, p in enumerate(Ps)])
    Z[2] = state(2, Ps[2], speed=0.02)  # nearly radial: falls onto body 1
    # a collision (terminal event) in one lane
    b = simulate_batch(Z, Ps, T_EVAL, min_separation=1.0, **TOL)
    assert b.path == "lockstep"
    assert b.status[2] == "collision" and 0 < b.n_out[2] < T_EVAL.size
    assert [b.status[i] for i in (0, 1, 3, 4, 5, 6)] == ["success"] * 6
    assert_bitwise(b, simulate_batch(Z, Ps, T_EVAL, min_separation=1.0, lockstep=False, **TOL))
    good = [0, 1, 3, 4, 6]
    alone = simulate_batch(Z[good], [Ps[i] for i in good], T_EVAL, min_separation=1.0, **TOL)
    np.testing.assert_array_equal(b.y[good], alone.y)  # the failing lane changed nothing
    # without a floor, and a lane that starts almost at the singularity: the plunging lanes
    # fail (non-finite values, step too small or the step limit)
    Z[5] = state(5, Ps[5], speed=0.0)
    Z[5, contract.GAMMA] = [0.05, 0.0, 0.0]
    c = simulate_batch(Z, Ps, T_EVAL, max_steps=600, **TOL)
    assert c.status[5] in ("nonfinite", "step_too_small", "max_steps")
    assert c.status[2] in ("nonfinite", "step_too_small", "max_steps")
    assert [c.status[i] for i in good] == ["success"] * 5
    assert_bitwise(c, simulate_batch(Z, Ps, T_EVAL, max_steps=600, lockstep=False, **TOL))
    assert_is_simulate(c, Z, Ps, max_steps=600, **TOL)
    np.testing.assert_array_equal(c.y[good], alone.y)


def test_fallbacks_to_the_per_state_path():
    be = c_backend(2)
    Ps = [params(k) for k in range(3)]
    Z = np.stack([state(k, p) for k, p in enumerate(Ps)])
    assert simulate_batch(Z, Ps, T_EVAL, lockstep=False, **TOL).path == "per-state"
    assert simulate_batch(Z, Ps, T_EVAL, method="gbs", **TOL).path == "per-state"
    r = simulate_batch(Z, Ps, T_EVAL, reconstruct=True, **TOL)  # no vectorised rhs_attitude
    assert r.path == "per-state"
    s = simulate(Z[1], Ps[1], T_EVAL, reconstruct=True, **TOL)
    np.testing.assert_array_equal(r.z[1], s.z)
    np.testing.assert_array_equal(r.R1[1], s.R1)
    with pytest.raises(F2BPInputError, match="lockstep must be True or False"):
        simulate_batch(Z, Ps, T_EVAL, lockstep="yes")
    P = np.stack([p.vector for p in Ps])
    with pytest.raises(ValueError, match="for dop853 only"):
        BatchStepper(be.lib, be.rhs_ptr, P, Z, 0.0, method="gbs", rtol=1e-9, atol=1e-9,
                     vec_fn=be.rhs_vecp_ptr)
    bs = BatchStepper(be.lib, be.rhs_ptr, P, Z, 0.0, method="dop853", rtol=1e-9, atol=1e-9,
                      vec_fn=be.rhs_vecp_ptr)
    one = np.ones(3, dtype=np.int64)
    with pytest.raises(ValueError, match="only once"):
        bs.advance([0, 0], T_EVAL, one * T_EVAL.size, np.zeros((3, T_EVAL.size, 21)),
                   np.zeros(3, dtype=np.int64), t_end=np.full(3, 40.0), hmax=np.zeros(3),
                   step_limit=np.zeros(3, dtype=np.int64))
