"""Spread of the final-state error over 100 Didymos orbits under 1-ulp perturbations of z0, for
gbs (and, for comparison, dop853) at one tolerance: is a setting that reaches the issue-4 bound
(1e-11) reliable or lucky?

    .venv/bin/python benchmarks/gbs_spread.py --tol 1e-17 --runs 8
    .venv/bin/python benchmarks/gbs_spread.py --tol 1e-17 --methods gbs:romberg dop853

Perturbation and reference as benchmarks/dop853_spread.py (run k moves Gamma_x and P_y by k ulp;
reference: build/dop853_reference_100.npz from dop853_precision.py).  Methods: ``gbs`` (default
sequence), ``gbs:<sequence>``, ``dop853`` (auto precision mode).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402
import dop853_precision as dp  # noqa: E402
import gbs_precision as gp  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tol", type=float, default=1e-17)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--methods", nargs="+", default=["gbs", "dop853"])
    args = ap.parse_args(argv)

    setup = bc.didymos(100.0)
    ref = dp.reference(setup, bc.ROOT / "build" / "dop853_reference_100.npz")
    print(f"rtol=atol={args.tol:g}, {args.runs} runs with z0 moved by k ulp in Gamma_x and P_y")
    print("| method | steps | errors | max | mean |")
    print("|---|---|---|---|---|")
    for spec in args.methods:
        method, _, seq = spec.partition(":")
        errs, steps = [], set()
        for k in range(args.runs):
            z0 = setup.z0.copy()
            z0[15] = z0[15] + k * np.spacing(z0[15])
            z0[19] = z0[19] + k * np.spacing(z0[19])
            sol, _ = gp.run(setup, method, args.tol, seq or None, 1, z0=z0)
            errs.append(bc.block_rel_err(sol.z[-1], ref))
            steps.add(sol.nsteps)
        print(f"| {spec} | {min(steps)}..{max(steps)} | {' '.join(f'{e:.2g}' for e in errs)} | "
              f"{max(errs):.3g} | {np.mean(errs):.3g} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
