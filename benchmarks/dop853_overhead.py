"""Per-step overhead of dop853 (scalar and lockstep): the integrator sources of this tree against
those of a git revision, timed in turns in one session, and a bitwise comparison of their
results.

    .venv/bin/python benchmarks/dop853_overhead.py --ref main --rounds 3
    .venv/bin/python benchmarks/dop853_overhead.py --ref main --bitwise

Two runtime libraries are compared: one built from the C integrator sources
``src/f2bp_sym/runtime/core/csrc`` of this tree (``new``), one from those of the revision
``--ref`` (``ref``, extracted by ``git archive``); the generated code is this tree's in both.
Timings: both libraries loaded in one process, each configuration run once per round with each
library in turn; CPU time of the calling thread (the machine is shared), best of the rounds
(set OPENBLAS_NUM_THREADS=1 so that idle BLAS threads do not compete):

- us per step on the shipped Didymos scenario (order 2, 100 orbits, 20000 outputs): plain at
  rtol = atol = 1e-12, compensated at 1e-14 (``simulate``, the stepper's statistics);
- ms per sample of ``simulate_batch`` (lockstep) over the plain runs of the first 32 / 256
  dart-ensemble samples (to sample 0's end time, outputs at 0 and there), tol 1e-10 and 1e-12.

``--bitwise`` instead runs, in one child process per library, a set of cases (plain,
compensated, few outputs, events, terminal event, attitude, variational with the error mask,
vector atol, lockstep and per-state batches, the in-process ensemble path with impacts) and
compares every output array and step counter byte for byte.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CSRC_REL = "src/f2bp_sym/runtime/core/csrc"


# ------------------------------------------------------------------------------------------
# child side
# ------------------------------------------------------------------------------------------


def _use_csrc(csrc: str | None) -> None:
    """Make the runtime library the one built from the integrator sources in ``csrc`` (loaded,
    or built and cached, on the spot; both libraries stay loaded)."""
    if not csrc:
        return
    from f2bp_sym.runtime.core import backends, steppers

    steppers.CSRC = Path(csrc)
    backends.CSRC = Path(csrc)
    backends.clear_backends()
    backends.get_backend(2)


def _dart(n: int) -> tuple[np.ndarray, list[Any], np.ndarray]:
    from f2bp_sym.runtime.app.ensemble import Ensemble

    ens = Ensemble.from_scenario("dart-ensemble", samples=n)
    Z, Ps, t_end = [], [], None
    for i in range(n):
        z0, p, t_eval, _ = ens.scenario(i).build()
        Z.append(np.asarray(z0, float))
        Ps.append(p)
        if t_end is None:
            t_end = float(t_eval[-1])
    return np.stack(Z), Ps, np.array([0.0, t_end])


def time_in_turns(sources: dict[str, str], rounds: int, quick: bool
                  ) -> dict[str, dict[str, float]]:
    """Each timed configuration run once per round with the library of each of ``sources``
    (name: csrc folder) in turn, in this process; the best of ``rounds`` per step (Didymos) or
    per sample (batch), per source."""
    sys.path.insert(0, str(HERE))
    import bench_common as bc

    import f2bp_sym

    s = bc.didymos(20.0 if quick else 100.0)
    cases: list[tuple[str, Any]] = []
    for mode, tol in (("plain", 1e-12), ("compensated", 1e-14)):
        def run(mode=mode, tol=tol):
            sol = f2bp_sym.simulate(s.z0, s.params, s.t_eval, rtol=tol, atol=tol,
                                    precision=mode)
            return sol.nsteps / 1e6
        cases.append((f"didymos {mode} {tol:g}: us/step", run))
    for n in ((32,) if quick else (32, 256)):
        Z, Ps, t = _dart(n)
        for tol in (1e-10, 1e-12):
            def run_b(Z=Z, Ps=Ps, t=t, tol=tol, n=n):
                b = f2bp_sym.simulate_batch(Z, Ps, t, rtol=tol, atol=tol)
                assert b.path == "lockstep", b.path
                return n * 1e-3
            cases.append((f"batch {n} (lockstep) tol {tol:g}: ms/sample", run_b))
    best = {name: {k: np.inf for k, _ in cases} for name in sources}
    for src in sources.values():  # warm: build or load, first calls
        _use_csrc(src)
        for _, fn in cases:
            fn()
    for _ in range(rounds):
        for name, src in sources.items():
            _use_csrc(src)
            for k, fn in cases:
                t0 = time.thread_time()
                unit = fn()
                best[name][k] = min(best[name][k], (time.thread_time() - t0) / unit)
    return best


def _digest(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:24]


def _sol_key(sol: Any) -> dict[str, Any]:
    rec = {"z": _digest(sol.z), "t": _digest(sol.t), "status": sol.status,
           "steps": [int(sol.nsteps), int(sol.naccept), int(sol.nreject), int(sol.nfev)],
           "t_reached": float(sol.t_reached).hex()}
    for name in ("R1", "stm"):
        v = getattr(sol, name, None)
        if v is not None:
            rec[name] = _digest(v)
    if getattr(sol, "events", None):
        rec["events"] = _digest([[e.t, *e.z] for e in sol.events])
    return rec


def child_bitwise() -> dict[str, Any]:
    """Results of the comparison cases, as digests of their bytes and step counters."""
    sys.path.insert(0, str(HERE))
    import bench_common as bc

    import f2bp_sym
    from f2bp_sym import Event
    from f2bp_sym.runtime.app.ensemble import Ensemble
    from f2bp_sym.runtime.app.ensemble.batchrun import run_samples

    res: dict[str, Any] = {}
    s = bc.didymos(100.0)
    s10 = bc.didymos(10.0)
    z0, p, te = s.z0, s.params, s.t_eval
    T = s.period
    sim = f2bp_sym.simulate
    res["plain 1e-12"] = _sol_key(sim(z0, p, te, rtol=1e-12, atol=1e-12, precision="plain"))
    res["compensated 1e-14"] = _sol_key(sim(z0, p, te, rtol=1e-14, atol=1e-14,
                                            precision="compensated"))
    res["auto 1e-15 (10 orbits)"] = _sol_key(sim(z0, p, s10.t_eval, rtol=1e-15, atol=1e-15))
    two = np.array([0.0, 100.0 * T])
    res["plain 1e-10, 2 outputs"] = _sol_key(sim(z0, p, two, rtol=1e-10, atol=1e-10))
    res["compensated 1e-14, 2 outputs"] = _sol_key(sim(z0, p, two, rtol=1e-14, atol=1e-14,
                                                       precision="compensated"))
    evs = [Event.periapsis(), Event.apoapsis(), Event.time(3.3 * T),
           Event.separation(float(np.linalg.norm(z0[15:18])) * 1.0001)]
    for mode, tol in (("plain", 1e-12), ("compensated", 1e-14)):
        res[f"events {mode}"] = _sol_key(sim(z0, p, s10.t_eval, rtol=tol, atol=tol,
                                             precision=mode, events=evs))
        res[f"events {mode}, 2 outputs"] = _sol_key(sim(z0, p, np.array([0.0, 10 * T]),
                                                        rtol=tol, atol=tol, precision=mode,
                                                        events=evs))
    res["terminal event"] = _sol_key(sim(z0, p, s10.t_eval, rtol=1e-12, atol=1e-12,
                                         events=[Event.time(4.7 * T, terminal=True)]))
    res["attitude"] = _sol_key(sim(z0, p, s10.t_eval, rtol=1e-12, atol=1e-12,
                                   reconstruct=True))
    res["variational"] = _sol_key(sim(z0, p, s10.t_eval[::10], rtol=1e-11, atol=1e-11,
                                      variational=True))
    res["variational compensated"] = _sol_key(sim(z0, p, s10.t_eval[::10], rtol=1e-14,
                                                  atol=1e-14, variational=True))
    atol = np.abs(z0) * 1e-12 + 1e-14
    res["vector atol"] = _sol_key(sim(z0, p, s10.t_eval, rtol=1e-12, atol=atol))
    Z, Ps, t = _dart(32)
    for tol in (1e-10, 1e-12, 1e-14):
        for lock in (True, False):
            b = f2bp_sym.simulate_batch(Z, Ps, t, rtol=tol, atol=tol, lockstep=lock)
            res[f"batch 32 tol {tol:g} lockstep={lock}"] = {
                "y": _digest(b.y), "status": sorted({str(x) for x in b.status}), "path": b.path,
                "stats": _digest(*(b.stats[k] for k in sorted(b.stats)))}
    tg = np.linspace(0.0, t[-1], 501)
    sep = float(np.min(np.linalg.norm(Z[:8, 15:18], axis=1))) * 0.9999
    b = f2bp_sym.simulate_batch(Z[:8], Ps[:8], tg, rtol=1e-12, atol=1e-12,
                                min_separation=sep)
    res["batch 8 dense + separation"] = {"y": _digest(b.y), "path": b.path,
                                     "stats": _digest(*(b.stats[k] for k in sorted(b.stats)))}
    ens = Ensemble.from_scenario("dart-ensemble", samples=6)
    for i, r in enumerate(run_samples(ens, range(6))):
        res[f"ensemble sample {i}"] = (_sol_key(r.sol) if r is not None and r.sol is not None
                                       else repr(r))
    return res


# ------------------------------------------------------------------------------------------
# parent side
# ------------------------------------------------------------------------------------------


def _extract(ref: str, dest: Path) -> Path:
    """The integrator sources of revision ``ref`` in ``dest``/csrc."""
    tar = dest / "csrc.tar"
    with tar.open("wb") as fh:
        subprocess.run(["git", "-C", str(ROOT), "archive", ref, CSRC_REL], stdout=fh,
                       check=True)
    with tarfile.open(tar) as tf:
        tf.extractall(dest, filter="data")
    return dest / CSRC_REL


def _child(csrc: str) -> dict[str, Any]:
    cmd = [sys.executable, __file__, "--child", "--csrc", csrc]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    r = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    if r.returncode != 0:
        raise SystemExit(f"child failed ({' '.join(cmd)}):\n{r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", default="main", help="git revision of the reference sources")
    ap.add_argument("--rounds", type=int, default=7, help="rounds in turns (timing)")
    ap.add_argument("--quick", action="store_true", help="20 orbits, 32 samples")
    ap.add_argument("--bitwise", action="store_true", help="compare results, no timing")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--csrc", default="", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.child:
        _use_csrc(args.csrc)
        print(json.dumps(child_bitwise()))
        return 0

    new = str(ROOT / CSRC_REL)
    with tempfile.TemporaryDirectory(prefix="dop853_ref_") as tmp:
        ref = str(_extract(args.ref, Path(tmp)))
        if args.bitwise:
            a, b = _child(ref), _child(new)
            bad = [k for k in a if a[k] != b.get(k)]
            for k in a:
                print(f"{'SAME' if k not in bad else 'DIFF'}  {k}: {json.dumps(b.get(k))}")
            print(f"{len(a) - len(bad)} of {len(a)} cases identical to {args.ref}")
            return 1 if bad else 0
        best = time_in_turns({"ref": ref, "new": new}, args.rounds, args.quick)
    print(f"| measurement (best of {args.rounds}, in turns) | {args.ref} | this tree | "
          f"ratio |")
    print("|---|---|---|---|")
    for k in best["ref"]:
        r, n = best["ref"][k], best["new"][k]
        print(f"| {k} | {r:.3f} | {n:.3f} | {n / r:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
