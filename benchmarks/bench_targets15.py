"""The rows of the targets table for the performance issue (f2bp against heyoka at its best),
read from the results of one `run_all.py` run: section 8 (equal accuracy, RHS cost per order),
section 5 (cost per operation against the order), section 2 (cold start) and the ensemble
section (9) when present.  Each row says what the run measured and, where a target is not met,
what limits it, from the same numbers."""

from __future__ import annotations

from typing import Any

TARGET_ERR = 1e-11  # the accuracy of the comparison (final-state error)
TARGET_EQUAL = 0.5  # f2bp's fastest wall at <= 1e-11 over heyoka's fastest


def _g(x: float | None, d: int = 3) -> str:
    return "-" if x is None else f"{x:.{d}g}"


def _yes(ok: bool | None) -> str:
    return "n/a" if ok is None else ("**yes**" if ok else "**no**")


def equal_accuracy_rows(hb: dict[str, Any]) -> list[list[str]]:
    """One row per set-up of section 8."""
    rows = []
    for res in hb.get("integrate", {}).get("setups", []):
        f, h, ratio = res.get("f2bp_fastest"), res.get("heyoka_fastest"), res.get("ratio")
        target = (f"at equal accuracy (final-state error <= 1e-11, 100 orbits) f2bp's fastest "
                  f"<= {TARGET_EQUAL}x heyoka's fastest warm run, heyoka at its best "
                  f"(issue 15): {res['label']}")
        if f is None:
            rows.append([target, "no f2bp setting reached 1e-11", "**no**", ""])
            continue
        fs = f"{f['label']}: {_g(f['wall'])} s, {f['nsteps']} steps (err {_g(f['err'])})"
        if h is None:
            hrows = [r for r in res["rows"] if r["method"].startswith("heyoka")]
            best = min((r["err"] for r in hrows), default=None)
            why = ("heyoka's infinity-norm error control over blocks of very different size "
                   "(SI: |Pi1| ~ 3e13 next to R ~ 1) stops its error short of 1e-11 at the "
                   "tolerances it accepts" if "SI" in res["label"] else
                   f"heyoka's error does not fall below {_g(best)} at any tolerance of its "
                   "sweep (down to 1e-16)")
            rows.append([target, f"{fs}; heyoka reached no setting <= 1e-11 (its smallest "
                         f"error {_g(best)})", "n/a (heyoka does not reach the accuracy)", why])
            continue
        met = ratio is not None and ratio <= TARGET_EQUAL
        # per-step costs from the walls timed in turns when there are any (the sweep's walls
        # were taken one method after the other)
        turns = res.get("turns") or {}
        fw, hw = turns.get("f2bp", f["wall"]), turns.get("heyoka", h["wall"])
        lim = "" if met else (
            f"f2bp takes {f['nsteps']} steps against heyoka's {h['nsteps']} Taylor steps "
            f"(order {h.get('order', '?')}): per step f2bp costs "
            f"{fw / max(f['nsteps'], 1) * 1e6:.1f} us, heyoka "
            f"{hw / max(h['nsteps'], 1) * 1e6:.1f} us"
            + (f" (walls in turns: f2bp {_g(fw)} s, heyoka {_g(hw)} s)" if turns else "")
            + _step_limits(res))
        rows.append([target, f"{fs}; {h['label']}: {_g(h['wall'])} s, {h['nsteps']} "
                     f"steps (err {_g(h['err'])}); f2bp/heyoka = {_g(ratio)} (in turns)",
                     _yes(met), lim])
    return rows


def _step_limits(res: dict[str, Any]) -> str:
    """Why f2bp's methods need their step counts in this set-up, from the sweep's rows: gbs
    (Romberg) landing on the outputs, the odex sequence's accuracy floor, dop853's steps, the
    Taylor method's cost per step."""
    rows, nout = res["rows"], res.get("nout")
    out = []
    gbs = [r for r in rows if r["method"] == "f2bp gbs" and r["err"] <= TARGET_ERR]
    if gbs and nout:
        g = min(gbs, key=lambda r: r["wall"])
        if g["nsteps"] >= 0.9 * (nout - 1):
            out.append(f"gbs (Romberg) lands on the {nout - 1} output intervals ({g['nsteps']} "
                       "steps): its dense output (degree <= 7) is not within the tolerance "
                       "over its natural steps")
    odex = [r for r in rows if r["method"] == "f2bp gbs-odex"]
    if odex:
        o = min(odex, key=lambda r: r["err"])
        out.append(f"gbs-odex (steps independent of the outputs) reaches at best {o['err']:.2g} "
                   f"({o['label']}, {o['nsteps']} steps, {o['wall']:.3g} s)")
    dop = [r for r in rows if r["method"] == "f2bp dop853" and r["err"] <= TARGET_ERR]
    if dop:
        d = min(dop, key=lambda r: r["wall"])
        out.append(f"dop853 (order 8) needs {d['nsteps']} steps ({d['wall']:.3g} s)")
    tay = [r for r in rows if r["method"] == "f2bp taylor" and r["err"] <= TARGET_ERR]
    if tay:
        t = min(tay, key=lambda r: r["wall"])
        out.append(f"taylor takes {t['nsteps']} steps ({t['label']}, "
                   f"{1e6 * t['wall'] / max(t['nsteps'], 1):.3g} us per step in the sweep; "
                   "its generated recurrences are scalar reductions, one helper call per "
                   "operation and coefficient order)")
    return "; " + "; ".join(out) if out else ""


def _best(ns: dict[str, float], peer: str, *words: str) -> tuple[str, float] | None:
    """The cheapest implementation of ``peer`` (its label's first word) whose label contains
    every word."""
    hits = [(k, v) for k, v in ns.items()
            if k.split()[0] == peer and all(w in k for w in words)]
    return min(hits, key=lambda kv: kv[1]) if hits else None


def rhs_rows(hb: dict[str, Any]) -> list[list[str]]:
    """Batched RHS per state against heyoka's cfunc, per order of section 8."""
    rows = []
    for row in hb.get("rhs", []):
        o, ns = row["order"], row["ns_per_state"]
        # the kernel the runtime runs for these parameters (f2bp_sym.rhs, the integrators)
        kernel = row.get("runtime_kernel", "rhs")
        label = "f2bp C rhs, sym kernel" if kernel == "rhs_sym" else "f2bp C rhs"
        f = (label, ns[label]) if label in ns else _best(ns, "f2bp")
        hp, hc = _best(ns, "heyoka", "par[]"), _best(ns, "heyoka", "constants")
        target = (f"batched RHS per state <= 0.5x heyoka cfunc (p as par[]) and <= heyoka "
                  f"cfunc with p as constants (issue 15), order {o}")
        if f is None or hp is None:
            rows.append([target, f"{f[0]} {f[1]:.0f} ns/state; heyoka not measured at "
                         "this order" if f else "not measured", "n/a", ""])
            continue
        r_par = f[1] / hp[1]
        r_con = f[1] / hc[1] if hc else None
        met = r_par <= 0.5 and (r_con is None or r_con <= 1.0)
        rows.append([target, f"{f[0]} (the kernel the runtime picks here: {kernel}) "
                     f"{f[1]:.0f} ns vs {hp[0]} {hp[1]:.0f} ns ({r_par:.2f}x)"
                     + (f" and {hc[0]} {hc[1]:.0f} ns ({r_con:.2f}x)" if hc else ""),
                     _yes(met), "" if met else "see section 8 and docs/performance.md"])
    return rows


def per_op_row(r5: dict[str, Any]) -> list[list[str]]:
    """Order 6's cost per operation against order 4's (section 5)."""
    by = {r["order"]: r for r in r5.get("rows", [])}
    if 4 not in by or 6 not in by:
        return []
    per = {o: by[o]["rhs_ns_per_state"] / by[o]["ops"][f"f2bp_o{o}_rhs"] for o in (4, 6)}
    q = per[6] / per[4]
    return [["order-6 RHS cost per operation no worse than order 4's (issue 15)",
             f"order 6 {per[6]:.3f} ns/op ({by[6]['rhs_ns_per_state']:.0f} ns, "
             f"{by[6]['ops']['f2bp_o6_rhs']} ops) vs order 4 {per[4]:.3f} ns/op "
             f"({by[4]['rhs_ns_per_state']:.0f} ns, {by[4]['ops']['f2bp_o4_rhs']} ops): "
             f"{q:.2f}x", _yes(q <= 1.0 + 0.1),  # 10 %: the run-to-run spread of section 5
             "" if q <= 1.1 else "section 5; what limits it: docs/performance.md"]]


def cold_row(r2: dict[str, Any]) -> list[list[str]]:
    """The first run after installation (install-time library, no compile) against heyoka's
    fastest cold start (section 2's cold-start runs)."""
    cold = r2.get("cold", {})
    fc = cold.get("f2bp, cached library")
    hys = {k: v for k, v in cold.items() if k.startswith("heyoka")}
    if fc is None or not hys:
        return []
    k, v = min(hys.items(), key=lambda kv: kv[1]["wall"])
    ok = fc["wall"] <= v["wall"]
    return [["first run after a fresh install no slower than heyoka's cold start (issue 15)",
             f"f2bp {fc['wall']:.3g} s (the library built at install time) vs {k} "
             f"{v['wall']:.3g} s: {fc['wall'] / v['wall']:.2f}x", _yes(ok),
             "" if ok else "see the cold-start table of section 2"]]


def ensemble_row(r9: dict[str, Any] | None) -> list[list[str]]:
    """Section 9 (the ensemble on Dask): the scaling from 1 to 2 workers (issue 14) and the
    throughput per core against heyoka's ensemble / batch modes at equal accuracy (issues 14
    and 15)."""
    if not r9:
        return []
    out = []
    if r9.get("scaling_2_vs_1") is not None:
        q = r9["scaling_2_vs_1"]
        out.append(["ensemble throughput with 2 workers >= 1.8x 1 worker (issue 14)",
                    f"{q:.2f}x (per-task overhead {r9.get('overhead_per_task_s', 0) * 1e3:.0f}"
                    " ms)", _yes(q >= 1.8), "" if q >= 1.8 else
                    "2 worker processes on 2 cores share them with the scheduler, the client "
                    "and the store writes (section 9)"])
    peers = r9.get("peers") or {}
    f, h = peers.get("f2bp_best"), peers.get("heyoka_best")
    if f is not None:
        if h is None:
            out.append(["ensemble throughput per core >= 2x heyoka's ensemble / batch mode at "
                        "equal accuracy (issues 14, 15)", f"{f['name']}: "
                        f"{f['per_sample_core_s'] * 1e3:.1f} ms per sample; no heyoka row "
                        "reached f2bp's error", "n/a", ""])
        else:
            ratio = peers["ratio"]
            out.append(["ensemble throughput per core >= 2x heyoka's ensemble / batch mode at "
                        "equal accuracy (issues 14, 15)",
                        f"{f['name']}: {f['per_sample_core_s'] * 1e3:.1f} ms per sample "
                        f"(err {f['max_err']:.1e}) vs {h['name']}: "
                        f"{h['per_sample_core_s'] * 1e3:.1f} ms (err {h['max_err']:.1e}): "
                        f"{ratio:.2f}x", _yes(ratio >= 2.0), "" if ratio >= 2.0 else
                        "heyoka's batch mode advances 4 samples per SIMD Taylor step; f2bp's "
                        "lockstep dop853 evaluates the stages of all samples through the 4-wide "
                        "vectorised rhs, but each sample's stage combinations, error estimate "
                        "and step control stay scalar, and at order 2 they cost as much as the "
                        "vectorised rhs (docs/performance.md, section 9)"])
    return out


def rows(R: dict[str, Any]) -> list[list[str]]:
    """Every issue-15 row that the run's sections allow."""
    out: list[list[str]] = []
    hb = R.get("heyoka_best") or {}
    out += equal_accuracy_rows(hb)
    out += rhs_rows(hb)
    if R.get("orders"):
        out += per_op_row(R["orders"])
    if R.get("integrate"):
        out += cold_row(R["integrate"])
    out += ensemble_row(R.get("ensemble_dask"))
    return out
