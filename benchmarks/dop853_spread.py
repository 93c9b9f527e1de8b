"""Spread of the DOP853 final-state error over 100 Didymos orbits under 1-ulp perturbations of
z0 (issue 4): separates the systematic part of the round-off error (the same in every run)
from its random part (a random walk that changes sign from run to run).

    .venv/bin/python benchmarks/dop853_spread.py --tol 1e-15 --runs 8

Uses the reference cached by dop853_precision.py (build/dop853_reference_100.npz; run that
first).  The perturbed initial states differ from z0 by one ulp in one component of Gamma and
of P: the reference is not recomputed, since a 1-ulp change of z0 moves the exact final state
by ~1e-16 relative (the flow is not chaotic over 100 orbits at this level).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402
import dop853_precision as dp  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tol", type=float, default=1e-15)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--modes", nargs="+", default=["plain", "compensated"], choices=dp.MODES)
    args = ap.parse_args(argv)

    import f2bp_sym

    setup = bc.didymos(100.0)
    ref = dp.reference(setup, bc.ROOT / "build" / "dop853_reference_100.npz")
    zdot_ref = np.asarray(f2bp_sym.rhs(ref.astype(float), setup.params))
    print(f"rtol=atol={args.tol:g}, {args.runs} runs with z0 moved by k ulp in Gamma_x and P_y")
    print("| mode | errors | time shifts (s) | mean shift | std of shift |")
    print("|---|---|---|---|---|")
    for mode in args.modes:
        errs, shifts = [], []
        for k in range(args.runs):
            z0 = setup.z0.copy()
            z0[15] = z0[15] + k * np.spacing(z0[15])
            z0[19] = z0[19] + k * np.spacing(z0[19])
            sol = f2bp_sym.simulate(z0, setup.params, setup.t_eval, rtol=args.tol,
                                    atol=args.tol, precision=mode)
            errs.append(bc.block_rel_err(sol.z[-1], ref))
            shifts.append(bc.time_shift_split(sol.z[-1], ref, zdot_ref)[0])
        print(f"| {mode} | {' '.join(f'{e:.2g}' for e in errs)} | "
              f"{' '.join(f'{s:.2g}' for s in shifts)} | {np.mean(shifts):.3g} | "
              f"{np.std(shifts):.3g} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
