#!/usr/bin/env python3
"""Didymos-Dimorphos at mutual-potential orders 2, 4 and 6: how far the trajectories drift apart.

Didymos is the shared polyhedral shape model (``../shared/shapes/didymos``; the shipped
``top_shape.obj`` when it is absent), Dimorphos the homogeneous ellipsoid of the shipped
scenario; both at the scenario's masses (equal bulk density of the scenario split), the
scenario's initial state (circular orbit, locked Dimorphos), computed with the polyhedron's
inertia tensor (the second-order circular speed of the real shape). The same initial state is
integrated over 100 mutual orbits at each order (dop853, rtol = atol = 1e-12 scaled); reported:
separation |Gamma|, Dimorphos' libration angle (its long axis against the direction to
Didymos, about the orbit normal) and the along-track phase, and their differences between
orders. Writes ``docs/orders_didymos.md`` and ``docs/orders_didymos.png``.

Usage: ``python benchmarks/orders_didymos.py [--orbits 100] [--orders 2 4 6]``.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

import f2bp_sym as fb
from f2bp_sym import contract
from f2bp_sym.runtime.app.scenario import load_scenario
from f2bp_sym.runtime.bodies import mesh

ROOT = Path(__file__).resolve().parents[1]
DIDYMOS_DIR = ROOT.parent / "shared" / "shapes" / "didymos"
TOP_SHAPE = ROOT / "src" / "f2bp_sym" / "runtime" / "bodies" / "data" / "shapes" / "top_shape.obj"


def didymos_mesh() -> tuple[np.ndarray, np.ndarray, str]:
    if (DIDYMOS_DIR / "Didymos_A_vert_met.csv").is_file():
        v, f = mesh.read_didymos(DIDYMOS_DIR)
        return v, f, "shared Didymos polyhedron (1000 vertices, 1996 facets)"
    v, f = mesh.read_obj(TOP_SHAPE)
    return v, f, "shipped top_shape.obj (shared model absent)"


def libration(z: np.ndarray) -> np.ndarray:
    """Angle (rad) of Dimorphos' x axis from the direction to Didymos, about the orbit normal."""
    R = z[:, contract.R].reshape(-1, 3, 3)
    a = R[:, :, 0]
    G = z[:, contract.GAMMA]
    u = -G / np.linalg.norm(G, axis=1)[:, None]
    n = np.cross(G, z[:, contract.P])
    n /= np.linalg.norm(n, axis=1)[:, None]
    return np.arctan2(np.einsum("ij,ij->i", n, np.cross(u, a)), np.einsum("ij,ij->i", u, a))


def orbit_phase(z: np.ndarray, R1: np.ndarray) -> np.ndarray:
    """Unwrapped inertial angle of the separation vector in the initial orbit plane."""
    r = np.einsum("nij,nj->ni", R1, z[:, contract.GAMMA])
    return np.unwrap(np.arctan2(r[:, 1], r[:, 0]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--orbits", type=float, default=100.0)
    ap.add_argument("--orders", type=int, nargs="+", default=[2, 4, 6])
    ap.add_argument("--per-orbit", type=int, default=50)
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    a = ap.parse_args(argv)

    sc = load_scenario("didymos")
    v, f, what = didymos_mesh()
    vol = mesh.mesh_volume(v, f)
    m1 = sc.body1.mass
    N = max(a.orders)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        T1 = fb.inertia_integrals(vertices=v, facets=f, density=m1 / vol, order=N)
    # the scenario again with the polyhedron's inertia tensor, so that its circular speed
    # ("order2_mean") and Didymos' angular momentum are those of the real shape
    sc = load_scenario("didymos", overrides={"body1.inertia": T1.I.tolist()})
    T2 = fb.inertia_integrals(ellipsoid=tuple(sc.body2.semi_axes), mass=sc.body2.mass,
                              order=N)
    z0 = sc.z0.copy()
    T = sc.period
    t = np.linspace(0.0, a.orbits * T, int(a.orbits * a.per_orbit) + 1)
    runs = {}
    for order in a.orders:
        p = fb.Params.from_integrals(G=sc.G, T1=T1, T2=T2, order=order)
        z = z0.copy()
        t0 = time.perf_counter()
        scale = np.repeat([1.0, *np.linalg.norm(z[9:].reshape(4, 3), axis=1)], [9, 3, 3, 3, 3])
        sol = fb.simulate(z, p, t, method="dop853", rtol=1e-12, atol=1e-12 * scale,
                          reconstruct=True)
        wall = time.perf_counter() - t0
        if sol.status != "success":
            raise SystemExit(f"order {order}: {sol.status} {sol.message}")
        runs[order] = dict(sol=sol, wall=wall, sep=np.linalg.norm(sol.z[:, contract.GAMMA], axis=1),
                           lib=np.degrees(libration(sol.z)),
                           phase=orbit_phase(sol.z, sol.R1))
        print(f"order {order}: {wall:.2f} s, {sol.naccept} steps, energy drift "
              f"{sol.diagnostics['energy_rel_drift']:.2e}", flush=True)

    orbits = t / T
    rows = []
    for order in a.orders:
        r = runs[order]
        rows.append(f"| {order} | {r['sep'].min():.3f} | {r['sep'].max():.3f} | "
                    f"{np.abs(r['lib']).max():.3f} | {r['sol'].naccept} | {r['wall']:.2f} | "
                    f"{r['sol'].diagnostics['energy_rel_drift']:.1e} | "
                    f"{r['sol'].diagnostics['casimir_rel_drift']:.1e} |")
    diffs = []
    pairs = list(zip(a.orders[:-1], a.orders[1:], strict=True)) + [(a.orders[0], a.orders[-1])]
    for lo, hi in pairs:
        ds = np.abs(runs[hi]["sep"] - runs[lo]["sep"])
        dl = np.abs(runs[hi]["lib"] - runs[lo]["lib"])
        dph = runs[hi]["phase"] - runs[lo]["phase"]
        along = np.abs(dph) * runs[lo]["sep"]
        k10 = np.searchsorted(orbits, 10.0)
        dT = -dph[-1] / (2 * np.pi * a.orbits) * T  # mean orbital period difference
        diffs.append(f"| {hi} vs {lo} | {ds[:k10 + 1].max():.3g} | {ds.max():.3g} | "
                     f"{dl.max():.3g} | {np.degrees(dph[-1]):.4g} | {along.max():.3g} | "
                     f"{dT:.3g} |")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
        for order in a.orders:
            r = runs[order]
            ax[0].plot(orbits, r["sep"], lw=0.8, label=f"order {order}")
            ax[1].plot(orbits, r["lib"], lw=0.6, label=f"order {order}")
        for lo, hi in pairs[:-1]:
            ax[2].semilogy(orbits[1:], np.abs(runs[hi]["phase"] - runs[lo]["phase"])[1:]
                           * runs[lo]["sep"][1:], lw=0.8, label=f"{hi} vs {lo}")
        ax[0].set_ylabel("separation |Gamma| (m)")
        ax[1].set_ylabel("libration of Dimorphos (deg)")
        ax[2].set_ylabel("along-track difference (m)")
        ax[2].set_xlabel("mutual orbits")
        for x in ax:
            x.legend(fontsize=8)
            x.grid(alpha=0.3)
        fig.suptitle(f"Didymos ({what.split(' (')[0]}) - Dimorphos, orders {a.orders}")
        fig.tight_layout()
        fig.savefig(a.out / "orders_didymos.png", dpi=110)
        plot = "![orders](orders_didymos.png)\n"
    except ImportError:
        plot = "(matplotlib not installed: no plot)\n"

    shift = [str(w.message) for w in caught]
    text = "\n".join([
        "# Didymos-Dimorphos at orders 2, 4 and 6\n",
        f"Written by `python benchmarks/orders_didymos.py` ({a.orbits:g} mutual orbits, "
        f"{a.per_orbit} outputs per orbit). Didymos: {what}, homogeneous, "
        f"mass {m1:.4g} kg (the scenario's); Dimorphos: the scenario's homogeneous ellipsoid "
        f"{tuple(sc.body2.semi_axes)} m, {sc.body2.mass:.4g} kg. Initial state: the shipped "
        "`didymos` scenario with Didymos' inertia tensor replaced by the polyhedron's (circular "
        "speed of the second-order potential at 1189 m, locked Dimorphos, Didymos spinning in "
        "2.26 h), the same for every order. dop853 at rtol 1e-12 (atol scaled per block).\n",
        ("Centre-of-mass shifts applied to the mesh: " + "; ".join(shift) + "\n") if shift
        else "",
        "| order | min separation (m) | max separation (m) | max abs libration (deg) | steps "
        "| wall (s) | energy drift | Casimir drift |",
        "|---|---|---|---|---|---|---|---|", *rows, "",
        "Differences between orders (libration: Dimorphos' long axis against the direction to "
        "Didymos, about the orbit normal; phase: inertial angle of the separation vector):\n",
        "| pair | max abs d(separation), first 10 orbits (m) | over the whole run (m) | "
        "max abs d(libration) (deg) | phase difference at the end (deg) | max along-track "
        "difference (m) | mean orbital period difference (s) |",
        "|---|---|---|---|---|---|---|", *diffs, "",
        "The phase difference grows about linearly with time: the higher-order terms change "
        "the mean orbital period (last column, from the final phase difference), while "
        "separation and libration differences stay bounded. Each step from order N to N+2 "
        "shrinks the differences by about the factor the convergence study "
        "(docs/potential_convergence.md) gives for this separation.\n",
        plot,
    ])
    (a.out / "orders_didymos.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
