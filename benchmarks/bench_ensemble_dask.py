"""Section 9: ensemble throughput on Dask (docs/ensemble.md), the shipped ``dart-ensemble``.

Measures, on this machine:

* the cost of one sample in-process (no Dask, no store): the tasks' batched C stepping
  (``run_chunk_arrays``: one batched call per integration phase of a chunk) and the per-sample
  reference path (``batch=False``: one Integrator per sample), the same bytes; and the serial
  run with its store writes (``run_serial``);
* samples/s per core on a LocalCluster of 1 and 2 single-threaded worker processes (wall time
  of ``run_ensemble`` after the cluster is up; the scaling is the ratio of the throughputs);
* the scheduler overhead per task: the mean wall time per task of no-op tasks on the 2-worker
  cluster, and the measured gap (workers x wall - task seconds) / tasks of the real run;
* with heyoka installed (the bench extra), heyoka at its best for ensembles against f2bp on the
  same plain runs (each sample's initial state and parameters, no impact, no attitude, one end
  time): heyoka's closed-form order-2 system of ``bench_heyoka_best`` (compact_mode=False,
  km/h/1e9 kg units, per-sample parameters as ``par[]``) as a scalar ``taylor_adaptive`` loop,
  ``taylor_adaptive_batch`` (batch size = its recommended SIMD width), and
  ``ensemble_propagate_until`` / ``ensemble_propagate_until_batch`` (threads = the cores used;
  cost per core = wall x threads / samples); f2bp's ``simulate`` loop and ``simulate_batch``
  (one C call for all samples); every final state against f2bp dop853 at rtol = atol = 1e-15
  (compensated), and the equal-accuracy ratio: f2bp's cheapest row against heyoka's cheapest
  row at least as accurate;
* a projection to ``--project-samples`` samples on ``--project-cores`` cores: the chunk size
  keeping the per-task overhead under 5 % (``o / (k c + o) < 0.05``: ``k > 19 o / c``) and the
  resulting wall time.

Run: ``.venv/bin/python benchmarks/bench_ensemble_dask.py [--samples 32] [--json out.json]``
(needs the ensemble extra), or through ``run_all.py`` (section 9, rows in results.md).
It prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _noop(x: int) -> int:
    return x


def measure(n_samples: int, chunk: int, workers: tuple[int, ...]) -> dict[str, Any]:
    from f2bp_sym.runtime.app.ensemble import Ensemble
    from f2bp_sym.runtime.app.ensemble.execute import cluster_client, run_ensemble, run_serial
    from f2bp_sym.runtime.app.ensemble.outputs import run_chunk_arrays

    text = Ensemble.from_scenario("dart-ensemble").text.replace("chunk = 8 ",
                                                                f"chunk = {chunk} ")
    ens = Ensemble(text, source="dart-ensemble (bench)", samples=n_samples)
    res: dict[str, Any] = {"samples": n_samples, "chunk": ens.chunk, "runs": {}}
    with tempfile.TemporaryDirectory(prefix="f2bp-bench-ens-") as tmp:
        run_chunk_arrays(ens, 0, 0, batch=True)  # libraries loaded, caches warm
        run_chunk_arrays(ens, 0, 0, batch=False)
        for key, batch in (("in_process_batched", True), ("in_process_per_sample", False)):
            t0 = time.perf_counter()
            for k in range(ens.n_chunks):
                run_chunk_arrays(ens, k, 0, batch=batch)
            wall = time.perf_counter() - t0
            res[key] = {"wall": wall, "per_sample": wall / n_samples}
        t0 = time.perf_counter()
        done = run_serial(ens, Path(tmp) / "serial.zarr")
        wall = time.perf_counter() - t0
        res["serial"] = {"wall": wall, "per_sample": wall / n_samples,
                         "task_seconds": sum(d.seconds for d in done)}
        for w in workers:
            with cluster_client(workers=w, local_directory=Path(tmp) / f"dask{w}") as client:
                client.submit(_noop, 0).result()  # workers up and imported
                t0 = time.perf_counter()
                done = run_ensemble(ens, Path(tmp) / f"w{w}.zarr", client)
                wall = time.perf_counter() - t0
                task_s = sum(d.seconds for d in done)
                row = {"workers": w, "wall": wall, "samples_per_s": n_samples / wall,
                       "samples_per_s_per_core": n_samples / wall / w,
                       "task_seconds": task_s, "tasks": len(done),
                       "gap_per_task": (w * wall - task_s) / len(done)}
                if w == max(workers):
                    m = 200
                    client.gather(client.map(_noop, range(20), pure=False))
                    t0 = time.perf_counter()
                    client.gather(client.map(_noop, range(m), pure=False))
                    row["noop_per_task"] = (time.perf_counter() - t0) / m
                res["runs"][w] = row
    return res


def _samples(n: int) -> list[tuple[np.ndarray, Any, dict[str, Any]]]:
    from f2bp_sym.runtime.app.ensemble import Ensemble

    ens = Ensemble.from_scenario("dart-ensemble", samples=n)
    out = []
    for i in range(n):
        z0, p, t_eval, kw = ens.scenario(i).build()
        out.append((z0, p, float(t_eval[-1])))
    return out


def peer_rows(hy: Any, n: int, hy_tols: tuple[float, ...], f2bp_tols: tuple[float, ...],
              cores: int = 2) -> dict[str, Any]:
    """f2bp (``simulate`` loop, ``simulate_batch``) and heyoka at its best for ensembles on
    the plain runs of ``n`` dart-ensemble samples (module docstring); per-sample cost per core
    and the max block error of the final states against the f2bp reference at 1e-15."""
    import bench_common as bc

    import f2bp_sym

    runs = _samples(n)
    t_end = runs[0][2]  # one end time for all (sample 0's 9 orbits), as heyoka's ensemble has
    Z = np.stack([z for z, _, _ in runs])
    Ps = [p for _, p, _ in runs]
    t = np.array([0.0, t_end])
    ref = f2bp_sym.simulate_batch(Z, Ps, t, rtol=1e-15, atol=1e-15).z[:, -1]
    rows: list[dict[str, Any]] = []

    def err(fin: np.ndarray) -> float:
        return max(bc.block_rel_err(fin[i], ref[i]) for i in range(len(fin)))

    def add(name: str, wall: float, used: int, fin: np.ndarray, peer: str, tol: float) -> None:
        rows.append({"name": name, "peer": peer, "tol": tol, "wall": wall, "cores": used,
                     "per_sample_core_s": wall * used / n, "max_err": err(fin)})
        bc.log(f"  {name}: {wall * used / n * 1e3:.2f} ms/sample/core, "
               f"err {rows[-1]['max_err']:.1e}")

    for method, tol in [("dop853", x) for x in f2bp_tols] + [("gbs", f2bp_tols[0])]:
        f2bp_sym.simulate_batch(Z[:1], Ps[:1], t, method=method, rtol=tol, atol=tol)  # warm
        # dop853: the lockstep path (stages of all samples through the vectorised rhs), then
        # the per-state path (one sample after the other in the same C call); gbs: per-state
        for lock in ((True, False) if method == "dop853" else (False,)):
            wall, b = bc.wall(lambda m=method, tl=tol, lk=lock: f2bp_sym.simulate_batch(
                Z, Ps, t, method=m, rtol=tl, atol=tl, lockstep=lk))
            add(f"f2bp simulate_batch ({method}{', ' + b.path if method == 'dop853' else ''}, "
                f"tol {tol:g}), one C call", wall, 1, b.z[:, -1], "f2bp", tol)
        wall, fin = bc.wall(lambda m=method, tl=tol: np.stack([f2bp_sym.simulate(
            Z[i], Ps[i], t, method=m, rtol=tl, atol=tl).z[-1] for i in range(n)]))
        add(f"f2bp simulate loop ({method}, tol {tol:g})", wall, 1, fin, "f2bp-loop", tol)
    if hy is None:
        return {"rows": rows, "heyoka": False, "samples": n, "t_end": t_end}
    import bench_heyoka_best as hb

    fz, fu = hb.unit_factors()
    W = Z * fz  # km / h / 1e9 kg
    P = np.stack([f2bp_sym.Params(G=p.G * fu["G"], m1=p.m1 * fu["m"], m2=p.m2 * fu["m"],
                                  I1=np.asarray(p.I1) * fu["I"],
                                  I2=np.asarray(p.I2) * fu["I"]).vector for p in Ps])
    te = t_end * fu["t"]
    v, rhs, _ = hb.heyoka_system(hy)
    system = list(zip(v, rhs, strict=True))
    simd = int(hy.recommended_simd_size())
    nb = n - n % simd
    for tol in hy_tols:
        t0 = time.perf_counter()
        ta = hy.taylor_adaptive(system, W[0], pars=P[0], tol=tol, compact_mode=False)
        build = time.perf_counter() - t0

        def one(ta=ta) -> np.ndarray:
            fin = np.empty_like(W)
            for i in range(n):
                ta.time = 0.0
                ta.state[:] = W[i]
                ta.pars[:] = P[i]
                ta.propagate_until(te)
                fin[i] = ta.state
            return fin / fz

        wall, fin = bc.wall(one)
        add(f"heyoka taylor_adaptive loop (tol {tol:g}; JIT {build:.1f} s)", wall, 1, fin,
            "heyoka", tol)

        def gen(tc, i):
            tc.time = 0.0
            tc.state[:] = W[i]
            tc.pars[:] = P[i]
            return tc

        wall, out = bc.wall(lambda ta=ta: hy.ensemble_propagate_until(ta, te, n, gen))
        add(f"heyoka ensemble_propagate_until ({cores} threads, tol {tol:g})", wall, cores,
            np.stack([o[0].state for o in out]) / fz, "heyoka", tol)
        if nb < simd:
            continue
        t0 = time.perf_counter()
        tab = hy.taylor_adaptive_batch(system, np.ascontiguousarray(W[:simd].T),
                                       pars=np.ascontiguousarray(P[:simd].T), tol=tol,
                                       compact_mode=False)
        build = time.perf_counter() - t0

        def batch(tab=tab) -> np.ndarray:
            fin = np.empty((nb, W.shape[1]))
            for j in range(0, nb, simd):
                tab.set_time(np.zeros(simd))
                tab.state[:] = W[j:j + simd].T
                tab.pars[:] = P[j:j + simd].T
                tab.propagate_until(te)
                fin[j:j + simd] = tab.state.T
            return fin / fz[None, :]

        wall, fin = bc.wall(batch)
        rows.append({"name": f"heyoka taylor_adaptive_batch (SIMD {simd}, tol {tol:g}; JIT "
                             f"{build:.1f} s)", "peer": "heyoka", "tol": tol, "wall": wall,
                     "cores": 1, "per_sample_core_s": wall / nb,
                     "max_err": max(bc.block_rel_err(fin[i], ref[i]) for i in range(nb))})
        bc.log(f"  {rows[-1]['name']}: {rows[-1]['per_sample_core_s'] * 1e3:.2f} ms/sample/core")

        def bgen(tc, j):
            tc.set_time(np.zeros(simd))
            tc.state[:] = W[j * simd:(j + 1) * simd].T
            tc.pars[:] = P[j * simd:(j + 1) * simd].T
            return tc

        wall, out = bc.wall(lambda tab=tab: hy.ensemble_propagate_until_batch(
            tab, te, nb // simd, bgen))
        fin = np.concatenate([o[0].state.T for o in out]) / fz[None, :]
        rows.append({"name": f"heyoka ensemble_propagate_until_batch (SIMD {simd}, {cores} "
                             f"threads, tol {tol:g})", "peer": "heyoka", "tol": tol,
                     "wall": wall, "cores": cores, "per_sample_core_s": wall * cores / nb,
                     "max_err": max(bc.block_rel_err(fin[i], ref[i]) for i in range(nb))})
        bc.log(f"  {rows[-1]['name']}: {rows[-1]['per_sample_core_s'] * 1e3:.2f} ms/sample/core")
    best_f = min((r for r in rows if r["peer"] == "f2bp"), key=lambda r: r["per_sample_core_s"])
    ok = [r for r in rows if r["peer"] == "heyoka" and r["max_err"] <= best_f["max_err"]]
    best_h = min(ok, key=lambda r: r["per_sample_core_s"]) if ok else None
    return {"rows": rows, "heyoka": True, "samples": n, "t_end": t_end, "simd": simd,
            "f2bp_best": best_f, "heyoka_best": best_h,
            "ratio": (best_h["per_sample_core_s"] / best_f["per_sample_core_s"]
                      if best_h else None)}


def projection(c: float, o: float, samples: float, cores: int, limit: float = 0.05
               ) -> dict[str, Any]:
    """Chunk size k with o / (k c + o) < limit, and the wall time of ``samples`` on ``cores``."""
    k = max(1, math.ceil((1 - limit) / limit * o / c))
    tasks = math.ceil(samples / k)
    wall = tasks * (k * c + o) / cores
    return {"per_sample_s": c, "overhead_per_task_s": o, "chunk": k, "tasks": tasks,
            "overhead_fraction": o / (k * c + o), "wall_s": wall,
            "scheduler_tasks_per_s_needed": cores / (k * c + o)}


def run(hy: Any, samples: int = 32, chunk: int = 8, peer_samples: int = 16,
        quick: bool = False, project_samples: float = 1e6, project_cores: int = 1000
        ) -> dict[str, Any]:
    """Every measurement of the module docstring; the dict bench_report renders (section 9)."""
    import bench_common as bc

    bc.log(f"section 9: dart-ensemble, {samples} samples in chunks of {chunk}, 1 and 2 workers")
    res = measure(samples, chunk, (1, 2))
    r1, r2 = res["runs"][1], res["runs"][2]
    res["scaling_2_vs_1"] = r2["samples_per_s"] / r1["samples_per_s"]
    c = r1["task_seconds"] / samples
    o = max(r2["noop_per_task"], r2["gap_per_task"], r1["gap_per_task"])
    res["per_sample_s"], res["overhead_per_task_s"] = c, o
    res["projection"] = projection(c, o, project_samples, project_cores)
    res["project_samples"], res["project_cores"] = project_samples, project_cores
    res["quick"] = quick
    if peer_samples:
        bc.log(f"section 9: f2bp and heyoka on {peer_samples} samples' plain runs")
        res["peers"] = peer_rows(hy, peer_samples,
                                 (1e-12,) if quick else (1e-10, 1e-12, 1e-14),
                                 (1e-12,) if quick else (1e-10, 1e-12, 1e-14))
    res["load_average"] = bc.load_average()
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--chunk", type=int, default=8)
    ap.add_argument("--peer-samples", type=int, default=16)
    ap.add_argument("--quick", action="store_true", help="one tolerance per peer")
    ap.add_argument("--project-samples", type=float, default=1e6)
    ap.add_argument("--project-cores", type=int, default=1000)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    import bench_common as bc
    import bench_report

    res = run(bc.heyoka_module(False), a.samples, a.chunk, a.peer_samples, a.quick,
              a.project_samples, a.project_cores)
    print(bench_report.ensemble_dask_section(res))
    if a.json:
        a.json.write_text(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
