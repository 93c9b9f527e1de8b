"""Quadrature point clouds of homogeneous bodies, for the exact mutual potential.

* :func:`gauss_jacobi`: Gauss-Jacobi nodes and weights on [-1, 1] (Golub-Welsch);
* :func:`tetrahedron_rule`: the collapsed (Duffy) Gauss rule on the unit tetrahedron;
* :func:`ellipsoid_quadrature`: a homogeneous ellipsoid in spherical coordinates;
* :func:`polyhedron_quadrature`: a homogeneous closed polyhedron, one tetrahedron per facet.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from ..core.errors import F2BPInputError
from . import mesh as _mesh
from .shapes import check_axes, mass_from, raw_polyhedron_moments, report_com_shift

__all__ = ["ellipsoid_quadrature", "gauss_jacobi", "polyhedron_quadrature", "tetrahedron_rule"]


def gauss_jacobi(n: int, alpha: float, beta: float) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Jacobi nodes/weights on [-1, 1] for the weight (1-x)^alpha (1+x)^beta
    (Golub-Welsch: eigenvalues of the Jacobi matrix of the monic recurrence)."""
    if n < 1:
        raise F2BPInputError(f"quadrature: n must be >= 1, got {n}")
    k = np.arange(n, dtype=float)
    ab = alpha + beta
    s = 2.0 * k + ab
    diag = np.empty(n)
    diag[0] = (beta - alpha) / (ab + 2.0)
    if n > 1:
        sk = s[1:]
        diag[1:] = (beta**2 - alpha**2) / (sk * (sk + 2.0))
    kk = np.arange(1, n, dtype=float)
    s1 = 2.0 * kk + ab
    off2 = 4.0 * kk * (kk + alpha) * (kk + beta) * (kk + ab) / (s1**2 * (s1 + 1.0) * (s1 - 1.0))
    Jm = np.diag(diag) + np.diag(np.sqrt(off2), 1) + np.diag(np.sqrt(off2), -1)
    x, vec = np.linalg.eigh(Jm)
    mu0 = (
        2.0 ** (ab + 1.0) * math.gamma(alpha + 1.0) * math.gamma(beta + 1.0) / math.gamma(ab + 2.0)
    )
    return x, mu0 * vec[0, :] ** 2


@cache
def tetrahedron_rule(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Conical product rule on the unit simplex {u, v, w >= 0, u+v+w <= 1}: n^3 points, exact
    for polynomials of degree <= 2n-1 (Stroud 1971, sec. 2.7).  Collapsed coordinates
    u = s, v = (1-s) t, w = (1-s)(1-t) r with Jacobian (1-s)^2 (1-t); Gauss-Jacobi in s (weight
    (1-s)^2) and t (weight (1-t)), Gauss-Legendre in r.  Returns (barycentric (n^3, 3) = (u,v,w),
    weights summing to 1/6)."""
    xs, ws = gauss_jacobi(n, 2.0, 0.0)
    xt, wt = gauss_jacobi(n, 1.0, 0.0)
    xr, wr = np.polynomial.legendre.leggauss(n)
    s, t, r = (xs + 1) / 2, (xt + 1) / 2, (xr + 1) / 2
    ws, wt, wr = ws / 8.0, wt / 4.0, wr / 2.0
    S, Tt, Rr = np.meshgrid(s, t, r, indexing="ij")
    W = ws[:, None, None] * wt[None, :, None] * wr[None, None, :]
    u = S
    v = (1 - S) * Tt
    w = (1 - S) * (1 - Tt) * Rr
    return np.stack([u.ravel(), v.ravel(), w.ravel()], axis=1), W.ravel()


def ellipsoid_quadrature(
    a: float, b: float, c: float, *, n: int = 8, mass=None, density=None
) -> tuple[np.ndarray, np.ndarray]:
    """Point cloud (points (2 n^3, 3), masses) representing the homogeneous ellipsoid.

    Spherical product rule on the unit ball mapped by diag(a, b, c): Gauss-Legendre in r (with the
    r^2 weight) and in cos(theta) (n points each), trapezoid in phi (2n points).  It reproduces
    every inertia integral of degree <= 2n - 3 exactly (positive weights, all points inside).
    """
    a, b, c = check_axes((a, b, c))
    if int(n) != n or n < 1:
        raise F2BPInputError(f"ellipsoid_quadrature: n must be an integer >= 1, got {n!r}")
    n = int(n)
    m = mass_from(mass, density, 4.0 / 3.0 * math.pi * a * b * c, "ellipsoid")
    xr, wr = np.polynomial.legendre.leggauss(n)
    r, wr = (xr + 1) / 2, wr / 2 * ((xr + 1) / 2) ** 2
    mu, wmu = np.polynomial.legendre.leggauss(n)
    nphi = 2 * n
    phi = 2 * math.pi * (np.arange(nphi) + 0.5) / nphi
    wphi = np.full(nphi, 2 * math.pi / nphi)
    R_, M_, P_ = np.meshgrid(r, mu, phi, indexing="ij")
    W = wr[:, None, None] * wmu[None, :, None] * wphi[None, None, :]
    sn = np.sqrt(1 - M_**2)
    pts = np.stack([a * R_ * sn * np.cos(P_), b * R_ * sn * np.sin(P_), c * R_ * M_], axis=-1)
    W = W.ravel()
    return pts.reshape(-1, 3), m * W / W.sum()


def polyhedron_quadrature(
    vertices, facets, *, n: int = 3, mass=None, density=None, name: str = "polyhedron"
) -> tuple[np.ndarray, np.ndarray]:
    """Point cloud (points (m n^3, 3), masses) representing a homogeneous closed triangle mesh.

    The mesh (validated) is shifted to its centre of mass (reported if not at the origin), cut
    into the tetrahedra (centre of mass, facet) and each is given the :func:`tetrahedron_rule`
    of order n, weights density * det[A, B, C] * w (signed).  Moments of degree <= 2n - 1 are
    exact.
    For a body not star-shaped about its centre of mass some weights are negative and some points
    lie outside the body (the signed sum is still exact for smooth integrands).
    """
    v, f = _mesh.validate_mesh(vertices, facets, name=name)
    ref = v.mean(axis=0)
    raw1 = raw_polyhedron_moments(v - ref, f, 1)
    volume = raw1[0]
    com = ref + raw1[1:4] / volume
    report_com_shift(com, float(np.max(np.ptp(v, axis=0))), name)
    m = mass_from(mass, density, volume, name)
    vc = v - com
    A, B, C = vc[f[:, 0]], vc[f[:, 1]], vc[f[:, 2]]
    det = np.einsum("ij,ij->i", A, np.cross(B, C))
    bary, w = tetrahedron_rule(int(n))
    pts = (
        bary[None, :, 0, None] * A[:, None, :]
        + bary[None, :, 1, None] * B[:, None, :]
        + bary[None, :, 2, None] * C[:, None, :]
    )
    wts = det[:, None] * w[None, :] * (m / volume)
    return pts.reshape(-1, 3), wts.ravel()
