"""Section 5: cost and generation time against the order of the mutual potential (issue 5).

For every configured order: export of the potential program and rendering of the C/NumPy code
(timed in this process, into a temporary folder, compared byte for byte with generated/), the
C compile time of the order's library with the runtime's flags, the operation count of each
generated function, and the batched C RHS cost per state (same random states for every
order), with the term count of a direct inertia-integral sum for comparison.
"""

from __future__ import annotations

import ctypes
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import bench_common as bc
import numpy as np


def _ops(path: Path) -> dict[str, int]:
    out: dict[str, int] = {}
    name = None
    for line in path.read_text().splitlines():
        s = line.strip()
        if s.startswith("* f2bp_o") and ":" in s:
            name = s[2:].split(":")[0]
        elif s.startswith("* operations:") and name and not name.endswith("_batch"):
            out.setdefault(name, int(s.split()[2]))
            name = None
    return out


def _direct_terms(order: int) -> int:
    """Terms of the double sum over (a, b <= a) multi-indices of the expansion, each a product
    of an R-polynomial of degree |b| (C(|b|+8, 8) monomials) with the integrals: the size a
    direct inertia-integral sum would evaluate (it grows roughly like N^12)."""
    from math import comb

    total = 0
    for n in range(order + 1):
        for i in range(n, -1, -1):
            for j in range(n - i, -1, -1):
                a = (i, j, n - i - j)
                for b0 in range(a[0] + 1):
                    for b1 in range(a[1] + 1):
                        for b2 in range(a[2] + 1):
                            nb = b0 + b1 + b2
                            if nb == 1 or n - nb == 1:
                                continue
                            total += comb(nb + 8, 8)
    return total


def run(orders: list[int], n_states: int, quick: bool) -> dict[str, Any]:
    import f2bp_sym as fb
    from f2bp_sym.codegen.generate import load_spec, render_order
    from f2bp_sym.derivation.export import export_json
    from f2bp_sym.runtime.core import backends, cbuild

    gen_dir = bc.ROOT / "generated"
    rows = []
    setup = bc.didymos(1)
    rng = np.random.default_rng(12345)
    Z = bc.random_states(setup.z0, n_states, rng)
    cc, flags = bc.compiler_info()
    for order in orders:
        row: dict[str, Any] = {"order": order}
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            t0 = time.perf_counter()
            export_json(order, tmp / f"expressions_o{order}.json")
            row["export_s"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            paths = render_order(load_spec(tmp / f"expressions_o{order}.json"), tmp)
            row["render_s"] = time.perf_counter() - t0
            row["identical"] = all((gen_dir / p.name).read_bytes() == p.read_bytes()
                                   for p in paths)
            row["c_lines"] = len((tmp / f"f2bp_o{order}.c").read_text().splitlines())
            row["c_bytes"] = (tmp / f"f2bp_o{order}.c").stat().st_size
            # compile the order's C file alone with the runtime's flags
            src = tmp / f"f2bp_o{order}.c"
            flags = [f for f in cbuild.DEFAULT_FLAGS if f != "-shared"]
            # (the contract header the file includes is in generated/)
            cmd = [*cbuild.find_compiler(), *flags, f"-I{gen_dir}", "-c", src.name, "-o", "o.o"]
            t0 = time.perf_counter()
            res = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
            row["compile_s"] = time.perf_counter() - t0
            row["compile_cmd"] = " ".join(cmd)
            if res.returncode:
                row["compile_error"] = res.stderr[-2000:]
                bc.log(f"  order {order}: compile FAILED: {res.stderr[-500:]}")
        row["ops"] = _ops(gen_dir / f"f2bp_o{order}.c")
        row["direct_terms"] = _direct_terms(order)
        # RHS cost: order-N parameters from ellipsoid integrals of the Didymos scenario bodies
        from f2bp_sym.runtime.app.scenario import load_scenario

        sc = load_scenario("didymos", overrides={"order": order})
        p = sc.params()
        t0 = time.perf_counter()
        backends.get_backend(order, "c")  # compiles (or loads from the cache) the library
        row["library_s"] = time.perf_counter() - t0
        zc = np.ascontiguousarray(Z)
        # the general kernel (the program whose operations are counted): the vectorised
        # f2bp_oN_rhs_vec, its scalar loop f2bp_oN_rhs_batch, and the kernel for
        # reflection-symmetric bodies f2bp_oN_rhs_sym_vec (what f2bp_sym.rhs runs for these
        # ellipsoid parameters), called directly and timed in turns
        be = backends.get_backend(order, "c")
        if isinstance(be, backends.CBackend):
            pv = np.ascontiguousarray(p.vector, dtype=np.float64)
            out = np.empty_like(zc)
            args = (ctypes.c_long(n_states), ctypes.c_void_p(zc.ctypes.data),
                    ctypes.c_void_p(pv.ctypes.data), ctypes.c_void_p(out.ctypes.data))
            fns = {}
            for key, sym in (("vec", "rhs_vec"), ("scalar", "rhs_batch"),
                             ("sym", "rhs_sym_vec")):
                if hasattr(be.lib, f"f2bp_o{order}_{sym}"):
                    cfn = getattr(be.lib, f"f2bp_o{order}_{sym}")
                    fns[key] = lambda cfn=cfn, args=args: cfn(*args)
            tims = bc.time_interleaved(fns, 3 if quick else 9)
            row["rhs_ns_per_state"] = tims["vec"].best / n_states * 1e9
            row["rhs_ns_median"] = tims["vec"].median / n_states * 1e9
            row["rhs_scalar_ns_per_state"] = tims["scalar"].best / n_states * 1e9
            if "sym" in tims:
                row["rhs_sym_ns_per_state"] = tims["sym"].best / n_states * 1e9
            row["runtime_kernel"] = be.select("rhs", pv)
            row["rhs_vec_isa"] = be.vec_isa
        else:  # no compiler: the NumPy fallback through the public function
            fb.rhs(zc, p, backend="c")  # warm
            tb = bc.time_calls(lambda p=p, zc=zc: fb.rhs(zc, p, backend="c"),
                               repeat=3 if quick else 9)
            row["rhs_ns_per_state"] = tb.best / n_states * 1e9
            row["rhs_ns_median"] = tb.median / n_states * 1e9
        rows.append(row)
        bc.log(f"  order {order}: export {row['export_s']:.1f} s, render {row['render_s']:.1f} s, "
               f"compile {row['compile_s']:.1f} s, rhs {row['ops'].get(f'f2bp_o{order}_rhs')} "
               f"ops, {row['rhs_ns_per_state']:.0f} ns/state")
    return {"rows": rows, "n_states": n_states, "compiler": cc, "flags": flags}
