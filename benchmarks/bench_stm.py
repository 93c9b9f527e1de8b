"""The state-transition matrix over 100 Didymos orbits (issue 12 target: at rtol 1e-12 the
variational run costs at most 25x the plain run).

For each order and method (dop853, gbs) the shipped Didymos scenario (no attitude) is run with
and without ``variational=True`` at rtol = atol = 1e-12, timed in turns
(:func:`bench_common.time_interleaved`); the variational run takes the same steps (error norm
on z only), so the ratio is the cost of ``rhs_variational`` (rhs, jacobian, the 21 x 21
product) and of the 462-dimensional stage arithmetic against the 21-dimensional one.  A third
run adds the parameter sensitivities :data:`SENSITIVITIES` (``rhs_sensitivity``: also the dense
``d zdot/dp`` and ``J S``; 9 columns), timed in the same turns (``sens``, ``sens_ratio``).

heyoka comparison (order 2 only: its equations come from generated/expressions_o2.json through
:mod:`bench_heyoka`, like section 2): the same right-hand sides in the same units as section 2
(the scenario's SI units, state scaled per block by powers of two, z = diag(s) w, so heyoka's
infinity-norm error control sees components of order one), extended with
``heyoka.var_ode_sys(sys, heyoka.var_args.vars, order=1)`` (the 441 first-order sensitivities
d w / d w0, started at the identity) and integrated by ``taylor_adaptive(...,
compact_mode=True)`` over the same output grid (compact mode as in section 2: with
``compact_mode=False`` the 462-equation system had not finished compiling after 7 minutes at
tol 1e-12 on this shared machine under load ~4 (stopped), against 5 s compact).  The STM
error of each run is max |Phi_w - Phi_w,ref| / max |Phi_w,ref| in the scaled variables
(Phi_w = diag(s)^-1 Phi_z diag(s)), against f2bp dop853 at rtol = atol = 1e-15; heyoka at
tol = eps checks how well that reference resolves.  heyoka is timed warm (construction, i.e.
the LLVM compilation, reported apart) at the loosest tolerance of a sweep whose STM error is
at most f2bp's at rtol 1e-12.

Run alone: ``python benchmarks/bench_stm.py [--quick]`` prints the rows as JSON."""

from __future__ import annotations

import json
import sys
from typing import Any

import bench_common as bc
import numpy as np

#: the parameters of the sensitivity rows (9 columns: G, m1, m2, the six entries of I2)
SENSITIVITIES = ("G", "m1", "m2", "I2")


def _phi_w(stm_z: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """diag(s)^-1 Phi_z diag(s): the STM of the scaled variables w = z / s."""
    return stm_z * (scale[None, :] / scale[:, None])


def _stm_err(phi_w: np.ndarray, ref_w: np.ndarray) -> float:
    return float(np.abs(phi_w - ref_w).max() / np.abs(ref_w).max())


def heyoka_compare(hy: Any, orbits: float, f2bp_rows: list[dict[str, Any]], rounds: int,
                   tols: list[float], compact: bool = True) -> dict[str, Any]:
    """The heyoka var_ode_sys rows at order 2 (see the module docstring)."""
    import bench_heyoka as bh

    import f2bp_sym
    from f2bp_sym.runtime.app.scenario import load_scenario

    sc = load_scenario("didymos", overrides={"order": 2, "time.duration": orbits,
                                             "time.outputs_per_orbit": 20})
    z0, params, t_eval, _ = sc.build()
    z0 = np.asarray(z0, float)
    p = np.asarray(params.vector, float)
    n = z0.size
    scale = bh.block_scale(z0)
    spec = bh.load_spec()
    variables, rhs = bh.rhs_expressions(hy, spec, scale)
    system = list(zip(variables[:n], rhs, strict=True))
    vsys = hy.var_ode_sys(system, hy.var_args.vars, order=1)

    bc.log("section 7: reference STM (f2bp dop853 rtol=atol=1e-15)")
    ref = f2bp_sym.simulate(z0, params, t_eval, variational=True, method="dop853",
                            rtol=1e-15, atol=1e-15)
    if not ref.success:
        raise RuntimeError(f"reference STM run failed: {ref.message}")
    ref_w = _phi_w(np.asarray(ref.stm[-1]), scale)
    ref_z = np.asarray(ref.z[-1])

    def heyoka_run(tol: float, timed: bool) -> dict[str, Any]:
        tb, ta = bc.wall(lambda: hy.taylor_adaptive(vsys, z0 / scale, pars=p, tol=tol,
                                                    compact_mode=compact))
        s0 = np.array(ta.state, copy=True)  # z0 / s and the identity
        holder: dict[str, Any] = {}

        def go():
            ta.time = float(t_eval[0])
            ta.state[:] = s0
            holder["r"] = ta.propagate_grid(np.asarray(t_eval, float))

        tm = bc.time_calls(go, repeat=min(rounds, 2) if timed else 1, warmup=0)
        res = holder["r"]
        if not any(k in str(res[0]) for k in ("time_limit", "success")):
            raise RuntimeError(f"heyoka tol={tol:g}: outcome {res[0]}")
        last = np.asarray(res[-1])[-1]
        phi_w = np.vstack([last[ta.get_vslice(order=1, component=i)] for i in range(n)])
        row = {"tol": tol, "compact_mode": compact, "taylor_order": int(ta.order),
               "nsteps": int(res[3]),
               "compile_s": tb, "run": tm.as_dict(),
               "stm_err": _stm_err(phi_w, ref_w),
               "z_err": float(np.abs(last[:n] * scale - ref_z).max() / np.abs(ref_z).max())}
        bc.log(f"  heyoka var_ode_sys tol={tol:g}: order {row['taylor_order']}, "
               f"{row['nsteps']} steps, compile {tb:.1f} s, run {tm.best:.3f} s, "
               f"STM err {row['stm_err']:.2e}")
        return row

    check = heyoka_run(float(np.finfo(float).eps), timed=False)
    out: dict[str, Any] = {"reference": {"kind": "f2bp dop853 rtol=atol=1e-15, variational",
                                         "nsteps": int(ref.nsteps),
                                         "heyoka_eps_diff": check["stm_err"]},
                           "sweep": [], "rows": []}
    for fr in f2bp_rows:
        if fr["order"] != 2:
            continue
        sol = f2bp_sym.simulate(z0, params, t_eval, variational=True, method=fr["method"],
                                rtol=1e-12, atol=1e-12)
        fr["stm_err"] = _stm_err(_phi_w(np.asarray(sol.stm[-1]), scale), ref_w)
    target = min(fr["stm_err"] for fr in f2bp_rows if fr["order"] == 2)
    chosen = None
    for tol in tols:  # loosest first
        r = heyoka_run(tol, timed=False)
        out["sweep"].append(r)
        if r["stm_err"] <= target:
            chosen = tol
            break
    out["reached"] = chosen is not None
    if chosen is None:  # reported as such: heyoka timed at the tightest tolerance tried
        bc.log(f"  no heyoka tolerance in {tols} reaches f2bp's STM error {target:.2e}")
        chosen = tols[-1]
    best = heyoka_run(chosen, timed=True)
    out["chosen"] = best
    for fr in f2bp_rows:
        if fr["order"] == 2:
            out["rows"].append({"method": fr["method"], "f2bp_s": fr["stm"]["best"],
                                "f2bp_stm_err": fr["stm_err"], "heyoka_s": best["run"]["best"],
                                "heyoka_stm_err": best["stm_err"], "heyoka_tol": chosen,
                                "f2bp_nsteps": fr["nsteps"], "heyoka_nsteps": best["nsteps"],
                                "ratio": fr["stm"]["best"] / best["run"]["best"]})
    return out


def run(orders: list[int], orbits: float = 100.0, rounds: int = 3, hy: Any = None,
        tols: list[float] | None = None) -> dict[str, Any]:
    import f2bp_sym
    from f2bp_sym.runtime.app.scenario import load_scenario

    rows = []
    for order in orders:
        sc = load_scenario("didymos", overrides={"order": order, "time.duration": orbits,
                                                 "time.outputs_per_orbit": 20})
        z0, p, t_eval, _ = sc.build()
        for method in ("dop853", "gbs"):
            kw = {"method": method, "rtol": 1e-12, "atol": 1e-12}
            last: dict[str, Any] = {}

            def plain(kw=kw, z0=z0, p=p, t=t_eval, last=last):
                last["plain"] = f2bp_sym.simulate(z0, p, t, **kw)

            def variational(kw=kw, z0=z0, p=p, t=t_eval, last=last):
                last["stm"] = f2bp_sym.simulate(z0, p, t, variational=True, **kw)

            def sensitivity(kw=kw, z0=z0, p=p, t=t_eval, last=last):
                last["sens"] = f2bp_sym.simulate(z0, p, t, variational=True,
                                                 sensitivities=SENSITIVITIES, **kw)

            tm = bc.time_interleaved({"plain": plain, "stm": variational, "sens": sensitivity},
                                     rounds)
            a, b, c = last["plain"], last["stm"], last["sens"]
            if not (a.success and b.success and c.success):
                raise RuntimeError(f"order {order} {method}: {a.message} / {b.message} / "
                                   f"{c.message}")
            rows.append({
                "order": order, "method": method, "orbits": orbits,
                "plain": tm["plain"].as_dict(), "stm": tm["stm"].as_dict(),
                "ratio": tm["stm"].best / tm["plain"].best,
                "nsteps": int(b.nsteps), "same_steps": int(a.nsteps) == int(b.nsteps),
                "same_z": bool(np.array_equal(a.z, b.z)),
                "max_abs_stm": float(np.abs(b.stm[-1]).max()),
                "sens": tm["sens"].as_dict(), "sens_ratio": tm["sens"].best / tm["plain"].best,
                "sens_columns": len(c.sensitivity_names),
                "sens_same_stm": bool(np.array_equal(b.stm, c.stm)),
            })
            bc.log(f"order {order} {method}: plain {tm['plain'].best:.3f} s, stm "
                   f"{tm['stm'].best:.3f} s, ratio {rows[-1]['ratio']:.1f}; with "
                   f"{len(c.sensitivity_names)} sensitivities {tm['sens'].best:.3f} s, ratio "
                   f"{rows[-1]['sens_ratio']:.1f}")
    out: dict[str, Any] = {"rows": rows, "target_ratio": 25.0}
    if hy is not None and 2 in orders:
        out["heyoka"] = heyoka_compare(hy, orbits, rows, rounds,
                                       tols or [1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12])
    return out


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    hy = bc.heyoka_module("--no-heyoka" in sys.argv)
    out = (run([2], orbits=5.0, rounds=2, hy=hy, tols=[1e-6, 1e-8, 1e-10]) if quick
           else run([2, 4], hy=hy))
    print(json.dumps(out, indent=1))
