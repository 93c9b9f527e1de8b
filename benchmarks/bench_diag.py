"""Diagnostics of the long-run accuracy of dop853 (section 2): what its error floor over many
orbits is made of.

* restart every orbit: 100 `simulate` calls of one orbit each, t from 0 every time (tests
  whether round-off in the time variable t += h matters);
* the accuracy of the C right-hand side along the orbit against a long-double evaluation of the
  same expressions (heyoka cfunc, fp_type=np.longdouble), next to heyoka's double cfunc;
* a fixed-step DOP853 written here in NumPy long double with the long-double right-hand side,
  once with the Butcher tableau rounded to double (what any double-precision DOP853 uses) and
  once with the tableau's decimal literals read in long double (from the runtime's C source);
* f2bp's order-4 splitting at a small step, as an independent check of the reference.
"""

from __future__ import annotations

import re
import time
from typing import Any

import bench_common as bc
import numpy as np

CSRC = bc.ROOT / "src" / "f2bp_sym" / "runtime" / "core" / "csrc" / "f2bp_dop853.c"


def dop853_tableau_from_c() -> tuple[np.ndarray, np.ndarray]:
    """(A 12x12, b 12) of DOP853 in long double, from the decimal literals of the C source."""
    src = CSRC.read_text()
    start = src.index("DOP_A[16][15] = {") + len("DOP_A[16][15] = {")
    rows: list[str] = []
    depth, cur = 1, ""
    for ch in src[start:]:
        if ch == "{":
            depth += 1
            cur = ""
            continue
        if ch == "}":
            depth -= 1
            if depth == 0:
                break
            rows.append(cur)
            continue
        if depth == 2:
            cur += ch
    A = np.zeros((16, 16), dtype=np.longdouble)
    for i, r in enumerate(rows):
        for m in re.finditer(r"\[(\d+)\]\s*=\s*([-+0-9.eE]+)", r):
            A[i, int(m.group(1))] = np.longdouble(m.group(2))
    bsrc = src[src.index("DOP_B[12] = {") + len("DOP_B[12] = {"):]
    bsrc = bsrc[:bsrc.index("}")]
    b = np.array([np.longdouble(x.strip()) for x in bsrc.split(",") if x.strip()])
    if len(rows) < 12 or b.size != 12:
        raise ValueError("could not parse the DOP853 tableau from the C source")
    return A[:12, :12], b


def _fixed_dop853_ld(cf, p, z0, t_end, nsteps, A, b) -> np.ndarray:
    ld = np.longdouble
    h = ld(t_end) / nsteps
    y = np.asarray(z0, dtype=ld).copy()
    K = np.zeros((12, 21), dtype=ld)
    pl = np.asarray(p, dtype=ld)
    for _ in range(nsteps):
        K[0] = cf(y, pars=pl)
        for i in range(1, 12):
            K[i] = cf(y + h * (A[i, :i] @ K[:i]), pars=pl)
        y = y + h * (b @ K)
    return y


def _fixed_dop853_hilo(P, z0, t_end, nsteps, A, b, lo: bool) -> np.ndarray:
    """Fixed-step DOP853 in double with the f2bp C RHS; with ``lo`` every coefficient is the
    pair (hi, lo) = (double(c), double(c - hi)) and the stage sums add the lo terms."""
    import f2bp_sym

    Ah = A.astype(float)
    Al = (A - Ah.astype(np.longdouble)).astype(float)
    bh = b.astype(float)
    bl = (b - bh.astype(np.longdouble)).astype(float)
    h = t_end / nsteps
    y = np.array(z0, dtype=float)
    K = np.zeros((12, 21))
    for _ in range(nsteps):
        K[0] = f2bp_sym.rhs(y, P)
        for i in range(1, 12):
            inc = Ah[i, :i] @ K[:i]
            if lo:
                inc = inc + Al[i, :i] @ K[:i]
            K[i] = f2bp_sym.rhs(y + h * inc, P)
        inc = bh @ K
        if lo:
            inc = inc + bl @ K
        y = y + h * inc
    return y


def chunking(setup: bc.Setup, orbits: float = 10, per_orbit: int = 2000,
             chunk: int = 777) -> dict[str, float]:
    """Do the fixed-step C steppers give the same result when the step budget stops them in
    the middle of an output interval?  (`simulate` sizes its budgets by wall-clock time.)
    Uses the runtime's stepper classes directly; returns the block difference per method."""
    from f2bp_sym import contract
    from f2bp_sym.runtime.core import backends as B
    from f2bp_sym.runtime.core import steppers

    STATUS = contract.STATUS_CODES

    be = B.get_backend(2, "c")
    p = setup.params.vector
    h = setup.period / per_orbit
    t_eval = setup.t_eval[setup.t_eval <= orbits * setup.period * (1 + 1e-12)]
    out = {}
    t_end = float(t_eval[-1])
    for meth in ("splitting", "rk4", "dop853"):
        finals = []
        for lim in (0, chunk):
            if meth == "splitting":
                st = steppers.Splitting(be.lib, be.potential_ptr, p, setup.z0, 0.0, h=h,
                                        order=4, R1_0=np.eye(3))
            elif meth == "dop853":
                st = steppers.Dop853(be.lib, be.rhs_ptr, p, setup.z0, 0.0, rtol=1e-12,
                                     atol=1e-12, t_end=t_end, h0=0.0, hmax=t_end)
            else:
                st = steppers.Rk4(be.lib, be.rhs_ptr, p, setup.z0, 0.0, h=h)
            yout = np.empty((t_eval.size, st.dim))
            while st.stats.nout < t_eval.size:
                done = st.stats.nout
                status = st.advance(t_eval[done:], yout[done:],
                                    st.stats.nsteps + lim if lim else 0)
                if status not in (STATUS["success"], STATUS["max_steps"]):
                    raise RuntimeError(f"{meth}: status {status}")
            finals.append(yout[-1, contract.R.start:contract.NSTATE].copy())
        out[meth] = bc.block_rel_err(finals[1], finals[0])
    return out


def _sum_b_defect(b: np.ndarray) -> float:
    from fractions import Fraction

    return float(sum(Fraction(float(x)) for x in b) - 1)


def run(runner, hy: Any, nsteps_ld: int = 25000, split_per_orbit: int = 16000,
        nsteps_hilo: int = 40000) -> dict[str, Any]:
    import f2bp_sym

    s = runner.s
    P = s.params
    T = s.period
    t_end = float(s.t_eval[-1])
    out: dict[str, Any] = {}

    # restart every orbit (t stays below one period)
    tol = 1e-14
    n = int(round(s.orbits))
    z = s.z0.copy()
    t0 = time.perf_counter()
    for _ in range(n):
        z = f2bp_sym.simulate(z, P, [0.0, t_end / n], rtol=tol, atol=tol).z[-1]
    row = {"what": f"f2bp dop853 rtol=atol={tol:g}, restarted at t = 0 every orbit "
                   f"({n} simulate calls)", "wall": time.perf_counter() - t0}
    row.update(runner.metrics(z))
    out["restart"] = row
    bc.log(f"  diag restart per orbit: err {row['err']:.2e}")

    # independent check of the reference: order-4 splitting with a small step
    t0 = time.perf_counter()
    sol = f2bp_sym.simulate(s.z0, P, [0.0, t_end], method="splitting", h=T / split_per_orbit,
                            splitting_order=4)
    row = {"what": f"f2bp splitting order 4, h = T/{split_per_orbit}",
           "wall": time.perf_counter() - t0, "nsteps": sol.nsteps, "per_orbit": split_per_orbit}
    row.update(runner.metrics(sol.z[-1]))
    out["splitting"] = row
    bc.log(f"  diag splitting T/{split_per_orbit}: err {row['err']:.2e}")

    try:
        out["chunking"] = {"diff": chunking(s), "orbits": 10, "per_orbit": 2000, "chunk": 777}
        bc.log(f"  diag chunking: {out['chunking']['diff']}")
    except Exception as exc:  # noqa: BLE001 - uses runtime internals; report, do not fail
        out["chunking_error"] = repr(exc)

    if hy is None:
        return out
    import bench_heyoka as bh

    spec = bh.load_spec()
    vars_, rhs = bh.rhs_expressions(hy, spec)
    cfl = hy.cfunc(rhs, vars_, fp_type=np.longdouble)
    cfd = hy.cfunc(rhs, vars_)
    p = P.vector

    # accuracy of the RHS along one orbit
    Z = f2bp_sym.simulate(s.z0, P, np.linspace(0.0, T, 101), rtol=1e-12, atol=1e-12).z
    pl = p.astype(np.longdouble)
    exact = np.array([cfl(z.astype(np.longdouble), pars=pl) for z in Z])
    c = np.asarray(f2bp_sym.rhs(Z, P)).astype(np.longdouble)
    hd = np.array([cfd(z, pars=p) for z in Z]).astype(np.longdouble)
    acc = {}
    for name, sl in bc.BLOCKS.items():
        nrm = np.linalg.norm(exact[:, sl].astype(float), axis=1)
        ok = nrm > 0
        if not np.any(ok):
            continue
        ec = np.linalg.norm((c[:, sl] - exact[:, sl]).astype(float), axis=1)[ok] / nrm[ok]
        eh = np.linalg.norm((hd[:, sl] - exact[:, sl]).astype(float), axis=1)[ok] / nrm[ok]
        acc[name] = {"c": float(ec.max()), "heyoka": float(eh.max())}
    out["rhs_accuracy"] = acc

    # fixed-step DOP853 in long double: tableau rounded to double vs long double
    try:
        A, b = dop853_tableau_from_c()
    except (ValueError, OSError) as exc:
        out["tableau_error"] = str(exc)
        return out
    Ad = A.astype(float).astype(np.longdouble)
    bd = b.astype(float).astype(np.longdouble)
    rows = []
    for label, AA, bb in (("tableau rounded to double", Ad, bd),
                          ("tableau in long double", A, b)):
        t0 = time.perf_counter()
        z_end = _fixed_dop853_ld(cfl, p, s.z0, t_end, nsteps_ld, AA, bb)
        row = {"what": f"fixed-step DOP853 in long double (NumPy, long-double RHS), "
                       f"{nsteps_ld} steps, {label}", "wall": time.perf_counter() - t0}
        row.update(runner.metrics(z_end))
        rows.append(row)
        bc.log(f"  diag {row['what']}: err {row['err']:.2e}")
    out["ld_dop853"] = rows
    out["sum_b_minus_1"] = {"double": _sum_b_defect(bd.astype(float)),
                            "long double": float(np.sum(b) - 1)}

    # the same in double arithmetic, tableau as double hi + lo pairs (a possible fix)
    rows = []
    for lo in (False, True):
        t0 = time.perf_counter()
        z_end = _fixed_dop853_hilo(P, s.z0, t_end, nsteps_hilo, A, b, lo)
        label = "tableau as double hi + lo pairs" if lo else "tableau rounded to double"
        row = {"what": f"fixed-step DOP853 in double (NumPy, f2bp C RHS), {nsteps_hilo} steps, "
                       f"{label}", "wall": time.perf_counter() - t0}
        row.update(runner.metrics(z_end))
        rows.append(row)
        bc.log(f"  diag {row['what']}: err {row['err']:.2e}")
    out["hilo"] = rows
    return out
