#!/usr/bin/env python3
"""Run the derivation, verification and code generation; write everything into generated/.

Thin driver: all logic lives in f2bp_sym.derivation, .verification and .codegen. Usage:
``python derive/derive_all.py --out generated`` (what ``make derive`` runs).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_D = {}  # derived systems, inherited by forked workers


def _row(args):
    from f2bp_sym.verification.identities import checks, run_row
    from f2bp_sym.verification.program_checks import generic_checks, order_checks, run_order_row

    order, key = args
    for c in checks(_D[2]) + generic_checks(_D[2]):
        if c[0] == key:
            return order, run_row(*c)
    for c in order_checks(order):
        if c[0] == key:
            return order, run_order_row(*c)
    raise KeyError(key)


def _erratum(k):
    from f2bp_sym.verification.errata import Erratum, entries

    t0 = time.perf_counter()
    e = entries(_D[2])[k]()
    return Erratum(**{**e.__dict__, "seconds": time.perf_counter() - t0})


def _codegen(args):
    order, out = args
    from f2bp_sym.codegen.generate import load_spec, render_order
    from f2bp_sym.derivation.export import export_json

    t0 = time.perf_counter()
    export_json(order, Path(out) / f"expressions_o{order}.json")
    t1 = time.perf_counter()
    paths = render_order(load_spec(Path(out) / f"expressions_o{order}.json"), Path(out))
    return order, [p.name for p in paths], t1 - t0, time.perf_counter() - t1


def _task(task):
    """One unit of pool work: ("codegen", order) | ("row", order, key) | ("erratum", k)."""
    if task[0] == "codegen":
        return task, _codegen((task[1], task[2]))
    if task[0] == "row":
        return task, _row((task[1], task[2]))
    return task, _erratum(task[1])


def _cost(task) -> float:
    """Rough expected seconds (longest first keeps both workers busy to the end)."""
    if task[0] == "codegen":
        return 4.0 * task[1] ** 1.5
    if task[0] == "row":
        order, key = task[1], task[2]
        if "_o" in key:
            return 0.2 * order**3
        return {"casimir_flow": 11, "attitude_orthogonality": 30, "reduction": 6, "energy": 5,
                "ep_hamilton": 5,
                "lambda_jacobi": 3.5, "structure_antisymmetry": 2.7}.get(key, 1.5)
    return 2.0


def configured_orders() -> list[int]:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return list(cfg["tool"]["f2bp-sym"]["orders"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=ROOT / "generated")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timings", type=Path, default=ROOT / "build" / "derive-timings.md")
    a = ap.parse_args(argv)
    out: Path = a.out
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()

    from f2bp_sym.codegen.generate import render_contract, render_package_files, tool_versions
    from f2bp_sym.derivation.generic_potential import derive_generic
    from f2bp_sym.derivation.system import derive
    from f2bp_sym.verification import report
    from f2bp_sym.verification.errata import entries
    from f2bp_sym.verification.identities import checks
    from f2bp_sym.verification.program_checks import generic_checks, order_checks

    orders = configured_orders()
    if 2 not in orders:
        print("[tool.f2bp-sym] orders must include 2", file=sys.stderr)
        return 2
    render_contract(out)  # f2bp_contract.h: the contract's numbers, for every order
    timings: list[tuple[str, float]] = []
    t0 = time.perf_counter()
    _D[2] = derive(2)  # the paper's system, fully expanded: identities, errata, equations.md
    timings.append(("derivation (expanded, order 2)", time.perf_counter() - t0))
    t0 = time.perf_counter()
    derive_generic()
    timings.append(("derivation (generic potential: Legendre, bracket, Jacobian)",
                    time.perf_counter() - t0))
    print(f"derived in {sum(v for _, v in timings):.1f} s", flush=True)

    # the paper's identities on the expanded order-2 system, the generic-V rows, and the
    # program rows of every configured order; the programs are exported and rendered by the
    # workers (one task per order), everything scheduled longest first
    row_keys = [(2, c[0]) for c in checks(_D[2]) + generic_checks(_D[2])]
    for order in orders:
        row_keys += [(order, c[0]) for c in order_checks(order)]
    n_err = len(entries(_D[2]))
    tasks = [("codegen", o, str(out)) for o in orders]
    tasks += [("row", o, k) for o, k in row_keys] + [("erratum", k) for k in range(n_err)]
    results = {}
    ctx = mp.get_context("fork")
    with ctx.Pool(a.jobs) as pool:
        for task, res in pool.imap_unordered(_task, sorted(tasks, key=_cost, reverse=True)):
            results[task] = res
    rows = [results[("row", o, k)] for o, k in row_keys]
    errs = [results[("erratum", k)] for k in range(n_err)]
    for o in orders:
        order, names, t_export, t_render = results[("codegen", o, str(out))]
        timings.append((f"potential program and export, order {order}", t_export))
        timings.append((f"code generation, order {order} ({', '.join(names)})", t_render))

    failed = []
    print(f"\n{'order':>5} {'identity':<28} {'status':<30} {'s':>7}")
    for order, r in rows:
        print(f"{order:>5} {r.key:<28} {r.status:<30} {r.seconds:7.2f}")
        timings.append((f"verify {r.key}", r.seconds))
        if not r.ok:
            failed.append((order, r.key, r.status))
    n_paper = len(checks(_D[2]))
    n_generic = len(generic_checks(_D[2]))
    plain = [r for _, r in rows]
    (out / "verification.md").write_text(report.verification_md(
        plain[:n_paper], 2, generic=plain[n_paper:n_paper + n_generic],
        per_order=plain[n_paper + n_generic:]))
    for stale in sorted(out.glob("verification_o*.md")):
        stale.unlink()
    (out / "errata.md").write_text(report.errata_md(errs))
    (out / "equations.md").write_text(report.equations_md(_D[2]))
    print(f"\nerrata: {len(errs)} printed results, "
          f"{sum(e.verdict == 'differs' for e in errs)} differ")
    for e in errs:
        timings.append((f"erratum {e.label}", e.seconds))
    render_package_files(out, orders, {k: v for k, v in tool_versions().items()
                                       if k != "python"})
    total = time.perf_counter() - t_start
    a.timings.parent.mkdir(parents=True, exist_ok=True)
    head = "# make derive timings (seconds, this machine)\n\n| step | s |\n|---|---|\n"
    a.timings.write_text(head
                         + "".join(f"| {k} | {v:.2f} |\n" for k, v in timings)
                         + f"| **total (wall)** | {total:.1f} |\n")
    print(f"\nmake derive: {total:.1f} s wall on {mp.cpu_count()} cores "
          f"(timings in {a.timings})")
    if failed:
        print(f"VERIFICATION FAILED: {failed}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
