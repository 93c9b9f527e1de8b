"""Markdown rendering of the benchmark results (benchmarks/results.md)."""

from __future__ import annotations

from typing import Any

import bench_targets15
from bench_common import fmt

EPS = 2.220446049250313e-16


def _table(header: list[str], rows: list[list[Any]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _yes(ok: bool | None) -> str:
    return "n/a" if ok is None else ("**yes**" if ok else "**no**")


def _tol(t: float) -> str:
    return "eps" if abs(t - EPS) < 1e-20 else f"{t:g}"


def _rhs_row(r1: dict[str, Any], key: str) -> dict[str, Any] | None:
    return next((r for r in r1["rows"] if r["key"] == key), None)


def _ns(r: dict[str, Any], n: int) -> float:
    return r["batch"]["best"] / n * 1e9


# --------------------------------------------------------------------------------------------
# targets
# --------------------------------------------------------------------------------------------


def _targets(R: dict[str, Any]) -> str:
    rows = []
    r1 = R.get("rhs")
    if r1:
        n = r1["n_states"]
        c = _rhs_row(r1, "c")
        lam = _rhs_row(r1, "lambdify")
        h = _rhs_row(r1, "heyoka")
        hc = _rhs_row(r1, "heyoka_const")
        nat = r1.get("native")
        if h is not None:
            ratio = _ns(c, n) / _ns(h, n)
            sl = _rhs_row(r1, "c_scalar")
            kern = c.get("c_kernel", "rhs")
            lim = (f"Generated C: {c.get('c_ops', '?')} ops per state (`f2bp_o2_{kern}`, the "
                   f"kernel the runtime runs for these parameters: the order-2 potential "
                   f"program and zdot = B(z) grad H, one SymPy CSE"
                   + (", with the parameters that vanish for reflection-symmetric bodies "
                      "fixed to 0" if kern == "rhs_sym" else "")
                   + f"), vectorised across states (`f2bp_o2_{kern}_vec`: blocks of 4 states "
                   f"in structure-of-arrays form, the AVX2 instance chosen at run time"
                   + (f"; the scalar loop costs {_ns(sl, n):.0f} ns/state" if sl else "")
                   + f"); heyoka (given the same "
                   f"program statement by statement): {h['ops']['total']} ops in its "
                   f"decomposition, JIT for this CPU, {r1['heyoka'].get('simd', '?')} "
                   f"states per SIMD lane group.")
            if nat:
                lim += (f" With `F2BP_SYM_CFLAGS=-march=native` the C batch costs "
                        f"{nat['batch_best'] / nat['n'] * 1e9:.0f} ns/state vs "
                        f"{nat['default_batch_best'] / nat['n'] * 1e9:.0f} ns/state for the "
                        f"default build in the same comparison (subprocesses, alternately).")
            if hc is not None:
                lim += (f" heyoka with p folded in as constants (zero off-diagonal inertia "
                        f"entries drop out): {_ns(hc, n):.0f} ns/state "
                        f"({_ns(c, n) / _ns(hc, n):.2f}x C's cost).")
            med = c["batch"]["median"] / h["batch"]["median"]
            if hc is not None:
                rc = _ns(c, n) / _ns(hc, n)
                rows.append(["batched C RHS cost per state <= 0.5x heyoka cfunc (p as par[]) "
                             "and <= heyoka cfunc with p as constants (issue 15)",
                             f"C/heyoka par[] = {ratio:.2f}, C/heyoka constants = {rc:.2f}",
                             _yes(ratio <= 0.5 and rc <= 1.0), "order 2 here; orders 4 and 6: "
                             "section 8 (RHS cost per state)"])
            rows.append(["batched C RHS cost per state <= heyoka cfunc (p as par[])",
                         f"C {_ns(c, n):.0f} ns vs heyoka {_ns(h, n):.0f} ns per state (best "
                         f"of {c['batch']['repeats']}"
                         + (", timed in turns" if c["batch"].get("interleaved") else "")
                         + f"): C/heyoka = {ratio:.2f} (medians: "
                         f"{med:.2f})", _yes(ratio <= 1.0)
                         + (" (within run-to-run noise)" if abs(ratio - 1) < 0.1 else ""), lim])
        else:
            rows.append(["batched C RHS cost per state <= heyoka cfunc", "heyoka not installed",
                         "n/a", ""])
        ratio = _ns(lam, n) / _ns(c, n)
        rows.append(["batched C RHS >= 100x cheaper than lambdify per state",
                     f"lambdify {_ns(lam, n):.0f} ns vs C {_ns(c, n):.0f} ns: "
                     f"{ratio:.0f}x", _yes(ratio >= 100),
                     f"lambdify(cse=True) is vectorised NumPy: each of the ~{c.get('c_ops', 4300)}"
                     f" operations is one pass over N-long arrays, "
                     f"{_ns(lam, n) / (c.get('c_ops') or 4300):.2f} ns per operation and state, "
                     f"vs {_ns(c, n) / (c.get('c_ops') or 4300):.2f} ns in the C code: memory "
                     f"traffic, not interpretation, so batching leaves no 100x gap. Per scalar "
                     f"call: lambdify {lam['scalar']['best'] * 1e6:.0f} us vs C "
                     f"{c['scalar']['best'] * 1e6:.1f} us "
                     f"({lam['scalar']['best'] / c['scalar']['best']:.0f}x, mostly call "
                     f"overhead on the C side)."])
    r2 = R.get("integrate")
    c_ops = (R.get("rhs") or {"rows": [{}]})["rows"][0].get("c_ops")  # section 1, if run
    if r2:
        hd = r2["headline"]
        f, sn, sc = hd["f2bp"], hd["scipy_numpy"], hd["scipy_c"]
        st = hd["scipy_steps"]
        ratio = sn["wall"] / f["wall"]
        ratio_c = sc["wall"] / f["wall"]
        rows.append(["dop853 at 1e-12 >= 100x faster than solve_ivp DOP853 (f2bp NumPy RHS)",
                     f"{fmt(f['wall'])} s vs {fmt(sn['wall'])} s: {ratio:.0f}x (vs solve_ivp "
                     f"with the C RHS: {ratio_c:.0f}x)", _yes(ratio >= 100),
                     f"solve_ivp pays {sn['wall'] / sn['nfev'] * 1e6:.0f} us per NumPy RHS call "
                     f"(NumPy overhead on ~{c_ops or '?'} "
                     f"operations) plus its Python step loop; "
                     f"with the C RHS (~{sc['wall'] / sc['nfev'] * 1e6:.0f} us per RHS "
                     f"evaluation incl. its step overhead) the Python loop is what is left."])
        f_att = f["nsteps"]
        s_att = st["naccept"] + st["nreject"]
        dev = abs(f_att - s_att) / s_att
        rows.append(["same step count (within a few percent)",
                     f"f2bp {f['nsteps']} steps ({f['nreject']} rejected) vs solve_ivp "
                     f"{st['naccept']} accepted + {st['nreject']} rejected: "
                     f"{100 * dev:.1f} % apart", _yes(dev <= 0.05),
                     "Both are Hairer's DOP853 step control; solve_ivp's initial step and "
                     "step-factor limits differ slightly."])
        d = sn["diff_vs_f2bp"]
        lim = (f"Both integrators' global errors at tol 1e-12 over {r2['orbits']:g} orbits are "
               f"{fmt(f.get('err', float('nan')))} (f2bp) and "
               f"{fmt(sn.get('err', float('nan')))} (solve_ivp) against the reference: the "
               f"two final states cannot agree better than their errors (mostly a phase "
               f"drift along the orbit).")
        rows.append(["final states of dop853 and solve_ivp agree to 1e-10 relative",
                     f"max block relative difference {fmt(d)}", _yes(d <= 1e-10), lim])
        rows.append(_equal_accuracy_row(r2))
        rows.append(_cold_row(r2))
    r3 = R.get("derive")
    if r3 and r3["derive"].get("total") is not None:
        tot = r3["derive"]["total"]
        rows.append(["make derive under 2 minutes on 2 cores",
                     f"{tot:.0f} s ({r3['derive']['source'].split(':')[0]})",
                     _yes(tot < 120),
                     _derive_limit(r3)])
    r5 = R.get("orders")
    if r5:
        by = {r["order"]: r for r in r5["rows"]}
        if 2 in by and 4 in by:
            q = by[4]["rhs_ns_per_state"] / by[2]["rhs_ns_per_state"]
            rows.append(["order-4 RHS costs at most 10x order 2 per evaluation (issue 5)",
                         f"order 4 {by[4]['rhs_ns_per_state']:.0f} ns vs order 2 "
                         f"{by[2]['rhs_ns_per_state']:.0f} ns per state: {q:.1f}x "
                         f"({by[4]['ops'].get('f2bp_o4_rhs')} vs "
                         f"{by[2]['ops'].get('f2bp_o2_rhs')} operations)", _yes(q <= 10),
                         "The potential program grows with the number of multi-index pairs "
                         "(section 5), not with the fully expanded polynomial."])
        top = max(by)
        g = by[top]["export_s"] + by[top]["render_s"]
        cc = ("failed" if by[top].get("compile_error")
              else f"{by[top]['compile_s']:.1f} s")
        rows.append(["order 6 generates in under 10 minutes on 2 cores (issue 5)",
                     f"order {top}: export {by[top]['export_s']:.1f} s + render "
                     f"{by[top]['render_s']:.1f} s = {g:.1f} s; C compile {cc}",
                     _yes(g < 600) if top >= 6 else "n/a",
                     "CSE of the largest function (the jacobian, with the Hessian program) "
                     "dominates rendering; the compile time of the big straight-line C "
                     "functions is paid once per machine (library cache)."])
    r6 = R.get("equilibria")
    if r6:
        by = {r["order"]: r for r in r6["rows"]}
        for o, lim in ((2, 0.05), (6, 1.0)):
            if o in by:
                b = by[o]["solve"]["best"]
                rows.append([f"equilibrium solve under {lim * 1e3:.0f} ms at order {o} "
                             "(issue 12)", f"{b * 1e3:.1f} ms (median "
                             f"{by[o]['solve']['median'] * 1e3:.1f} ms), {by[o]['iterations']} "
                             "Newton steps", _yes(b < lim),
                             "Each Newton step is one generated rhs + jacobian call and a "
                             "22 x 15 least-squares solve; the Jacobian's cost grows with "
                             "the order (section 5)."])
    r7 = R.get("stm")
    if r7:
        for r in r7["rows"]:
            rows.append([f"STM over {r['orbits']:g} Didymos orbits at rtol 1e-12 at most "
                         f"{r7['target_ratio']:g}x the plain run (issue 12), order {r['order']} "
                         f"{r['method']}", f"{r['ratio']:.1f}x ({r['stm']['best']:.3f} s vs "
                         f"{r['plain']['best']:.3f} s, {r['nsteps']} steps"
                         f"{', same steps and z' if r['same_steps'] and r['same_z'] else ''})",
                         _yes(r["ratio"] <= r7["target_ratio"]),
                         "Each stage evaluates rhs + jacobian and the 21 x 21 product over "
                         "J's non-zero entries."])
        hv = r7.get("heyoka")
        for r in (hv or {}).get("rows", []):
            win = r["ratio"] <= 1.0
            rows.append([f"STM over {r7['rows'][0]['orbits']:g} Didymos orbits no slower than "
                         "heyoka var_ode_sys (order 1) at equal STM accuracy (issue 12 goal), "
                         f"order 2 {r['method']}",
                         f"f2bp {r['f2bp_s']:.3f} s (STM err {r['f2bp_stm_err']:.1e}) vs "
                         f"heyoka {r['heyoka_s']:.3f} s at tol {r['heyoka_tol']:g} (STM err "
                         f"{r['heyoka_stm_err']:.1e}): f2bp/heyoka = {r['ratio']:.2f}"
                         + ("" if hv.get("reached", True) else " (NOT at equal accuracy)"),
                         _yes(win),
                         ("f2bp is faster" if win else "heyoka is faster")
                         + f" ({r['f2bp_nsteps']} f2bp steps, {r['heyoka_nsteps']} heyoka "
                         "Taylor steps); heyoka's JIT compile time is excluded (section 7)."])
    rows += bench_targets15.rows(R)
    if not rows:
        return ""
    return "## Targets\n\n" + _table(["target", "measured (this run)", "met", "what limits it"],
                                     rows) + "\n"


def _derive_limit(r3: dict[str, Any]) -> str:
    g = r3["derive"]["groups"]
    txt = (f"Sum of step times: derivation {g['derivation']:.0f} s (before the workers start), "
           f"code generation {g['code generation']:.0f} s, verification "
           f"{g['verification']:.0f} s and errata {g['errata']:.0f} s on 2 worker processes; "
           f"slowest step: {r3['derive']['slowest'][0][0]} ({r3['derive']['slowest'][0][1]:.0f}"
           f" s).")
    gen = r3.get("generation")
    if gen:
        name, secs = max(gen["steps"].items(), key=lambda kv: kv[1])
        txt += (f" Within code generation (timed alone): {name} {secs:.0f} s of "
                f"{gen['total']:.0f} s.")
    return txt


def _f2bp_points(r2: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    pts = []
    for name, rows in r2["sweeps"].items():
        if name.startswith("f2bp"):
            pts += [(name, r) for r in rows]
    return pts


def _hy_points(r2: dict[str, Any]) -> list[dict[str, Any]]:
    return list(r2.get("heyoka", []))


def _setting(name: str, r: dict[str, Any], period: float) -> str:
    if "dop853" in name or "DOP853" in name or "gbs" in name:
        return f"rtol=atol={_tol(r['rtol'])}"
    if "heyoka" in r.get("method", ""):
        return f"tol={_tol(r['tol'])}" + (", high_accuracy" if r.get("high_accuracy") else "")
    if "h" in r:
        return f"h=T/{period / r['h']:.0f}"
    return ""


def _equal_accuracy_row(r2: dict[str, Any]) -> list[str]:
    goal = 1e-11
    f_ok = [(n, r) for n, r in _f2bp_points(r2) if r.get("err", 1) <= goal]
    h_ok = [r for r in _hy_points(r2) if r.get("err", 1) <= goal]
    f_all = _f2bp_points(r2)
    best_f = min(f_all, key=lambda nr: nr[1].get("err", 1)) if f_all else None
    target = "at equal accuracy (final-state error <= 1e-11 vs the reference), f2bp's fastest " \
             "method no slower than heyoka's warm run"
    if not r2["reference"].get("higher_precision"):
        return [target, "no higher-precision reference (heyoka missing)", "n/a", ""]
    hy_txt = "no heyoka run reached 1e-11"
    if h_ok:
        hb = min(h_ok, key=lambda r: r["wall"])
        hy_txt = (f"heyoka fastest at <= 1e-11: {hb['method']} {_setting('', hb, 0)}: "
                  f"{fmt(hb['wall'])} s (error {fmt(hb['err'])})")
    if f_ok:
        fb_name, fb = min(f_ok, key=lambda nr: nr[1]["wall"])
        f_txt = (f"f2bp fastest at <= 1e-11: {fb_name} "
                 f"{_setting(fb_name, fb, r2['period'])}: {fmt(fb['wall'])} s "
                 f"(error {fmt(fb['err'])})")
        met = (fb["wall"] <= hb["wall"]) if h_ok else None
        ratio = f"; f2bp/heyoka = {fb['wall'] / hb['wall']:.2f}" if h_ok else ""
        measured = f"{f_txt}; {hy_txt}{ratio}"
    else:
        measured = (f"no f2bp method reached 1e-11: best {best_f[0]} "
                    f"{_setting(best_f[0], best_f[1], r2['period'])} with error "
                    f"{fmt(best_f[1]['err'])}; {hy_txt}")
        met = False
        # at the accuracy f2bp does reach: its fastest run vs heyoka's fastest at least as good
        lvl = best_f[1]["err"]
        f_lvl = min((r for _, r in f_all if r.get("err", 1) <= lvl), key=lambda r: r["wall"])
        h_lvl = [r for r in _hy_points(r2) if r.get("err", 1) <= lvl]
        if h_lvl:
            hl = min(h_lvl, key=lambda r: r["wall"])
            measured += (f". At the accuracy f2bp does reach ({fmt(lvl)}): f2bp "
                         f"{fmt(f_lvl['wall'])} s vs heyoka's fastest run at least as accurate "
                         f"({hl['method']} {_setting('', hl, 0)}) {fmt(hl['wall'])} s: "
                         f"f2bp/heyoka = {f_lvl['wall'] / hl['wall']:.2f}")
    parts = []
    for name in ("f2bp dop853", "f2bp gbs"):
        rs = [r for r in r2["sweeps"].get(name, []) if "err" in r]
        if rs:
            b = min(rs, key=lambda r: r["err"])
            parts.append(f"{name[5:]} reaches {fmt(b['err'])} at rtol {_tol(b['rtol'])} "
                         f"({b['nsteps']} steps, {fmt(b['wall'])} s)")
    lim = ("; ".join(parts) + ". Below ~1e-11 the final-state error is a random walk of "
           "round-off over the steps (mostly a shift along the orbit), so methods that take "
           "fewer steps get further: dop853 uses compensated (hi + lo) coefficients and "
           "compensated sums below rtol 1e-13; gbs (Gragg-Bulirsch-Stoer, Romberg sequence) "
           "takes ~2x fewer steps at the same tolerance. Diagnostics in section 2.")
    return [target, measured, _yes(met), lim]


def _cold_row(r2: dict[str, Any]) -> list[str]:
    cold = r2.get("cold", {})
    fc = cold.get("f2bp, cached library")
    fcc = cold.get("f2bp, compile included (empty F2BP_SYM_CACHE)")
    hys = {k: v for k, v in cold.items() if k.startswith("heyoka") and "tol=1e-12" in k}
    target = "cold start >= 10x faster than heyoka's cold start"
    if not hys or fc is None:
        return [target, "heyoka not installed" if fc else "not measured", "n/a", ""]
    parts = []
    met = True
    for k, v in hys.items():
        ratio = v["wall"] / fc["wall"]
        met = met and ratio >= 10
        parts.append(f"{k.split(', ', 1)[1]}: {fmt(v['wall'])} s ({ratio:.1f}x f2bp cached)")
    measured = (f"f2bp cached {fmt(fc['wall'])} s"
                + (f", compile included {fmt(fcc['wall'])} s" if fcc else "")
                + "; heyoka (tol 1e-12) " + "; ".join(parts))
    fph = fc["phases"]
    lim = (f"f2bp cached: import {fmt(fph['import'])} s, library load "
           f"{fmt(fph['backend (compile or load)'])} s, run {fmt(fph['run'])} s. ")
    if fcc:
        lim += (f"With an empty cache the C compile "
                f"({fmt(fcc['phases']['backend (compile or load)'])} s) dominates: "
                f"{fcc['wall'] / min(v['wall'] for v in hys.values()):.1f}x heyoka's fastest "
                f"cold start. ")
    hj = next((v for k, v in hys.items() if "JSON" in k), None)
    if hj:
        ph = hj["phases"]
        lim += ("heyoka from the JSON: " + ", ".join(f"{k} {fmt(s)} s" for k, s in ph.items())
                + ". heyoka's run itself is slower here because at tol 1e-12 it integrates "
                  "more accurately than dop853 at 1e-12 (see section 2).")
    return [target, measured, _yes(met), lim]


# --------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------


def _machine(R: dict[str, Any]) -> str:
    m = R["machine"]
    rows = [[k, v] for k, v in m.items()]
    rows.append(["load average (1/5/15 min) at start / end",
                 f"{R['load_start']} / {R['load_end']}"])
    return ("## Machine\n\n" + _table(["", ""], rows)
            + "\nThe machine is shared with other work (see the load averages): every timing is "
              "the best of several repeats unless marked otherwise, and ratios are from this "
              "run only.\n\n")


def _rhs(r1: dict[str, Any]) -> str:
    n = r1["n_states"]
    c = _rhs_row(r1, "c")
    rows = []
    for r in r1["rows"]:
        ns = _ns(r, n)
        rows.append([r["name"], f"{fmt(r['build_s'])} s ({r['build_what']})",
                     f"{ns:.0f} / {r['batch']['median'] / n * 1e9:.0f}",
                     f"{ns / _ns(c, n):.2f}", f"{r['scalar']['best'] * 1e6:.2f}",
                     fmt(r["dev"])])
    nf = r1.get("numpy_fortran")
    if nf:
        rows.append(["generated NumPy module called directly with a Fortran-ordered z "
                     "(diagnostic)", "-", f"{nf['batch_best'] / n * 1e9:.0f} / -",
                     f"{nf['batch_best'] / n * 1e9 / _ns(c, n):.2f}", "-", fmt(nf["dev"])])
    nat = r1.get("native")
    if nat:
        rows.append(["f2bp C compiled with `F2BP_SYM_CFLAGS=-march=native` (diagnostic; "
                     f"default build in the same comparison: "
                     f"{nat['default_batch_best'] / nat['n'] * 1e9:.0f} ns/state)",
                     f"{fmt(nat['compile_s'])} s (compile, fresh cache)",
                     f"{nat['batch_best'] / nat['n'] * 1e9:.0f} / -",
                     f"{nat['batch_best'] / nat['n'] * 1e9 / _ns(c, n):.2f}", "-", "-"])
    txt = ("## 1. Right-hand side cost per state\n\n"
           f"{n} random valid states (R uniformly random rotations; Pi1, Pi2, P random "
           f"directions at 0.5-1.5x the Didymos magnitudes; |Gamma| in 0.8-1.5x the Didymos "
           f"separation), Didymos parameters; one batched call from Python per repeat.\n\n"
           + _table(["implementation", "build", "batched ns/state (best / median)",
                     "relative to C", "one scalar call from Python (us)",
                     "max deviation from C (per output, / max abs)"], rows))
    txt += ("\nWhat was done to make each fast: f2bp C: the batch entry point over a "
            "C-contiguous (N, 21) array (one ctypes call). f2bp NumPy: the generated module "
            "evaluates all states with array operations. lambdify: `cse=True`, "
            "`modules=\"numpy\"`, state columns passed as contiguous rows of z^T, parameters as "
            "Python floats, scalar call with Python floats. heyoka: `cfunc` with default "
            "options, inputs (21, N) and a preallocated (21, N) `outputs` array, "
            "`heyoka.set_nthreads(1)` (one core, like the C loop; heyoka's own benchmark does "
            "the same); p as par[] needs a (39, N) `pars` array for batches; scalar calls pass "
            "1-D arrays and a preallocated output.\n")
    h = _rhs_row(r1, "heyoka")
    if h is not None:
        o = h["ops"]
        txt += (f"\nOperation counts: the generated C rhs has {c.get('c_ops', '?')} operations "
                f"(SymPy count_ops after CSE); heyoka's decomposition of the same expressions "
                f"has {o['total']} elementary operations ({o['add/sub']} add/sub, {o['mul']} "
                f"mul, {o['div']} div, {o['pow/sqrt']} pow/sqrt, n-ary sums counted as n-1).\n")
    return txt + "\n"


def _integrate(r2: dict[str, Any]) -> str:
    hd = r2["headline"]
    ref = r2["reference"]
    T = r2["period"]
    txt = f"## 2. Didymos scenario, {r2['orbits']:g} mutual orbits\n\n"
    txt += (f"The shipped `didymos` scenario (`load_scenario(\"didymos\")`, duration overridden "
            f"to {r2['orbits']:g} orbits, its grid of 200 outputs per orbit: "
            f"{r2['n_outputs']} outputs), orbital period T = {T:.1f} s; the 21-dimensional "
            f"state (no attitude reconstruction, no collision check) for every integrator.\n\n")
    txt += f"Reference: {ref['kind']}"
    if "nsteps" in ref:
        txt += f", {ref['nsteps']} steps"
    if "order" in ref:
        txt += f", Taylor order {ref['order']}"
    if "wall_s" in ref:
        txt += f", {ref['wall_s']:.1f} s"
    if "check_diff" in ref:
        txt += (f". A second long-double run at tol {ref['check_tol']:g} differs from it by "
                f"{fmt(ref['check_diff'])} (an upper bound on the error of the looser run; the "
                f"reference is better than that)")
    txt += (".\nError measure: max over the blocks R, Pi1, Pi2, Gamma, P of "
            "|z_b - z_ref,b| / |z_ref,b| at the final time; energy and Casimir errors are "
            "|X(t_end) - X(0)| / |X(0)| (f2bp's C energy/casimir on the final states).\n\n")
    f, sn, sc, st = hd["f2bp"], hd["scipy_numpy"], hd["scipy_c"], hd["scipy_steps"]
    rows = [
        ["f2bp `simulate(method=\"dop853\")` (C loop)", f"{fmt(f['wall'])} (best of 3)",
         f"{f['nsteps']} ({f['nreject']} rejected)", f["nfev"], fmt(f["energy_err"]),
         fmt(f["casimir_err"]), fmt(f.get("err")), "-"],
        ["`solve_ivp(method=\"DOP853\")`, f2bp NumPy RHS (scalar calls)",
         f"{fmt(sn['wall'])} (once)",
         f"{st['naccept'] + st['nreject']} ({st['nreject']} rejected) *", sn["nfev"],
         fmt(sn["energy_err"]), fmt(sn["casimir_err"]), fmt(sn.get("err")),
         fmt(sn["diff_vs_f2bp"])],
        ["`solve_ivp(method=\"DOP853\")`, f2bp C RHS (`f2bp_sym.rhs`, scalar calls)",
         f"{fmt(sc['wall'])}", f"{st['naccept'] + st['nreject']} ({st['nreject']} rejected)",
         sc["nfev"], fmt(sc["energy_err"]), fmt(sc["casimir_err"]), fmt(sc.get("err")),
         fmt(sc["diff_vs_f2bp"])],
    ]
    txt += ("### f2bp dop853 vs solve_ivp DOP853, rtol = atol = 1e-12\n\n"
            + _table(["integrator", "wall (s)", "steps", "RHS evaluations", "energy error",
                      "Casimir error", "final-state error vs reference",
                      "difference from f2bp's final state"], rows))
    txt += (f"\n\\* solve_ivp reports no step count: accepted steps are len(sol.t) - 1 of a "
            f"run without t_eval (C RHS; solve_ivp's steps do not depend on t_eval), rejected "
            f"ones (nfev - 2) / 12 - accepted. The NumPy-RHS and C-RHS runs took "
            f"{sn['nfev']} and {sc['nfev']} RHS evaluations and their final states differ by "
            f"{fmt(hd['numpy_vs_c_rhs_diff'])}. solve_ivp evaluates 12 stages per step plus 3 "
            f"for the dense output of steps with outputs, f2bp 12 plus 3 likewise.\n\n")
    hys = r2.get("heyoka", [])
    if hys:
        rows = []
        for r in hys:
            rows.append([r["method"] + (" (high_accuracy)" if r["high_accuracy"] else ""),
                         _tol(r["tol"]), r["order"], r["nsteps"], fmt(r["construct_s"]),
                         fmt(r["wall"]), fmt(r.get("err")), fmt(r["energy_err"]),
                         fmt(r["casimir_err"])])
        txt += ("### heyoka taylor_adaptive (double, compact mode)\n\n"
                + _table(["configuration", "tol", "Taylor order", "steps",
                          "construction incl. JIT (s, in-process)", "warm wall (s, best of 2)",
                          "final-state error", "energy error", "Casimir error"], rows))
        txt += ("\n\"SI\": the equations exactly as f2bp integrates them (SI units). heyoka's "
                "error control works on the infinity norm of the whole state, which here is "
                "|Pi1| ~ 3e13, so R (~1) is controlled only to tol * 3e13. \"scaled\": the same "
                "equations in w = z / s with per-block powers of two s (exact), so that all "
                "blocks are O(1); this is the set-up heyoka needs and the one used below. "
                "compact_mode=True: without it the JIT compilation of this system took "
                "832 s (order 15) in a one-off trial on this machine while it was loaded, so "
                "it is not part of "
                "`make bench`. Cubes of state variables are given to heyoka as products "
                "(its generic power recurrence divides by the base, which is 0 for Gamma_z "
                "at t0).\n\n")
    txt += _sweeps(r2)
    txt += _diag(r2)
    txt += _cold(r2)
    return txt


def _sweeps(r2: dict[str, Any]) -> str:
    rows = []
    for name, rs in r2["sweeps"].items():
        for r in rs:
            rows.append([name, _setting(name, r, r2["period"]), fmt(r["wall"]),
                         r.get("nsteps", "-"), r.get("nfev", "-"), fmt(r.get("err")),
                         fmt(r.get("time_shift")), fmt(r.get("err_without_time_shift"))])
    txt = "### Work-precision\n\n"
    if r2.get("plot"):
        txt += f"![work-precision]({r2['plot']})\n\n"
    txt += _table(["method", "setting", "warm wall (s)", "steps", "RHS/potential evaluations",
                   "final-state error", "best time shift (s)", "error after removing it"], rows)
    txt += ("\nf2bp and heyoka rows are the best of 2 runs (splitting, rk4: 1 run), solve_ivp "
            "rows one run. \"best time shift\": the dt minimising "
            "|z - z_ref - dt zdot_ref| (block-normalised); a small remainder means the error is "
            "a position along the trajectory (timing), not a wrong trajectory.\n\n")
    return txt


def _diag(r2: dict[str, Any]) -> str:
    dg = r2.get("diag")
    if not dg:
        return ""
    rows = []
    for key in ("restart", "splitting"):
        if key in dg:
            r = dg[key]
            rows.append([r["what"], fmt(r["wall"]), fmt(r.get("err")), fmt(r.get("time_shift")),
                         fmt(r.get("err_without_time_shift"))])
    for r in dg.get("ld_dop853", []) + dg.get("hilo", []):
        rows.append([r["what"], fmt(r["wall"]), fmt(r.get("err")), fmt(r.get("time_shift")),
                     fmt(r.get("err_without_time_shift"))])
    txt = ("### dop853 accuracy diagnostics\n\n"
           + _table(["experiment", "wall (s)", "final-state error", "best time shift (s)",
                     "error after removing it"], rows))
    acc = dg.get("rhs_accuracy")
    if acc:
        txt += ("\nRHS accuracy on 101 states along one orbit, against the same expressions "
                "evaluated in long double (heyoka cfunc, fp_type=np.longdouble), max relative "
                "error per block: "
                + "; ".join(f"{k}: C {fmt(v['c'])}, heyoka double {fmt(v['heyoka'])}"
                            for k, v in acc.items()) + ".\n")
    if "sum_b_minus_1" in dg:
        d = dg["sum_b_minus_1"]
        txt += (f"\nOrder-condition defect of the weights, sum(b) - 1 in exact arithmetic: "
                f"{fmt(d['double'])} for the double-rounded b, {fmt(d['long double'])} in long "
                f"double. The Pi1, Pi2 rates are small differences of large terms, so their "
                f"relative errors above are large for both evaluations alike.\n")
    ch = dg.get("chunking")
    if ch:
        txt += (f"\nReproducibility of the fixed-step C steppers: the same run "
                f"({ch['orbits']} orbits, h = T/{ch['per_orbit']}) once in one call and once "
                f"stopped every {ch['chunk']} steps by the step budget gives final states that "
                f"differ by " + ", ".join(f"{k} {fmt(v)}" for k, v in ch["diff"].items())
                + " (dop853 at rtol 1e-12 in the same test). The step grid of an output "
                  "interval is fixed when the interval starts, so a resumed stepper takes the "
                  "same steps: these differences should be exactly 0.\n")
    if "tableau_error" in dg:
        txt += f"\nTableau experiment skipped: {dg['tableau_error']}\n"
    return txt + "\n"


def _cold(r2: dict[str, Any]) -> str:
    cold = r2.get("cold", {})
    if not cold:
        return ""
    rows = []
    for k, v in cold.items():
        ph = ", ".join(f"{a} {fmt(s)}" for a, s in v["phases"].items())
        rows.append([k, fmt(v["wall"]), ph, v.get("nsteps", "-")])
    return ("### Cold start (fresh subprocess, rtol/tol 1e-12 unless stated)\n\n"
            "Each row is one `python benchmarks/bench_cold.py ...` process, timed from outside "
            "(interpreter start-up included): import, set-up, any compilation, the same "
            f"{r2['orbits']:g}-orbit run on the same grid. An untimed process importing all "
            "packages runs first so that no row pays for disk reads. f2bp compile-included: "
            "`F2BP_SYM_CACHE` pointing to an empty folder; cached: the same folder again "
            "(best of 2). heyoka has no on-disk JIT cache; pickling a taylor_adaptive keeps its "
            "compiled code, which is heyoka's closest equivalent.\n\n"
            + _table(["configuration", "wall (s)", "phases inside the process (s)", "steps"],
                     rows) + "\n")


def _derive(r3: dict[str, Any]) -> str:
    txt = "## 3. Derivation, code generation, compilation\n\n"
    d = r3["derive"]
    if d.get("total") is not None:
        g = d["groups"]
        txt += (f"`make derive` ({d['source']}): **{d['total']:.1f} s** wall"
                + (f" ({d['wall_outside']:.1f} s including interpreter start-up)"
                   if "wall_outside" in d else "")
                + ". Sum of step times: derivation " f"{g['derivation']:.1f} s, code generation "
                f"{g['code generation']:.1f} s, verification {g['verification']:.1f} s, errata "
                f"{g['errata']:.1f} s (code generation, verification and errata run on 2 worker "
                f"processes).")
        if "output_identical_to_generated" in d:
            txt += (" Output identical to generated/: "
                    f"{'yes' if d['output_identical_to_generated'] else 'no'}.")
        txt += "\n\nSlowest steps:\n\n" + _table(["step", "s"], [[n, f"{s:.2f}"]
                                                                 for n, s in d["slowest"]])
    else:
        txt += f"`make derive`: {d.get('source')}\n"
    gen = r3.get("generation")
    if gen:
        txt += ("\nCode generation of order 2 timed in this process (`render_order` as a whole; "
                "the CSE of each function is shared by the C and NumPy files):\n\n"
                + _table(["step", "s"], [[k, f"{v:.2f}"] for k, v in gen["steps"].items()])
                + f"\nTotal {gen['total']:.1f} s; rendered files identical to generated/: "
                + ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in gen["identical"].items())
                + ".\n")
    comp = r3.get("compile", {})
    if comp:
        txt += ("\nC compilation with the runtime's flags:\n\n"
                + _table(["source", "lines", "wall (s)", "command"],
                         [[k, v["lines"], f"{v['seconds']:.2f}", f"`{v['cmd']}`"]
                          for k, v in comp.items()]))
    ops = r3.get("ops", [])
    if ops:
        txt += ("\nOperation counts of the generated functions (the `operations:` comments of "
                "generated/f2bp_o2.c):\n\n"
                + _table(["function", "operations", "detail"],
                         [[f"`{o['function']}`", o["ops"], o["detail"]] for o in ops]))
    return txt + "\n"


def _ensemble(r4: dict[str, Any]) -> str:
    rows = []
    for r in r4["rows"]:
        rows.append([r["name"], f"{r['measured']} of {r['states']}"
                     + (" (extrapolated)" if r["extrapolated"] else ""),
                     fmt(r["wall"]), fmt(r["orbits_per_s"]),
                     fmt(r.get("max_diff_vs_f2bp")) if "max_diff_vs_f2bp" in r else "-"])
    f = r4["rows"][0]
    extra = ""
    for r in r4["rows"][1:]:
        extra += (f" f2bp / {r.get('short', r['name'])}: "
                  f"{f['orbits_per_s'] / r['orbits_per_s']:.0f}x.")
    return ("## 4. Ensemble throughput\n\n"
            f"{r4['n_states']} perturbed Didymos initial states (R turned by ~1e-3 rad, the "
            f"other blocks changed by ~1e-3 relative), each over {r4['orbits']:g} orbits, "
            f"rtol = atol = {r4['tol']:g}, output at the end only; one process (one core), "
            "so orbits per second = orbits per second per core.\n\n"
            + _table(["integrator", "states measured", "wall for all states (s)",
                      "orbits / s / core", "max final-state difference from f2bp"], rows)
            + f"\nRatios of orbits per second:{extra} The heyoka rows run at their own "
              "accuracy (at tol 1e-12 heyoka's final-state error is far below dop853's at 1e-12, "
              "section 2).\n\n")


def ensemble_dask_section(r9: dict[str, Any]) -> str:
    """Section 9 (benchmarks/bench_ensemble_dask.py): the ensemble on Dask, the peers."""
    if "skipped" in r9:
        return f"## 9. Ensemble on Dask\n\nNot run: {r9['skipped']}.\n\n"
    s, sb, sp = r9["serial"], r9["in_process_batched"], r9["in_process_per_sample"]
    r1, r2 = r9["runs"][1], r9["runs"][2]
    rows = [["cost per sample in-process, batched C stepping (the tasks' path, no store)",
             f"{sb['per_sample']:.4f} s"],
            ["cost per sample in-process, one Integrator per sample (reference path)",
             f"{sp['per_sample']:.4f} s ({sp['per_sample'] / sb['per_sample']:.2f}x the "
             f"batched path)"],
            ["cost per sample of the serial run with its Zarr writes (`run_serial`)",
             f"{s['per_sample']:.4f} s"]]
    for w, r in r9["runs"].items():
        rows.append([f"{w} worker(s): {r9['samples']} samples in {r['tasks']} tasks",
                     f"{r['wall']:.2f} s, {r['samples_per_s']:.2f} samples/s, "
                     f"{r['samples_per_s_per_core']:.2f} samples/s per core"])
    rows.append(["scaling 2 workers / 1 worker (target >= 1.8x)",
                 f"{r9['scaling_2_vs_1']:.2f}x"])
    rows.append(["scheduler overhead per task: no-op tasks (2 workers)",
                 f"{r2['noop_per_task'] * 1e3:.2f} ms"])
    rows.append(["overhead per task in the runs ((workers x wall - task s) / tasks)",
                 f"1 worker {r1['gap_per_task'] * 1e3:.1f} ms, 2 workers "
                 f"{r2['gap_per_task'] * 1e3:.1f} ms"])
    pj = r9["projection"]
    rows.append([f"projection: {r9['project_samples']:.0e} samples on {r9['project_cores']} "
                 f"cores (c = {r9['per_sample_s']:.4f} s/sample, o = "
                 f"{r9['overhead_per_task_s'] * 1e3:.1f} ms/task, the larger measured "
                 f"overhead)",
                 f"chunk >= {pj['chunk']} samples for < 5 % overhead "
                 f"({100 * pj['overhead_fraction']:.1f} %), {pj['tasks']} tasks, "
                 f"{pj['wall_s'] / 60:.1f} min, scheduler load "
                 f"{pj['scheduler_tasks_per_s_needed']:.0f} tasks/s"])
    text = ("## 9. Ensemble on Dask\n\n"
            f"The shipped `dart-ensemble` (9 orbits, the DART impact at 3.5 orbits, attitude and "
            f"sidereal events, dop853 at 1e-12), chunks of {r9['chunk']} samples; local "
            f"cluster of single-threaded worker processes; load average "
            f"{r9.get('load_average', '?')}.\n\n"
            + _table(["measurement", "value"], rows))
    peers = r9.get("peers")
    if peers:
        prow = [[r["name"], f"{r['cores']}", fmt(r["per_sample_core_s"] * 1e3),
                 fmt(r["max_err"])] for r in peers["rows"]]
        text += ("\nPeers on the same plain runs (each sample's initial state and parameters, "
                 f"no impact, no attitude, {peers['samples']} samples to t = "
                 f"{peers['t_end']:.6g} s): errors are the max block-relative final-state error "
                 "against f2bp dop853 at 1e-15; heyoka at its best for ensembles (closed-form "
                 "order-2 system, compact_mode=False, km/h/1e9 kg, per-sample `par[]`, SIMD "
                 f"width {peers.get('simd', '-')}); cost per core = wall x cores / samples.\n\n"
                 + _table(["run", "cores", "ms per sample per core", "max error"], prow))
        if peers.get("heyoka"):
            bf, bh = peers["f2bp_best"], peers["heyoka_best"]
            if bh is None:
                text += (f"\nNo heyoka row reaches f2bp's cheapest row's accuracy "
                         f"({bf['name']}: {bf['max_err']:.1e}).\n")
            else:
                verdict = "f2bp wins" if peers["ratio"] >= 1 else "heyoka wins"
                text += (f"\nAt equal accuracy: f2bp's cheapest ({bf['name']}, error "
                         f"{bf['max_err']:.1e}) against heyoka's cheapest at least as accurate "
                         f"({bh['name']}, {bh['max_err']:.1e}): heyoka / f2bp cost per sample "
                         f"per core = {peers['ratio']:.2f} (target >= 2; {verdict}).\n")
        else:
            text += "\nheyoka is not installed (bench extra): its rows are missing.\n"
    return text + "\n"


def _fmt_ns(v: float | None) -> str:
    return "-" if v is None else f"{v:.0f}"


def _per_op(ns: float | None, ops: int | None) -> str:
    return "-" if ns is None or not ops else f"{ns / ops:.3f}"


def _orders(r5: dict[str, Any]) -> str:
    rows = []
    base = r5["rows"][0]
    for r in r5["rows"]:
        o = r["order"]
        ops = r["ops"]
        rows.append([o, ops.get(f"f2bp_o{o}_rhs"), ops.get(f"f2bp_o{o}_jacobian"),
                     ops.get(f"f2bp_o{o}_potential"), r["direct_terms"],
                     f"{r['rhs_ns_per_state']:.0f}",
                     f"{r['rhs_ns_per_state'] / base['rhs_ns_per_state']:.2f}",
                     _fmt_ns(r.get("rhs_scalar_ns_per_state")),
                     _per_op(r["rhs_ns_per_state"], ops.get(f"f2bp_o{o}_rhs")),
                     _per_op(r.get("rhs_scalar_ns_per_state"), ops.get(f"f2bp_o{o}_rhs")),
                     ops.get(f"f2bp_o{o}_rhs_sym", "-"), _fmt_ns(r.get("rhs_sym_ns_per_state")),
                     r.get("runtime_kernel", "-"),
                     f"{r['export_s']:.1f}", f"{r['render_s']:.1f}",
                     "**failed**" if r.get("compile_error") else f"{r['compile_s']:.1f}",
                     r["c_lines"], "yes" if r["identical"] else "**no**"])
    return ("## 5. Cost and generation time against the order of the mutual potential\n\n"
            f"Batched C RHS over {r5['n_states']} random Didymos-like states (order-N "
            "parameters: the scenario's homogeneous ellipsoids), best of repeats; export = "
            "potential program + JSON, render = CSE and printing of all six functions (C and "
            "NumPy), compile = `" + (r5["rows"][0].get("compile_cmd") or "") + "` of the "
            "order's C file alone. 'RHS' is the batched `rhs` (the generated kernel vectorised "
            "across states, `f2bp_oN_rhs_vec`), 'scalar loop' the same program one state at a "
            "time (`f2bp_oN_rhs_batch`), 'sym' the kernel for reflection-symmetric bodies "
            "(`f2bp_oN_rhs_sym_vec`, the rhs program with the parameters that vanish for such "
            "bodies fixed to 0 before the CSE), all three called directly and timed in turns; "
            "'runtime kernel' is the one `f2bp_sym.rhs` and the integrators run for these "
            "parameters; ns/op = ns/state over the general rhs operations. 'direct terms' "
            "counts the terms of a direct double sum over "
            "the multi-index pairs of the expansion (each an R-polynomial of degree |b| times "
            "the integrals; it grows roughly like N^12): what a generator that expands the "
            "potential fully would print.\n\n"
            + _table(["order", "rhs ops", "jacobian ops", "potential ops", "direct terms",
                      "RHS ns/state", "vs order 2", "scalar loop ns/state",
                      "ns/op", "scalar ns/op", "sym ops", "sym ns/state", "runtime kernel",
                      "export (s)", "render (s)", "compile (s)",
                      "C lines", "identical to generated/"], rows) + "\n")


def _equilibria(r6: dict[str, Any]) -> str:
    rows = [[r["order"], f"{r['separation']:.6g}", f"{r['solve']['best'] * 1e3:.2f}",
             f"{r['solve']['median'] * 1e3:.2f}", r["iterations"], f"{r['residual']:.1e}",
             f"{r['period_h']:.6f}", f"{r['analysis']['best'] * 1e3:.0f}", r["verdict"]]
            for r in r6["rows"]]
    return ("## 6. Relative-equilibrium solve against the order\n\n"
            "Didymos scenario bodies at the scenario's separation, doubly synchronous kind, "
            "C backend, from the Keplerian guess (best / median of repeats, the order's library "
            "already loaded). 'analysis' = leaf-restricted linearisation, energy-Casimir "
            "Hessian (finite differences of the generated energy, ~1400 states in batches) and "
            "named modes.\n\n"
            + _table(["order", "separation (m)", "solve best (ms)", "median (ms)",
                      "Newton steps", "scaled residual", "orbit period (h)", "analysis (ms)",
                      "stability"], rows) + "\n")


def _stm(r7: dict[str, Any]) -> str:
    rows = [[r["order"], r["method"], f"{r['orbits']:g}", f"{r['plain']['best']:.3f}",
             f"{r['stm']['best']:.3f}", f"{r['ratio']:.1f}", r["nsteps"],
             "yes" if r["same_steps"] and r["same_z"] else "no", f"{r['max_abs_stm']:.3g}"]
            for r in r7["rows"]]
    return ("## 7. State-transition matrix (variational equations)\n\n"
            "Shipped Didymos scenario, rtol = atol = 1e-12, `simulate(..., variational=True)` "
            "against the plain run (best of interleaved repeats); the error control runs over z "
            "only, so both take the same steps.\n\n"
            + _table(["order", "method", "orbits", "plain (s)", "with STM (s)", "ratio", "steps",
                      "same steps and z", "max abs Phi(t_end)"], rows) + "\n"
            + _stm_heyoka(r7.get("heyoka")))


def _stm_heyoka(hv: dict[str, Any] | None) -> str:
    if not hv:
        return ("heyoka is not available (or section 7 ran without it): no var_ode_sys "
                "comparison.\n\n")
    ref = hv["reference"]
    sweep = [[f"{r['tol']:g}", r["taylor_order"], r["nsteps"], f"{r['compile_s']:.1f}",
              f"{r['run']['best']:.3f}", f"{r['stm_err']:.2e}", f"{r['z_err']:.2e}"]
             for r in hv["sweep"]]
    c = hv["chosen"]
    rows = [[r["method"], f"{r['f2bp_s']:.3f}", f"{r['f2bp_stm_err']:.2e}",
             f"{r['heyoka_tol']:g}", f"{r['heyoka_s']:.3f}", f"{r['heyoka_stm_err']:.2e}",
             f"{r['ratio']:.2f}", "f2bp" if r["ratio"] <= 1.0 else "heyoka"]
            for r in hv["rows"]]
    return ("### Against heyoka's variational integration (order 2)\n\n"
            "heyoka `taylor_adaptive(var_ode_sys(sys, var_args.vars, order=1), "
            f"compact_mode={c.get('compact_mode', True)})` on the same order-2 equations (from "
            "generated/expressions_o2.json, SI units with the state scaled per block by powers "
            "of two as in section 2), over the same output grid.  STM error = max |Phi_w - "
            "Phi_w,ref| / max |Phi_w,ref| of the scaled variables at t_end, against "
            f"{ref['kind']} ({ref['nsteps']} steps; heyoka at tol = eps differs from it by "
            f"{ref['heyoka_eps_diff']:.1e}, which bounds what the errors below resolve).  "
            "heyoka's tolerance is the loosest of the sweep whose STM error is at most f2bp's "
            "at rtol 1e-12; its run times are warm (best of repeats), its construction "
            f"(LLVM compilation) is apart: {c['compile_s']:.1f} s at tol {c['tol']:g}.\n\n"
            + _table(["method", "f2bp (s)", "f2bp STM err", "heyoka tol", "heyoka (s)",
                      "heyoka STM err", "f2bp / heyoka", "faster"], rows) + "\n"
            + ("" if hv.get("reached", True) else
               "**Not at equal accuracy**: no tolerance of the sweep reached f2bp's STM error; "
               "heyoka is timed at the tightest one.\n\n")
            + "heyoka sweep (untimed single runs, loosest first; stops at the first tolerance "
            "that reaches f2bp's STM error):\n\n"
            + _table(["tol", "Taylor order", "steps", "compile (s)", "run (s)", "STM err",
                      "z err"], sweep) + "\n")


def render(R: dict[str, Any]) -> str:
    parts = [
        "# f2bp-sym benchmarks\n\n",
        f"Written by `benchmarks/run_all.py` ({'quick smoke run' if R['quick'] else 'full run'})"
        f" on {R['date']}; the whole run took {R['total_s']:.0f} s. "
        + ("Every number and ratio below was measured in this one run (the only exception is "
           "marked \"one-off trial\")." if not R.get("merged_runs") else
           "The sections come from more than one run (which: the notes below); every section's "
           "numbers and ratios were measured in one run (the only exception is marked "
           "\"one-off trial\").")
        + " Regenerate with `make bench`.\n\n",
    ]
    if R.get("notes"):
        parts.append("".join(f"- {n}\n" for n in R["notes"]) + "\n")
    parts.append(_targets(R))
    parts.append(_machine(R))
    if R.get("rhs"):
        parts.append(_rhs(R["rhs"]))
    if R.get("integrate"):
        parts.append(_integrate(R["integrate"]))
    if R.get("derive"):
        parts.append(_derive(R["derive"]))
    if R.get("ensemble"):
        parts.append(_ensemble(R["ensemble"]))
    if R.get("orders"):
        parts.append(_orders(R["orders"]))
    if R.get("equilibria"):
        parts.append(_equilibria(R["equilibria"]))
    if R.get("stm"):
        parts.append(_stm(R["stm"]))
    if R.get("ensemble_dask"):
        parts.append(ensemble_dask_section(R["ensemble_dask"]))
    return "".join(parts)
