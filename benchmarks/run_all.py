#!/usr/bin/env python3
"""Run the f2bp-sym benchmarks and write benchmarks/results.md (what `make bench` runs).

Sections: 1. RHS cost per state (f2bp C, f2bp NumPy, sympy.lambdify, heyoka cfunc);
2. the Didymos scenario over 100 orbits (f2bp dop853 vs solve_ivp DOP853 vs heyoka, accuracy
against a long-double reference, work-precision plot, cold starts); 3. `make derive`, code
generation, C compile time, operation counts; 4. ensemble throughput; 5. RHS cost, generation
and compile time against the order of the mutual potential; 6. the relative-equilibrium solve
and its stability analysis against the order; 7. the state-transition matrix; 8. heyoka at its
best at equal accuracy; 9. the ensemble on Dask (throughput per core with 1 and 2 workers,
scheduler overhead, the cluster projection, heyoka's batch and ensemble modes).  heyoka is optional:
without it every non-heyoka row still runs.  ``--quick`` is a small smoke run (seconds).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import sys
import time
import traceback
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_common as bc  # noqa: E402


def _atomic_write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


#: section number -> key of its results in R
SECTION_KEYS = {"1": "rhs", "2": "integrate", "3": "derive", "4": "ensemble", "5": "orders",
                "6": "equilibria", "7": "stm", "8": "heyoka_best", "9": "ensemble_dask"}


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + f".tmp-{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _fill_from(R: dict, previous: Path, keys: dict[str, str], ran: str) -> str:
    """Take the sections not in ``ran`` from the pickled results of an earlier run, and say so
    in the notes (with that run's date and load averages); returns the sections taken."""
    old = pickle.loads(previous.read_bytes())
    taken = [n for n, k in keys.items() if n not in ran and k in old]
    for n in taken:
        R[keys[n]] = old[keys[n]]
    if taken:
        R["notes"].append(
            f"section{'s' if len(taken) > 1 else ''} {', '.join(taken)} "
            f"{'are' if len(taken) > 1 else 'is'} from an earlier run of this script on "
            f"{old.get('date')} (load averages {old.get('load_start')} at its start, "
            f"{old.get('load_end')} at its end; its notes: "
            f"{'; '.join(old.get('notes', [])) or 'none'}). Every table's ratios are from the "
            "one run that measured it.")
    return "".join(taken)



def label_rhs_kernel(r1: dict[str, Any], setup: bc.Setup) -> None:
    """Section 1's C row: the kernel ``f2bp_sym.rhs`` runs for the setup's parameters
    (``rhs_sym`` for reflection-symmetric bodies, else ``rhs``) and its operation count."""
    import bench_derive

    from f2bp_sym.runtime.core import backends

    kernel = backends.select_system("rhs", 2, list(setup.params.vector))
    ops = {o["function"]: o["ops"] for o in bench_derive.operation_counts()}
    r1["rows"][0]["c_kernel"] = kernel
    r1["rows"][0]["c_ops"] = ops.get(f"f2bp_o2_{kernel}")

def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=bc.BENCH_DIR / "results.md")
    ap.add_argument("--json", type=Path, default=None, help="also write the raw results")
    ap.add_argument("--quick", action="store_true", help="small smoke run")
    ap.add_argument("--no-heyoka", action="store_true", help="run as if heyoka were missing")
    ap.add_argument("--derive", choices=("auto", "run", "skip"), default="run",
                    help="run: time derive/derive_all.py into a temporary folder (default); "
                         "auto: read build/derive-timings.md when it is newer than every input "
                         "of the derivation, else run")
    ap.add_argument("--no-native", action="store_true",
                    help="skip the -march=native diagnostic build of the C RHS")
    ap.add_argument("--sections", default="123456789", help="which sections to run, e.g. 12")
    ap.add_argument("--keep", type=Path, default=None,
                    help="after each section, save the results so far to this file (pickle)")
    ap.add_argument("--previous", type=Path, action="append", default=[],
                    help="a --keep file of an earlier run: the sections not run now are taken "
                         "from it (each table keeps the ratios of the run that measured it; "
                         "the report names which sections came from which run); repeatable, "
                         "the first file that has a section gives it")
    a = ap.parse_args(argv)

    t_start = time.perf_counter()
    hy = bc.heyoka_module(a.no_heyoka)
    R: dict = {"quick": a.quick, "date": time.strftime("%Y-%m-%d %H:%M %Z"),
               "load_start": bc.load_average(), "notes": []}
    bc.log(f"machine info (heyoka: {'yes' if hy else 'no'}; quick: {a.quick})")
    R["machine"] = bc.machine_info()
    if hy is None:
        R["notes"].append("heyoka is not available: its rows are missing and the accuracy "
                          "reference is a double-precision f2bp run (not higher precision).")
    if a.quick:
        R["notes"].append("quick smoke run: small sizes, not a benchmark result.")

    failed = []

    def section(key: str, label: str, fn):
        if key[0] not in a.sections:
            return
        bc.log(f"=== section {label}")
        try:
            R[key[1:]] = fn()
        except Exception:  # noqa: BLE001 - one failing section must not lose the others
            failed.append(label)
            tb = traceback.format_exc()
            bc.log(f"section {label} FAILED:\n{tb}")
            R["notes"].append(f"section {label} failed: {tb.strip().splitlines()[-1]}")
        if a.keep is not None:
            _atomic_write_bytes(a.keep, pickle.dumps(R))

    import bench_derive
    import bench_ensemble
    import bench_integrate
    import bench_rhs

    def s1():
        setup = bc.didymos(10)
        out = bench_rhs.run(setup, 2_000 if a.quick else 100_000, hy, quick=a.quick,
                            native=not a.no_native)
        label_rhs_kernel(out, setup)
        return out

    def s2():
        setup = bc.didymos(1 if a.quick else 100, 50 if a.quick else 200)
        png = a.out.parent / "work_precision.png"
        return bench_integrate.run(setup, hy, a.quick, png)

    def s3():
        return bench_derive.run("skip" if a.quick else a.derive, a.quick)

    def s4():
        setup = bc.didymos(1 if a.quick else 10)
        if a.quick:
            return bench_ensemble.run(setup, hy, 20, 2, 0, 4)
        return bench_ensemble.run(setup, hy, 1000, 10, 1, 40)

    def s5():
        import tomllib

        import bench_orders

        cfg = tomllib.loads((bc.ROOT / "pyproject.toml").read_text())
        orders = list(cfg["tool"]["f2bp-sym"]["orders"])
        return bench_orders.run(orders[:2] if a.quick else orders,
                                2_000 if a.quick else 20_000, a.quick)

    section("1rhs", "1 (RHS cost)", s1)
    section("2integrate", "2 (Didymos integration)", s2)
    section("4ensemble", "4 (ensemble)", s4)
    section("3derive", "3 (derive, codegen, compile)", s3)
    section("5orders", "5 (cost and generation time vs order)", s5)

    def s6():
        import bench_equilibria

        return bench_equilibria.run([2, 3] if a.quick else [2, 3, 4, 5, 6], a.quick)

    section("6equilibria", "6 (relative-equilibrium solve)", s6)

    def s7():
        import bench_stm

        return (bench_stm.run([2], orbits=5.0, rounds=2, hy=hy, tols=[1e-6, 1e-8, 1e-10])
                if a.quick else bench_stm.run([2, 4], hy=hy))

    section("7stm", "7 (state-transition matrix)", s7)

    def s8():  # issue 15: heyoka at its best (closed-form V2, compact_mode=False, km/h/1e9 kg)
        if hy is None:
            return {"skipped": "heyoka is not installed"}
        import bench_heyoka_best

        return bench_heyoka_best.run(a.quick)

    section("8heyoka_best", "8 (heyoka at its best, equal accuracy)", s8)

    def s9():  # issue 14: the ensemble on Dask (needs the ensemble extra)
        import importlib.util

        if any(importlib.util.find_spec(m) is None for m in ("distributed", "zarr")):
            return {"skipped": "the ensemble extra (dask[distributed], zarr) is not installed"}
        import bench_ensemble_dask

        if a.quick:
            return bench_ensemble_dask.run(hy, samples=4, chunk=2, peer_samples=4, quick=True)
        return bench_ensemble_dask.run(hy, samples=256, chunk=32, peer_samples=32)

    section("9ensemble_dask", "9 (ensemble on Dask)", s9)

    R["load_end"] = bc.load_average()
    R["total_s"] = time.perf_counter() - t_start
    if a.keep is not None:
        _atomic_write_bytes(a.keep, pickle.dumps(R))
    ran = a.sections
    if a.previous:
        R["merged_runs"] = True
        R["notes"].append(f"section{'s' if len(a.sections) > 1 else ''} "
                          f"{', '.join(a.sections)} {'are' if len(a.sections) > 1 else 'is'} "
                          "from this run.")
    for prev in a.previous:
        ran += _fill_from(R, prev, SECTION_KEYS, ran)
    import bench_report

    text = bench_report.render(R)
    if R.get("heyoka_best", {}).get("integrate"):
        import bench_heyoka_best

        text = text.rstrip("\n") + "\n\n" + bench_heyoka_best.markdown(R["heyoka_best"])
    _atomic_write(a.out, text)
    if a.json is not None:
        _atomic_write(a.json, json.dumps(R, indent=1, default=_json_default))
    bc.log(f"wrote {a.out} ({R['total_s']:.0f} s)")
    if failed:
        bc.log(f"sections failed: {failed}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
