"""Method "taylor" on the four Didymos set-ups of bench_heyoka_best (principal / non-principal
inertia, SI / km/h/1e9 kg, order 2; 100 orbits, 200 outputs per orbit): wall time, steps, ns
per Taylor step and the final-state error (bench_common.block_rel_err) against f2bp's own
tightest runs (dop853 rtol = atol = 3e-17, compensated; the long-double heyoka reference of
bench_heyoka_best needs heyoka).  ``python benchmarks/bench_taylor.py [--orbits N]``; one
process, no heyoka, a few minutes at 100 orbits.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_common as bc  # noqa: E402  (benchmarks/ is not a package)
import bench_heyoka_best as hb  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--orbits", type=float, default=100.0)
    ap.add_argument("--tols", default="1e-13,1e-14,1e-15,1e-16")
    a = ap.parse_args(argv)
    import f2bp_sym

    tols = [float(x) for x in a.tols.split(",")]
    for S in hb.make_setups(a.orbits, 200):
        ref = f2bp_sym.simulate(S["z0"], S["params"], S["t_eval"][[0, -1]], method="dop853",
                                rtol=3e-17, atol=3e-17)
        ref2 = f2bp_sym.simulate(S["z0"], S["params"], S["t_eval"][[0, -1]], method="gbs",
                                 rtol=1e-14, atol=1e-14)
        zr = ref.z[-1]
        print(f"{S['label']}: reference dop853 3e-17 ({ref.nsteps} steps); gbs 1e-14 differs "
              f"by {bc.block_rel_err(ref2.z[-1], zr):.1e}")
        runs = [("dop853", 1e-15), ("dop853", 1e-16)] + [("taylor", t) for t in tols]
        for method, tol in runs:
            best = np.inf
            for _ in range(2):
                t0 = time.perf_counter()
                sol = f2bp_sym.simulate(S["z0"], S["params"], S["t_eval"], method=method,
                                        rtol=tol, atol=tol)
                best = min(best, time.perf_counter() - t0)
            err = bc.block_rel_err(sol.z[-1], zr)
            print(f"  {method:7s} tol {tol:.0e}: {best:7.3f} s, {sol.nsteps:6d} steps, "
                  f"{1e9 * best / sol.nsteps:9.0f} ns/step, err {err:.2e} ({sol.status})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
