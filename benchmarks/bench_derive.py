"""Section 3: `make derive` time, generation time per artifact, C compile time, operation
counts of the generated functions."""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import bench_common as bc

TIMINGS = bc.ROOT / "build" / "derive-timings.md"
#: inputs of `make derive`: a timings file newer than all of them is "fresh"
_DERIVE_INPUTS = ("src/f2bp_sym/definitions", "src/f2bp_sym/derivation",
                  "src/f2bp_sym/verification", "src/f2bp_sym/codegen", "derive", "templates")


def parse_timings(text: str) -> dict[str, Any]:
    rows = []
    total = None
    for line in text.splitlines():
        m = re.match(r"\|\s*(.+?)\s*\|\s*([0-9.]+)\s*\|\s*$", line)
        if not m:
            continue
        name, secs = m.group(1), float(m.group(2))
        if "total" in name:
            total = secs
        else:
            rows.append((name, secs))
    groups = {"derivation": 0.0, "code generation": 0.0, "verification": 0.0, "errata": 0.0}
    for name, secs in rows:
        if name.startswith("derivation"):
            groups["derivation"] += secs
        elif name.startswith("code generation"):
            groups["code generation"] += secs
        elif name.startswith("verify"):
            groups["verification"] += secs
        elif name.startswith("erratum"):
            groups["errata"] += secs
    slowest = sorted(rows, key=lambda r: -r[1])[:6]
    return {"total": total, "groups": groups, "slowest": slowest, "n_rows": len(rows)}


def _newest_input() -> float:
    newest = 0.0
    for rel in _DERIVE_INPUTS:
        for path in (bc.ROOT / rel).rglob("*"):
            if path.is_file() and path.suffix in (".py", ".jinja", ".toml", ".json", ""):
                newest = max(newest, path.stat().st_mtime)
    newest = max(newest, (bc.ROOT / "pyproject.toml").stat().st_mtime)
    return newest


def derive_time(mode: str) -> dict[str, Any]:
    """mode: "run" (derive into a temporary folder), "auto" (read build/derive-timings.md when
    it is newer than every input of the derivation, else run), "skip"."""
    if mode == "skip":
        return {"source": "skipped"}
    if mode == "auto" and TIMINGS.is_file() and TIMINGS.stat().st_mtime >= _newest_input():
        out = parse_timings(TIMINGS.read_text())
        stamp = time.strftime("%Y-%m-%d %H:%M", time.localtime(TIMINGS.stat().st_mtime))
        out["source"] = (f"read from build/derive-timings.md (written {stamp}, newer than "
                         "every input of the derivation)")
        return out
    with tempfile.TemporaryDirectory(prefix="f2bp-bench-derive-") as tmp:
        tmp = Path(tmp)
        cmd = [sys.executable, str(bc.ROOT / "derive" / "derive_all.py"), "--out",
               str(tmp / "generated"), "--timings", str(tmp / "t.md")]
        bc.log(f"  running {' '.join(cmd[1:])} (about 3 minutes)")
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=bc.ROOT, timeout=3600)
        wall = time.perf_counter() - t0
        if res.returncode != 0 or not (tmp / "t.md").is_file():
            return {"source": "run failed", "wall": wall, "stderr": res.stderr[-2000:]}
        out = parse_timings((tmp / "t.md").read_text())
        same = all((tmp / "generated" / f).read_bytes() == (bc.ROOT / "generated" / f).read_bytes()
                   for f in ("f2bp_o2.c", "f2bp_o2_numpy.py", "expressions_o2.json"))
        out["source"] = ("run now: derive/derive_all.py --out <tmp> --timings <tmp>/t.md "
                         "(2 worker processes)")
        out["wall_outside"] = wall
        out["output_identical_to_generated"] = same
        return out


def generation_per_artifact() -> dict[str, Any]:
    """Time the code generation of order 2 in this process: parsing the exported spec, then
    ``render_order`` as a whole (one CSE per function, shared by the C and NumPy files, the
    template-loop functions, printing and rendering) into a temporary folder, and check the
    bytes against generated/."""
    from f2bp_sym.codegen import generate as G

    t: dict[str, float] = {}
    t0 = time.perf_counter()
    spec = G.load_spec(bc.SPEC_PATH)
    t["load_spec (parse expressions_o2.json)"] = time.perf_counter() - t0
    identical = {}
    with tempfile.TemporaryDirectory(prefix="f2bp-bench-gen-") as tmp:
        t0 = time.perf_counter()
        paths = G.render_order(spec, tmp)
        t[f"render_order, order {spec.order} (one CSE per function, C and NumPy printing, "
          f"{len(paths)} files)"] = time.perf_counter() - t0
        for path in paths:
            identical[path.name] = (path.read_bytes()
                                    == (bc.ROOT / "generated" / path.name).read_bytes())
    return {"steps": t, "identical": identical, "total": sum(t.values())}


def compile_times(quick: bool) -> dict[str, Any]:
    """Compile the generated C file (and the integrators) with the runtime's flags."""
    from f2bp_sym.runtime.core import cbuild

    cc = cbuild.find_compiler()
    _, flags = bc.compiler_info()
    flags = [f for f in flags if f not in cbuild.LIBS]
    from f2bp_sym.runtime.core import steppers

    # the integrators: every csrc/*.c together (they include the generated contract header)
    jobs = [("integrators (csrc/*.c)", sorted(steppers.CSRC.glob("*.c")))]
    if not quick:
        jobs.insert(0, (bc.C_SOURCE.name, [bc.C_SOURCE]))
    incs = [steppers.CSRC, bc.C_SOURCE.parent]
    out = {}
    with tempfile.TemporaryDirectory(prefix="f2bp-bench-cc-") as tmp:
        for name, srcs in jobs:
            stem = srcs[0].stem if len(srcs) == 1 else "integrators"
            cmd = [*cc, *flags, *(f"-I{d}" for d in incs), *map(str, srcs), "-o",
                   str(Path(tmp) / (stem + ".so")), *cbuild.LIBS]
            t0 = time.perf_counter()
            res = subprocess.run(cmd, capture_output=True, text=True)
            secs = time.perf_counter() - t0
            rels = [str(s.relative_to(bc.ROOT)) for s in srcs]
            shown = [*cc, *flags, *(f"-I{d.relative_to(bc.ROOT)}" for d in incs), *rels, "-o",
                     f"<tmp>/{stem}.so", *cbuild.LIBS]
            out[name] = {"seconds": secs, "ok": res.returncode == 0, "cmd": " ".join(shown),
                         "lines": sum(len(s.read_text().splitlines()) for s in srcs)}
            bc.log(f"  cc {name}: {secs:.1f} s")
    return out


def operation_counts() -> list[dict[str, Any]]:
    text = bc.C_SOURCE.read_text()
    rows = []
    for m in re.finditer(r"/\*\n \* (f2bp_o\d+_\w+): ([^\n]*)\n \* operations: (\d+) \(([^)]*)\)",
                         text):
        rows.append({"function": m.group(1), "what": m.group(2), "ops": int(m.group(3)),
                     "detail": m.group(4)})
    return rows


def run(mode: str, quick: bool) -> dict[str, Any]:
    res: dict[str, Any] = {}
    bc.log("section 3: operation counts, C compile")
    res["ops"] = operation_counts()
    res["compile"] = compile_times(quick)
    if not quick:
        bc.log("section 3: code generation per artifact (about a minute)")
        res["generation"] = generation_per_artifact()
        bc.log(f"  generation total {res['generation']['total']:.1f} s")
    bc.log(f"section 3: make derive ({mode})")
    res["derive"] = derive_time(mode)
    if res["derive"].get("total") is not None:
        bc.log(f"  make derive total {res['derive']['total']:.1f} s")
    return res
