"""heyoka at its best against f2bp at equal accuracy (issue 15, step 1).

heyoka is set up the way its users would set it up:

* the order-2 mutual potential written out in closed form (MacCullagh's second-order
  expansion for both bodies, e.g. Scheeres, Orbital Motion in Strongly Perturbed Environments,
  2012, Sec. 7.1; Maciejewski 1995, Celest. Mech. 63, 1, eq. (2.29) to second order):
  ``V = -G m1 m2 / r - G / (2 r^3) [m2 (tr I1 - 3 g.I1 g) + m1 (tr I2 - 3 g.(R I2 R^T) g)]``,
  ``g = Gamma / r``, and the Hamiltonian
  ``H = |P|^2 / (2 m) + (Pi1 - Gamma x P).I1^-1 (Pi1 - Gamma x P) / 2 + Pi2.I2^-1 Pi2 / 2 + V``;
  its gradient by ``heyoka.diff``; the equations ``zdot = B(z) grad H`` are the f2bp spec's
  ``rhs`` over the symbols ``Hz_l`` (the Lie-Poisson structure, linear in grad H), so heyoka's
  right-hand side is independent of f2bp's potential program and checked against f2bp's rhs at
  random states (:func:`check_against_f2bp`);
* ``compact_mode=False`` (this form JIT-compiles in seconds and runs faster than compact mode);
* units in which its infinity-norm error control is balanced: km, hours, 1e9 kg for Didymos
  (and SI as a second set-up, where |Pi1| ~ 3e13 dominates the norm).

Everything is measured in one run by :func:`run`: the long-double reference, heyoka's and f2bp's
tolerance sweeps, the cost at equal accuracy (final-state error <= 1e-11 after 100 orbits), and
the right-hand-side cost per state (f2bp C ``rhs``, general and specialised for
reflection-symmetric bodies, heyoka cfunc with p as par[] and folded in as constants).
``python benchmarks/bench_heyoka_best.py`` prints
the JSON; ``--quick`` is a smoke run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_common as bc  # noqa: E402
import numpy as np  # noqa: E402

#: km / h / 1e9 kg: factors from SI to these units
KM, HOUR, GKG = 1e-3, 1.0 / 3600.0, 1e-9
TARGET = 1e-11


# --------------------------------------------------------------------------------------------
# units and set-ups
# --------------------------------------------------------------------------------------------

def unit_factors() -> tuple[np.ndarray, dict[str, float]]:
    """Per-entry factors of z and the factors of G, masses, inertia from SI to km/h/1e9 kg."""
    from f2bp_sym import contract

    mom = GKG * KM * KM / HOUR  # angular momentum: kg m^2 / s -> 1e9 kg km^2 / h
    lin = GKG * KM / HOUR       # linear momentum
    fz = np.ones(contract.NSTATE)
    fz[contract.PI1] = mom
    fz[contract.PI2] = mom
    fz[contract.GAMMA] = KM
    fz[contract.P] = lin
    return fz, {"G": KM ** 3 / (GKG * HOUR ** 2), "m": GKG, "I": GKG * KM * KM, "t": HOUR}


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def make_setups(orbits: float, outputs_per_orbit: int, order: int = 2) -> list[dict[str, Any]]:
    """Didymos (the shipped scenario: both bodies in principal axes) and a non-principal
    variant (both inertia tensors expressed in axes turned by 0.3 rad, so that every
    off-diagonal entry is non-zero; the same initial state), each in SI and in km/h/1e9 kg."""
    from f2bp_sym import Params, contract
    from f2bp_sym.runtime.app.scenario import load_scenario

    base = bc.didymos(orbits, outputs_per_orbit)
    P0 = load_scenario("didymos", overrides={"order": order}).params()
    fz, fu = unit_factors()
    Q1, Q2 = _rotation([1.0, 2.0, 3.0], 0.3), _rotation([-2.0, 1.0, 0.5], 0.3)
    out = []
    for inertia in ("principal", "non-principal"):
        I1, I2 = np.array(P0.I1), np.array(P0.I2)
        if inertia == "non-principal":
            I1, I2 = Q1 @ I1 @ Q1.T, Q2 @ I2 @ Q2.T
            I1, I2 = 0.5 * (I1 + I1.T), 0.5 * (I2 + I2.T)
        for units in ("SI", "km/h/1e9kg"):
            if units == "SI":
                kw: dict[str, Any] = dict(G=P0.G, m1=P0.m1, m2=P0.m2, I1=I1, I2=I2)
                z0, t = base.z0.copy(), base.t_eval.copy()
            else:
                kw = dict(G=P0.G * fu["G"], m1=P0.m1 * fu["m"], m2=P0.m2 * fu["m"],
                          I1=I1 * fu["I"], I2=I2 * fu["I"])
                z0, t = base.z0 * fz, base.t_eval * fu["t"]
            if order >= 3:  # degree-n integrals scale with mass * length^n (not rotated)
                t1, t2 = np.array(P0.T1, float), np.array(P0.T2, float)
                if units != "SI":
                    deg = np.concatenate([[n] * len(contract.integral_indices(n))
                                          for n in range(3, order + 1)])
                    t1, t2 = t1 * GKG * KM ** deg, t2 * GKG * KM ** deg
                kw.update(T1=t1, T2=t2)
            params = Params(order=order, **kw)
            out.append({"label": f"{inertia} inertia, {units}, order {order}",
                        "inertia": inertia, "units": units, "order": order,
                        "z0": z0, "t_eval": t, "params": params})
    return out


# --------------------------------------------------------------------------------------------
# heyoka model: closed-form V2, H, grad H by heyoka.diff, zdot = B(z) grad H
# --------------------------------------------------------------------------------------------

def heyoka_system(hy, p: np.ndarray | None = None) -> tuple[list, list]:
    """(variables, right-hand sides) of the order-2 problem written the heyoka user's way
    (module docstring); p as ``par[k]`` (f2bp's layout) or, given ``p``, as constants."""
    import bench_heyoka as bh
    import sympy

    from f2bp_sym import contract

    spec = bh.load_spec()
    z_syms = list(spec.state)[:contract.NSTATE]
    v = [hy.expression(s.name) for s in z_syms]

    def par(k: int):
        return hy.par[k] if p is None else hy.expression(float(p[k]))

    def pb(name: str):
        b = contract.param_block(name)
        return [[par(b.start + 3 * i + j) for j in range(3)] for i in range(3)]

    G, m1, m2 = (par(contract.param_block(n).start) for n in ("G", "m1", "m2"))
    I1, I2, K1, K2 = pb("I1"), pb("I2"), pb("I1_inv"), pb("I2_inv")
    R = [v[contract.R.start + 3 * i: contract.R.start + 3 * i + 3] for i in range(3)]
    Pi1 = v[contract.PI1]
    Pi2 = v[contract.PI2]
    Ga = v[contract.GAMMA]
    Pm = v[contract.P]

    def dot(a, b):
        return hy.sum([a[i] * b[i] for i in range(3)])

    def matvec(M, x):
        return [hy.sum([M[i][j] * x[j] for j in range(3)]) for i in range(3)]

    def cross(a, b):
        return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

    rsq = dot(Ga, Ga)
    rinv = 1.0 / hy.sqrt(rsq)
    rinv3 = rinv * rinv * rinv
    rinv5 = rinv3 * rinv * rinv
    gb = [hy.sum([R[j][i] * Ga[j] for j in range(3)]) for i in range(3)]  # R^T Gamma
    tr1 = I1[0][0] + I1[1][1] + I1[2][2]
    tr2 = I2[0][0] + I2[1][1] + I2[2][2]
    V = (-G * m1 * m2 * rinv
         - 0.5 * G * rinv3 * (m2 * tr1 + m1 * tr2)
         + 1.5 * G * rinv5 * (m2 * dot(Ga, matvec(I1, Ga)) + m1 * dot(gb, matvec(I2, gb))))
    m = m1 * m2 / (m1 + m2)
    w = [Pi1[i] - cross(Ga, Pm)[i] for i in range(3)]
    H = (0.5 * dot(Pm, Pm) / m + 0.5 * dot(w, matvec(K1, w)) + 0.5 * dot(Pi2, matvec(K2, Pi2))
         + V)
    sd: dict = {s: x for s, x in zip(z_syms, v, strict=True)}
    for ll in range(contract.NSTATE):
        sd[sympy.Symbol(f"Hz_{ll}", real=True)] = hy.diff(H, v[ll])
    rhs = [hy.from_sympy(e, sd) for e in spec.functions["rhs"]]
    return v, rhs, H


def check_against_f2bp(hy, params, n: int = 200, seed: int = 7) -> dict[str, float]:
    """Max relative deviation of heyoka's rhs and H from f2bp's (NumPy) rhs and energy at
    random states (per output, relative to its max abs over the states)."""
    import f2bp_sym

    rng = np.random.default_rng(seed)
    setup = bc.didymos(1)
    Z = np.ascontiguousarray(bc.random_states(setup.z0, n, rng))
    pv = np.asarray(params.vector)
    v, rhs, H = heyoka_system(hy)
    cf = hy.cfunc(rhs + [H], v)
    out = cf(np.ascontiguousarray(Z.T), pars=np.repeat(pv[:, None], n, axis=1))
    ref = np.asarray(f2bp_sym.rhs(Z, params, backend="numpy"))
    eref = np.asarray(f2bp_sym.energy(Z, params, backend="numpy"))
    dev = np.abs(out[:-1].T - ref) / np.maximum(np.max(np.abs(ref), axis=0), 1e-300)
    edev = np.abs(out[-1] - eref) / np.max(np.abs(eref))
    return {"rhs_max_rel_dev": float(dev.max()), "energy_max_rel_dev": float(edev.max())}


# --------------------------------------------------------------------------------------------
# runs
# --------------------------------------------------------------------------------------------

def reference(hy, S: dict[str, Any]) -> np.ndarray:
    """Long-double heyoka final state (tol = eps of long double, high_accuracy, compact mode,
    the f2bp program equations in block-scaled variables: bench_heyoka), in S's units."""
    import bench_heyoka as bh

    spec = bh.load_spec()
    scale = bh.block_scale(S["z0"])
    system = bh.ode_system(hy, spec, scale)
    ld = np.longdouble
    w0 = S["z0"] / scale
    ta = bh.taylor(hy, system, w0, np.asarray(S["params"].vector), None, fp=ld,
                   high_accuracy=True)
    out, _ = bh.propagate(ta, w0, np.asarray([S["t_eval"][0], S["t_eval"][-1]]), fp=ld)
    return out[-1].astype(ld) * scale.astype(ld)


class F2bpRun:
    """f2bp ``simulate`` on S's grid at rtol = atol = tol."""

    def __init__(self, S: dict[str, Any], method: str, tol: float) -> None:
        # "gbs-odex": gbs with the odex sequence (dense output in the step control)
        self.S, self.method, self.tol = S, method, tol
        self.label = f"f2bp {method} rtol=atol={tol:g}"

    def __call__(self):
        import f2bp_sym

        S = self.S
        method, _, seq = self.method.partition("-")
        extra = {"sequence": seq} if seq else {}
        return f2bp_sym.simulate(S["z0"], S["params"], S["t_eval"], method=method,
                                 rtol=self.tol, atol=self.tol, **extra)

    def row(self, sol, wall: float) -> dict[str, Any]:
        return {"method": f"f2bp {self.method}", "label": self.label, "tol": self.tol,
                "wall": wall, "nsteps": int(sol.nsteps),
                "err": bc.block_rel_err(sol.z[-1], self.S["ref"])}


class HeyokaRun:
    """heyoka ``propagate_grid`` of one compiled integrator (one tolerance, p as par[]) on
    S's grid from S's initial state and parameters."""

    def __init__(self, S: dict[str, Any], ta, tol: float, build_s: float) -> None:
        self.S, self.ta, self.tol, self.build_s = S, ta, tol, build_s
        self.label = f"heyoka tol={tol:g}"

    def __call__(self):
        S, ta = self.S, self.ta
        ta.pars[:] = np.asarray(S["params"].vector, float)
        ta.time = float(S["t_eval"][0])
        ta.state[:] = np.asarray(S["z0"], float)
        return ta.propagate_grid(np.asarray(S["t_eval"], float))

    def row(self, res, wall: float) -> dict[str, Any]:
        return {"method": "heyoka taylor_adaptive", "label": self.label, "tol": self.tol,
                "wall": wall, "nsteps": int(res[3]), "order": int(self.ta.order),
                "build_s": self.build_s,
                "err": bc.block_rel_err(np.asarray(res[-1])[-1], self.S["ref"])}


def _measure(run, repeat: int) -> dict[str, Any]:
    holder: dict[str, Any] = {}

    def go():
        holder["r"] = run()

    tm = bc.time_calls(go, repeat=repeat, warmup=1)
    return run.row(holder["r"], tm.best)


def fastest(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    ok = [r for r in rows if r["err"] <= TARGET]
    return min(ok, key=lambda r: r["wall"]) if ok else None


def wait_for(path: Path | None, text: str) -> float:
    """Block until ``path`` contains ``text`` (e.g. the end of a `make derive` running
    alongside); the seconds waited."""
    t0 = time.perf_counter()
    while path is not None and text not in (path.read_text() if path.exists() else ""):
        time.sleep(5)
    return time.perf_counter() - t0


def integrate(hy, setups: list[dict[str, Any]], quick: bool,
              wait: Path | None = None) -> dict[str, Any]:
    """References, heyoka's tolerance sweep (one JIT per tolerance, shared by the set-ups
    through par[]), f2bp's sweeps, then the fastest of each at <= TARGET re-timed in turns."""
    out: dict[str, Any] = {"setups": [], "heyoka_builds": {}}
    for S in setups:
        t0 = time.perf_counter()
        S["ref"] = reference(hy, S)
        bc.log(f"  {S['label']}: reference {time.perf_counter() - t0:.1f} s")
    rep = 1 if quick else 3
    # down to heyoka's default tolerance (machine epsilon) and below: its best accuracy
    hy_tols = [1e-14] if quick else [1e-13, 1e-14, 1e-15, float(np.finfo(float).eps), 1e-16]
    runs: dict[str, list] = {S["label"]: [] for S in setups}
    v, rhs, _ = heyoka_system(hy)
    sys_ = list(zip(v, rhs, strict=True))
    for tol in hy_tols:
        S0 = setups[0]
        tb = time.perf_counter()
        ta = hy.taylor_adaptive(sys_, np.asarray(S0["z0"], float),
                                pars=np.asarray(S0["params"].vector, float), tol=tol,
                                compact_mode=False)
        build = time.perf_counter() - tb
        out["heyoka_builds"][f"{tol:g}"] = {"build_s": build, "order": int(ta.order)}
        bc.log(f"  heyoka tol {tol:g}: JIT (compact_mode=False) {build:.1f} s, order {ta.order}")
        for S in setups:
            runs[S["label"]].append(HeyokaRun(S, ta, tol, build))
    out["waited_s"] = wait_for(wait, "rc=")
    sweeps = {"dop853": [1e-14, 1e-15, 1e-16, 3e-17],
              "gbs": [1e-11, 1e-12, 1e-13, 1e-14],
              "gbs-odex": [1e-13, 1e-14, 1e-15],
              "taylor": [1e-13, 1e-14, 1e-15, 1e-16]}
    if quick:
        sweeps = {"dop853": [1e-15], "gbs": [1e-13], "gbs-odex": [1e-14], "taylor": [1e-14]}
    for S in setups:
        for method, tols in sweeps.items():
            runs[S["label"]] += [F2bpRun(S, method, tol) for tol in tols]
    for S in setups:
        rows = []
        for r in runs[S["label"]]:
            row = _measure(r, rep)
            rows.append(row)
            bc.log(f"    {S['label']}: {row['label']}: {row['wall']:.3f} s, {row['nsteps']} "
                   f"steps, err {row['err']:.2e}")
        f = fastest([r for r in rows if r["method"].startswith("f2bp")])
        h = fastest([r for r in rows if r["method"].startswith("heyoka")])
        res: dict[str, Any] = {"label": S["label"], "rows": rows, "f2bp_fastest": f,
                               "heyoka_fastest": h, "ratio": None,
                               "nout": int(np.asarray(S["t_eval"]).size)}
        if f and h:  # the two winners again, in turns (same machine load for both)
            pair = {name: next(r for r in runs[S["label"]] if r.label == row["label"])
                    for name, row in (("f2bp", f), ("heyoka", h))}
            tim = bc.time_interleaved({k: r for k, r in pair.items()}, 2 if quick else 5)
            res["turns"] = {k: t.best for k, t in tim.items()}
            res["ratio"] = tim["f2bp"].best / tim["heyoka"].best
            bc.log(f"  {S['label']}: f2bp {f['label']} / heyoka {h['label']} = "
                   f"{res['ratio']:.2f} (in turns)")
        out["setups"].append(res)
    return out


def c_ops(path: Path, names: list[str]) -> dict[str, int]:
    """Operation counts of the C functions ``names`` (their comments in the generated file)."""
    out: dict[str, int] = {}
    cur = None
    for line in path.read_text().splitlines():
        s = line.strip()
        if s.startswith("* f2bp_o") and ":" in s:
            cur = s[2:].split(":")[0]
        elif s.startswith("* operations:") and cur in names:
            out.setdefault(cur, int(s.split()[2]))
            cur = None
    return out


def principal_params(order: int):
    """Didymos scenario parameters of ``order`` with both inertia tensors diagonal (the
    shipped scenario's are; made exact here)."""
    from f2bp_sym import Params
    from f2bp_sym.runtime.app.scenario import load_scenario

    p = load_scenario("didymos", overrides={"order": order}).params()
    kw: dict[str, Any] = {"G": p.G, "m1": p.m1, "m2": p.m2, "I1": np.diag(p.I1),
                          "I2": np.diag(p.I2), "order": order}
    if order >= 3:
        kw.update(T1=p.T1, T2=p.T2)
    return Params(**kw)


def rhs_costs(hy, orders: list[int], n: int, rounds: int) -> list[dict[str, Any]]:
    """Batched RHS cost per state (one call over n states, best of ``rounds`` in turns):
    f2bp C ``rhs`` at principal parameters (the vectorised kernel ``f2bp_oN_rhs_vec``, its
    baseline instance and the scalar loop ``f2bp_oN_rhs_batch``; the kernel specialised for
    reflection-symmetric bodies ``f2bp_oN_rhs_sym_vec`` when the runtime picks it), and heyoka
    cfunc of f2bp's program (and at order 2 of the closed-form model), each with p as par[]
    and folded in as constants (single thread; compact mode from order 4)."""
    import ctypes

    import bench_heyoka as bh

    import f2bp_sym
    from f2bp_sym import contract
    from f2bp_sym.codegen.generate import load_spec
    from f2bp_sym.runtime.core import backends

    rng = np.random.default_rng(12345)
    Z = np.ascontiguousarray(bc.random_states(bc.didymos(1).z0, n, rng))
    ZT = np.ascontiguousarray(Z.T)
    rows = []
    for order in orders:
        P = principal_params(order)
        pv = np.array(P.vector)
        pv.flags.writeable = False
        # the kernel f2bp_sym.rhs and the integrators pick for these parameters: the one
        # specialised for reflection-symmetric bodies (rhs_sym) when p has exact zeros there
        info: dict[str, Any] = {"order": order, "build_s": {}, "ops": {},
                                "runtime_kernel": backends.select_system("rhs", order, pv)}
        fns: dict[str, Any] = {}
        be = backends.get_backend(order, "c")
        if isinstance(be, backends.CBackend):
            out = np.empty_like(Z)
            # the general kernel (f2bp_oN_rhs_vec, what f2bp_sym.rhs runs for any p), the same
            # program one state at a time (f2bp_oN_rhs_batch), the vectorised kernel's
            # baseline instance (no AVX2), and the sym kernel (f2bp_oN_rhs_sym_vec)
            kernels = [("f2bp C rhs", "rhs_vec"), ("f2bp C rhs, scalar loop", "rhs_batch"),
                       ("f2bp C rhs, vectorised baseline (no AVX2)", "rhs_vec_baseline")]
            if info["runtime_kernel"] == "rhs_sym":
                kernels.append(("f2bp C rhs, sym kernel", "rhs_sym_vec"))
            for label, sym in kernels:
                cfn = getattr(be.lib, f"f2bp_o{order}_{sym}")
                args = (ctypes.c_long(n), ctypes.c_void_p(Z.ctypes.data),
                        ctypes.c_void_p(pv.ctypes.data), ctypes.c_void_p(out.ctypes.data))
                fns[label] = lambda cfn=cfn, args=args, out=out: cfn(*args)
            info["vec_isa"] = be.vec_isa
        else:  # no compiler: the public entry point (NumPy)
            fns["f2bp C rhs"] = lambda pv=pv: f2bp_sym.rhs(Z, pv, backend="c")
        src = bc.ROOT / "generated" / f"f2bp_o{order}.c"
        info["ops"].update(c_ops(src, [f"f2bp_o{order}_rhs", f"f2bp_o{order}_rhs_sym"]))
        # heyoka's from_sympy takes no rationals like 1/3 (the order >= 3 programs have them):
        # bench_heyoka gives them as doubles
        if hy is not None:
            hy.set_nthreads(1)
            spec = load_spec(bc.ROOT / "generated" / f"expressions_o{order}.json")
            models = []
            if order == 2:
                models.append(("heyoka cfunc closed form, par[]", *heyoka_system(hy)[:2], True))
                models.append(("heyoka cfunc closed form, constants",
                               *heyoka_system(hy, pv)[:2], False))
            models.append(("heyoka cfunc f2bp program, par[]", *bh.rhs_expressions(hy, spec),
                           True))
            models.append(("heyoka cfunc f2bp program, constants",
                           *bh.rhs_expressions(hy, spec, None, pv), False))
            hout = np.empty((contract.NSTATE, n))
            pars = np.ascontiguousarray(np.repeat(np.asarray(pv)[:, None], n, axis=1))
            for label, vv, rr, use_par in models:
                tb = time.perf_counter()
                cf = hy.cfunc(rr, vv, compact_mode=order >= 4)
                info["build_s"][label] = time.perf_counter() - tb
                info["ops"][label] = bh.decomposition_ops(cf)["total"]
                if use_par:
                    fns[label] = (lambda cf=cf, pars=pars, hout=hout:
                                  cf(ZT, pars=pars, outputs=hout))
                else:
                    fns[label] = (lambda cf=cf, hout=hout: cf(ZT, outputs=hout))
                bc.log(f"  order {order}: {label} built in {info['build_s'][label]:.1f} s")
        tim = bc.time_interleaved(fns, rounds)
        info["ns_per_state"] = {k: t.best / n * 1e9 for k, t in tim.items()}
        info["ns_per_state_median"] = {k: t.median / n * 1e9 for k, t in tim.items()}
        bc.log(f"  order {order}: " + ", ".join(f"{k} {v:.0f}" for k, v in
                                                 info["ns_per_state"].items()))
        rows.append(info)
    return rows


def run(quick: bool = False, orders: list[int] | None = None,
        wait: Path | None = None) -> dict[str, Any]:
    hy = bc.heyoka_module(False)
    if hy is None:
        raise SystemExit("heyoka is not installed (pip install heyoka, or the bench extra)")
    R: dict[str, Any] = {"date": time.strftime("%Y-%m-%d %H:%M %Z"),
                         "load_start": bc.load_average(), "machine": bc.machine_info()}
    setups = make_setups(2 if quick else 100, 200)
    R["check"] = check_against_f2bp(hy, setups[2]["params"])
    bc.log(f"  heyoka closed-form model vs f2bp (non-principal): {R['check']}")
    R["integrate"] = integrate(hy, setups, quick, wait)
    R["rhs"] = rhs_costs(hy, orders or ([2] if quick else [2, 4, 6]), 2000 if quick else 20000,
                         3 if quick else 15)
    R["load_end"] = bc.load_average()
    return R


def markdown(R: dict[str, Any]) -> str:
    """The tables of :func:`run` as Markdown (section 8 of benchmarks/results.md and
    docs/performance.md)."""

    def g(x: float | None, d: int = 3) -> str:
        return "-" if x is None else f"{x:.{d}g}"

    L = ["## 8. heyoka at its best vs f2bp at equal accuracy (issue 15)", "",
         "heyoka: the order-2 mutual potential in closed form (MacCullagh), H and grad H by "
         "heyoka.diff, compact_mode=False, p as par[] (one JIT per tolerance shared by the "
         "set-ups), single thread. 100 Didymos orbits on the scenario's grid (200 outputs per "
         "orbit); final-state error (max block relative error) against a long-double heyoka "
         "reference of the same set-up; walls are best of 3 (after one warm-up).", ""]
    chk = R.get("check", {})
    L.append(f"heyoka model vs f2bp at 200 random states (non-principal inertia): rhs max rel. "
             f"deviation {g(chk.get('rhs_max_rel_dev'))}, H {g(chk.get('energy_max_rel_dev'))}.")
    L.append("")
    integ = R.get("integrate", {})
    builds = integ.get("heyoka_builds", {})
    if builds:
        L.append("heyoka JIT (compact_mode=False) per tolerance: " + ", ".join(
            f"tol {k}: {g(v['build_s'])} s (Taylor order {v['order']})"
            for k, v in builds.items()) + ".")
        L.append("")
    L += ["| set-up | f2bp fastest at <= 1e-11 | heyoka fastest at <= 1e-11 | f2bp / heyoka "
          "(in turns) | target <= 0.5 |", "|---|---|---|---|---|"]
    for res in integ.get("setups", []):
        f, h = res.get("f2bp_fastest"), res.get("heyoka_fastest")
        fs = f"{f['label']}: {g(f['wall'])} s (err {g(f['err'])})" if f else "none"
        hs = f"{h['label']}: {g(h['wall'])} s (err {g(h['err'])})" if h else "none"
        ratio = res.get("ratio")
        L.append(f"| {res['label']} | {fs} | {hs} | {g(ratio)} | "
                 f"{'yes' if ratio is not None and ratio <= 0.5 else 'no'} |")
    L += ["", "| set-up | method | wall (s) | steps | final-state error |", "|---|---|---|---|---|"]
    for res in integ.get("setups", []):
        for r in res["rows"]:
            L.append(f"| {res['label']} | {r['label']} | {g(r['wall'])} | {r['nsteps']} | "
                     f"{g(r['err'])} |")
    L += ["", "RHS cost per state (batched, 20000 random states, best of 15 in turns; "
          "principal-axes Didymos parameters; heyoka cfunc single thread, compact mode from "
          "order 4; \"f2bp C rhs\" is the general kernel, \"sym kernel\" the one generated "
          "with the moments that vanish for reflection-symmetric bodies fixed to 0, which "
          "the runtime picks for these parameters: "
          + ", ".join(f"order {r['order']} {r.get('runtime_kernel', 'rhs')}"
                      for r in R.get("rhs", [])) + "):",
          "", "| order | implementation | ns/state | operations |", "|---|---|---|---|"]
    for row in R.get("rhs", []):
        ops = row.get("ops", {})
        o = row["order"]
        names = {"f2bp C rhs": f"f2bp_o{o}_rhs", "f2bp C rhs, sym kernel": f"f2bp_o{o}_rhs_sym"}
        for k, v in row["ns_per_state"].items():
            L.append(f"| {o} | {k} | {v:.0f} | {ops.get(names.get(k, k), '-')} |")
    L.append("")
    return "\n".join(L)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--orders", default="")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--wait", type=Path, default=None,
                    help="before the f2bp runs, wait until this file contains 'rc=' (a "
                         "`make derive` log)")
    a = ap.parse_args(argv)
    orders = [int(x) for x in a.orders.split(",") if x] or None
    R = run(a.quick, orders, a.wait)
    text = json.dumps(R, indent=1, default=str)
    if a.json:
        tmp = a.json.with_name(f".{a.json.name}.tmp")
        tmp.write_text(text)
        tmp.replace(a.json)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
