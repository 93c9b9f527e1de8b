"""Ensemble throughput on Dask (docs/ensemble.md): the shipped ``dart-ensemble`` samples.

Measures, on this machine:

* the cost of one sample (serial, in-process: ``run_serial``, no Dask);
* samples/s per core on a LocalCluster of 1 and 2 single-threaded worker processes (wall time
  of ``run_ensemble`` after the cluster is up; the scaling is the ratio of the throughputs);
* the scheduler overhead per task: the mean wall time per task of no-op tasks on the 2-worker
  cluster, and the measured gap (workers x wall - task seconds) / tasks of the real run;
* with heyoka installed (the bench extra): heyoka's ``ensemble_propagate_until`` of the same
  equations (``bench_heyoka``: the generated order-2 expressions, per-sample parameters as
  ``par[]``) on the same samples' initial states and parameters, against f2bp's ``simulate``
  of the same plain runs (no impact, no attitude), both errors against f2bp dop853 at 1e-14;
* a projection to ``--project-samples`` samples on ``--project-cores`` cores: the chunk size
  keeping the per-task overhead under 5 % (``o / (k c + o) < 0.05``: ``k > 19 o / c``) and the
  resulting wall time.

Run: ``.venv/bin/python benchmarks/bench_ensemble_dask.py [--samples 32] [--json out.json]``
(needs the ensemble extra). It prints a markdown table.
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

    text = Ensemble.from_scenario("dart-ensemble").text.replace("chunk = 8 ",
                                                                f"chunk = {chunk} ")
    ens = Ensemble(text, source="dart-ensemble (bench)", samples=n_samples)
    res: dict[str, Any] = {"samples": n_samples, "chunk": ens.chunk, "runs": {}}
    with tempfile.TemporaryDirectory(prefix="f2bp-bench-ens-") as tmp:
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


def heyoka_rows(n: int, tols: tuple[float, ...]) -> list[dict[str, Any]] | None:
    try:
        import heyoka as hy
    except ImportError:
        return None
    import bench_common as bc
    import bench_heyoka as bh

    import f2bp_sym
    from f2bp_sym.runtime.app.ensemble import Ensemble

    ens = Ensemble.from_scenario("dart-ensemble", samples=n)
    runs = []
    for i in range(n):
        z0, p, t_eval, kw = ens.scenario(i).build()
        runs.append((z0, p, float(t_eval[-1]), kw))
    t_end = runs[0][2]  # one end time for all (sample 0's 9 orbits), as heyoka's ensemble has
    ref = np.array([f2bp_sym.simulate(z, p, [0.0, t_end], rtol=1e-14, atol=1e-14).z[-1]
                    for z, p, _, _ in runs])
    rows = []
    t0 = time.perf_counter()
    fin = np.array([f2bp_sym.simulate(z, p, [0.0, t_end], rtol=kw["rtol"],
                                      atol=kw["atol"]).z[-1] for (z, p, _, kw) in runs])
    wall = time.perf_counter() - t0
    rows.append({"name": "f2bp simulate (dop853, C loop), one core", "wall": wall,
                 "per_sample_core_s": wall / n,
                 "max_err": max(bc.block_rel_err(fin[i], ref[i]) for i in range(n))})
    spec = bh.load_spec()
    scale = bh.block_scale(runs[0][0])
    system = bh.ode_system(hy, spec, scale)
    P = np.array([np.asarray(p.vector) for _, p, _, _ in runs])
    W = np.array([z / scale for z, _, _, _ in runs])
    cores = min(2, n)
    for tol in tols:
        ta = bh.taylor(hy, system, W[0], P[0], tol)

        def gen(ta_copy, i):
            ta_copy.time = 0.0
            ta_copy.state[:] = W[i]
            ta_copy.pars[:] = P[i]
            return ta_copy

        t0 = time.perf_counter()
        fins = []
        for i in range(n):  # one core: a scalar integrator reset per sample
            gen(ta, i).propagate_until(t_end)
            fins.append(ta.state * scale)
        wall = time.perf_counter() - t0
        rows.append({"name": f"heyoka taylor_adaptive loop (tol {tol:g}, one core)",
                     "wall": wall, "per_sample_core_s": wall / n,
                     "max_err": max(bc.block_rel_err(fins[i], ref[i]) for i in range(n))})
        t0 = time.perf_counter()
        out = hy.ensemble_propagate_until(ta, t_end, n, gen)
        wall = time.perf_counter() - t0
        finh = np.array([o[0].state * scale for o in out])
        rows.append({"name": f"heyoka ensemble_propagate_until (tol {tol:g}, {cores} threads)",
                     "wall": wall, "per_sample_core_s": wall * cores / n,
                     "max_err": max(bc.block_rel_err(finh[i], ref[i]) for i in range(n))})
    return rows


def projection(c: float, o: float, samples: float, cores: int, limit: float = 0.05
               ) -> dict[str, Any]:
    """Chunk size k with o / (k c + o) < limit, and the wall time of ``samples`` on ``cores``."""
    k = max(1, math.ceil((1 - limit) / limit * o / c))
    tasks = math.ceil(samples / k)
    wall = tasks * (k * c + o) / cores
    return {"per_sample_s": c, "overhead_per_task_s": o, "chunk": k, "tasks": tasks,
            "overhead_fraction": o / (k * c + o), "wall_s": wall,
            "scheduler_tasks_per_s_needed": cores / (k * c + o)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--chunk", type=int, default=2)
    ap.add_argument("--heyoka-samples", type=int, default=8)
    ap.add_argument("--project-samples", type=float, default=1e6)
    ap.add_argument("--project-cores", type=int, default=1000)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    res = measure(a.samples, a.chunk, (1, 2))
    r1, r2 = res["runs"][1], res["runs"][2]
    res["scaling_2_vs_1"] = r2["samples_per_s"] / r1["samples_per_s"]
    c = r1["task_seconds"] / a.samples
    o = max(r2["noop_per_task"], r2["gap_per_task"], r1["gap_per_task"])
    res["projection"] = projection(c, o, a.project_samples, a.project_cores)
    res["heyoka"] = (heyoka_rows(a.heyoka_samples, (1e-12, 1e-10, 1e-9, 1e-8))
                     if a.heyoka_samples else None)
    import bench_common as bc

    res["load_average"] = bc.load_average()
    lines = [f"load average during the run: {res['load_average']}", "",
             "| measurement | value |", "|---|---|",
             f"| serial cost per sample (dart-ensemble, 9 orbits, in-process) | "
             f"{res['serial']['per_sample']:.3f} s |"]
    for w, r in res["runs"].items():
        lines.append(f"| {w} worker(s): {a.samples} samples in {r['tasks']} tasks | "
                     f"{r['wall']:.2f} s, {r['samples_per_s']:.2f} samples/s, "
                     f"{r['samples_per_s_per_core']:.2f} samples/s per core |")
    lines.append(f"| scaling 2 workers / 1 worker | {res['scaling_2_vs_1']:.2f}x |")
    lines.append(f"| scheduler overhead per task: no-op tasks (2 workers) | "
                 f"{r2['noop_per_task'] * 1e3:.2f} ms |")
    lines.append(f"| overhead per task in the runs (workers x wall - task s) / tasks | "
                 f"1 worker {r1['gap_per_task'] * 1e3:.1f} ms, 2 workers "
                 f"{r2['gap_per_task'] * 1e3:.1f} ms |")
    pj = res["projection"]
    lines.append(f"| projection: {a.project_samples:.0e} samples on {a.project_cores} cores "
                 f"(c = {c:.3f} s/sample, o = {o * 1e3:.1f} ms/task) | chunk >= {pj['chunk']} "
                 f"(overhead {100 * pj['overhead_fraction']:.1f} %), {pj['tasks']} tasks, "
                 f"{pj['wall_s'] / 60:.1f} min, scheduler load "
                 f"{pj['scheduler_tasks_per_s_needed']:.0f} tasks/s |")
    for row in res["heyoka"] or []:
        lines.append(f"| {row['name']} | {row['per_sample_core_s'] * 1e3:.1f} ms per sample "
                     f"per core, max block error {row['max_err']:.1e} |")
    if res["heyoka"] is None:
        lines.append("| heyoka comparison | heyoka not installed (bench extra) |")
    print("\n".join(lines))
    if a.json:
        a.json.write_text(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
