"""Exact mutual gravitational potential of two rigid bodies: the validation oracle for the
truncated series (runtime layer: NumPy only).

State convention (``docs/architecture.md``): everything in the body-1 frame, ``Gamma`` is the
vector from the centre of mass of body 1 to that of body 2, ``R = R1^T R2`` maps body-2
coordinates to the body-1 frame, so a point ``Y`` of body 2 sits at ``Gamma + R Y``.  Each body is
a cloud of point masses about its centre of mass (``x_i, m_i`` for body 1, ``y_j, n_j`` for
body 2):

    V(Gamma, R)   = -G sum_ij m_i n_j / |d_ij|,       d_ij = Gamma + R y_j - x_i
    dV/dGamma     =  G sum_ij m_i n_j d_ij / |d_ij|^3
    dV/dR_ab      =  G sum_ij m_i n_j (d_ij)_a (y_j)_b / |d_ij|^3     (R as a free 3x3 matrix)

and the torques about each body's centre of mass, from the forces on the points,

    torque1 (body-1 frame) = sum_i x_i x F_i,            F_i = +G m_i sum_j n_j d_ij / |d_ij|^3
    torque2 (body-2 frame) = sum_j y_j x (R^T F_j),      F_j = -G n_j sum_i m_i d_ij / |d_ij|^3

which satisfy ``torque2 = -vee(R^T dV/dR - (dV/dR)^T R)`` and
``torque1 + R torque2 + Gamma x (-dV/dGamma) = 0`` (tested).

For continuous bodies (ellipsoids, polyhedra) each body is represented by a quadrature point cloud
(:func:`body_cloud`: spherical product Gauss rule for ellipsoids, conical-product Gauss rules on
the tetrahedra of a mesh), so the double integral is a pairwise sum; :func:`converged_potential`
refines both clouds until the value settles and reports the refinement history.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..core.errors import F2BPInputError
from . import mesh as _mesh
from . import quadrature as _quadrature
from . import shapes as _shapes

__all__ = [
    "MutualPotential",
    "mutual_potential",
    "ExactPotential",
    "body_cloud",
    "converged_potential",
    "maccullagh_potential",
    "vee",
]


def vee(A) -> np.ndarray:
    """vee of the skew part convention: for A = hat(w), vee(A) = w = (A21, A02, A10)."""
    A = np.asarray(A, dtype=float)
    return np.array([A[2, 1], A[0, 2], A[1, 0]])


@dataclass
class MutualPotential:
    """Result of :func:`mutual_potential` (see the module docstring for the definitions)."""

    V: float
    dV_dGamma: np.ndarray
    dV_dR: np.ndarray
    torque1: np.ndarray
    torque2: np.ndarray
    npairs: int = 0
    info: dict = field(default_factory=dict)

    @property
    def force2(self) -> np.ndarray:
        """Total force on body 2 (body-1 frame) = -dV/dGamma."""
        return -self.dV_dGamma

    def contract(self) -> np.ndarray:
        """``[V, dV/dGamma (3), dV/dR row-major (9)]``: the first 13 entries of the generated
        ``potential`` output."""
        return np.concatenate([[self.V], self.dV_dGamma, self.dV_dR.reshape(-1)])


def _cloud(points, masses, what: str) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(points, dtype=float)
    if x.ndim == 1 and x.shape == (3,):
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 1:
        raise F2BPInputError(f"{what}: points must be an (n, 3) array, got shape {x.shape}")
    m = np.asarray(masses, dtype=float).reshape(-1)
    if m.shape[0] != x.shape[0]:
        raise F2BPInputError(f"{what}: {m.shape[0]} masses for {x.shape[0]} points")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(m))):
        raise F2BPInputError(f"{what}: points and masses must be finite")
    return x, m


def _state(Gamma, R) -> tuple[np.ndarray, np.ndarray]:
    g = np.asarray(Gamma, dtype=float).reshape(-1)
    Rm = np.asarray(R, dtype=float)
    if Rm.shape == (9,):
        Rm = Rm.reshape(3, 3)
    if g.shape != (3,) or Rm.shape != (3, 3):
        raise F2BPInputError(f"Gamma must have shape (3,) and R (3, 3), got {g.shape}, {Rm.shape}")
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(Rm))):
        raise F2BPInputError("Gamma and R must be finite")
    return g, Rm


def mutual_potential(
    x1,
    m1,
    x2,
    m2,
    Gamma,
    R,
    *,
    G: float = 1.0,
    chunk_pairs: int = 1_000_000,
) -> MutualPotential:
    """Pairwise-sum mutual potential, its Gamma and R partials and the torques (see module doc).

    ``x1`` (n1, 3), ``m1`` (n1,): body 1's points (body-1 frame, about its centre of mass);
    ``x2``, ``m2``: body 2's points in body-2 coordinates.  Masses may be signed (quadrature
    weights).  Work is blocked so that at most ``chunk_pairs`` pairs are held at once.
    """
    x1, m1 = _cloud(x1, m1, "body 1")
    x2, m2 = _cloud(x2, m2, "body 2")
    g, Rm = _state(Gamma, R)
    p2 = x2 @ Rm.T + g  # body-2 points in the body-1 frame
    n1, n2 = x1.shape[0], x2.shape[0]
    c2 = min(n2, max(1, chunk_pairs))
    c1 = max(1, min(n1, chunk_pairs // c2))
    V = 0.0
    s2 = np.zeros((n2, 3))  # sum_i m_i n_j d_ij / |d|^3, per body-2 point
    f1 = np.zeros((n1, 3))  # sum_j m_i n_j d_ij / |d|^3, per body-1 point
    rmin2 = math.inf
    for i0 in range(0, n1, c1):
        xi, mi = x1[i0 : i0 + c1], m1[i0 : i0 + c1]
        for j0 in range(0, n2, c2):
            pj, mj = p2[j0 : j0 + c2], m2[j0 : j0 + c2]
            d = pj[None, :, :] - xi[:, None, :]
            r2 = np.einsum("ijk,ijk->ij", d, d)
            rmin2 = min(rmin2, float(r2.min()))
            if rmin2 == 0.0:
                raise F2BPInputError(
                    "mutual_potential: a point of body 1 coincides with one of body 2"
                )
            inv = 1.0 / np.sqrt(r2)
            mm = mi[:, None] * mj[None, :]
            V -= float(np.sum(mm * inv))
            w = mm * inv**3
            s2[j0 : j0 + c2] += np.einsum("ij,ijk->jk", w, d)
            f1[i0 : i0 + c1] += np.einsum("ij,ijk->ik", w, d)
    dVdG = G * s2.sum(axis=0)
    dVdR = G * (s2.T @ x2)
    F2 = -G * s2  # forces on body-2 points, body-1 frame
    torque2 = np.cross(x2, F2 @ Rm).sum(axis=0)  # F2 @ Rm = (R^T F_j) row-wise
    torque1 = np.cross(x1, G * f1).sum(axis=0)
    return MutualPotential(
        V=G * V,
        dV_dGamma=dVdG,
        dV_dR=dVdR,
        torque1=torque1,
        torque2=torque2,
        npairs=n1 * n2,
        info={"min_distance": math.sqrt(rmin2)},
    )


class ExactPotential:
    """The exact mutual potential of two fixed point clouds: ``ExactPotential(body1, body2, G)``
    with ``body = (points, masses)``; call with ``(Gamma, R)`` for a :class:`MutualPotential`."""

    def __init__(self, body1, body2, G: float = 1.0, *, chunk_pairs: int = 1_000_000):
        self.x1, self.m1 = _cloud(*body1, "body 1")
        self.x2, self.m2 = _cloud(*body2, "body 2")
        self.G = float(G)
        self.chunk_pairs = int(chunk_pairs)

    def __call__(self, Gamma, R) -> MutualPotential:
        return mutual_potential(
            self.x1, self.m1, self.x2, self.m2, Gamma, R, G=self.G, chunk_pairs=self.chunk_pairs
        )

    def V(self, Gamma, R) -> float:
        return self(Gamma, R).V

    def dV_dGamma(self, Gamma, R) -> np.ndarray:
        return self(Gamma, R).dV_dGamma

    def dV_dR(self, Gamma, R) -> np.ndarray:
        return self(Gamma, R).dV_dR


def body_cloud(
    *,
    points=None,
    masses=None,
    ellipsoid=None,
    vertices=None,
    facets=None,
    obj: str | os.PathLike | None = None,
    mass=None,
    density=None,
    n: int = 4,
) -> tuple[np.ndarray, np.ndarray]:
    """A point cloud ``(points, masses)`` about the centre of mass standing for one body:

    * ``points`` + ``masses``: as given, shifted to the centre of mass (reported by a
      :class:`~f2bp_sym.runtime.bodies.shapes.CentreOfMassShiftWarning` if needed);
    * ``ellipsoid=(a, b, c)`` + ``mass``/``density``: :func:`~.quadrature.ellipsoid_quadrature`
      (2 n^3 points, moments exact to degree 2n - 3);
    * ``vertices`` + ``facets`` or ``obj`` + ``mass``/``density``:
      :func:`~.quadrature.polyhedron_quadrature` (n^3 points per facet, exact to degree 2n - 1).
    """
    src = _shapes.mass_source("body_cloud", points, ellipsoid, obj, vertices, facets)
    if src == "points":
        x, w = _shapes.check_points(points, masses, mass)
        com = (w @ x) / w.sum()
        size = float(np.max(np.ptp(x, axis=0))) if x.shape[0] > 1 else 1.0
        _shapes.report_com_shift(com, size if size > 0 else 1.0, "points")
        return x - com, w
    if src == "ellipsoid":
        a, b, c = _shapes.check_axes(ellipsoid)
        return _quadrature.ellipsoid_quadrature(a, b, c, n=n, mass=mass, density=density)
    if src == "obj":
        v, f = _mesh.read_obj(obj)
        name = os.fspath(obj)
    else:
        if vertices is None or facets is None:
            raise F2BPInputError("body_cloud: vertices and facets go together")
        v, f, name = vertices, facets, "polyhedron"
    return _quadrature.polyhedron_quadrature(v, f, n=n, mass=mass, density=density, name=name)


def converged_potential(
    body1: dict,
    body2: dict,
    Gamma,
    R,
    *,
    G: float = 1.0,
    n_start: int = 2,
    n_max: int = 12,
    rtol: float = 1e-10,
    max_pairs: int = 400_000_000,
) -> MutualPotential:
    """Exact potential of two continuous bodies, refined until converged.

    ``body1``/``body2``: keyword dicts for :func:`body_cloud` (without ``n``), e.g.
    ``dict(ellipsoid=(a, b, c), mass=m)`` or ``dict(vertices=v, facets=f, density=rho)``.
    The quadrature order n of both clouds grows from ``n_start`` until the relative change of
    ``[V, dV/dGamma, dV/dR]`` between successive orders is below ``rtol`` (then the finer result is
    returned), or until ``n_max`` / ``max_pairs`` (then ``info["converged"]`` is False).
    ``info["history"]``: list of ``(n, npairs, V, relative change)``.
    """
    history: list[tuple[int, int, float, float]] = []
    prev = None
    res = None
    converged = False
    for n in range(n_start, n_max + 1):
        c1 = body_cloud(**body1, n=n)
        c2 = body_cloud(**body2, n=n)
        if prev is not None and c1[0].shape[0] * c2[0].shape[0] > max_pairs:
            break
        res = mutual_potential(*c1, *c2, Gamma, R, G=G)
        vec = res.contract()
        change = math.inf
        if prev is not None:
            change = float(np.max(np.abs(vec - prev)) / np.max(np.abs(vec)))
        history.append((n, res.npairs, res.V, change))
        prev = vec
        if change < rtol:
            converged = True
            break
    assert res is not None
    res.info.update(history=history, converged=converged, n=history[-1][0])
    return res


def maccullagh_potential(G: float, m1: float, m2: float, I1, I2, Gamma, R) -> float:
    """Second-order (MacCullagh) far-field mutual potential:

    V2 = -G m1 m2 / r - G / (2 r^3) [m2 (tr I1 - 3 g.I1 g) + m1 (tr I2 - 3 g2.I2 g2)],
    g = Gamma / r, g2 = R^T g, I1 / I2 the inertia tensors about the centres of mass in their
    body frames.  The error is O(r^-4) (O(r^-5) for centrally symmetric bodies).
    """
    g, Rm = _state(Gamma, R)
    I1 = np.asarray(I1, dtype=float)
    I2 = np.asarray(I2, dtype=float)
    r = float(np.linalg.norm(g))
    u = g / r
    u2 = Rm.T @ u
    t1 = np.trace(I1) - 3.0 * u @ I1 @ u
    t2 = np.trace(I2) - 3.0 * u2 @ I2 @ u2
    return float(-G * m1 * m2 / r - G / (2.0 * r**3) * (m2 * t1 + m1 * t2))
