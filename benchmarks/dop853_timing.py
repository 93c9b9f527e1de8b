"""Cost of the compensated DOP853 path (issue 4): plain vs compensated on the Didymos scenario
(100 orbits, rtol = atol = tol), timed in turns so that load changes hit both alike.

    .venv/bin/python benchmarks/dop853_timing.py --tols 1e-12 1e-14 --rounds 5
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tols", type=float, nargs="+", default=[1e-12, 1e-14])
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)

    import f2bp_sym

    s = bc.didymos(100.0)
    f2bp_sym.rhs(s.z0, s.params)
    print("| rtol=atol | steps | plain best / median (s) | compensated best / median (s) | "
          "ratio of best |")
    print("|---|---|---|---|---|")
    for tol in args.tols:
        steps = {}

        def go(mode, tol=tol, steps=steps):
            sol = f2bp_sym.simulate(s.z0, s.params, s.t_eval, rtol=tol, atol=tol,
                                    precision=mode)
            steps[mode] = sol.nsteps

        tm = bc.time_interleaved({m: (lambda m=m: go(m)) for m in ("plain", "compensated")},
                                 args.rounds)
        p, c = tm["plain"], tm["compensated"]
        print(f"| {tol:.0e} | {steps['plain']} / {steps['compensated']} | {p.best:.3f} / "
              f"{p.median:.3f} | {c.best:.3f} / {c.median:.3f} | {c.best / p.best:.3f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
