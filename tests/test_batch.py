"""The batched C stepping (csrc/f2bp_batch.c, f2bp_sym.simulate_batch) and its use by the
ensemble tasks.

References: each state of a batch against ``simulate`` of that state alone (the per-state C
loop of the Integrator: the batch must give the same bytes, steps and status), for batch sizes
0..9, dop853 and gbs, shared and per-state parameters; spheres without spin against Kepler
(tests/oracles/analytic.py); one failing state (a collision, a step limit) among good ones;
the ensemble chunk through the batch against the per-sample reference path.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles import analytic

from f2bp_sym import BatchSolution, F2BPInputError, Params, contract, simulate, simulate_batch

G, M1, M2 = 1.0, 3.0, 1.0
T_EVAL = np.linspace(0.0, 40.0, 23)
TOL = {"rtol": 1e-11, "atol": 1e-11}


def params(k: int = 0) -> Params:
    """Triaxial bodies; body 2's mass and body 1's inertia change with ``k``."""
    s = 1.0 + 0.07 * k
    return Params(G=G, m1=M1, m2=M2 * s,
                  I1=(0.4 * s * M1 * 0.64, 0.45 * M1 * 0.64, 0.5 * M1 * 0.64),
                  I2=(0.3 * M2 * 0.25, 0.4 * M2 * 0.25, 0.5 * M2 * 0.25))


def state(k: int = 0, p: Params | None = None, speed: float = 0.9) -> np.ndarray:
    """A bound, inclined, spinning state (different for each ``k``)."""
    p = params(k) if p is None else p
    m = p.m1 * p.m2 / (p.m1 + p.m2)
    z = np.zeros(contract.NSTATE)
    z[contract.R] = np.eye(3).ravel()
    gam = np.array([4.0 + 0.13 * k, 0.0, 0.1])
    P = m * np.array([0.0, speed - 0.01 * k, 0.05])
    z[contract.GAMMA] = gam
    z[contract.P] = P
    z[contract.PI1] = p.I1 @ np.array([0.0, 0.02 * k, 0.3]) + np.cross(gam, P)
    z[contract.PI2] = p.I2 @ np.array([0.0, 0.01, 0.2 + 0.01 * k])
    return z


def assert_same_as_simulate(b: BatchSolution, Z, Ps, method: str, **kw) -> None:
    for i in range(len(Z)):
        s = simulate(Z[i], Ps[i], T_EVAL, method=method, **kw)
        n = int(b.n_out[i])
        assert b.status[i] == s.status, i
        assert n == s.t.size, i
        np.testing.assert_array_equal(b.z[i, :n], s.z, err_msg=f"state {i}")
        assert np.isnan(b.y[i, n:]).all()
        if s.R1 is not None:
            np.testing.assert_array_equal(b.R1[i, :n], s.R1)
        for key in ("nfev", "nsteps", "naccept", "nreject"):
            assert int(b.stats[key][i]) == getattr(s, key), (i, key)
        assert float(b.stats["t_reached"][i]) == s.t_reached


@pytest.mark.parametrize("method", ["dop853", "gbs"])
@pytest.mark.parametrize("M", range(10))
def test_batch_sizes_0_to_9_are_bitwise_simulate(method, M):
    Z = np.stack([state(k) for k in range(M)]) if M else np.zeros((0, contract.NSTATE))
    Ps = [params(k) for k in range(M)]
    b = simulate_batch(Z, Ps, T_EVAL, method=method, **TOL)
    assert b.y.shape == (M, T_EVAL.size, contract.NSTATE) and len(b) == M
    assert b.status.tolist() == ["success"] * M
    assert_same_as_simulate(b, Z, Ps, method, **TOL)


@pytest.mark.parametrize("method", ["dop853", "gbs"])
def test_shared_parameters_and_attitude_are_bitwise_simulate(method):
    p = params(1)
    Z = np.stack([state(k, p) for k in range(4)])
    b = simulate_batch(Z, p, T_EVAL, method=method, reconstruct=True, **TOL)
    assert b.y.shape == (4, T_EVAL.size, contract.NSTATE_ATTITUDE)
    assert_same_as_simulate(b, Z, [p] * 4, method, reconstruct=True, **TOL)
    # the same states with other parameters per state: different steps, still each simulate's
    Ps = [params(k) for k in range(4)]
    c = simulate_batch(Z, np.stack([q.vector for q in Ps]), T_EVAL, method=method, **TOL)
    assert not np.array_equal(c.z[1:], b.z[1:])
    assert_same_as_simulate(c, Z, Ps, method, **TOL)


def test_rk4_is_bitwise_simulate():
    Z = np.stack([state(k) for k in range(3)])
    Ps = [params(k) for k in range(3)]
    b = simulate_batch(Z, Ps, T_EVAL, method="rk4", h=0.05)
    assert_same_as_simulate(b, Z, Ps, "rk4", h=0.05)


def test_spheres_follow_kepler():
    """Independent of simulate: non-spinning spheres move on Kepler orbits."""
    p = Params(G=G, m1=M1, m2=M2, I1=(0.4 * M1 * 0.64,) * 3, I2=(0.4 * M2 * 0.25,) * 3)
    m = M1 * M2 / (M1 + M2)
    Z, starts = [], []
    for e in (0.1, 0.3, 0.6):
        r0 = np.array([4.0, 0.0, 0.0])
        v0 = np.array([0.0, math.sqrt(G * (M1 + M2) / 4.0 * (1 + e)), 0.0])  # periapsis
        z = np.zeros(contract.NSTATE)
        z[contract.R] = np.eye(3).ravel()
        z[contract.GAMMA], z[contract.P] = r0, m * v0
        z[contract.PI1] = np.cross(r0, m * v0)
        Z.append(z)
        starts.append((r0, v0))
    b = simulate_batch(np.stack(Z), p, T_EVAL, rtol=1e-13, atol=1e-13)
    for i, (r0, v0) in enumerate(starts):
        pos, _ = analytic.kepler(r0, v0, G * (M1 + M2), T_EVAL)
        np.testing.assert_allclose(b.z[i, :, 15:18], pos, rtol=0, atol=1e-9)


def test_a_failing_state_does_not_stop_the_others():
    Ps = [params(k) for k in range(5)]
    Z = np.stack([state(k) for k in range(5)])
    Z[2] = state(2, speed=0.05)  # nearly radial: falls onto body 1
    b = simulate_batch(Z, Ps, T_EVAL, min_separation=1.0, **TOL)
    assert b.status.tolist() == ["success", "success", "collision", "success", "success"]
    assert 0 < b.n_out[2] < T_EVAL.size
    assert np.linalg.norm(b.z[2, b.n_out[2] - 1, 15:18]) >= 1.0
    assert_same_as_simulate(b, Z, Ps, "dop853", min_separation=1.0, **TOL)
    # a step limit that only the plunging state reaches
    c = simulate_batch(Z, Ps, T_EVAL, max_steps=400, **TOL)
    assert c.status[2] in ("max_steps", "nonfinite", "step_too_small")
    assert [c.status[i] for i in (0, 1, 3, 4)] == ["success"] * 4
    assert_same_as_simulate(c, Z, Ps, "dop853", max_steps=400, **TOL)


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"Z0": np.zeros((2, 20))}, r"Z0 must have shape \(M, 21\)"),
    ({"Z0": "x"}, "Z0 must be"),
    ({"nan_row": 1}, r"Z0\[1\] has non-finite entries"),
    ({"P": "p"}, "P must be a Params"),
    ({"P_rows": 3}, "P: 3 parameter rows for 2 states"),
    ({"bad_P": 1}, r"P\[1\]"),
    ({"method": "splitting"}, "method must be one of"),
    ({"rtol": -1.0}, "rtol"),
    ({"rtol": 1e-30}, "rtol = 1e-30 is below"),
    ({"atol": [1.0, 2.0]}, "atol must be a scalar or have 21"),
    ({"t_eval": [0.0, float("nan")]}, "t_eval"),
    ({"method": "rk4"}, "needs a step size h"),
    ({"method": "rk4", "h": 0.1, "rtol": 1e-9}, "fixed-step"),
    ({"min_separation": 10.0}, r"Z0\[0\]: the separation"),
    ({"max_steps": 0}, "max_steps must be a positive integer"),
    ({"precision": "quad"}, "precision must be one of"),
])
def test_bad_arguments_are_named(kwargs, needle):
    Z = np.stack([state(0), state(1)])
    P: object = [params(0), params(1)]
    kw = dict(kwargs)
    if "Z0" in kw:
        Z = kw.pop("Z0")
    if "nan_row" in kw:
        Z[kw.pop("nan_row"), 3] = np.nan
    if "P" in kw:
        P = kw.pop("P")
    if "P_rows" in kw:
        P = [params(k) for k in range(kw.pop("P_rows"))]
    if "bad_P" in kw:
        rows = np.stack([params(0).vector, params(1).vector])
        rows[kw.pop("bad_P"), 1] = -1.0  # a negative mass
        P = rows
    t_eval = kw.pop("t_eval", T_EVAL)
    with pytest.raises(F2BPInputError, match=needle):
        simulate_batch(Z, P, t_eval, **kw)


# ------------------------------------------------------------------ the ensemble tasks
ENSEMBLE = """
name = "kicked-ellipsoids"
[body1]
semi_axes = [420.0, 410.0, 310.0]
density = 2170.0
inertia = "ellipsoid"
period_hours = 2.26
[body2]
semi_axes = [87.0, 85.0, 57.0]
density = 2400.0
inertia = "ellipsoid"
spin = "synchronous"
[attitude]
locked = true
offset_deg = 0.0
[orbit]
type = "circular"
separation = 1190.0
[time]
duration = 3.0
unit = "orbits"
outputs_per_orbit = 20
[integrator]
method = "METHOD"
rtol = 1e-11
atol = 1e-11
[output]
reconstruct = true
[[impact]]
name = "kick"
after_orbits = 1.5
frame = "orbit"
mass = 579.4
velocity = [0.0, -6144.9, 0.0]
beta = 3.0
[ensemble]
samples = 9
seed = 3
chunk = 9
[ensemble.vary]
"body2.density" = { normal = [2400.0, 300.0] }
"attitude.offset_deg" = { normal = [0.0, 1.0] }
"orbit.separation" = { values = [1190.0, 1150.0, 400.0] }
"impact.beta" = { values = [3.0, 150.0, 2.0] }
"""


@pytest.mark.parametrize("method", ["dop853", "gbs"])
def test_ensemble_chunk_through_the_batch_is_bitwise_the_per_sample_path(method):
    pytest.importorskip("zarr", reason="the ensemble extra is installed by make venv")
    from f2bp_sym.runtime.app.ensemble import Ensemble
    from f2bp_sym.runtime.app.ensemble.batchrun import run_samples
    from f2bp_sym.runtime.app.ensemble.outputs import STATUS_CODES, run_chunk_arrays

    ens = Ensemble(ENSEMBLE.replace("METHOD", method))
    runs = run_samples(ens, list(range(ens.samples)))
    assert all(r is not None for r in runs)  # every sample went through the batch
    ref = run_chunk_arrays(ens, 0, batch=False)
    got = run_chunk_arrays(ens, 0, batch=True)
    assert set(got) == set(ref)
    for name in ref:
        assert got[name].dtype == ref[name].dtype, name
        np.testing.assert_array_equal(got[name], ref[name], err_msg=name)
    st = ref["status"].tolist()  # (separation, beta): the first grid field varies fastest
    ok, bad, hit = STATUS_CODES["success"], STATUS_CODES["invalid_input"], STATUS_CODES["collision"]
    assert st == [ok, ok, bad, hit, hit, bad, ok, ok, bad]  # 400 m < r1 + r2 = 507 m: refused
    # beta = 150 drops Dimorphos onto Didymos after the kick (at 1.5 of 3 orbits)
    assert ref["t_reached"][0] / 2 < ref["t_reached"][3] < ref["t_reached"][0]
    # a kick against the motion shortens the period
    assert (ref["period_change"][[0, 1, 6, 7]] < 0).all()


@pytest.mark.parametrize("method", ["dop853", "gbs"])
def test_batch_stepper_events_beyond_the_hit_buffer_match_the_single_stepper(method):
    """~50 apsis crossings per state (the hit buffer holds 16): drained and resumed, the hits
    and rows are those of the single C stepper with the same event."""
    from f2bp_sym.runtime.core import backends, steppers
    from f2bp_sym.runtime.core.batchstep import BatchStepper

    be = backends.get_backend(2, "c")
    Ps = [params(k) for k in range(3)]
    Z = np.stack([state(k) for k in range(3)])
    t = np.linspace(0.0, 600.0, 31)
    ev = steppers.EventSpec("radial_velocity")
    cls = steppers.Dop853 if method == "dop853" else steppers.Gbs
    bs = BatchStepper(be.lib, be.rhs_ptr, np.stack([p.vector for p in Ps]), Z, 0.0,
                      method=method, rtol=1e-10, atol=1e-10, events=[[ev]] * 3)
    yout = np.empty((3, t.size, contract.NSTATE))
    done = np.zeros(3, dtype=np.int64)
    codes = bs.advance(np.arange(3), t, np.full(3, t.size), yout, done,
                       t_end=np.full(3, t[-1]), hmax=np.full(3, t[-1]),
                       step_limit=np.zeros(3, dtype=np.int64))
    assert codes.tolist() == [contract.STATUS_CODES["success"]] * 3
    for i in range(3):
        one = cls(be.lib, be.rhs_ptr, Ps[i].vector, Z[i], 0.0, rtol=1e-10, atol=1e-10,
                  t_end=t[-1], hmax=t[-1], events=[ev])
        rows = np.empty((t.size, contract.NSTATE))
        assert one.advance(t, rows) == contract.STATUS_CODES["success"]
        np.testing.assert_array_equal(yout[i], rows)
        a, b = bs.take_events(i), one.take_events()
        assert len(a) == len(b) > 40
        assert [(h.t, h.index, h.direction) for h in a] == [(h.t, h.index, h.direction) for h in b]
        np.testing.assert_array_equal(np.stack([h.y for h in a]), np.stack([h.y for h in b]))
        assert int(bs.stats["nsteps"][i]) == one.stats.nsteps


@pytest.mark.parametrize(("method", "option"), [("gbs", {"sequence": "bulirsch"}),
                                                 ("dop853", {"precision": "plain"}),
                                                 ("dop853", {"precision": "compensated"})])
def test_method_settings_are_those_of_simulate(method, option):
    Z = np.stack([state(k) for k in range(3)])
    Ps = [params(k) for k in range(3)]
    b = simulate_batch(Z, Ps, T_EVAL, method=method, **option, **TOL)
    assert_same_as_simulate(b, Z, Ps, method, **option, **TOL)


def rotation_about_z(angle: float, stretch: float = 0.0) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0 + stretch]])


@pytest.mark.parametrize(("row", "edit", "needle"), [
    (3, "stretch", r"Z0\[3\]\[0:9\] \(R\) is not orthogonal"),
    (2, "reflect", r"Z0\[2\]\[0:9\] \(R\) is not a rotation"),
    (4, "gamma", r"Z0\[4\]\[15:18\] \(Gamma\) is zero"),
    (1, "inf", r"Z0\[1\] has non-finite entries at indices \[7\]"),
])
def test_rows_are_checked_like_check_state(row, edit, needle):
    """The batched screen of the initial states (batch._check_rows) accepts and rejects
    what the per-state check (checks.check_state) does, naming the first bad row: R off
    SO(3) by 2e-10 in max |R^T R - I| (over the 1e-10 tolerance) or a reflection, Gamma = 0,
    an infinite entry; R off by 0.7e-10 (inside the tolerance, outside the screen's margin)
    is accepted."""
    Z = np.stack([state(k) for k in range(6)])
    Ps = [params(k) for k in range(6)]
    Z[5, :9] = rotation_about_z(0.3, 0.35e-10).ravel()  # |R^T R - I| = 0.7e-10: accepted
    if edit == "stretch":
        Z[row, :9] = rotation_about_z(1.1, 1e-10).ravel()
    elif edit == "reflect":
        Z[row, :9] = (rotation_about_z(0.2) @ np.diag([1.0, 1.0, -1.0])).ravel()
    elif edit == "gamma":
        Z[row, 15:18] = 0.0
    else:
        Z[row, 7] = np.inf
    Z[row + 1, 3] = np.nan  # a later bad row: the first one is named
    with pytest.raises(F2BPInputError, match=needle):
        simulate_batch(Z, Ps, T_EVAL, **TOL)
    good = np.delete(Z, [row, row + 1], axis=0)
    b = simulate_batch(good, [Ps[k] for k in range(6) if k not in (row, row + 1)], T_EVAL,
                       **TOL)
    assert list(b.status) == ["success"] * good.shape[0]
