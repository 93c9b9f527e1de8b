"""GBS extrapolation vs DOP853 on the Didymos scenario (issue 4): steps, right-hand side
evaluations, wall time and final-state error after 100 mutual orbits against the long-double
heyoka reference, per tolerance, both methods in the same run.

    .venv/bin/python benchmarks/gbs_precision.py                     # 1e-10 .. 1e-16
    .venv/bin/python benchmarks/gbs_precision.py --tols 1e-15 1e-16 3e-17 --methods gbs \\
        --sequences harmonic bulirsch romberg

Set-up and reference as benchmarks/dop853_precision.py (``load_scenario("didymos")``, 100 orbits,
200 outputs per orbit, ``rtol = atol = tol`` scalar in SI units; the heyoka long-double
reference cached in ``build/dop853_reference_100.npz``).  ``dop853`` runs in its default (auto)
precision mode, ``gbs`` with the step-number sequence(s) given by ``--sequences`` (default:
the default of ``simulate``).  Wall: best of ``--repeat`` runs of ``simulate`` (C loop, chunked
driver, outputs included), one core.  Error: max block relative error of the final state; time
shift: the part of it that is a shift along the trajectory (see bench_common.time_shift_split).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402
import dop853_precision as dp  # noqa: E402

SEQUENCES = ("harmonic", "bulirsch", "romberg")


def run(setup: bc.Setup, method: str, tol: float, seq: str | None, repeat: int,
        z0: np.ndarray | None = None) -> tuple[object, float]:
    import f2bp_sym

    z0 = setup.z0 if z0 is None else z0
    best, sol = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        sol = f2bp_sym.simulate(z0, setup.params, setup.t_eval, method=method, rtol=tol,
                                atol=tol, sequence=seq or "romberg")
        best = min(best, time.perf_counter() - t0)
    return sol, best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tols", type=float, nargs="+",
                    default=[1e-10, 1e-12, 1e-13, 1e-14, 1e-15, 1e-16])
    ap.add_argument("--methods", nargs="+", default=["gbs", "dop853"], choices=["gbs", "dop853"])
    ap.add_argument("--sequences", nargs="+", default=[None], choices=[*SEQUENCES, None])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    import f2bp_sym

    setup = bc.didymos(100.0)
    ref = dp.reference(setup, bc.ROOT / "build" / "dop853_reference_100.npz")
    zdot_ref = np.asarray(f2bp_sym.rhs(ref.astype(float), setup.params))
    f2bp_sym.rhs(setup.z0, setup.params)  # load the library before timing
    print(f"Didymos, 100 orbits, {setup.t_eval.size} outputs; wall = best of {args.repeat}")
    print("| rtol=atol | method | steps (rejected) | RHS evals | wall (s) | final-state error "
          "| time shift (s) |")
    print("|---|---|---|---|---|---|---|")
    for tol in args.tols:
        for method in args.methods:
            for seq in (args.sequences if method == "gbs" else [None]):
                sol, wall = run(setup, method, tol, seq, args.repeat)
                name = method if seq is None else f"{method} ({seq})"
                if sol.status != "success":
                    print(f"| {tol:.0e} | {name} | {sol.status}: {sol.message} |||||")
                    continue
                err = bc.block_rel_err(sol.z[-1], ref)
                dt, _ = bc.time_shift_split(sol.z[-1], ref, zdot_ref)
                print(f"| {tol:.0e} | {name} | {sol.nsteps} ({sol.nreject}) | {sol.nfev} | "
                      f"{wall:.3f} | {err:.3g} | {dt:.3g} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
