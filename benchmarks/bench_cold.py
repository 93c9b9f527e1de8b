"""Subprocess tasks of the benchmarks (cold starts and the -march=native RHS build).

``python benchmarks/bench_cold.py TASK ARG``; prints one JSON line with phase timings (seconds,
measured inside the process from its first statement) on stdout.  Tasks:

* ``f2bp JOB.json``: import f2bp_sym, load the Didymos scenario, get the C backend (compiles it
  unless F2BP_SYM_CACHE already holds the library), simulate with dop853.  The output also says
  whether f2bp_sym's bytecode came from a .pyc file (``bytecode``).
* ``heyoka-json JOB.json``: import heyoka, read generated/expressions_o2.json with SymPy
  (``f2bp_sym.codegen.generate.load_spec``), ``from_sympy``, build ``taylor_adaptive`` (JIT),
  propagate over the grid.
* ``heyoka-pickle JOB.json``: as above but the heyoka ODE system is unpickled from a file written
  by the parent (no SymPy).
* ``heyoka-pickle-ta JOB.json``: unpickle a whole ``taylor_adaptive`` (it carries its compiled
  code), propagate.
* ``rhs-native DIR``: compile the C backend (F2BP_SYM_CFLAGS from the environment) and time the
  batched RHS on DIR/Z.npy, DIR/p.npy.
"""

import time

_START = time.perf_counter()

import json  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _since() -> float:
    return time.perf_counter() - _START


def task_f2bp(job: dict) -> dict:
    t = {}
    import f2bp_sym
    from f2bp_sym.runtime.app.scenario import load_scenario
    from f2bp_sym.runtime.core import backends

    t["import"] = _since()
    sc = load_scenario("didymos", overrides={"time.duration": float(job["orbits"]),
                                             "time.outputs_per_orbit": int(job["opo"])})
    z0, params, t_eval, _ = sc.build()
    t0 = time.perf_counter()
    backends.get_backend(params.order, "c")
    t["backend (compile or load)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = f2bp_sym.simulate(z0, params, t_eval, method="dop853", rtol=job["tol"],
                            atol=job["tol"])
    t["run"] = time.perf_counter() - t0
    return {"phases": t, "final": sol.z[-1].tolist(), "nsteps": sol.nsteps,
            "status": sol.status, "bytecode": _bytecode_mode(f2bp_sym)}


def _bytecode_mode(module) -> str:
    """Whether ``module`` was imported from cached bytecode or compiled from source in this
    process (PYTHONDONTWRITEBYTECODE=1 with no __pycache__, e.g. an editable install in such an
    environment, costs tens of milliseconds of compilation at every start)."""
    import os

    cached = getattr(module.__spec__, "cached", None)
    return "cached .pyc" if cached and os.path.exists(cached) else "compiled from source"


def _heyoka_run(hy, system, job, t, ta=None):
    import bench_heyoka as bh
    import numpy as np

    w0 = np.array(job["w0"])
    t_eval = np.array(job["t_eval"])
    if ta is None:
        t0 = time.perf_counter()
        ta = bh.taylor(hy, system, w0, np.array(job["p"]), job["tol"])
        t["taylor_adaptive (JIT)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    out, res = bh.propagate(ta, w0, t_eval)
    t["run"] = time.perf_counter() - t0
    final = out[-1] * np.array(job["scale"])
    return {"phases": t, "final": final.tolist(), "nsteps": int(res[3]),
            "status": str(res[0])}


def task_heyoka_json(job: dict) -> dict:
    t = {}
    import heyoka as hy

    t["import heyoka"] = _since()
    t0 = time.perf_counter()
    import bench_heyoka as bh
    import numpy as np

    spec = bh.load_spec()
    t["import sympy + load_spec"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    system = bh.ode_system(hy, spec, np.array(job["scale"]))
    t["from_sympy"] = time.perf_counter() - t0
    return _heyoka_run(hy, system, job, t)


def task_heyoka_pickle(job: dict) -> dict:
    t = {}
    import pickle

    import heyoka as hy

    t["import heyoka"] = _since()
    t0 = time.perf_counter()
    with open(job["system_pickle"], "rb") as fh:
        system = pickle.load(fh)
    t["unpickle system"] = time.perf_counter() - t0
    return _heyoka_run(hy, system, job, t)


def task_heyoka_pickle_ta(job: dict) -> dict:
    t = {}
    import pickle

    import heyoka as hy

    t["import heyoka"] = _since()
    t0 = time.perf_counter()
    with open(job["ta_pickle"], "rb") as fh:
        ta = pickle.load(fh)
    t["unpickle taylor_adaptive"] = time.perf_counter() - t0
    return _heyoka_run(hy, None, job, t, ta=ta)


def task_rhs_native(folder: str) -> dict:
    import numpy as np

    import f2bp_sym
    from f2bp_sym.runtime.core import backends

    Z = np.load(Path(folder) / "Z.npy")
    p = np.load(Path(folder) / "p.npy")
    t0 = time.perf_counter()
    backends.get_backend(2, "c")
    compile_s = time.perf_counter() - t0
    f2bp_sym.rhs(Z, p)
    best = float("inf")
    for _ in range(7):
        t0 = time.perf_counter()
        f2bp_sym.rhs(Z, p)
        best = min(best, time.perf_counter() - t0)
    return {"compile_s": compile_s, "batch_best": best, "n": int(Z.shape[0])}


def main(argv: list[str]) -> int:
    task, arg = argv[0], argv[1]
    if task == "rhs-native":
        out = task_rhs_native(arg)
    else:
        with open(arg) as fh:
            job = json.load(fh)
        fn = {"f2bp": task_f2bp, "heyoka-json": task_heyoka_json,
              "heyoka-pickle": task_heyoka_pickle,
              "heyoka-pickle-ta": task_heyoka_pickle_ta}[task]
        out = fn(job)
        out["inside_total"] = _since()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
