"""Section 4: ensemble throughput, perturbed Didymos initial states over a few orbits."""

from __future__ import annotations

from typing import Any

import bench_common as bc
import numpy as np


def run(setup: bc.Setup, hy: Any, n_states: int, n_scipy: int, n_scipy_numpy: int,
        n_heyoka: int, tol: float = 1e-12) -> dict[str, Any]:
    from scipy.integrate import solve_ivp

    import f2bp_sym

    P = setup.params
    T = setup.period
    t_end = setup.orbits * T
    rng = np.random.default_rng(65803)
    Z0 = bc.perturbed_states(setup.z0, n_states, rng)
    t_eval = np.array([0.0, t_end])
    res: dict[str, Any] = {"n_states": n_states, "orbits": setup.orbits, "tol": tol,
                           "rows": []}

    f2bp_sym.simulate(Z0[0], P, t_eval, rtol=tol, atol=tol)  # library loaded, caches warm
    finals = np.empty((n_states, 21))
    bc.log(f"section 4: f2bp dop853, {n_states} states x {setup.orbits:g} orbits")
    secs, _ = bc.wall(lambda: [_f2bp_one(f2bp_sym, Z0[i], P, t_eval, tol, finals, i)
                               for i in range(n_states)])
    res["rows"].append({"name": "f2bp dop853 (C loop), Python loop over `simulate`",
                        "states": n_states, "measured": n_states, "wall": secs,
                        "orbits_per_s": n_states * setup.orbits / secs,
                        "extrapolated": False})
    bc.log(f"  {secs:.2f} s, {n_states * setup.orbits / secs:.0f} orbits/s")
    bc.log(f"section 4: f2bp dop853 simulate_batch, {n_states} states in one C call")
    secs, b = bc.wall(lambda: f2bp_sym.simulate_batch(Z0, P, t_eval, rtol=tol, atol=tol))
    res["rows"].append({"name": f"f2bp dop853, `simulate_batch` (all states in one C call, "
                                f"{b.path} path)",
                        "short": "f2bp simulate_batch",
                        "states": n_states, "measured": n_states, "wall": secs,
                        "orbits_per_s": n_states * setup.orbits / secs,
                        "extrapolated": False,
                        "max_diff_vs_f2bp": max(bc.block_rel_err(b.z[i, -1], finals[i])
                                                for i in range(n_states))})
    bc.log(f"  {secs:.2f} s, {n_states * setup.orbits / secs:.0f} orbits/s")
    bc.log(f"section 4: f2bp dop853 simulate_batch per-state path, {n_states} states")
    secs, b = bc.wall(lambda: f2bp_sym.simulate_batch(Z0, P, t_eval, rtol=tol, atol=tol,
                                                      lockstep=False))
    res["rows"].append({"name": "f2bp dop853, `simulate_batch(lockstep=False)` (one C call, "
                                "the states one after the other)",
                        "short": "f2bp simulate_batch per-state",
                        "states": n_states, "measured": n_states, "wall": secs,
                        "orbits_per_s": n_states * setup.orbits / secs,
                        "extrapolated": False,
                        "max_diff_vs_f2bp": max(bc.block_rel_err(b.z[i, -1], finals[i])
                                                for i in range(n_states))})
    bc.log(f"  {secs:.2f} s, {n_states * setup.orbits / secs:.0f} orbits/s")

    for backend, n in (("c", n_scipy), ("numpy", n_scipy_numpy)):
        if n <= 0:
            continue
        fin = np.empty((n, 21))

        def loop(backend=backend, n=n, fin=fin):
            for i in range(n):
                sol = solve_ivp(lambda t, y, b=backend: f2bp_sym.rhs(y, P, backend=b),
                                (0.0, t_end), Z0[i], method="DOP853", t_eval=t_eval,
                                rtol=tol, atol=tol)
                fin[i] = sol.y[:, -1]

        bc.log(f"section 4: solve_ivp DOP853 ({backend} RHS), {n} states")
        secs, _ = bc.wall(loop)
        diff = max(bc.block_rel_err(fin[i], finals[i]) for i in range(n))
        res["rows"].append({
            "name": f"solve_ivp DOP853 ({'C' if backend == 'c' else 'NumPy'} RHS), loop",
            "states": n_states, "measured": n, "wall": secs * n_states / n,
            "orbits_per_s": n * setup.orbits / secs, "extrapolated": n < n_states,
            "max_diff_vs_f2bp": diff,
            "short": f"solve_ivp ({'C' if backend == 'c' else 'NumPy'} RHS)"})
        bc.log(f"  {secs:.2f} s for {n}, {n * setup.orbits / secs:.1f} orbits/s")

    if hy is not None and n_heyoka > 0:
        res["rows"] += _heyoka_rows(hy, setup, Z0, finals, n_heyoka, t_end, tol)
    return res


def _f2bp_one(f2bp_sym, z0, P, t_eval, tol, finals, i):
    finals[i] = f2bp_sym.simulate(z0, P, t_eval, rtol=tol, atol=tol).z[-1]


def _heyoka_rows(hy, setup, Z0, finals, n, t_end, tol) -> list[dict[str, Any]]:
    import bench_heyoka as bh

    spec = bh.load_spec()
    scale = bh.block_scale(setup.z0)
    system = bh.ode_system(hy, spec, scale)
    p = setup.params.vector
    rows = []
    W = Z0[:n] / scale
    # one scalar integrator, reset for every state
    ta = bh.taylor(hy, system, W[0], p, tol)
    fin = np.empty((n, 21))

    def scalar_loop():
        for i in range(n):
            ta.time = 0.0
            ta.state[:] = W[i]
            ta.propagate_until(t_end)
            fin[i] = ta.state * scale

    bc.log(f"section 4: heyoka scaled tol={tol:g}, scalar integrator, {n} states")
    secs, _ = bc.wall(scalar_loop)
    diff = max(bc.block_rel_err(fin[i], finals[i]) for i in range(n))
    rows.append({"name": f"heyoka taylor_adaptive (scaled, tol={tol:g}), loop",
                 "short": "heyoka scalar",
                 "states": Z0.shape[0], "measured": n, "wall": secs * Z0.shape[0] / n,
                 "orbits_per_s": n * setup.orbits / secs, "extrapolated": True,
                 "max_diff_vs_f2bp": diff})
    bc.log(f"  {secs:.2f} s, {n * setup.orbits / secs:.1f} orbits/s")
    # batch mode (SIMD), as heyoka's docs recommend for ensembles
    bs = hy.recommended_simd_size()
    nb = n - n % bs
    if nb >= bs:
        tab = hy.taylor_adaptive_batch(system, np.ascontiguousarray(W[:bs].T),
                                       pars=np.repeat(p[:, None], bs, axis=1), tol=tol,
                                       compact_mode=True)
        finb = np.empty((nb, 21))

        def batch_loop():
            for j in range(0, nb, bs):
                tab.set_time(np.zeros(bs))
                tab.state[:] = W[j:j + bs].T
                tab.propagate_until(t_end)
                finb[j:j + bs] = (tab.state.T * scale)

        bc.log(f"section 4: heyoka batch mode (batch size {bs}), {nb} states")
        secs, _ = bc.wall(batch_loop)
        diff = max(bc.block_rel_err(finb[i], finals[i]) for i in range(nb))
        rows.append({"name": f"heyoka taylor_adaptive_batch (batch {bs}, scaled, tol={tol:g})",
                     "short": "heyoka batch mode",
                     "states": Z0.shape[0], "measured": nb, "wall": secs * Z0.shape[0] / nb,
                     "orbits_per_s": nb * setup.orbits / secs, "extrapolated": True,
                     "max_diff_vs_f2bp": diff})
        bc.log(f"  {secs:.2f} s, {nb * setup.orbits / secs:.1f} orbits/s")
    return rows
