"""DOP853 round-off floor on the Didymos scenario (issue 4): final-state error after 100 mutual
orbits against a long-double heyoka reference, per tolerance and per precision mode of the C
stepper.

    .venv/bin/python benchmarks/dop853_precision.py                # modes auto, plain; 1e-12..1e-15
    .venv/bin/python benchmarks/dop853_precision.py --tols 1e-14 3e-15 --modes plain compensated

Set-up exactly as section 2 of results.md (bench_integrate.py): ``load_scenario("didymos")``
over 100 orbits, 200 outputs per orbit, no reconstruction, ``rtol = atol = tol`` (scalar, SI
units).  The reference is heyoka ``taylor_adaptive`` in long double (tol = eps,
high_accuracy=True, compact mode, state scaled per block by powers of two), as
``bench_integrate.Runner.reference``; it takes a minute or so and is cached in
``build/dop853_reference_<orbits>.npz`` (keyed by z0, p and the output grid).

Modes (``f2bp_dop853_set_precision``): ``auto`` (what ``simulate`` does: the compensated path
for rtol < 1e-13 [F2BP_DOP853_COMPENSATED_RTOL], else plain), ``plain`` (double arithmetic, the
tableau rounded to double: the integrator before issue 4, bit for bit), ``compensated``.
Wall times: best of ``--repeat`` runs of the C loop (through the same chunked driver as
``simulate``), one core.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402

MODES = ("auto", "plain", "compensated")


def reference(setup: bc.Setup, cache: Path) -> np.ndarray:
    key = hashlib.sha256(setup.z0.tobytes() + setup.params.vector.tobytes()
                         + setup.t_eval.tobytes()).hexdigest()[:16]
    if cache.exists():
        d = np.load(cache)
        if str(d["key"]) == key:
            return d["z_end"].astype(np.longdouble)
    import bench_heyoka as bh
    import heyoka as hy

    spec = bh.load_spec()
    scale = bh.block_scale(setup.z0)
    system = bh.ode_system(hy, spec, scale)
    ld = np.longdouble
    w0 = setup.z0 / scale  # exact: powers of two
    t0 = time.perf_counter()
    ta = bh.taylor(hy, system, w0, setup.params.vector, None, fp=ld, high_accuracy=True)
    out, res = bh.propagate(ta, w0, setup.t_eval, fp=ld)
    z_end = out[-1].astype(ld) * scale.astype(ld)
    print(f"reference: heyoka long double, {res[3]} steps, {time.perf_counter() - t0:.1f} s",
          flush=True)
    cache.parent.mkdir(parents=True, exist_ok=True)
    # long double as (hi, lo) doubles so that the .npz is portable and exact
    hi = z_end.astype(float)
    lo = (z_end - hi.astype(ld)).astype(float)
    np.savez(cache, key=key, hi=hi, lo=lo, z_end=z_end)
    return z_end


def run_one(setup: bc.Setup, tol: float, mode: str, repeat: int) -> dict:
    import f2bp_sym

    best, sol = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        sol = f2bp_sym.simulate(setup.z0, setup.params, setup.t_eval, rtol=tol, atol=tol,
                                precision=mode)
        best = min(best, time.perf_counter() - t0)
    return {"sol": sol, "wall": best}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--orbits", type=float, default=100.0)
    ap.add_argument("--tols", type=float, nargs="+", default=[1e-12, 1e-13, 1e-14, 1e-15])
    ap.add_argument("--modes", nargs="+", default=["auto", "plain"], choices=MODES)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)

    import f2bp_sym

    setup = bc.didymos(args.orbits)
    ref = reference(setup, bc.ROOT / "build" / f"dop853_reference_{args.orbits:g}.npz")
    zdot_ref = np.asarray(f2bp_sym.rhs(ref.astype(float), setup.params))
    f2bp_sym.rhs(setup.z0, setup.params)  # load the library before timing
    print(f"Didymos, {args.orbits:g} orbits, {setup.t_eval.size} outputs; error = max block "
          "relative error of the final state vs the long-double reference")
    print("| rtol=atol | mode | steps (rejected) | wall (s) | final-state error | time shift (s) "
          "| error without the shift |")
    print("|---|---|---|---|---|---|---|")
    for tol in args.tols:
        for mode in args.modes:
            r = run_one(setup, tol, mode, args.repeat)
            sol = r["sol"]
            z = sol.z[-1]
            err = bc.block_rel_err(z, ref)
            dt, rem = bc.time_shift_split(z, ref, zdot_ref)
            print(f"| {tol:.0e} | {mode} | {sol.nsteps} ({sol.nreject}) | {r['wall']:.3f} | "
                  f"{err:.3g} | {dt:.3g} | {rem:.3g} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
