"""Inertia integrals of rigid bodies (runtime layer: NumPy only, never SymPy).

The inertia integrals of a body of mass density mu are

    T[(i, j, k)] = integral of x^i y^j z^k dmu,          i + j + k <= order,

taken about the body's **centre of mass**, in the body axes **as given** (never rotated
implicitly).  Degree 0 is the mass, degree 1 vanishes, degree 2 is the second-moment matrix
``J = integral x x^T dmu`` (so ``I = tr(J) Id - J`` is the inertia tensor and
``J = tr(I)/2 Id - I``).
Within a degree n the canonical (contract) order is: for i = n..0, for j = n-i..0, k = n-i-j,
i.e. (n,0,0), (n-1,1,0), (n-1,0,1), (n-2,2,0), ...  (see ``docs/architecture.md``).

Sources (:func:`inertia_integrals`, exactly one):

* point clouds (``points``, ``masses``): direct sums;
* homogeneous triaxial ellipsoids (``ellipsoid=(a, b, c)``): closed form
  ``T_(2i,2j,2k) = m 3 (2i-1)!! (2j-1)!! (2k-1)!! a^2i b^2j c^2k / (2(i+j+k)+3)!!``, odd
  exponents vanish (derivation in :func:`ellipsoid_integrals`);
* homogeneous polyhedra (``vertices`` + ``facets``, or an ``obj`` file): exact integration over
  the tetrahedra (centre of mass, facet) with signed volumes (:func:`polyhedron_integrals`).

A source whose centre of mass is not at the origin is shifted to it, with a
:class:`CentreOfMassShiftWarning` stating the offset; :func:`principal_axes` and :func:`rotate`
are the explicit ways to change axes (the rotation applied is recorded in
``InertiaIntegrals.rotation``).

Quadrature point clouds for the exact mutual potential (:mod:`.exact_potential`):
:func:`ellipsoid_quadrature`, :func:`polyhedron_quadrature`.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from ..core.errors import F2BPInputError
from . import mesh as _mesh

__all__ = [
    "CentreOfMassShiftWarning",
    "InertiaIntegrals",
    "monomials",
    "n_monomials",
    "inertia_integrals",
    "point_integrals",
    "ellipsoid_integrals",
    "polyhedron_integrals",
    "principal_axes",
    "rotate",
]

#: relative size (|com| / body extent) above which a centre-of-mass shift is reported
COM_WARN_RTOL = 1e-10


class CentreOfMassShiftWarning(UserWarning):
    """The input's centre of mass was not at the origin; the integrals were taken about it."""


# --------------------------------------------------------------------------------------------
# monomial bookkeeping
# --------------------------------------------------------------------------------------------


@cache
def monomials(n: int) -> tuple[tuple[int, int, int], ...]:
    """Exponents (i, j, k) of degree n in the contract order: i = n..0, j = n-i..0, k = n-i-j."""
    if n < 0:
        raise F2BPInputError(f"degree must be >= 0, got {n}")
    return tuple((i, j, n - i - j) for i in range(n, -1, -1) for j in range(n - i, -1, -1))


def n_monomials(n: int) -> int:
    """(n+1)(n+2)/2 monomials of degree n."""
    return (n + 1) * (n + 2) // 2


def _check_order(order) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 2:
        raise F2BPInputError(f"order must be an integer >= 2, got {order!r}")
    return int(order)


# --------------------------------------------------------------------------------------------
# the container
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class InertiaIntegrals:
    """Inertia integrals ``T[(i, j, k)]`` (i + j + k <= ``order``) about the centre of mass.

    ``com``: where the centre of mass of the input was, in the input's coordinates (the integrals
    are about it; zero if the input was centred).  ``rotation``: the rotation Q applied by
    :func:`rotate` (coordinates here are ``Q^T (x_input - com)``; identity if never rotated).
    ``radius``: the bounding radius about the centre of mass (the largest distance of a point,
    vertex or semi-axis from it) when the source is known, else None; ``Params.from_integrals``
    takes it as the body's entry of ``Params.radii`` (the order-N expansion converges for
    separations above r1 + r2).
    """

    order: int
    T: dict[tuple[int, int, int], float]
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    source: str = ""
    radius: float | None = None

    def __post_init__(self) -> None:
        _check_order(self.order)
        missing = [m for n in range(self.order + 1) for m in monomials(n) if m not in self.T]
        if missing:
            raise F2BPInputError(f"InertiaIntegrals: T lacks the monomials {missing[:5]}...")
        if not self.T[(0, 0, 0)] > 0:
            raise F2BPInputError(f"InertiaIntegrals: mass must be > 0, got {self.T[(0, 0, 0)]}")

    # -- access -------------------------------------------------------------------------------
    def __getitem__(self, key: tuple[int, int, int]) -> float:
        return self.T[tuple(key)]

    @property
    def mass(self) -> float:
        return float(self.T[(0, 0, 0)])

    @property
    def J(self) -> np.ndarray:
        """Second moments ``J_ab = integral x_a x_b dmu`` (3x3)."""
        t = self.T
        return np.array(
            [
                [t[(2, 0, 0)], t[(1, 1, 0)], t[(1, 0, 1)]],
                [t[(1, 1, 0)], t[(0, 2, 0)], t[(0, 1, 1)]],
                [t[(1, 0, 1)], t[(0, 1, 1)], t[(0, 0, 2)]],
            ]
        )

    @property
    def I(self) -> np.ndarray:  # noqa: E743  (the inertia tensor is called I)
        """Inertia tensor ``I = tr(J) Id - J``."""
        j = self.J
        return np.trace(j) * np.eye(3) - j

    def degree(self, n: int) -> np.ndarray:
        """The integrals of degree n, in the contract order."""
        if not 0 <= n <= self.order:
            raise F2BPInputError(f"degree {n} not available (integrals up to order {self.order})")
        return np.array([self.T[m] for m in monomials(n)])

    def vector(self, degrees: int | Iterable[int] | None = None) -> np.ndarray:
        """Flat array of the integrals of degrees 3..N in the contract order (the parameter block
        of ``docs/architecture.md``).  ``degrees``: None (3..order), an int N (3..N) or an explicit
        iterable of degrees.  Empty for N < 3.
        """
        if degrees is None:
            degs: list[int] = list(range(3, self.order + 1))
        elif isinstance(degrees, (int, np.integer)):
            degs = list(range(3, int(degrees) + 1))
        else:
            degs = [int(d) for d in degrees]
        if not degs:
            return np.zeros(0)
        return np.concatenate([self.degree(n) for n in degs])

    def as_array(self) -> np.ndarray:
        """All integrals of degrees 0..order, concatenated in the contract order."""
        return np.concatenate([self.degree(n) for n in range(self.order + 1)])

    @classmethod
    def from_dict(
        cls, T: dict, *, order: int | None = None, source: str = "dict"
    ) -> InertiaIntegrals:
        """Wrap given integrals (keys (i, j, k)); degree-1 values must vanish (centred)."""
        T = {tuple(int(x) for x in k): float(v) for k, v in T.items()}
        if order is None:
            order = max(sum(k) for k in T)
        order = _check_order(order)
        T = {k: v for k, v in T.items() if sum(k) <= order}
        obj = cls(order=order, T=T, source=source)
        scale = math.sqrt(abs(obj.J.trace()) * obj.mass) + 1e-300
        d1 = np.array([T[m] for m in monomials(1)])
        if np.max(np.abs(d1)) > 1e-9 * scale:
            raise F2BPInputError(
                f"InertiaIntegrals.from_dict: degree-1 integrals {d1.tolist()} do not vanish "
                "(the integrals must be about the centre of mass)"
            )
        return obj

    def __repr__(self) -> str:
        return (
            f"InertiaIntegrals(order={self.order}, mass={self.mass:.6g}, "
            f"I_diag={np.diag(self.I).tolist()}, source={self.source!r})"
        )


def report_com_shift(com: np.ndarray, size: float, what: str) -> None:
    """Warn (:class:`CentreOfMassShiftWarning`) when the centre of mass ``com`` of ``what`` is
    off the origin by more than ``COM_WARN_RTOL`` times the body's ``size``."""
    off = float(np.linalg.norm(com))
    if off > COM_WARN_RTOL * max(size, 1e-300):
        warnings.warn(
            f"{what}: centre of mass is at ({com[0]:.6g}, {com[1]:.6g}, {com[2]:.6g}), "
            f"{off:.6g} from the origin ({off / size:.3g} of the body size); the inertia "
            f"integrals are taken about the centre of mass (coordinates shifted by -com; axes "
            "not rotated)",
            CentreOfMassShiftWarning,
            stacklevel=_user_stacklevel(),
        )


def _user_stacklevel() -> int:
    """warnings stacklevel of the first caller outside this package folder (for
    :func:`report_com_shift`, which calls it)."""
    here = os.path.dirname(os.path.abspath(__file__))
    frame = sys._getframe(2)  # the caller of report_com_shift
    level = 2
    while frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == here:
        frame = frame.f_back
        level += 1
    return level


def _from_moments(vals: np.ndarray, order: int, com, source: str,
                  radius: float | None = None) -> InertiaIntegrals:
    keys = [m for n in range(order + 1) for m in monomials(n)]
    T = {k: float(v) for k, v in zip(keys, vals, strict=True)}
    for m in monomials(1):
        T[m] = 0.0  # about the centre of mass by construction
    return InertiaIntegrals(order=order, T=T, com=np.asarray(com, float), source=source,
                            radius=radius)


# --------------------------------------------------------------------------------------------
# point clouds
# --------------------------------------------------------------------------------------------


def _raw_point_moments(x: np.ndarray, w: np.ndarray, order: int) -> np.ndarray:
    """sum_p w_p x_p^i y_p^j z_p^k for all monomials of degree <= order (contract order)."""
    pw = np.ones((x.shape[0], 3, order + 1))
    for e in range(1, order + 1):
        pw[:, :, e] = pw[:, :, e - 1] * x
    out = []
    for n in range(order + 1):
        for i, j, k in monomials(n):
            out.append(w @ (pw[:, 0, i] * pw[:, 1, j] * pw[:, 2, k]))
    return np.array(out)


def check_points(points, masses, mass) -> tuple[np.ndarray, np.ndarray]:
    """Validated point cloud: positions (n, 3) and point masses (n,) from ``points`` and
    ``masses`` (default equal, summing to ``mass``); errors name the bad field."""
    x = np.asarray(points, dtype=float)
    if x.ndim == 1 and x.shape == (3,):
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 1:
        raise F2BPInputError(f"points must be an (n, 3) array, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise F2BPInputError("points: not all coordinates are finite")
    if masses is None:
        if mass is None:
            raise F2BPInputError("points: give masses (n,) or a total mass (split equally)")
        if not (np.isfinite(mass) and mass > 0):
            raise F2BPInputError(f"mass must be > 0, got {mass!r}")
        w = np.full(x.shape[0], float(mass) / x.shape[0])
    else:
        if mass is not None:
            raise F2BPInputError("points: give masses or mass, not both")
        w = np.asarray(masses, dtype=float).reshape(-1)
        if w.shape[0] != x.shape[0]:
            raise F2BPInputError(f"masses has {w.shape[0]} entries for {x.shape[0]} points")
        bad = np.flatnonzero(~(np.isfinite(w) & (w > 0)))
        if bad.size:
            raise F2BPInputError(
                f"masses: point {int(bad[0])} has non-positive or non-finite mass {w[bad[0]]!r}"
            )
    return x, w


def point_integrals(points, masses=None, *, order: int, mass=None) -> InertiaIntegrals:
    """Inertia integrals of point masses (direct sums) about their centre of mass."""
    order = _check_order(order)
    x, w = check_points(points, masses, mass)
    com = (w @ x) / w.sum()
    size = float(np.max(np.ptp(x, axis=0))) if x.shape[0] > 1 else float(np.linalg.norm(com))
    report_com_shift(com, size if size > 0 else 1.0, "points")
    vals = _raw_point_moments(x - com, w, order)
    radius = float(np.max(np.linalg.norm(x - com, axis=1)))
    return _from_moments(vals, order, com, f"points (n={x.shape[0]})", radius)


# --------------------------------------------------------------------------------------------
# ellipsoids
# --------------------------------------------------------------------------------------------


def _dfact(n: int) -> int:
    """Double factorial, (-1)!! = 1."""
    return math.prod(range(n, 0, -2)) if n > 0 else 1


def _ellipsoid_moment(i: int, j: int, k: int, a: float, b: float, c: float) -> float:
    """T/m for the homogeneous solid ellipsoid (odd exponents vanish).

    With x = a u, y = b v, z = c w, the ellipsoid maps to the unit ball B.  In spherical
    coordinates, integral_B u^2i v^2j w^2k = integral_0^1 r^(2n+2) dr * integral_S2 (...) dS with
    n = i+j+k, and the sphere integral is 2 G(i+1/2) G(j+1/2) G(k+1/2) / G(n+3/2) (Folland, Amer.
    Math. Monthly 108 (2001) 446).  With G(i+1/2) = sqrt(pi) (2i-1)!! / 2^i this is
    4 pi (2i-1)!! (2j-1)!! (2k-1)!! / (2n+1)!!, so the ball integral is 4 pi P / (2n+3)!!, and
    dividing by the ball volume 4 pi / 3:  T/m = 3 P a^2i b^2j c^2k / (2n+3)!!.  Check: J_xx =
    m a^2 / 5.
    """
    if i % 2 or j % 2 or k % 2:
        return 0.0
    i2, j2, k2 = i // 2, j // 2, k // 2
    n = i2 + j2 + k2
    num = 3 * _dfact(2 * i2 - 1) * _dfact(2 * j2 - 1) * _dfact(2 * k2 - 1)
    return num / _dfact(2 * n + 3) * a**i * b**j * c**k


def check_axes(ellipsoid) -> tuple[float, float, float]:
    """Three positive finite semi-axes (a, b, c) from ``ellipsoid``; errors name the value."""
    try:
        a, b, c = (float(s) for s in ellipsoid)
    except (TypeError, ValueError):
        raise F2BPInputError(f"ellipsoid must be semi-axes (a, b, c), got {ellipsoid!r}") from None
    for nm, s in zip("abc", (a, b, c), strict=True):
        if not (math.isfinite(s) and s > 0):
            raise F2BPInputError(f"ellipsoid semi-axis {nm} must be > 0, got {s!r}")
    return a, b, c


def mass_from(mass, density, volume: float, what: str) -> float:
    """The body's mass: ``mass``, or ``density`` times ``volume`` (exactly one of them given);
    errors name ``what``."""
    if (mass is None) == (density is None):
        raise F2BPInputError(f"{what}: give exactly one of mass and density")
    if mass is not None:
        if not (np.isfinite(mass) and mass > 0):
            raise F2BPInputError(f"{what}: mass must be > 0, got {mass!r}")
        return float(mass)
    if not (np.isfinite(density) and density > 0):
        raise F2BPInputError(f"{what}: density must be > 0, got {density!r}")
    return float(density) * volume


def ellipsoid_integrals(
    a: float, b: float, c: float, *, order: int, mass=None, density=None
) -> InertiaIntegrals:
    """Closed-form integrals of the homogeneous ellipsoid with semi-axes a, b, c along x, y, z."""
    order = _check_order(order)
    a, b, c = check_axes((a, b, c))
    m = mass_from(mass, density, 4.0 / 3.0 * math.pi * a * b * c, "ellipsoid")
    vals = np.array(
        [
            m * _ellipsoid_moment(i, j, k, a, b, c)
            for n in range(order + 1)
            for i, j, k in monomials(n)
        ]
    )
    return _from_moments(vals, order, np.zeros(3), f"ellipsoid (a={a:g}, b={b:g}, c={c:g})",
                         max(a, b, c))


# --------------------------------------------------------------------------------------------
# polyhedra
# --------------------------------------------------------------------------------------------


@cache
def _compositions(order: int) -> tuple[np.ndarray, dict[tuple[int, int, int], int]]:
    """All (a, b, c) with a+b+c <= order (a table and its index)."""
    comps = [
        (a, b, d - a - b)
        for d in range(order + 1)
        for a in range(d, -1, -1)
        for b in range(d - a, -1, -1)
    ]
    return np.array(comps, dtype=np.int64), {cp: q for q, cp in enumerate(comps)}


@cache
def _tet_terms(order: int):
    """Terms of integral over the tetrahedron (0, A, B, C) of x^i y^j z^k, for all degrees.

    With x = A u + B v + C w on the unit simplex (dV = det[A,B,C] du dv dw):
    x^i = sum_{kx in comp(i)} i!/kx! (A_x u)^kx0 (B_x v)^kx1 (C_x w)^kx2, likewise y^j, z^k, and
    integral_simplex u^b0 v^b1 w^b2 = b0! b1! b2! / (n+3)!  (Dirichlet), b = kx + ky + kz.
    Returns (monomial index, coefficient, comp index of kx, ky, kz), one entry per term.
    """
    comps, index = _compositions(order)
    f = [math.factorial(q) for q in range(order + 4)]

    def comp_of(d):
        return [(a, b, d - a - b) for a in range(d, -1, -1) for b in range(d - a, -1, -1)]

    mono, coef, cx, cy, cz = [], [], [], [], []
    q = 0
    for n in range(order + 1):
        for i, j, k in monomials(n):
            for kx in comp_of(i):
                mx = f[i] / (f[kx[0]] * f[kx[1]] * f[kx[2]])
                for ky in comp_of(j):
                    my = f[j] / (f[ky[0]] * f[ky[1]] * f[ky[2]])
                    for kz in comp_of(k):
                        mz = f[k] / (f[kz[0]] * f[kz[1]] * f[kz[2]])
                        b0, b1, b2 = (kx[s] + ky[s] + kz[s] for s in range(3))
                        mono.append(q)
                        coef.append(mx * my * mz * f[b0] * f[b1] * f[b2] / f[n + 3])
                        cx.append(index[kx])
                        cy.append(index[ky])
                        cz.append(index[kz])
            q += 1
    return (np.array(mono), np.array(coef), np.array(cx), np.array(cy), np.array(cz))


def raw_polyhedron_moments(v: np.ndarray, f: np.ndarray, order: int) -> np.ndarray:
    """Exact integral of x^i y^j z^k over the polyhedron (unit density), contract order.

    The polyhedron is the signed sum of the tetrahedra (origin, facet); each monomial integral
    over a tetrahedron is a polynomial in its vertex coordinates (see :func:`_tet_terms`).
    Facets are processed in blocks to bound memory.
    """
    comps, _ = _compositions(order)
    mono, coef, cx, cy, cz = _tet_terms(order)
    nterm = mono.size
    sums = np.zeros(nterm)
    fblk = max(1, min(f.shape[0], 4_000_000 // (3 * comps.shape[0])))
    for f0 in range(0, f.shape[0], fblk):
        fb = f[f0 : f0 + fblk]
        A, B, C = v[fb[:, 0]], v[fb[:, 1]], v[fb[:, 2]]
        det = np.einsum("ij,ij->i", A, np.cross(B, C))
        nf = fb.shape[0]
        pw = np.ones((nf, 3, 3, order + 1))  # facet, vertex (A,B,C), coordinate, power
        verts = np.stack([A, B, C], axis=1)
        for e in range(1, order + 1):
            pw[..., e] = pw[..., e - 1] * verts
        # X[m][facet, comp] = A_m^c0 B_m^c1 C_m^c2
        X = [
            pw[:, 0, m, comps[:, 0]] * pw[:, 1, m, comps[:, 1]] * pw[:, 2, m, comps[:, 2]]
            for m in range(3)
        ]
        tblk = max(1, 2_000_000 // nf)
        for s in range(0, nterm, tblk):
            sl = slice(s, s + tblk)
            sums[sl] += det @ (X[0][:, cx[sl]] * X[1][:, cy[sl]] * X[2][:, cz[sl]])
    nmono = sum(n_monomials(n) for n in range(order + 1))
    return np.bincount(mono, weights=coef * sums, minlength=nmono)


def polyhedron_integrals(
    vertices, facets, *, order: int, mass=None, density=None, name: str = "polyhedron"
) -> InertiaIntegrals:
    """Exact integrals of a homogeneous closed triangle mesh (validated first; facets 0-based).

    Give the density or the total mass.  The centre of mass is computed first (degree <= 1),
    the vertices are shifted to it (reported if it is not at the origin) and all degrees are then
    integrated about it.
    """
    order = _check_order(order)
    v, f = _mesh.validate_mesh(vertices, facets, name=name)
    ref = v.mean(axis=0)
    raw1 = raw_polyhedron_moments(v - ref, f, 1)
    volume = raw1[0]
    com = ref + raw1[1:4] / volume
    size = float(np.max(np.ptp(v, axis=0)))
    report_com_shift(com, size, name)
    m = mass_from(mass, density, volume, name)
    vals = raw_polyhedron_moments(v - com, f, order) * (m / volume)
    radius = float(np.max(np.linalg.norm(v - com, axis=1)))
    return _from_moments(vals, order, com, f"{name} ({f.shape[0]} facets, volume {volume:.6g})",
                         radius)


# --------------------------------------------------------------------------------------------
# dispatcher
# --------------------------------------------------------------------------------------------


def mass_source(caller: str, points: Any, ellipsoid: Any, obj: Any, vertices: Any,
                facets: Any) -> str:
    """Which one of the mass-distribution arguments of ``caller`` is given: ``"points"``,
    ``"ellipsoid"``, ``"obj"`` or ``"vertices/facets"``; an error naming ``caller`` and what
    was given unless exactly one is."""
    given = [nm for nm, val in (("points", points), ("ellipsoid", ellipsoid), ("obj", obj),
                                ("vertices/facets", vertices if vertices is not None else facets))
             if val is not None]
    if len(given) != 1:
        raise F2BPInputError(f"{caller}: give exactly one source (points, ellipsoid, obj or "
                             f"vertices+facets); got {given or 'none'}")
    return given[0]


def inertia_integrals(
    *,
    points=None,
    masses=None,
    ellipsoid=None,
    mass=None,
    obj: str | os.PathLike | None = None,
    density=None,
    vertices=None,
    facets=None,
    order: int,
) -> InertiaIntegrals:
    """Inertia integrals up to ``order`` (>= 2) from exactly one source:

    * ``points`` (n, 3) with ``masses`` (n,) (or a total ``mass`` split equally);
    * ``ellipsoid=(a, b, c)`` semi-axes along x, y, z, with ``mass`` or ``density``;
    * ``vertices`` (n, 3) + ``facets`` (m, 3, 0-based), with ``mass`` or ``density``;
    * ``obj``: path of a triangle-mesh Wavefront OBJ file, with ``mass`` or ``density``.

    About the centre of mass (a shifted input is reported with a warning), axes as given.
    """
    src = mass_source("inertia_integrals", points, ellipsoid, obj, vertices, facets)
    if src != "points" and masses is not None:
        raise F2BPInputError("inertia_integrals: masses= only goes with points=")
    if src == "points":
        if density is not None:
            raise F2BPInputError("inertia_integrals: density does not apply to points")
        return point_integrals(points, masses, order=order, mass=mass)
    if src == "ellipsoid":
        a, b, c = check_axes(ellipsoid)
        return ellipsoid_integrals(a, b, c, order=order, mass=mass, density=density)
    if src == "obj":
        v, f = _mesh.read_obj(obj)
        return polyhedron_integrals(
            v, f, order=order, mass=mass, density=density, name=os.fspath(obj)
        )
    if vertices is None or facets is None:
        raise F2BPInputError("inertia_integrals: vertices and facets go together")
    return polyhedron_integrals(vertices, facets, order=order, mass=mass, density=density)


# --------------------------------------------------------------------------------------------
# axes
# --------------------------------------------------------------------------------------------


def principal_axes(T: InertiaIntegrals) -> tuple[np.ndarray, np.ndarray]:
    """Principal axes of the inertia tensor: ``(Q, moments)``.

    ``moments`` ascending (A <= B <= C); ``Q`` is a proper rotation (det +1) whose columns are the
    principal axes in the current frame, so that ``Q^T I Q = diag(moments)``; use
    ``rotate(T, Q)`` to express the integrals in those axes.  Signs: the largest component of the
    first two columns is positive, the third completes a right-handed triad.
    """
    moments, Q = np.linalg.eigh(T.I)
    Q = np.array(Q)
    for col in range(2):
        if Q[np.argmax(np.abs(Q[:, col])), col] < 0:
            Q[:, col] *= -1.0
    Q[:, 2] = np.cross(Q[:, 0], Q[:, 1])
    return Q, moments


@cache
def _shift_maps(n: int) -> tuple[np.ndarray, ...]:
    """For degree n-1 -> n: index (in degree n) of x*m, y*m, z*m for each degree-(n-1) monomial."""
    idx = {m: q for q, m in enumerate(monomials(n))}
    prev = monomials(n - 1)
    return tuple(
        np.array([idx[(i + (a == 0), j + (a == 1), k + (a == 2))] for i, j, k in prev])
        for a in range(3)
    )


def _rotation_matrix(Q: np.ndarray, n: int) -> np.ndarray:
    """M with (new degree-n integrals) = M @ (old ones), for new coordinates x' = Q^T x.

    Row for the new monomial x'^i y'^j z'^k: coefficients (over old monomials) of the polynomial
    (q1.x)^i (q2.x)^j (q3.x)^k, q_a the columns of Q, built by multiplying linear forms.
    """
    polys: dict[tuple[int, int, int], np.ndarray] = {(0, 0, 0): np.ones(1)}
    for d in range(1, n + 1):
        maps = _shift_maps(d)
        new: dict[tuple[int, int, int], np.ndarray] = {}
        for i, j, k in monomials(d):
            # multiply a degree-(d-1) polynomial by the linear form of the first nonzero slot
            a = 0 if i else (1 if j else 2)
            base = (i - (a == 0), j - (a == 1), k - (a == 2))
            p = polys[base]
            out = np.zeros(n_monomials(d))
            for b in range(3):
                np.add.at(out, maps[b], Q[b, a] * p)
            new[(i, j, k)] = out
        polys = new
    return np.array([polys[m] for m in monomials(n)])


def rotate(T: InertiaIntegrals, Q) -> InertiaIntegrals:
    """Integrals in rotated axes: new coordinates ``x' = Q^T x`` (columns of Q = new axes in the
    current frame), exact (each degree is a linear map of the same degree).  ``Q`` must be a
    rotation (orthogonal, det +1); the result records the cumulative rotation.
    """
    Q = np.asarray(Q, dtype=float)
    if Q.shape != (3, 3) or not np.all(np.isfinite(Q)):
        raise F2BPInputError(f"rotate: Q must be a finite 3x3 matrix, got shape {Q.shape}")
    err = float(np.max(np.abs(Q.T @ Q - np.eye(3))))
    if err > 1e-9 or np.linalg.det(Q) < 0:
        raise F2BPInputError(
            f"rotate: Q must be a proper rotation (orthogonality error {err:.3g}, "
            f"det {np.linalg.det(Q):.6g})"
        )
    vals = []
    for n in range(T.order + 1):
        vals.append(_rotation_matrix(Q, n) @ T.degree(n) if n >= 2 else T.degree(n))
    flat = np.concatenate(vals)
    keys = [m for n in range(T.order + 1) for m in monomials(n)]
    Tn = {k: float(v) for k, v in zip(keys, flat, strict=True)}
    return InertiaIntegrals(
        order=T.order,
        T=Tn,
        com=T.com.copy(),
        rotation=T.rotation @ Q,
        source=f"{T.source}, rotated",
        radius=T.radius,
    )
