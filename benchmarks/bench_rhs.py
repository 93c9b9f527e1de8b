"""Section 1: cost of the right-hand side per state, batched over N random valid states and in
one scalar call from Python, for f2bp C, f2bp NumPy, sympy.lambdify and a heyoka cfunc."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import bench_common as bc
import numpy as np


def _max_dev(out: np.ndarray, ref: np.ndarray) -> float:
    """max over components of max |out - ref| / max |ref| (per output component, over states)."""
    out = np.asarray(out, float).reshape(ref.shape)
    scale = np.max(np.abs(ref), axis=0)
    scale[scale == 0] = 1.0
    return float(np.max(np.max(np.abs(out - ref), axis=0) / scale))


def run(setup: bc.Setup, n_states: int, hy: Any, quick: bool = False,
        native: bool = True) -> dict[str, Any]:
    import sympy

    import f2bp_sym
    from f2bp_sym.codegen.generate import load_spec

    rng = np.random.default_rng(20240926)
    Z = bc.random_states(setup.z0, n_states, rng)
    P = setup.params
    p = P.vector
    z1 = Z[0].copy()
    rows: list[dict[str, Any]] = []
    rep_fast, rep_slow = (3, 2) if quick else (7, 3)
    n_scalar_fast, n_scalar_slow = (200, 20) if quick else (5000, 200)

    # ---- f2bp C
    t_build, _ = bc.wall(lambda: f2bp_sym.rhs(z1, P, backend="c"))
    ref = f2bp_sym.rhs(Z, P, backend="c")
    fast = {"c": lambda: f2bp_sym.rhs(Z, P, backend="c")}
    tb = bc.time_calls(fast["c"], repeat=rep_fast)
    ts = bc.time_calls(lambda: f2bp_sym.rhs(z1, P, backend="c"), repeat=5, number=n_scalar_fast)
    rows.append({"name": "f2bp C (`f2bp_sym.rhs(z, p, backend=\"c\")`)", "key": "c",
                 "build_s": t_build, "batch": tb.as_dict(), "scalar": ts.as_dict(),
                 "dev": 0.0,
                 "build_what": "load the compiled library (already in the cache)"})
    bc.log(f"  f2bp C: {tb.best / n_states * 1e9:.0f} ns/state batched, "
           f"{ts.best * 1e6:.2f} us scalar")

    # ---- f2bp C, the same program one state at a time (f2bp_o2_rhs_batch) and the vectorised
    # kernel's baseline instance (f2bp_o2_rhs_vec_baseline, no AVX2): what vectorising gains
    import ctypes

    from f2bp_sym.runtime.core import backends

    be = backends.get_backend(2, "c")
    if isinstance(be, backends.CBackend):
        pv = np.ascontiguousarray(p, dtype=np.float64)
        for key, sym, label in (("c_scalar", "batch", "f2bp C, scalar loop (`f2bp_o2_rhs_batch`)"),
                                ("c_baseline", "vec_baseline",
                                 "f2bp C, vectorised, baseline instance (no AVX2)")):
            cfn = getattr(be.lib, f"f2bp_o2_rhs_{sym}")
            outc = np.empty_like(Z)
            args = (ctypes.c_long(n_states), ctypes.c_void_p(Z.ctypes.data),
                    ctypes.c_void_p(pv.ctypes.data), ctypes.c_void_p(outc.ctypes.data))
            cfn(*args)
            # outc in the closure: args hold raw pointers into it (it must stay alive)
            fast[key] = lambda cfn=cfn, args=args, outc=outc: cfn(*args)
            tb = bc.time_calls(fast[key], repeat=rep_fast)
            rows.append({"name": label, "key": key, "build_s": 0.0, "batch": tb.as_dict(),
                         "scalar": ts.as_dict(), "dev": _max_dev(outc, ref),
                         "build_what": "in the library above"})
            bc.log(f"  {label}: {tb.best / n_states * 1e9:.0f} ns/state batched")
        rows[0]["vec_isa"] = be.vec_isa

    # ---- f2bp NumPy
    t_build, _ = bc.wall(lambda: f2bp_sym.rhs(z1, P, backend="numpy"))
    out = f2bp_sym.rhs(Z, P, backend="numpy")
    tb = bc.time_calls(lambda: f2bp_sym.rhs(Z, P, backend="numpy"), repeat=rep_slow)
    ts = bc.time_calls(lambda: f2bp_sym.rhs(z1, P, backend="numpy"), repeat=5,
                       number=n_scalar_slow)
    rows.append({"name": "f2bp NumPy (`backend=\"numpy\"`)", "key": "numpy", "build_s": t_build,
                 "batch": tb.as_dict(), "scalar": ts.as_dict(), "dev": _max_dev(out, ref),
                 "build_what": "import the generated module"})
    bc.log(f"  f2bp NumPy: {tb.best / n_states * 1e9:.0f} ns/state batched, "
           f"{ts.best * 1e6:.1f} us scalar")

    # diagnostic: the generated module itself with a Fortran-ordered z (contiguous columns;
    # f2bp_sym.rhs makes z C-contiguous, so its columns z[..., k] are strided)
    from f2bp_sym.runtime.core import backends

    mod = backends.get_backend(2, "numpy").module
    ZF = np.asfortranarray(Z)
    tb = bc.time_calls(lambda: mod.rhs(ZF, p), repeat=rep_slow)
    numpy_fortran = {"batch_best": tb.best, "dev": _max_dev(mod.rhs(ZF, p), ref)}
    bc.log(f"  generated NumPy module, Fortran-ordered z: {tb.best / n_states * 1e9:.0f} ns/state")

    # ---- sympy.lambdify(cse=True) of the same expressions
    t_load, spec = bc.wall(lambda: load_spec(bc.SPEC_PATH))
    # rhs reads the order's nparams entries (the tide block after them is rhs_tidal's alone)
    pk = [(s, k) for s, k in zip(spec.params, spec.param_index, strict=True) if k < spec.nparams]
    pvals = [float(p[k]) for _, k in pk]
    zsyms = list(spec.state)[: Z.shape[1]]  # rhs reads z only (the spec's state also has R1)
    t_lam, f = bc.wall(lambda: sympy.lambdify([zsyms, [s for s, _ in pk]],
                                              spec.inline("rhs"),
                                              modules="numpy", cse=True))
    ZT = np.ascontiguousarray(Z.T)
    rows_T = list(ZT)

    def lam_batch():
        return np.asarray(f(rows_T, pvals))

    zl = z1.tolist()
    out = lam_batch().T
    tb = bc.time_calls(lam_batch, repeat=rep_slow)
    ts = bc.time_calls(lambda: f(zl, pvals), repeat=5, number=n_scalar_slow)
    rows.append({"name": "sympy.lambdify(modules=\"numpy\", cse=True)", "key": "lambdify",
                 "build_s": t_lam, "batch": tb.as_dict(), "scalar": ts.as_dict(),
                 "dev": _max_dev(out, ref),
                 "build_what": f"lambdify with cse=True (plus {t_load:.1f} s to parse the "
                               "JSON expressions)"})
    bc.log(f"  lambdify: {tb.best / n_states * 1e9:.0f} ns/state batched, "
           f"{ts.best * 1e6:.1f} us scalar (lambdify {t_lam:.1f} s)")

    heyoka_info: dict[str, Any] = {}
    if hy is not None:
        import bench_heyoka as bh

        hy.set_nthreads(1)  # one core, like the C loop (heyoka's own benchmark does the same)
        outT = np.empty((21, n_states))
        pars = np.ascontiguousarray(np.repeat(p[:, None], n_states, axis=1))
        for constants, key, label in ((None, "heyoka", "heyoka cfunc, p as par[] (runtime)"),
                                      (p, "heyoka_const",
                                       "heyoka cfunc, p folded in as numeric constants")):
            t_build, cf = bc.wall(lambda c=constants: bh.rhs_cfunc(hy, spec, c))
            kw = {} if constants is not None else {"pars": pars}
            kw1 = {} if constants is not None else {"pars": p.copy()}
            cf(ZT, outputs=outT, **kw)
            out = outT.T.copy()
            fast[key] = lambda cf=cf, kw=kw: cf(ZT, outputs=outT, **kw)
            tb = bc.time_calls(fast[key], repeat=rep_fast)
            o1 = np.empty(21)
            ts = bc.time_calls(lambda cf=cf, kw1=kw1, o1=o1: cf(z1, outputs=o1, **kw1), repeat=5,
                               number=n_scalar_fast)
            ops = bh.decomposition_ops(cf)
            rows.append({"name": label, "key": key, "build_s": t_build, "batch": tb.as_dict(),
                         "scalar": ts.as_dict(), "dev": _max_dev(out, ref), "ops": ops,
                         "build_what": "from_sympy + JIT compilation (default options)"})
            bc.log(f"  {label}: {tb.best / n_states * 1e9:.0f} ns/state batched, "
                   f"{ts.best * 1e6:.2f} us scalar (build {t_build:.1f} s, {ops['total']} ops)")
        heyoka_info = {"nthreads": 1, "simd": hy.recommended_simd_size()}

    # the fast batched ones once more, in turns (robust against changes of machine load)
    if len(fast) > 1:
        rounds = 3 if quick else 15
        tims = bc.time_interleaved(fast, rounds)
        for r in rows:
            if r["key"] in tims:
                r["batch"] = {**tims[r["key"]].as_dict(), "interleaved": True}
        bc.log("  interleaved (" + str(rounds) + " rounds): " + ", ".join(
            f"{k} {t.best / n_states * 1e9:.0f} ns/state" for k, t in tims.items()))

    native_row = None
    if native and not quick:
        native_row = _native(Z, p)
        if native_row is not None:
            bc.log(f"  f2bp C with -march=native: "
                   f"{native_row['batch_best'] / n_states * 1e9:.0f} ns/state")
    return {"n_states": n_states, "rows": rows, "heyoka": heyoka_info, "native": native_row,
            "numpy_fortran": numpy_fortran}


def _native(Z: np.ndarray, p: np.ndarray) -> dict[str, Any] | None:
    """The C batch RHS compiled with F2BP_SYM_CFLAGS=-march=native (fresh cache) against the
    default build, each in its own subprocess, alternately twice (best of each)."""
    with tempfile.TemporaryDirectory(prefix="f2bp-bench-native-") as tmp:
        np.save(Path(tmp) / "Z.npy", Z)
        np.save(Path(tmp) / "p.npy", p)
        base = {k: v for k, v in os.environ.items() if k != "F2BP_SYM_CFLAGS"}
        envs = {"native": dict(base, F2BP_SYM_CFLAGS="-march=native",
                               F2BP_SYM_CACHE=str(Path(tmp) / "cache")),
                "default": base}
        cmd = [sys.executable, str(bc.BENCH_DIR / "bench_cold.py"), "rhs-native", tmp]
        best: dict[str, dict[str, Any]] = {}
        for _ in range(2):
            for key, env in envs.items():
                res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
                if res.returncode != 0:
                    bc.log(f"  -march=native comparison failed: {res.stderr[-500:]}")
                    return None
                out = json.loads(res.stdout.strip().splitlines()[-1])
                if key not in best:
                    best[key] = out
                else:
                    best[key]["batch_best"] = min(best[key]["batch_best"], out["batch_best"])
        out = dict(best["native"])
        out["default_batch_best"] = best["default"]["batch_best"]
        return out
