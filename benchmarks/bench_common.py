"""Shared helpers of the benchmarks: timing, the Didymos set-up, random states, error metrics,
machine description and progress output."""

from __future__ import annotations

import importlib
import math
import os
import platform
import re
import shlex
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from f2bp_sym import contract

ROOT = Path(__file__).resolve().parents[1]
BENCH_DIR = ROOT / "benchmarks"
SPEC_PATH = ROOT / "generated" / "expressions_o2.json"
C_SOURCE = ROOT / "generated" / "f2bp_o2.c"

#: blocks of the state vector (docs/architecture.md)
BLOCKS: dict[str, slice] = {
    "R": slice(0, 9),
    "Pi1": slice(9, 12),
    "Pi2": slice(12, 15),
    "Gamma": slice(15, 18),
    "P": slice(18, 21),
}

_T0 = time.perf_counter()


def log(msg: str) -> None:
    """A progress line on stdout (flushed), prefixed by the seconds since the start."""
    print(f"[bench {time.perf_counter() - _T0:7.1f} s] {msg}", flush=True)


# --------------------------------------------------------------------------------------------
# timing
# --------------------------------------------------------------------------------------------


@dataclass
class Timing:
    best: float  # seconds per call (minimum over repeats)
    median: float
    repeats: int
    number: int  # calls per repeat

    def as_dict(self) -> dict[str, float]:
        return {"best": self.best, "median": self.median, "repeats": self.repeats,
                "number": self.number}


def time_calls(fn: Callable[[], Any], repeat: int = 5, number: int = 1,
               warmup: int = 1) -> Timing:
    """Seconds per call of ``fn()``: best and median over ``repeat`` runs of ``number`` calls
    (after ``warmup`` untimed calls)."""
    for _ in range(warmup):
        fn()
    per = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        per.append((time.perf_counter() - t0) / number)
    return Timing(float(min(per)), float(np.median(per)), repeat, number)


def time_interleaved(fns: dict[str, Callable[[], Any]], rounds: int) -> dict[str, Timing]:
    """Like :func:`time_calls` for several functions, timed in turns (one call of each per
    round), so that a change of machine load hits all of them alike."""
    for fn in fns.values():
        fn()
    per: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            per[k].append(time.perf_counter() - t0)
    return {k: Timing(float(min(v)), float(np.median(v)), rounds, 1) for k, v in per.items()}


def wall(fn: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


# --------------------------------------------------------------------------------------------
# scenario, states, errors
# --------------------------------------------------------------------------------------------


@dataclass
class Setup:
    z0: np.ndarray
    params: Any  # f2bp_sym.Params
    t_eval: np.ndarray
    period: float
    orbits: float
    scenario: Any


def didymos(orbits: float, outputs_per_orbit: int = 200) -> Setup:
    """The shipped Didymos scenario over ``orbits`` mutual orbits (its own output grid of
    ``outputs_per_orbit`` outputs per orbit)."""
    from f2bp_sym.runtime.app.scenario import load_scenario

    sc = load_scenario("didymos", overrides={"time.duration": float(orbits),
                                             "time.outputs_per_orbit": int(outputs_per_orbit)})
    z0, params, t_eval, _ = sc.build()
    return Setup(np.asarray(z0, float), params, np.asarray(t_eval, float), float(sc.period),
                 float(orbits), sc)


def random_rotations(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3, 3) uniformly distributed rotations (normalised Gaussian quaternions)."""
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    w, x, y, z = q.T
    R = np.empty((n, 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def _random_vectors(n: int, scale: float, lo: float, hi: float,
                    rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal((n, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    return v * (scale * rng.uniform(lo, hi, n))[:, None]


def random_states(z0: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 21) valid states around the scale of ``z0``: R a uniformly random rotation; Pi1,
    Pi2, P random directions with magnitudes 0.5..1.5 times those of ``z0``; Gamma a random
    direction with |Gamma| in 0.8..1.5 times |Gamma0| (well away from 0 and from contact)."""
    Z = np.empty((n, 21))
    Z[:, contract.R] = random_rotations(n, rng).reshape(n, 9)
    for name, lo, hi in (("Pi1", 0.5, 1.5), ("Pi2", 0.5, 1.5), ("Gamma", 0.8, 1.5),
                         ("P", 0.5, 1.5)):
        sl = BLOCKS[name]
        Z[:, sl] = _random_vectors(n, float(np.linalg.norm(z0[sl])), lo, hi, rng)
    return Z


def small_rotation(axis_angle: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(axis_angle))
    if th == 0.0:
        return np.eye(3)
    k = axis_angle / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * (K @ K)


def perturbed_states(z0: np.ndarray, n: int, rng: np.random.Generator,
                     rel: float = 1e-3) -> np.ndarray:
    """(n, 21) perturbations of ``z0``: R turned by a random rotation of about ``rel`` rad,
    Pi1, Pi2, Gamma, P changed by random vectors of relative size ``rel``."""
    Z = np.tile(z0, (n, 1))
    R0 = z0[contract.R].reshape(3, 3)
    for i in range(n):
        Z[i, contract.R] = (small_rotation(rel * rng.standard_normal(3)) @ R0).ravel()
    for name in ("Pi1", "Pi2", "Gamma", "P"):
        sl = BLOCKS[name]
        Z[:, sl] += rel * float(np.linalg.norm(z0[sl])) * rng.standard_normal((n, 3))
    return Z


def block_rel_err(z: Any, ref: Any) -> float:
    """max over the blocks R, Pi1, Pi2, Gamma, P of |z_b - ref_b| / |ref_b| (2-norms; computed in
    the wider of the two dtypes)."""
    z = np.asarray(z)
    ref = np.asarray(ref)
    dt = np.result_type(z.dtype, ref.dtype, np.float64)
    z = z.astype(dt)
    ref = ref.astype(dt)
    return float(max(np.linalg.norm(z[sl] - ref[sl]) / np.linalg.norm(ref[sl])
                     for sl in BLOCKS.values()))


def block_errs(z: Any, ref: Any) -> dict[str, float]:
    z = np.asarray(z, dtype=np.longdouble)
    ref = np.asarray(ref, dtype=np.longdouble)
    return {k: float(np.linalg.norm(z[sl] - ref[sl]) / np.linalg.norm(ref[sl]))
            for k, sl in BLOCKS.items()}


def time_shift_split(z: Any, ref: Any, zdot_ref: np.ndarray) -> tuple[float, float]:
    """Split the final-state error into a shift along the flow and the rest: the time shift
    ``dt`` minimising the block-normalised |z - ref - dt zdot_ref|, and the block error that
    remains.  A pure timing error (e.g. round-off accumulated in the time variable) leaves a
    small remainder."""
    z = np.asarray(z, dtype=np.longdouble).astype(float)
    refd = np.asarray(ref, dtype=np.longdouble)
    d = (np.asarray(z, dtype=np.longdouble) - refd).astype(float)
    w = np.empty(21)
    for sl in BLOCKS.values():
        w[sl] = 1.0 / float(np.linalg.norm(refd[sl].astype(float)))
    a, b = w * zdot_ref, w * d
    dt = float(a @ b / (a @ a))
    rest = d - dt * zdot_ref
    rem = max(float(np.linalg.norm(rest[sl]) * w[sl][0]) for sl in BLOCKS.values())
    return dt, rem


# --------------------------------------------------------------------------------------------
# machine description
# --------------------------------------------------------------------------------------------


def _version(mod: str) -> str:
    try:
        return importlib.import_module(mod).__version__
    except Exception:  # noqa: BLE001 - optional packages
        return "not installed"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _cpu_flags() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                flags = set(line.split(":", 1)[1].split())
                keep = ["sse4_2", "avx", "avx2", "fma", "avx512f"]
                return " ".join(f for f in keep if f in flags)
    except OSError:
        pass
    return "unknown"


def _os_name() -> str:
    try:
        for line in Path("/etc/os-release").read_text().splitlines():
            if line.startswith("PRETTY_NAME="):
                return line.split("=", 1)[1].strip().strip('"') + f" (kernel {platform.release()})"
    except OSError:
        pass
    return platform.platform()


def _mem_total() -> str:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                kb = int(line.split()[1])
                return f"{kb / 1024 / 1024:.1f} GiB"
    except OSError:
        pass
    return "unknown"


def compiler_info() -> tuple[str, list[str]]:
    """(first line of ``cc --version``, flags the runtime compiles with)."""
    from f2bp_sym.runtime.core import cbuild

    cc = cbuild.find_compiler()
    try:
        res = subprocess.run([*cc, "--version"], capture_output=True, text=True, timeout=60)
        ver = (res.stdout or res.stderr).splitlines()[0].strip()
    except (OSError, IndexError, subprocess.SubprocessError):
        ver = "unknown"
    flags = [*cbuild.DEFAULT_FLAGS, *shlex.split(os.environ.get("F2BP_SYM_CFLAGS", "")),
             *cbuild.LIBS]
    return f"{shlex.join(cc)}: {ver}", flags


def machine_info() -> dict[str, str]:
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count() or 0
    cc, flags = compiler_info()
    hy = _version("heyoka")
    info = {
        "CPU": f"{_cpu_model()} (flags: {_cpu_flags()})",
        "cores": f"{os.cpu_count()} logical CPUs, {affinity} usable by this process",
        "memory": _mem_total(),
        "OS": _os_name(),
        "Python": f"{platform.python_version()} ({platform.python_implementation()}, "
                  f"{sys.executable})",
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "sympy": _version("sympy"),
        "heyoka": hy,
        "matplotlib": _version("matplotlib"),
        "C compiler": cc,
        "C flags (runtime)": " ".join(flags),
        "F2BP_SYM_CFLAGS": os.environ.get("F2BP_SYM_CFLAGS", "(unset)"),
        "BLAS threads env": ", ".join(
            f"{k}={os.environ[k]}" for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                             "MKL_NUM_THREADS") if k in os.environ
        ) or "(unset)",
    }
    if hy != "not installed":
        try:
            import heyoka

            info["heyoka SIMD width (double)"] = str(heyoka.recommended_simd_size())
        except Exception:  # noqa: BLE001
            pass
    return info


def load_average() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "unknown"


def heyoka_module(disabled: bool = False):
    """The heyoka module, or None when it is missing (or disabled)."""
    if disabled:
        return None
    try:
        import heyoka
    except ImportError:
        return None
    return heyoka


def fmt(x: float, digits: int = 3) -> str:
    """Compact number formatting for tables."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if x == 0:
        return "0"
    ax = abs(x)
    if 1e-3 <= ax < 1e5:
        s = f"{x:.{digits}g}"
    else:
        s = f"{x:.{max(digits - 1, 1)}e}"
        s = re.sub(r"e([+-])0*(\d)", r"e\1\2", s).replace("e+", "e")
    return s
