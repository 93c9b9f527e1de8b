"""Convergence of the order-N mutual potential against the exact potential (issue 5).

For N = 2..6 the symbolic series ``V_N`` of :func:`f2bp_sym.derivation.potential.mutual_potential`
(reduced form: R1 = Id, R2 = R, r = Gamma) and its partials ``dV_N/dGamma``, ``dV_N/dR``
(``sympy.diff``, R as a free 3x3 matrix) are lambdified (``modules="numpy", cse=True``) and
evaluated with the numeric inertia integrals of two test pairs:

* two irregular clouds of 30 random point masses (fixed seed); exact = pairwise sum
  (:func:`f2bp_sym.runtime.bodies.exact_potential.mutual_potential`);
* the shipped Didymos-like ``top_shape.obj`` and Dimorphos-like ``ellipsoid.obj`` (homogeneous
  polyhedra, density 2170 kg/m^3, SI units); exact = body 1's closed-form polyhedron field
  (Werner & Scheeres 1997) integrated over body 2 with the tetrahedral Gauss rule of
  :func:`f2bp_sym.runtime.bodies.quadrature.polyhedron_quadrature`, refined until it settles, and
  cross-checked at the real separation against the converged double quadrature of
  :func:`f2bp_sym.runtime.bodies.exact_potential.converged_potential`.

Errors (relative): V, the force ``dV/dGamma`` (vector error / norm) and the torque on body 2
``tau2 = -vee(R^T dV/dR - (dV/dR)^T R)`` (body-2 frame; vector error / norm).

Writes ``docs/potential_convergence.md`` and ``docs/potential_convergence.png``.
Run: ``.venv/bin/python benchmarks/potential_convergence.py [--max-order 6] [--no-plot]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sp

from f2bp_sym.definitions import state as s
from f2bp_sym.definitions.algebra import norm_to_sqrt
from f2bp_sym.derivation.potential import mutual_potential as series_potential
from f2bp_sym.derivation.system import bodies
from f2bp_sym.runtime.bodies import exact_potential as ep
from f2bp_sym.runtime.bodies import mesh as _mesh
from f2bp_sym.runtime.bodies.quadrature import polyhedron_quadrature
from f2bp_sym.runtime.bodies.shapes import (
    InertiaIntegrals,
    inertia_integrals,
    monomials,
)

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
DIDYMOS_DIR = ROOT.parent / "shared" / "shapes" / "didymos"
G_SI = 6.67430e-11
DENSITY = 2170.0
SEED = 20240605
CLOUD_FACTORS = (1.1, 1.5, 2.0, 3.0, 5.0)  # |Gamma| / (r1 + r2) for the point clouds
DIDYMOS_SEPARATIONS = (1189.0, 900.0, 700.0, 600.0)  # m; plus "near contact" (see main)
NEAR_CONTACT_FACTOR = 1.02  # near contact: 1.02 x the sum of the circumscribing radii


# --------------------------------------------------------------------------------------------
# the symbolic series, lambdified
# --------------------------------------------------------------------------------------------


def series_symbols(order: int) -> list[sp.Symbol]:
    """Arguments of the lambdified series: R (9, row-major), Gamma (3), G, m1, m2, I1 and I2
    (upper triangles, 6 each), T1 then T2 of degrees 3..order (contract order)."""
    args = list(s.R) + list(s.Gamma) + [s.G, s.m1, s.m2]
    for I in (s.I1, s.I2):
        args += [I[i, j] for i in range(3) for j in range(i, 3)]
    for body in (1, 2):
        for n in range(3, order + 1):
            args += [s.integral_symbol(body, e) for e in s.integral_exponents(n)]
    return args


def series_values(
    order: int, T1: InertiaIntegrals, T2: InertiaIntegrals, Gamma, R, G: float
) -> list[float]:
    """Numeric arguments matching :func:`series_symbols`."""
    vals = list(np.asarray(R, float).reshape(-1)) + list(np.asarray(Gamma, float))
    vals += [G, T1.mass, T2.mass]
    for T in (T1, T2):
        vals += [T.I[i, j] for i in range(3) for j in range(i, 3)]
    for T in (T1, T2):
        vals += list(T.vector(order))
    return [float(v) for v in vals]


@dataclass
class Series:
    """``V_N`` and its partials as one lambdified function; ``times`` in seconds per stage."""

    order: int
    func: object
    with_R: bool
    times: dict = field(default_factory=dict)
    count_ops: int = 0

    def __call__(self, T1, T2, Gamma, R, G: float):
        """(V, dV/dGamma (3,), dV/dR (3, 3) or None)."""
        out = self.func(*series_values(self.order, T1, T2, Gamma, R, G))
        V = float(out[0])
        dG = np.array([float(x) for x in out[1:4]])
        dR = np.array([float(x) for x in out[4:13]]).reshape(3, 3) if self.with_R else None
        return V, dG, dR


def build_series(order: int, *, with_R: bool = True) -> Series:
    """Symbolic V_N, sympy.diff partials (Gamma, and R if ``with_R``), lambdify; timed."""
    times = {}
    t0 = time.perf_counter()
    b1, b2 = bodies()
    V = series_potential(order, b1, b2, s.G, sp.eye(3), s.R, s.Gamma)
    times["V"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    outs = [V] + [sp.diff(V, g) for g in s.Gamma]
    if with_R:
        outs += [sp.diff(V, r) for r in s.R]
    times["diff"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    outs = [norm_to_sqrt(e) for e in outs]
    func = sp.lambdify(series_symbols(order), outs, modules="numpy", cse=True)
    times["lambdify"] = time.perf_counter() - t0
    times["total"] = times["V"] + times["diff"] + times["lambdify"]
    return Series(order, func, with_R, times, int(sp.count_ops(V)))


def torque2_from_dVdR(R, dVdR) -> np.ndarray:
    """Torque on body 2 in its own frame, ``-vee(R^T dV/dR - (dV/dR)^T R)``."""
    R = np.asarray(R, float)
    return -ep.vee(R.T @ dVdR - dVdR.T @ R)


def relative_errors(series_out, V, dVdG, tau2, R) -> tuple[float, float, float]:
    """Relative errors of V, the force (vector) and the torque on body 2 (vector)."""
    Vn, dGn, dRn = series_out
    eV = abs(Vn - V) / abs(V)
    eF = float(np.linalg.norm(dGn - dVdG) / np.linalg.norm(dVdG))
    eT = float(np.linalg.norm(torque2_from_dVdR(R, dRn) - tau2) / np.linalg.norm(tau2))
    return eV, eF, eT


# --------------------------------------------------------------------------------------------
# test bodies
# --------------------------------------------------------------------------------------------


def legendre_partial_sums(x1, m1, x2, m2, Gamma, R, G: float, order: int):
    """Independent evaluation of the truncated series for point clouds: with d = R y - x,
    ``1/|Gamma + d| = sum_n |d|^n P_n(c) / |Gamma|^(n+1)``, ``c = -Gamma.d / (|Gamma| |d|)``, the
    degree-n part of the Taylor series.  Returns, for N = 0..order, ``(V_N, dV_N/dGamma,
    dV_N/dR)`` (Legendre derivatives by P'_(n+1) = P'_(n-1) + (2n + 1) P_n)."""
    Gamma = np.asarray(Gamma, float)
    d = (x2 @ np.asarray(R).T)[None, :, :] - x1[:, None, :]  # (n1, n2, 3)
    w = -G * m1[:, None] * m2[None, :]
    g = float(np.linalg.norm(Gamma))
    rho = np.linalg.norm(d, axis=2)
    c = -(d @ Gamma) / (g * rho)
    dc_dG = -d / (g * rho)[..., None] - (c[..., None] * Gamma) / g**2
    dc_dd = -Gamma / (g * rho)[..., None] - c[..., None] * d / (rho**2)[..., None]
    P, Pm = np.ones_like(c), np.zeros_like(c)  # P_n, P_(n-1)
    dP, dPm = np.zeros_like(c), np.zeros_like(c)  # P'_n, P'_(n-1)
    V, dG, dd = 0.0, np.zeros(3), np.zeros_like(d)
    out = []
    for n in range(order + 1):
        scale = rho**n / g ** (n + 1)
        tn = scale * P
        V += float(np.sum(w * tn))
        dG += np.einsum("ij,ijk->k", w, -(n + 1) * tn[..., None] * Gamma / g**2)
        dG += np.einsum("ij,ijk->k", w * scale * dP, dc_dG)
        dd += (w * n * tn / rho**2)[..., None] * d + (w * scale * dP)[..., None] * dc_dd
        out.append((V, dG.copy(), np.einsum("ija,jb->ab", dd, x2)))
        P, Pm, dP, dPm = ((2 * n + 1) * c * P - n * Pm) / (n + 1), P, dPm + (2 * n + 1) * P, dP
    return out


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A random proper rotation (QR of a Gaussian matrix, sign-fixed)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def random_unit(rng: np.random.Generator) -> np.ndarray:
    u = rng.normal(size=3)
    return u / np.linalg.norm(u)


def point_clouds(seed: int = SEED, n: int = 30):
    """Two irregular clouds (points about their centres of mass, masses): body 1 stretched
    (1.0, 0.7, 0.5), body 2 smaller (0.5, 0.4, 0.3); masses uniform in [0.2, 1.8]."""
    rng = np.random.default_rng(seed)
    out = []
    for scale in ((1.0, 0.7, 0.5), (0.5, 0.4, 0.3)):
        x = rng.uniform(-1, 1, size=(n, 3)) * np.array(scale)
        m = rng.uniform(0.2, 1.8, size=n)
        out.append((x - (m @ x) / m.sum(), m))
    return out


class PolyhedronField:
    """Exact field of a homogeneous polyhedron (Werner & Scheeres 1997, Celest. Mech. 65, 313).

    ``phi(p) = -G rho int dV / |p - x|`` (potential energy per unit mass) and its gradient, via
    ``U = G rho / 2 sum_f (r.n_f) [sum_{e in f} (r_e.n_fe) L_e - (r.n_f) w_f]`` and
    ``grad U = -G rho sum_f n_f [sum_{e in f} (r_e.n_fe) L_e - (r.n_f) w_f]`` (r from p to the
    facet, n_fe the outward in-plane edge normal, L_e = ln((a+b+e)/(a+b-e)), w_f the signed solid
    angle); the per-facet edge sum is the usual edge-dyad sum split between the two facets.
    """

    def __init__(self, vertices, facets, density: float, G: float):
        v = np.asarray(vertices, float)
        f = np.asarray(facets)
        self.P = [v[f[:, k]] for k in range(3)]  # (F, 3) each
        n = np.cross(self.P[1] - self.P[0], self.P[2] - self.P[0])
        self.n = n / np.linalg.norm(n, axis=1)[:, None]
        self.edge_len = []
        self.edge_n = []
        for k in range(3):
            e = self.P[(k + 1) % 3] - self.P[k]
            self.edge_len.append(np.linalg.norm(e, axis=1))
            en = np.cross(e, self.n)
            self.edge_n.append(en / np.linalg.norm(en, axis=1)[:, None])
        self.Grho = G * density

    def __call__(self, p, chunk: int = 128) -> tuple[np.ndarray, np.ndarray]:
        p = np.atleast_2d(np.asarray(p, float))
        phi = np.empty(p.shape[0])
        grad = np.empty((p.shape[0], 3))
        for i0 in range(0, p.shape[0], chunk):
            q = p[i0 : i0 + chunk, None, :]
            r = [Pk[None, :, :] - q for Pk in self.P]  # (c, F, 3)
            d = [np.sqrt(np.einsum("cfk,cfk->cf", rk, rk)) for rk in r]
            S = 0.0
            for k in range(3):
                a, b, e = d[k], d[(k + 1) % 3], self.edge_len[k][None, :]
                L = np.log((a + b + e) / (a + b - e))
                S = S + np.einsum("cfk,fk->cf", r[k], self.edge_n[k]) * L
            num = np.einsum("cfk,cfk->cf", r[0], np.cross(r[1], r[2]))
            den = (
                d[0] * d[1] * d[2]
                + d[0] * np.einsum("cfk,cfk->cf", r[1], r[2])
                + d[1] * np.einsum("cfk,cfk->cf", r[2], r[0])
                + d[2] * np.einsum("cfk,cfk->cf", r[0], r[1])
            )
            w = 2.0 * np.arctan2(num, den)
            rn = np.einsum("cfk,fk->cf", r[0], self.n)
            bracket = S - rn * w
            phi[i0 : i0 + chunk] = -0.5 * self.Grho * np.sum(rn * bracket, axis=1)
            grad[i0 : i0 + chunk] = self.Grho * bracket @ self.n
        return phi, grad


def hybrid_exact(field1: PolyhedronField, cloud2, Gamma, R):
    """V, dV/dGamma, dV/dR, torque2 with body 1 exact and body 2 a quadrature cloud."""
    y, w = cloud2
    phi, grad = field1(y @ np.asarray(R).T + Gamma)
    V = float(w @ phi)
    dVdG = w @ grad
    dVdR = (grad * w[:, None]).T @ y
    return V, dVdG, dVdR, torque2_from_dVdR(R, dVdR)


# --------------------------------------------------------------------------------------------
# the runs
# --------------------------------------------------------------------------------------------


@dataclass
class CaseResult:
    name: str
    labels: list[str]  # one per separation
    rho: list[float]  # (r1 + r2) / |Gamma|
    orders: list[int]
    err: dict  # quantity -> array (n_sep, n_orders)
    notes: list[str] = field(default_factory=list)


def run_point_clouds(series: dict[int, Series]) -> CaseResult:
    (x1, m1), (x2, m2) = point_clouds()
    rng = np.random.default_rng(SEED + 1)
    R, u = random_rotation(rng), random_unit(rng)
    orders = sorted(series)
    T1 = inertia_integrals(points=x1, masses=m1, order=max(orders))
    T2 = inertia_integrals(points=x2, masses=m2, order=max(orders))
    r1 = float(np.max(np.linalg.norm(x1, axis=1)))
    r2 = float(np.max(np.linalg.norm(x2, axis=1)))
    err = {q: np.zeros((len(CLOUD_FACTORS), len(orders))) for q in ("V", "force", "torque")}
    labels, rho = [], []
    ident = [0.0] * len(orders)  # series vs Legendre partial sums, max over separations
    for i, k in enumerate(CLOUD_FACTORS):
        Gamma = k * (r1 + r2) * u
        ex = ep.mutual_potential(x1, m1, x2, m2, Gamma, R, G=1.0)
        tau = torque2_from_dVdR(R, ex.dV_dR)
        assert np.allclose(tau, ex.torque2, rtol=1e-10, atol=1e-14 * np.abs(ex.V))
        labels.append(f"{k:g} (r1+r2) = {k * (r1 + r2):.3f}")
        rho.append(1.0 / k)
        leg = legendre_partial_sums(x1, m1, x2, m2, Gamma, R, 1.0, max(orders))
        for j, N in enumerate(orders):
            out = series[N](T1, T2, Gamma, R, 1.0)
            e = relative_errors(out, ex.V, ex.dV_dGamma, tau, R)
            for q, val in zip(("V", "force", "torque"), e, strict=True):
                err[q][i, j] = val
            lv = np.concatenate([[leg[N][0]], leg[N][1], leg[N][2].ravel()])
            sv = np.concatenate([[out[0]], out[1], out[2].ravel()])
            scale = np.array([abs(ex.V)] + [np.linalg.norm(ex.dV_dGamma)] * 3 + [abs(ex.V)] * 9)
            ident[j] = max(ident[j], float(np.max(np.abs(sv - lv) / scale)))
    # control: body 1 shrunk to a near point mass (6-point star, size 1e-4): the torque on body
    # 2 then has no J1-J2 coupling and its error must fall order by order
    star = (np.vstack([np.eye(3), -np.eye(3)]) * 1e-4, np.full(6, m1.sum() / 6))
    Ts = inertia_integrals(points=star[0], masses=star[1], order=max(orders))
    ctrl = []
    for k in (3.0, 5.0):
        Gamma = k * (r1 + r2) * u
        ex = ep.mutual_potential(*star, x2, m2, Gamma, R, G=1.0)
        tau = torque2_from_dVdR(R, ex.dV_dR)
        e = [
            relative_errors(series[N](Ts, T2, Gamma, R, 1.0), ex.V, ex.dV_dGamma, tau, R)[2]
            for N in orders
        ]
        pairs = zip(orders, e, strict=True)
        ctrl.append(f"{k:g} (r1+r2): " + ", ".join(f"N={N} {x:.1e}" for N, x in pairs))
    notes = [
        f"30 + 30 random point masses (seed {SEED}), G = 1; circumscribing radii about the "
        f"centres of mass r1 = {r1:.4f}, r2 = {r2:.4f}; masses {m1.sum():.4f}, {m2.sum():.4f}.",
        "Exact: pairwise sum (f2bp_sym.runtime.bodies.exact_potential.mutual_potential), exact to "
        "rounding.",
        "",
        "Identity check of the series itself: [V_N, dV_N/dGamma, dV_N/dR] against the "
        "independent Legendre partial sums of the pairwise kernel (`legendre_partial_sums`; "
        "scaled by |V|, |dV/dGamma|, |V|), max over the separations: "
        + ", ".join(f"N={N} {x:.1e}" for N, x in zip(orders, ident, strict=True))
        + ". So the truncation error of the symbolic series is that of the multipole series "
        "itself (no wrong terms), including where it is not monotone in N.",
        "",
        "Control for the torque: with body 1 replaced by a near point mass of the same mass "
        "(6-point star of size 1e-4), the relative torque error on body 2 is "
        + "; ".join(ctrl)
        + ". (With the real body 1 the degree-4 term coupling J1 and J2 is comparable to the "
        "degree-3 term m1 T2 at these separations, so the torque error need not fall from N = 2 "
        "to N = 3.)",
    ]
    return CaseResult("point clouds", labels, rho, orders, err, notes)


def run_polyhedra(
    name: str,
    body1: tuple[np.ndarray, np.ndarray, str],
    body2: tuple[np.ndarray, np.ndarray, str],
    series: dict[int, Series],
    *,
    seed: int,
    cross_check: bool = True,
) -> CaseResult:
    """Two homogeneous polyhedra ``(vertices, facets, label)`` at the Didymos separations."""
    orders = sorted(series)
    (v1, f1, lab1), (v2, f2, lab2) = body1, body2
    T1 = inertia_integrals(vertices=v1, facets=f1, density=DENSITY, order=max(orders))
    T2 = inertia_integrals(vertices=v2, facets=f2, density=DENSITY, order=max(orders))
    v1c = v1 - T1.com  # about the centre of mass, as the integrals and the quadrature
    r1 = float(np.max(np.linalg.norm(v1c, axis=1)))
    r2 = float(np.max(np.linalg.norm(v2 - T2.com, axis=1)))
    field1 = PolyhedronField(v1c, f1, DENSITY, G_SI)
    rng = np.random.default_rng(seed)
    R, u = random_rotation(rng), random_unit(rng)
    seps = list(DIDYMOS_SEPARATIONS) + [NEAR_CONTACT_FACTOR * (r1 + r2)]
    err = {q: np.zeros((len(seps), len(orders))) for q in ("V", "force", "torque")}
    labels, rho, conv_rows = [], [], []
    clouds = {n: polyhedron_quadrature(v2, f2, n=n, density=DENSITY) for n in (2, 3, 4, 5)}
    for i, D in enumerate(seps):
        Gamma = D * u
        t0 = time.perf_counter()
        prev, levels = None, []
        for n in (2, 3, 4, 5):
            V, dG, dR, tau = hybrid_exact(field1, clouds[n], Gamma, R)
            if prev is not None:
                levels.append(
                    (
                        n,
                        abs(V - prev[0]) / abs(V),
                        np.linalg.norm(dG - prev[1]) / np.linalg.norm(dG),
                        np.linalg.norm(tau - prev[3]) / np.linalg.norm(tau),
                    )
                )
            prev = (V, dG, dR, tau)
        t_ex = time.perf_counter() - t0
        gap = min_gap(v1c, v2 - T2.com, Gamma, R)
        conv_rows.append((D, gap, levels[-2], levels[-1], t_ex))
        labels.append(f"{D:.0f} m" + (" (near contact)" if i == len(seps) - 1 else ""))
        rho.append((r1 + r2) / D)
        V, dG, dR, tau = prev
        for j, N in enumerate(orders):
            e = relative_errors(series[N](T1, T2, Gamma, R, G_SI), V, dG, tau, R)
            for q, val in zip(("V", "force", "torque"), e, strict=True):
                err[q][i, j] = val
    odd = max(abs(T1[m]) for m in monomials(3)) / (T1.mass * r1**3)
    odd2 = max(abs(T2[m]) for m in monomials(3)) / (T2.mass * r2**3)
    notes = [
        f"{lab1} ({len(f1)} facets) + {lab2} ({len(f2)} facets), density "
        f"{DENSITY:g} kg/m^3, G = {G_SI:g}; masses {T1.mass:.5g} kg, {T2.mass:.5g} kg; "
        f"circumscribing radii about the centres of mass r1 = {r1:.1f} m, r2 = {r2:.1f} m "
        f"(sum {r1 + r2:.1f} m; near contact = {NEAR_CONTACT_FACTOR:g} x the sum = "
        f"{seps[-1]:.1f} m). Largest third-degree integral / (m r^3): body 1 {odd:.1e}, "
        f"body 2 {odd2:.1e}.",
        "",
        "Exact: body 1 by the closed-form polyhedron field (Werner & Scheeres), body 2 by the "
        "tetrahedral Gauss rule (polyhedron_quadrature, n = 2..5, i.e. "
        f"{len(f2)} n^3 points, moments exact to degree 2n - 1). Reference = n = 5; its error is "
        "below the relative change n = 4 -> 5 (the change 3 -> 4 is 1e2 to 1e4 times larger: "
        "geometric convergence). Vertex gap: smallest distance between the vertices of the two "
        "placed bodies (an upper bound of the surface gap).",
        "",
        "| separation | vertex gap [m] | change 3->4: V, force, torque | change 4->5: V, force, "
        "torque | time [s] |",
        "|---|---|---|---|---|",
    ]
    for D, gap, l4, l5, t_ex in conv_rows:
        c4 = ", ".join(f"{x:.1e}" for x in l4[1:])
        c5 = ", ".join(f"{x:.1e}" for x in l5[1:])
        notes.append(f"| {D:.1f} m | {gap:.1f} | {c4} | {c5} | {t_ex:.1f} |")
    if cross_check:
        notes += ["", cross_check_quadrature(field1, clouds, v1, f1, v2, f2, seps[0] * u, R)]
    return CaseResult(name, labels, rho, orders, err, notes)


def min_gap(v1, v2, Gamma, R) -> float:
    """Smallest distance between the vertices of body 2 (placed) and those of body 1 (an upper
    bound of the surface gap, to show how close 'near contact' is)."""
    y = v2 @ np.asarray(R).T + Gamma
    d = np.linalg.norm(y[:, None, :] - v1[None, :, :], axis=2)
    return float(d.min())


def cross_check_quadrature(field1, clouds, v1, f1, v2, f2, Gamma, R) -> str:
    """The hybrid reference vs the double quadrature of exact_potential.converged_potential at
    the real separation (both bodies as Gauss clouds, n = 2 -> 3)."""
    t0 = time.perf_counter()
    res = ep.converged_potential(
        dict(vertices=v1, facets=f1, density=DENSITY),
        dict(vertices=v2, facets=f2, density=DENSITY),
        Gamma,
        R,
        G=G_SI,
        n_start=2,
        n_max=3,
    )
    t = time.perf_counter() - t0
    V, dG, _, tau = hybrid_exact(field1, clouds[5], Gamma, R)
    tq = torque2_from_dVdR(R, res.dV_dR)
    hist = ", ".join(f"n={h[0]}: change {h[3]:.1e}" for h in res.info["history"][1:])
    return (
        f"Cross-check at {np.linalg.norm(Gamma):.0f} m against "
        f"`exact_potential.converged_potential` (double tetrahedral quadrature, n = 2 -> 3, "
        f"{res.npairs:.2e} pairs, {t:.0f} s; its own convergence: {hist}; "
        f"converged={res.info['converged']} at rtol 1e-10): relative differences to the "
        f"reference V {abs(res.V - V) / abs(V):.1e}, force "
        f"{np.linalg.norm(res.dV_dGamma - dG) / np.linalg.norm(dG):.1e}, torque "
        f"{np.linalg.norm(tq - tau) / np.linalg.norm(tau):.1e}. The double quadrature converges "
        "slowly (body 1's cones from the centre of mass to each facet are ~400 m long, close to "
        "the separation), hence the hybrid reference."
    )


# --------------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------------


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores (shared with other jobs), Python "
        f"{platform.python_version()}, SymPy {sp.__version__}, NumPy {np.__version__}"
    )


def table(case: CaseResult, q: str) -> list[str]:
    head = "| separation | rho | " + " | ".join(f"N={N}" for N in case.orders) + " |"
    lines = [head, "|---|---|" + "---|" * len(case.orders)]
    for i, lab in enumerate(case.labels):
        vals = " | ".join(f"{x:.2e}" for x in case.err[q][i])
        lines.append(f"| {lab} | {case.rho[i]:.3f} | {vals} |")
    return lines


def monotone(case: CaseResult) -> list[str]:
    """Where the error fails to fall from one order to the next (equal within 1e-6 counts as
    'unchanged', e.g. N = 2 -> 3 for centrally symmetric bodies)."""
    out = []
    for q in ("V", "force", "torque"):
        rises, flats = [], []
        for i, lab in enumerate(case.labels):
            e = case.err[q][i]
            for j in range(len(e) - 1):
                step = f"{lab}: N={case.orders[j]}->{case.orders[j + 1]}"
                if e[j + 1] > e[j] * (1 + 1e-6):
                    rises.append(step)
                elif e[j + 1] > e[j] * (1 - 1e-6):
                    flats.append(step)
        txt = f"- {q}: "
        txt += "never rises" if not rises else "rises at " + "; ".join(rises)
        if flats:
            txt += "; unchanged (within 1e-6) at " + "; ".join(flats)
        out.append(txt + ".")
    return out


def write_report(series: dict[int, Series], cases: list[CaseResult], total: float) -> str:
    lines = [
        "# Convergence of the order-N mutual potential",
        "",
        "_Generated by `benchmarks/potential_convergence.py` (do not edit by hand; rerun "
        "`.venv/bin/python benchmarks/potential_convergence.py`)._",
        "",
        f"Machine: {machine()}. Total run time {total:.0f} s.",
        "",
        "The truncated series `V_N` (`f2bp_sym.derivation.potential.mutual_potential`, reduced "
        "form R1 = Id, R2 = R, r = Gamma; terms down to `|Gamma|^-(N+1)`) and its partials "
        "`dV_N/dGamma`, `dV_N/dR` (`sympy.diff`, R a free 3x3 matrix) are lambdified "
        "(`modules='numpy', cse=True`) over R, Gamma, G, m1, m2, the unique entries of I1 and "
        "I2 and the inertia integrals T1, T2 of degree 3..N, and evaluated with the bodies' "
        "numeric inertia integrals (`f2bp_sym.runtime.bodies.shapes.inertia_integrals`) "
        "at a random "
        "relative attitude R and a random direction of Gamma (fixed seeds).",
        "",
        "Relative errors: V: `|V_N - V| / |V|`; force: `|dV_N/dGamma - dV/dGamma| / "
        "|dV/dGamma|`; torque on body 2 (body-2 frame) `tau2 = -vee(R^T dV/dR - (dV/dR)^T R)`: "
        "`|tau2_N - tau2| / |tau2|`. `rho = (r1 + r2) / |Gamma|` with r1, r2 the circumscribing "
        "radii about the centres of mass; the series converges for rho < 1 and the V error is "
        "bounded by about `rho^(N+1) (1 + rho) / (1 - rho)` (Legendre bound).",
        "",
        "## Cost of the symbolic expansion per order",
        "",
        "| N | build V [s] | diff (12 partials) [s] | norm_to_sqrt + lambdify [s] | total [s] "
        "| count_ops(V) |",
        "|---|---|---|---|---|---|",
    ]
    for N, sr in sorted(series.items()):
        t = sr.times
        lines.append(
            f"| {N} | {t['V']:.1f} | {t['diff']:.1f} | {t['lambdify']:.1f} | {t['total']:.1f} "
            f"| {sr.count_ops} |"
        )
    for case in cases:
        lines += ["", f"## {case.name}", ""] + case.notes + [""]
        for q, title in (("V", "V"), ("force", "force dV/dGamma"), ("torque", "torque on body 2")):
            lines += [f"### Relative error of the {title}", ""] + table(case, q) + [""]
        lines += ["Monotonicity:", ""] + monotone(case)
    lines += ["", "![error vs N](potential_convergence.png)", ""]
    return "\n".join(lines)


def plot(cases: list[CaseResult], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(cases), 3, figsize=(13, 4.2 * len(cases)), squeeze=False)
    for row, case in zip(axes, cases, strict=True):
        for ax, q in zip(row, ("V", "force", "torque"), strict=True):
            for i, lab in enumerate(case.labels):
                (line,) = ax.semilogy(case.orders, case.err[q][i], "o-", label=lab)
                if q == "V":
                    rho = case.rho[i]
                    bound = [rho ** (N + 1) * (1 + rho) / (1 - rho) for N in case.orders]
                    ax.semilogy(case.orders, bound, ":", color=line.get_color(), lw=1)
            if q == "V":  # the bounds are loose: keep the measured errors readable
                e = case.err[q][case.err[q] > 0]
                ax.set_ylim(e.min() / 3, min(1.0, e.max() * 300))
            ax.set_title(
                f"{case.name}\n{q}" + (" (dotted: Legendre bound)" if q == "V" else ""), fontsize=9
            )
            ax.set_xlabel("order N")
            ax.set_ylabel("relative error")
            ax.set_xticks(case.orders)
            ax.grid(True, which="both", alpha=0.3)
        row[0].legend(fontsize=8, title="|Gamma|")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--max-order", type=int, default=6)
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--no-cross-check", action="store_true")
    ap.add_argument("--no-didymos", action="store_true", help="skip the shared Didymos model")
    ap.add_argument("--out", type=Path, default=DOCS / "potential_convergence.md")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    series = {}
    for N in range(2, args.max_order + 1):
        series[N] = build_series(N)
        print(f"order {N}: {series[N].times}", flush=True)
    cases = [run_point_clouds(series)]
    print("point clouds done", flush=True)
    ell = _mesh.read_obj(_mesh.shipped_shape_path("ellipsoid.obj")) + ("ellipsoid.obj",)
    top = _mesh.read_obj(_mesh.shipped_shape_path("top_shape.obj")) + ("top_shape.obj",)
    cases.append(
        run_polyhedra(
            "Didymos-like polyhedra (shipped shapes)",
            top,
            ell,
            series,
            seed=SEED + 2,
            cross_check=not args.no_cross_check,
        )
    )
    print("shipped polyhedra done", flush=True)
    if not args.no_didymos and (DIDYMOS_DIR / "Didymos_A_vert_met.csv").is_file():
        dv, df = _mesh.read_didymos(DIDYMOS_DIR)
        cases.append(
            run_polyhedra(
                "shared Didymos model + ellipsoid.obj",
                (dv, df, "shared Didymos model (../shared/shapes/didymos)"),
                ell,
                series,
                seed=SEED + 3,
                cross_check=False,
            )
        )
        print("shared Didymos done", flush=True)
    else:
        print(f"shared Didymos model not found at {DIDYMOS_DIR}: skipped", flush=True)
    total = time.perf_counter() - t_start
    text = write_report(series, cases, total)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    if not args.no_plot:
        plot(cases, args.out.with_suffix(".png"))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
