"""Section 2: the shipped Didymos scenario over many mutual orbits.

f2bp dop853 (stepping loop in C) vs scipy.integrate.solve_ivp(method="DOP853") on the f2bp
right-hand sides, heyoka's Taylor integrator, a long-double reference, tolerance sweeps (the
work-precision plot) and cold starts in fresh subprocesses."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import bench_common as bc
import numpy as np

EPS = float(np.finfo(float).eps)


def _energy_casimir_errors(z_end: np.ndarray, z0: np.ndarray, P) -> tuple[float, float]:
    import f2bp_sym

    z_end = np.asarray(z_end, dtype=np.longdouble).astype(float)
    H0, C0 = float(f2bp_sym.energy(z0, P)), float(f2bp_sym.casimir(z0, P))
    H, C = float(f2bp_sym.energy(z_end, P)), float(f2bp_sym.casimir(z_end, P))
    return abs(H - H0) / abs(H0), abs(C - C0) / abs(C0)


class Runner:
    """Holds the set-up and the reference; measures one configuration at a time."""

    def __init__(self, setup: bc.Setup, hy: Any, quick: bool) -> None:
        import f2bp_sym

        self.s = setup
        self.hy = hy
        self.quick = quick
        self.P = setup.params
        self.p = setup.params.vector
        self.t0 = float(setup.t_eval[0])
        self.t_end = float(setup.t_eval[-1])
        self.ref: np.ndarray | None = None
        self.ref_info: dict[str, Any] = {}
        self.zdot_ref: np.ndarray | None = None
        f2bp_sym.rhs(setup.z0, self.P)  # load the C library before any timing

    # -- metrics
    def metrics(self, z_end: np.ndarray) -> dict[str, float]:
        e_H, e_C = _energy_casimir_errors(z_end, self.s.z0, self.P)
        out = {"energy_err": e_H, "casimir_err": e_C}
        if self.ref is not None:
            out["err"] = bc.block_rel_err(z_end, self.ref)
            out["block_errs"] = bc.block_errs(z_end, self.ref)
            dt, rem = bc.time_shift_split(z_end, self.ref, self.zdot_ref)
            out["time_shift"] = dt
            out["err_without_time_shift"] = rem
        return out

    # -- reference
    def reference(self) -> None:
        import f2bp_sym

        hy = self.hy
        if hy is not None:
            import bench_heyoka as bh

            spec = bh.load_spec()
            scale = bh.block_scale(self.s.z0)
            system = bh.ode_system(hy, spec, scale)
            ld = np.longdouble
            w0 = self.s.z0 / scale  # exact: powers of two
            finals = {}
            for tol, ha in ((None, True), (1e-17, False)):
                tb, ta = bc.wall(lambda tol=tol, ha=ha: bh.taylor(hy, system, w0, self.p, tol,
                                                                   fp=ld, high_accuracy=ha))
                tr, (out, res) = bc.wall(lambda ta=ta: bh.propagate(ta, w0, self.s.t_eval,
                                                                      fp=ld))
                finals[tol] = out[-1].astype(ld) * scale.astype(ld)
                if tol is None:
                    self.ref_info = {
                        "kind": "heyoka taylor_adaptive in long double (80-bit x87, eps "
                                f"{float(np.finfo(ld).eps):.3g}), tol = eps, "
                                "high_accuracy=True, compact_mode=True, state scaled per "
                                "block by powers of two",
                        "order": int(ta.order), "nsteps": int(res[3]), "wall_s": tb + tr,
                        "higher_precision": True,
                    }
                bc.log(f"  reference ld tol={tol}: {res[3]} steps, {tb + tr:.1f} s")
            self.ref = finals[None]
            self.ref_info["check_tol"] = 1e-17
            self.ref_info["check_diff"] = bc.block_rel_err(finals[1e-17], self.ref)
        else:
            tol = 1e-15
            sol = f2bp_sym.simulate(self.s.z0, self.P, self.s.t_eval, rtol=tol, atol=tol)
            self.ref = sol.z[-1].astype(np.longdouble)
            self.ref_info = {"kind": "f2bp dop853 at rtol=atol=1e-15 in double (heyoka "
                                     "missing): NOT higher precision; errors below ~1e-10 "
                                     "are not resolved",
                             "nsteps": sol.nsteps, "higher_precision": False}
        self.zdot_ref = np.asarray(f2bp_sym.rhs(self.ref.astype(float), self.P))

    # -- f2bp
    def f2bp(self, method: str, repeat: int = 2, **kw) -> dict[str, Any]:
        import f2bp_sym

        holder = {}

        def go():
            holder["sol"] = f2bp_sym.simulate(self.s.z0, self.P, self.s.t_eval, method=method,
                                              **kw)

        tm = bc.time_calls(go, repeat=repeat, warmup=0)
        sol = holder["sol"]
        row = {"method": f"f2bp {method}", "wall": tm.best, "wall_median": tm.median,
               "nsteps": sol.nsteps, "nfev": sol.nfev, "nreject": sol.nreject,
               "status": sol.status, "final": sol.z[-1].tolist(), **kw}
        row.update(self.metrics(sol.z[-1]))
        return row

    # -- solve_ivp
    def solve_ivp(self, backend: str, tol: float, repeat: int = 1,
                  t_eval: np.ndarray | None = None) -> dict[str, Any]:
        from scipy.integrate import solve_ivp

        import f2bp_sym

        P = self.P

        def fun(t, y):
            return f2bp_sym.rhs(y, P, backend=backend)

        te = self.s.t_eval if t_eval is None else t_eval
        holder = {}

        def go():
            holder["sol"] = solve_ivp(fun, (self.t0, self.t_end), self.s.z0, method="DOP853",
                                      t_eval=te, rtol=tol, atol=tol)

        tm = bc.time_calls(go, repeat=repeat, warmup=0)
        sol = holder["sol"]
        z_end = sol.y[:, -1]
        row = {"method": f"solve_ivp DOP853 ({backend} RHS)", "wall": tm.best,
               "wall_median": tm.median, "nfev": int(sol.nfev), "status": sol.message,
               "rtol": tol, "atol": tol, "final": z_end.tolist()}
        row.update(self.metrics(z_end))
        return row

    def solve_ivp_steps(self, tol: float) -> dict[str, int]:
        """Accepted / rejected steps of solve_ivp DOP853 (C RHS): a run without t_eval (the step
        sequence does not depend on t_eval; outputs come from dense output)."""
        from scipy.integrate import solve_ivp

        import f2bp_sym

        P = self.P
        sol = solve_ivp(lambda t, y: f2bp_sym.rhs(y, P), (self.t0, self.t_end), self.s.z0,
                        method="DOP853", rtol=tol, atol=tol)
        acc = sol.t.size - 1
        attempts = (int(sol.nfev) - 2) / 12.0
        return {"naccept": acc, "nreject": int(round(attempts)) - acc,
                "nfev_no_dense": int(sol.nfev)}

    # -- heyoka
    def heyoka(self, system: list, scale: np.ndarray, tol: float, label: str,
               high_accuracy: bool = False, repeat: int = 2) -> dict[str, Any]:
        import bench_heyoka as bh

        w0 = self.s.z0 / scale
        tb, ta = bc.wall(lambda: bh.taylor(self.hy, system, w0, self.p, tol,
                                           high_accuracy=high_accuracy))
        holder = {}

        def go():
            holder["r"] = bh.propagate(ta, w0, self.s.t_eval)

        tm = bc.time_calls(go, repeat=repeat, warmup=0)
        out, res = holder["r"]
        z_end = out[-1] * scale
        row = {"method": label, "wall": tm.best, "wall_median": tm.median, "tol": tol,
               "order": int(ta.order), "nsteps": int(res[3]), "status": str(res[0]),
               "construct_s": tb, "high_accuracy": high_accuracy, "final": z_end.tolist()}
        row.update(self.metrics(z_end))
        return row


# --------------------------------------------------------------------------------------------


def run(setup: bc.Setup, hy: Any, quick: bool, png: Path | None) -> dict[str, Any]:
    R = Runner(setup, hy, quick)
    res: dict[str, Any] = {"orbits": setup.orbits, "period": setup.period,
                           "n_outputs": int(setup.t_eval.size)}
    bc.log("section 2: reference")
    R.reference()
    res["reference"] = R.ref_info

    # ---- headline at 1e-12
    tol = 1e-12
    bc.log("section 2: f2bp dop853 at 1e-12")
    head = {"f2bp": R.f2bp("dop853", repeat=3, rtol=tol, atol=tol)}
    bc.log(f"  {head['f2bp']['wall']:.3f} s, {head['f2bp']['nsteps']} steps")
    bc.log("section 2: solve_ivp DOP853 with the f2bp NumPy RHS at 1e-12 (slow)")
    head["scipy_numpy"] = R.solve_ivp("numpy", tol)
    bc.log(f"  {head['scipy_numpy']['wall']:.1f} s, nfev {head['scipy_numpy']['nfev']}")
    head["scipy_c"] = R.solve_ivp("c", tol, repeat=1 if quick else 2)
    bc.log(f"  solve_ivp + C RHS: {head['scipy_c']['wall']:.2f} s")
    head["scipy_steps"] = R.solve_ivp_steps(tol)
    f_end = np.array(head["f2bp"]["final"])
    for k in ("scipy_numpy", "scipy_c"):
        head[k]["diff_vs_f2bp"] = bc.block_rel_err(np.array(head[k]["final"]), f_end)
    head["numpy_vs_c_rhs_diff"] = bc.block_rel_err(np.array(head["scipy_numpy"]["final"]),
                                                   np.array(head["scipy_c"]["final"]))
    res["headline"] = head

    # ---- sweeps (work-precision)
    sweeps: dict[str, list[dict[str, Any]]] = {}
    tols = [1e-6, 1e-8, 1e-10, 1e-12] if quick else [1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11,
                                                      1e-12, 1e-13, 1e-14, 1e-15, 1e-16, 3e-17]
    bc.log("section 2: f2bp dop853 sweep")
    sweeps["f2bp dop853"] = [R.f2bp("dop853", rtol=t, atol=t) for t in tols]
    bc.log("section 2: f2bp gbs (Romberg extrapolation) sweep")
    gtols = [1e-8, 1e-12] if quick else [1e-8, 1e-10, 1e-12, 1e-13, 1e-14, 1e-15, 1e-16]
    sweeps["f2bp gbs"] = [R.f2bp("gbs", rtol=t, atol=t) for t in gtols]
    spo = [100, 400] if quick else [250, 500, 1000, 2000, 4000, 8000]
    bc.log("section 2: f2bp splitting (order 4) sweep")
    sweeps["f2bp splitting-4"] = [R.f2bp("splitting", repeat=1, h=setup.period / k,
                                         splitting_order=4) for k in spo]
    bc.log("section 2: f2bp rk4 sweep")
    sweeps["f2bp rk4"] = [R.f2bp("rk4", repeat=1, h=setup.period / k)
                          for k in ([200] if quick else [1000, 2000, 4000])]
    bc.log("section 2: solve_ivp (C RHS) sweep")
    sv_tols = [1e-6, 1e-9] if quick else [1e-6, 1e-8, 1e-10, 1e-11, 1e-13]
    sweeps["solve_ivp DOP853 (C RHS)"] = [R.solve_ivp("c", t) for t in sv_tols]
    sweeps["solve_ivp DOP853 (C RHS)"].append(head["scipy_c"])
    sweeps["solve_ivp DOP853 (C RHS)"].sort(key=lambda r: -r["rtol"])
    sweeps["solve_ivp DOP853 (NumPy RHS)"] = [head["scipy_numpy"]]
    for name, rows in sweeps.items():
        for r in rows:
            bc.log(f"  {name}: wall {r['wall']:.3f} s err {r.get('err', float('nan')):.2e}")

    hy_rows: list[dict[str, Any]] = []
    if hy is not None:
        import bench_heyoka as bh

        spec = bh.load_spec()
        scale = bh.block_scale(setup.z0)
        sys_scaled = bh.ode_system(hy, spec, scale)
        sys_si = bh.ode_system(hy, spec, None)
        one = np.ones(21)
        bc.log("section 2: heyoka taylor_adaptive (double)")
        cfgs = [(sys_si, one, 1e-12, "heyoka SI", False), (sys_si, one, EPS, "heyoka SI", False)]
        htols = [1e-8, 1e-12, EPS] if quick else [1e-6, 1e-8, 1e-10, 1e-12, 1e-14, EPS]
        cfgs += [(sys_scaled, scale, t, "heyoka scaled", False) for t in htols]
        cfgs += [(sys_scaled, scale, EPS, "heyoka scaled", True)]
        for system, sc, t, label, ha in cfgs:
            r = R.heyoka(system, sc, t, label, high_accuracy=ha)
            hy_rows.append(r)
            bc.log(f"  {label} tol={t:.3g} ha={ha}: wall {r['wall']:.3f} s, {r['nsteps']} "
                   f"steps, err {r.get('err', float('nan')):.2e}")
        sweeps["heyoka SI"] = [r for r in hy_rows if r["method"] == "heyoka SI"]
        sweeps["heyoka scaled"] = [r for r in hy_rows if r["method"] == "heyoka scaled"
                                   and not r["high_accuracy"]]
        sweeps["heyoka scaled, high_accuracy"] = [r for r in hy_rows
                                                  if r["method"] == "heyoka scaled"
                                                  and r["high_accuracy"]]
    res["heyoka"] = hy_rows
    res["sweeps"] = sweeps

    # ---- why dop853 stops improving over long runs
    bc.log("section 2: dop853 accuracy diagnostics")
    import bench_diag

    res["diag"] = (bench_diag.run(R, hy, nsteps_ld=250, split_per_orbit=400, nsteps_hilo=200)
                   if quick else bench_diag.run(R, hy))

    # ---- cold starts
    bc.log("section 2: cold starts (fresh subprocesses)")
    res["cold"] = cold_starts(setup, hy, quick)

    if png is not None:
        res["plot"] = work_precision_plot(sweeps, png, setup, R.ref_info)
    return res


# --------------------------------------------------------------------------------------------
# cold starts
# --------------------------------------------------------------------------------------------


def _subprocess(task: str, arg: str, env: dict[str, str]) -> dict[str, Any]:
    cmd = [sys.executable, str(bc.BENCH_DIR / "bench_cold.py"), task, arg]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"{task} failed:\n{res.stderr[-2000:]}")
    out = json.loads(res.stdout.strip().splitlines()[-1])
    out["wall"] = wall
    return out


def cold_starts(setup: bc.Setup, hy: Any, quick: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="f2bp-bench-cold-") as tmp:
        tmp = Path(tmp)
        env = dict(os.environ)
        # as installed packages are used: byte-compiled modules (this environment sets
        # PYTHONDONTWRITEBYTECODE and the editable install ships no .pyc: keep them in a
        # private cache, filled by the warm-up below); the same environment for every tool
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(tmp / "pycache")
        job = {"orbits": setup.orbits,
               "opo": int(round((setup.t_eval.size - 1) / setup.orbits)), "tol": 1e-12}
        (tmp / "f2bp.json").write_text(json.dumps(job))
        # warm the OS file cache (imports of everything) so that no run pays for disk reads
        subprocess.run([sys.executable, "-c",
                        "import numpy, sympy, f2bp_sym, f2bp_sym.codegen.generate"
                        + (", heyoka" if hy is not None else "")],
                       check=True, capture_output=True, env=env)
        if quick:  # the library this process already uses (no compilation)
            env_f = env
        else:
            env_f = dict(env, F2BP_SYM_CACHE=str(tmp / "cache"))
            r = _subprocess("f2bp", str(tmp / "f2bp.json"), env_f)
            out["f2bp, compile included (empty F2BP_SYM_CACHE)"] = r
            bc.log(f"  f2bp compile-included: {r['wall']:.2f} s")
        runs = [_subprocess("f2bp", str(tmp / "f2bp.json"), env_f) for _ in range(3)]
        out["f2bp, cached library"] = min(runs, key=lambda r: r["wall"])
        bc.log(f"  f2bp cached: {out['f2bp, cached library']['wall']:.2f} s")
        if hy is not None:
            import bench_heyoka as bh

            spec = bh.load_spec()
            scale = bh.block_scale(setup.z0)
            system = bh.ode_system(hy, spec, scale)
            w0 = setup.z0 / scale
            with open(tmp / "system.pkl", "wb") as fh:
                pickle.dump(system, fh)
            for tol in ((1e-12,) if quick else (1e-12, EPS)):
                ta = bh.taylor(hy, system, w0, setup.params.vector, tol)
                with open(tmp / f"ta-{tol:g}.pkl", "wb") as fh:
                    pickle.dump(ta, fh)
                hjob = {"w0": w0.tolist(), "scale": scale.tolist(),
                        "p": setup.params.vector.tolist(), "t_eval": setup.t_eval.tolist(),
                        "tol": tol, "system_pickle": str(tmp / "system.pkl"),
                        "ta_pickle": str(tmp / f"ta-{tol:g}.pkl")}
                jf = tmp / f"heyoka-{tol:g}.json"
                jf.write_text(json.dumps(hjob))
                for task, what in (("heyoka-json", "equations from the JSON via SymPy"),
                                   ("heyoka-pickle", "pickled heyoka ODE system"),
                                   ("heyoka-pickle-ta", "pickled taylor_adaptive (compiled)")):
                    r = min((_subprocess(task, str(jf), env) for _ in range(3)),
                            key=lambda x: x["wall"])  # best of 3, as for f2bp
                    key = f"heyoka scaled tol={tol:.3g}, {what}"
                    out[key] = r
                    bc.log(f"  {key}: {r['wall']:.2f} s")
    return out


# --------------------------------------------------------------------------------------------
# plot
# --------------------------------------------------------------------------------------------


def work_precision_plot(sweeps: dict[str, list[dict[str, Any]]], png: Path, setup: bc.Setup,
                        ref_info: dict[str, Any]) -> str | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    styles = {
        "f2bp dop853": ("C0", "o-"),
        "f2bp gbs": ("C8", "d-"),
        "f2bp splitting-4": ("C2", "s-"),
        "f2bp rk4": ("C4", "v-"),
        "solve_ivp DOP853 (C RHS)": ("C1", "^-"),
        "solve_ivp DOP853 (NumPy RHS)": ("C3", "D"),
        "heyoka SI": ("C7", "x--"),
        "heyoka scaled": ("C5", "P-"),
        "heyoka scaled, high_accuracy": ("C6", "*"),
    }
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for name, rows in sweeps.items():
        pts = sorted((r["err"], r["wall"]) for r in rows if "err" in r and r["err"] > 0)
        if not pts:
            continue
        color, st = styles.get(name, ("k", "o-"))
        xs, ys = zip(*pts, strict=True)
        ax.loglog(xs, ys, st, color=color, label=name, ms=6)
    ax.axvline(1e-11, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel(f"final-state error after {setup.orbits:g} orbits "
                  "(max over blocks of |dz_b|/|z_b|)")
    ax.set_ylabel("wall time, warm [s]")
    ref = "long-double heyoka" if ref_info.get("higher_precision") else "double dop853 1e-15"
    ax.set_title(f"Didymos, {setup.orbits:g} orbits, {setup.t_eval.size} outputs "
                 f"(reference: {ref})", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    tmp = png.with_name(png.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, png)
    return png.name
