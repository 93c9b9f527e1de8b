"""The two bodies and the system of a scenario: masses, shapes, inertia, spins, the
:class:`Scenario` record and its :class:`~f2bp_sym.runtime.core.params.Params`.

A body's inertia comes from its semi-axes (homogeneous ellipsoid), from a polyhedral ``shape``
(its inertia integrals are computed once, when the scenario is read, up to the scenario's
order, and kept on the :class:`Shape`) or is given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .... import contract
from ...core.errors import F2BPInputError
from .fields import Reader
from .orbits import state_to_elements
from .settings import FIXED_STEP, scaled_atol

if TYPE_CHECKING:  # pragma: no cover
    from ...bodies.shapes import InertiaIntegrals
    from ...core.params import Params

__all__ = [
    "BODY_KEYS",
    "G_SI",
    "Body",
    "Mesh",
    "Scenario",
    "Shape",
    "body_inertia",
    "body_shape_and_mass",
    "ellipsoid_inertia",
    "make_shape",
    "resolve_masses",
    "spin_spec",
]

#: Newtonian constant of gravitation, CODATA 2018, m^3 kg^-1 s^-2
G_SI = 6.67430e-11

#: keys of a [body1] / [body2] table
BODY_KEYS = {"name", "mass", "density", "semi_axes", "radius", "shape", "inertia", "spin",
             "period_hours", "spin_axis"}


def ellipsoid_inertia(mass: float, semi_axes: Any) -> np.ndarray:
    """Principal inertia tensor of a homogeneous ellipsoid with semi-axes (a, b, c) along x, y, z:
    ``m/5 diag(b^2 + c^2, a^2 + c^2, a^2 + b^2)``."""
    a, b, c = (float(v) for v in semi_axes)
    return mass / 5.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


# --------------------------------------------------------------------------------------------
# records
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Mesh:
    """A validated closed triangle mesh read from ``shape = ...`` (before its mass is known)."""

    path: str
    vertices: np.ndarray = field(repr=False)
    facets: np.ndarray = field(repr=False)
    volume: float


@dataclass(frozen=True)
class Shape:
    """A homogeneous polyhedral body model: the mesh and its inertia integrals about its centre
    of mass (exact, tetrahedra), computed once up to ``integrals.order``."""

    path: str
    vertices: np.ndarray = field(repr=False)
    facets: np.ndarray = field(repr=False)
    volume: float
    radius: float  # largest vertex distance from the centre of mass
    integrals: InertiaIntegrals = field(repr=False)


def make_shape(mesh: Mesh, mass: float, order: int) -> Shape:
    """The :class:`Shape` of ``mesh`` with total ``mass``: its inertia integrals up to
    ``max(order, 2)`` (one call of :func:`~f2bp_sym.runtime.bodies.shapes.polyhedron_integrals`;
    a shifted centre of mass is reported there) and its bounding radius about the centre of
    mass."""
    from ...bodies.shapes import polyhedron_integrals  # noqa: PLC0415 (lazy: import time)

    T = polyhedron_integrals(mesh.vertices, mesh.facets, order=max(order, 2), mass=mass,
                             name=mesh.path)
    radius = float(np.max(np.linalg.norm(mesh.vertices - T.com, axis=1)))
    return Shape(path=mesh.path, vertices=mesh.vertices, facets=mesh.facets,
                 volume=mesh.volume, radius=radius, integrals=T)


@dataclass(frozen=True)
class Body:
    """One body, in scenario units."""

    name: str
    mass: float
    inertia: np.ndarray  # (3, 3), body frame
    semi_axes: tuple[float, float, float] | None
    density: float | None
    omega: np.ndarray  # (3,) angular velocity in the body's own frame
    inertia_from: str  # "ellipsoid" | "principal" | "matrix" | "polyhedron"
    spin_from: str  # "vector" | "period" | "synchronous"
    shape: Shape | None = None  # polyhedral model (``shape = ...`` in the file)

    @property
    def volume(self) -> float | None:
        if self.shape is not None:
            return self.shape.volume
        if self.semi_axes is None:
            return None
        a, b, c = self.semi_axes
        return 4.0 / 3.0 * math.pi * a * b * c

    @property
    def bounding_radius(self) -> float | None:
        if self.shape is not None:
            return self.shape.radius
        return None if self.semi_axes is None else max(self.semi_axes)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; all quantities in the scenario's units (``units``).

    ``folder``: the folder that relative paths in the scenario (``shape = ...``) resolve
    against (the scenario file's folder; the working directory for text)."""

    name: str
    description: str
    source: str
    text: str
    units: dict[str, Any]  # length_m, mass_kg, time_s, names
    G: float
    order: int
    body1: Body
    body2: Body
    R: np.ndarray  # (3, 3) relative attitude R1^T R2 at t0
    Gamma: np.ndarray  # (3,)
    velocity: np.ndarray  # (3,) inertial relative velocity in body-1 axes, = P / m
    orbit: dict[str, Any]  # type and the values given
    period: float | None  # orbital period at t0 (time units), None if unbound
    duration: float
    t_eval: np.ndarray
    method: str
    rtol: float
    atol: float | str | tuple  # a number, "scaled" or 21 numbers
    h: float | None
    backend: str
    min_separation: float | None
    reconstruct: bool
    z0: np.ndarray = field(repr=False)
    folder: Path | None = None
    #: the [[impact]] tables (:class:`~.impacts.ImpactSpec`), in time order
    impacts: tuple[Any, ...] = ()
    #: the [tides] table (:class:`f2bp_sym.runtime.core.tides.Tides`), None if absent
    tides: Any = None
    #: the [sun] table (:class:`~f2bp_sym.runtime.core.sun.Sun`, scenario units), or None
    sun: Any = None

    @property
    def m(self) -> float:
        """Reduced mass m1 m2 / (m1 + m2)."""
        return self.body1.mass * self.body2.mass / (self.body1.mass + self.body2.mass)

    @property
    def mu(self) -> float:
        return self.G * (self.body1.mass + self.body2.mass)

    def params_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for :class:`f2bp_sym.Params` (order 2: inertia tensors; the bounding
        radii when both bodies have a shape, semi-axes or radius)."""
        radii = (self.body1.bounding_radius, self.body2.bounding_radius)
        return {"G": self.G, "m1": self.body1.mass, "m2": self.body2.mass,
                "I1": self.body1.inertia.copy(), "I2": self.body2.inertia.copy(),
                "order": self.order, "radii": None if None in radii else radii}

    def integrals(self) -> tuple[dict, dict]:
        """Inertia integrals of degrees 3..order of both bodies: dicts ``{(i, j, k): T_ijk}``
        in the parameter-vector order; a polyhedral body's from its :class:`Shape` (computed
        when the scenario was read), otherwise those of the homogeneous ellipsoid
        (:func:`~f2bp_sym.runtime.bodies.shapes.ellipsoid_integrals`)."""
        out = []
        for key, body in (("body1", self.body1), ("body2", self.body2)):
            if body.shape is not None:
                Ti = body.shape.integrals
            elif body.semi_axes is None:
                raise F2BPInputError(
                    f"{self.source}: order = {self.order} needs the shape of {key} "
                    f"(semi_axes, radius or shape) for its inertia integrals of degree >= 3")
            else:
                from ...bodies.shapes import ellipsoid_integrals  # noqa: PLC0415

                Ti = ellipsoid_integrals(*body.semi_axes, order=self.order, mass=body.mass)
            out.append({e: float(Ti[e]) for n in range(3, self.order + 1)
                        for e in contract.integral_indices(n)})
        return out[0], out[1]

    def params(self) -> Params:
        """The :class:`f2bp_sym.Params` of this scenario (imports the runtime core lazily). For
        order >= 3 with the degree-3..N inertia integrals of :meth:`integrals`."""
        from ...core.params import Params  # noqa: PLC0415 (lazy by design)

        kw = self.params_kwargs()
        if self.order >= 3:
            kw["T1"], kw["T2"] = self.integrals()
        try:
            return Params(**kw)
        except F2BPInputError as exc:
            raise F2BPInputError(f"{self.source}: {exc}") from None

    def atol_value(self) -> float | np.ndarray:
        """The absolute tolerance passed to simulate: a number or 21 per-component values."""
        if isinstance(self.atol, str):  # "scaled"
            return scaled_atol(self.rtol, self.z0, self.Gamma, self.velocity,
                               self.body2.inertia)
        if isinstance(self.atol, tuple):
            return np.array(self.atol, dtype=float)
        return self.atol

    def simulate_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of :func:`f2bp_sym.simulate` for this scenario."""
        kw: dict[str, Any] = {"method": self.method, "backend": self.backend,
                              "reconstruct": self.reconstruct,
                              "min_separation": self.min_separation}
        if self.tides is not None:
            kw["tides"] = self.tides
        if self.sun is not None:
            kw["sun"] = self.sun
        if self.method in FIXED_STEP:
            kw["h"] = self.h
        else:
            kw["rtol"] = self.rtol
            kw["atol"] = self.atol_value()
        return kw

    def build(self) -> tuple[np.ndarray, Params, np.ndarray, dict[str, Any]]:
        """``(z0 (21,), Params, t_eval, simulate kwargs)``:
        ``simulate(z0, params, t_eval, **kwargs)``."""
        return self.z0.copy(), self.params(), self.t_eval.copy(), self.simulate_kwargs()

    # ----------------------------------------------------------------------------------------
    def summary(self) -> str:
        """Human-readable resolved parameters and initial state (``f2bp show``)."""
        u = self.units
        L, M, T = u["length"], u["mass"], u["time"]
        lines = [f"scenario    {self.name}  ({self.source})"]
        if self.description:
            lines.append(f"            {self.description}")
        lines += [
            f"units       length = {L}, mass = {M}, time = {T};  G = {self.G:.10g} "
            f"{L}^3 {M}^-1 {T}^-2",
            f"order       {self.order}",
        ]
        for key, b in (("body1", self.body1), ("body2", self.body2)):
            lines.append(f"{key:<11} {b.name}")
            lines.append(f"  mass      {b.mass:.10g} {M}")
            if b.shape is not None:
                d = 2.0 * (3.0 * b.shape.volume / (4.0 * math.pi)) ** (1.0 / 3.0)
                lines.append(f"  shape     {b.shape.path}: {len(b.shape.vertices)} vertices, "
                             f"{len(b.shape.facets)} facets (volume-equivalent diameter "
                             f"{d:.6g} {L}, density {b.mass / b.volume:.6g} {M}/{L}^3)")
            if b.semi_axes is not None:
                sa = ", ".join(f"{v:.6g}" for v in b.semi_axes)
                d = 2.0 * (b.semi_axes[0] * b.semi_axes[1] * b.semi_axes[2]) ** (1.0 / 3.0)
                lines.append(f"  semi-axes [{sa}] {L}  (volume-equivalent diameter "
                             f"{d:.6g} {L}, density {b.mass / b.volume:.6g} {M}/{L}^3)")
            lines.append(f"  inertia   ({b.inertia_from}) {L}^2 {M}")
            for row in b.inertia:
                lines.append("            [" + ", ".join(f"{v:14.8e}" for v in row) + "]")
            w = float(np.linalg.norm(b.omega))
            per = f", period {2 * math.pi / w * u['time_s'] / 3600.0:.8g} h" if w > 0 else ""
            lines.append(f"  spin      ({b.spin_from}) Omega = " + _vec(b.omega)
                         + f" rad/{T}  (|Omega| = {w:.8g}{per})")
        lines.append("attitude    R = R1^T R2 =")
        for row in self.R:
            lines.append("            [" + ", ".join(f"{v: .12f}" for v in row) + "]")
        r = float(np.linalg.norm(self.Gamma))
        lines += [
            f"orbit       type = {self.orbit['type']}",
            f"  Gamma     {_vec(self.Gamma)} {L}  (separation {r:.10g} {L})",
            f"  velocity  {_vec(self.velocity)} {L}/{T}  (inertial, body-1 axes; "
            f"|v| = {np.linalg.norm(self.velocity):.10g})",
        ]
        el = state_to_elements(self.mu, self.Gamma, self.velocity)
        lines.append("  elements  (osculating, point mass) a = {a:.10g}, e = {e:.3e}, "
                     "i = {i_deg:.6g} deg, raan = {raan_deg:.6g} deg, argp = {argp_deg:.6g} deg, "
                     "nu = {true_anomaly_deg:.6g} deg".format(**el))
        if self.period is not None:
            lines.append(f"  period    {self.period:.10g} {T}  "
                         f"({self.period * u['time_s'] / 3600.0:.8g} h)")
        else:
            lines.append("  period    unbound orbit")
        n = len(self.t_eval)
        dt = self.t_eval[1] - self.t_eval[0] if n > 1 else 0.0
        orbits = f", {self.duration / self.period:.6g} orbits" if self.period else ""
        lines.append(f"time        duration {self.duration:.10g} {T}{orbits}; {n} outputs "
                     f"(step {dt:.6g} {T})")
        if self.method in FIXED_STEP:
            integ = f"h = {self.h:.6g} {T}"
        else:
            at = self.atol if isinstance(self.atol, str | float) else "per component"
            at = f"{at:.3g}" if isinstance(at, float) else at
            integ = f"rtol = {self.rtol:.3g}, atol = {at}"
        ms = "none" if self.min_separation is None else f"{self.min_separation:.6g} {L}"
        lines.append(f"integrator  {self.method}, {integ}, backend {self.backend}, "
                     f"collision below {ms}, reconstruct R1: {self.reconstruct}")
        lines.append("z0          [R (9), Pi1 (3), Pi2 (3), Gamma (3), P (3)]")
        for b in contract.STATE_BLOCKS:
            lines.append(f"  {b.name:<9} " + _vec(self.z0[b.slice]))
        for s in self.impacts:
            what = (f"dv = {_vec(s.dv)} {L}/{T}" if s.dv is not None else
                    f"impactor momentum = {_vec(s.momentum)} {M} {L}/{T}, beta = {s.beta:g}")
            when = f"t = {s.time:.6g} {T}" + (f", then the next {s.at}" if s.at else "")
            lines.append(f"impact      {s.name}: {when}; {what} ({s.frame} frame)")
        if self.tides is not None:  # the [tides] table (constant-lag torques)
            tw = self.tides
            width = "1e-3 n(t0)" if tw.sync_width is None else f"{tw.sync_width:.6g} rad/{T}"
            lines.append(f"tides       k2 = {tw.k2[0]:g}, {tw.k2[1]:g}; lag = {tw.lag[0]:g}, "
                         f"{tw.lag[1]:g} rad; radius = {tw.radius[0]:g}, {tw.radius[1]:g} {L}; "
                         f"sync width {width} (energy dissipated, not conserved)")
        return "\n".join(lines)


def _vec(v: Any) -> str:
    return "[" + ", ".join(f"{x: .10e}" for x in np.asarray(v, float).ravel()) + "]"


# --------------------------------------------------------------------------------------------
# reading the body tables
# --------------------------------------------------------------------------------------------

def read_mesh(f: Reader, bt: dict, key: str, folder: Path) -> Mesh:
    """Read and validate ``key.shape``: an OBJ file or a Didymos-style CSV folder, relative
    paths resolved against ``folder``."""
    from ...bodies import mesh  # noqa: PLC0415 (lazy: import time)

    spec = bt["shape"]
    if not isinstance(spec, str) or not spec:
        raise f.err(f"{key}.shape must be a path (OBJ file or CSV folder), got {spec!r}")
    path = Path(spec).expanduser()
    if not path.is_absolute():
        path = folder / path
    try:
        if path.is_dir():
            v, fc = mesh.read_didymos(path)
        elif path.is_file():
            v, fc = mesh.read_obj(path)
        else:
            raise f.err(f"{key}.shape = {spec!r}: no such file or folder ({path})")
        v, fc = mesh.validate_mesh(v, fc, name=f"{key}.shape {spec}")
    except F2BPInputError as exc:
        if str(exc).startswith(f.source):
            raise
        raise f.err(f"{key}.shape = {spec!r}: {exc}") from None
    except (OSError, ValueError) as exc:
        raise f.err(f"{key}.shape = {spec!r}: {exc}") from None
    return Mesh(path=str(spec), vertices=v, facets=fc, volume=float(mesh.mesh_volume(v, fc)))


def body_shape_and_mass(f: Reader, bt: dict, key: str, folder: Path) -> dict[str, Any]:
    """Name, semi-axes or mesh, mass or density and volume of the body table ``bt``
    (``mass`` None if it must come from [system])."""
    bname = f.string(bt, key, "name", key)
    semi = None
    given = [k for k in ("semi_axes", "radius", "shape") if k in bt]
    if len(given) > 1:
        raise f.err(f"give only one of {key}.{given[0]} and {key}.{given[1]}")
    mesh = read_mesh(f, bt, key, folder) if "shape" in bt else None
    if "semi_axes" in bt:
        semi = f.vector(bt, key, "semi_axes")
        if not np.all(semi > 0):
            raise f.err(f"{key}.semi_axes must be positive, got {bt['semi_axes']!r}")
        semi = tuple(float(x) for x in semi)
    elif "radius" in bt:
        r = f.number(bt, key, "radius", positive=True)
        semi = (r, r, r)
    mass = f.number(bt, key, "mass", positive=True)
    density = f.number(bt, key, "density", positive=True)
    if mass is not None and density is not None:
        raise f.err(f"give only one of {key}.mass and {key}.density")
    volume = mesh.volume if mesh is not None else (
        None if semi is None else 4.0 / 3.0 * math.pi * semi[0] * semi[1] * semi[2])
    if density is not None:
        if volume is None:
            raise f.err(f"{key}.density needs {key}.semi_axes, {key}.radius or {key}.shape")
        mass = volume * density
    return {"name": bname, "mass": mass, "density": density, "semi_axes": semi,
            "mesh": mesh, "volume": volume}


def resolve_masses(f: Reader, st: dict, raw: dict[str, dict[str, Any]]) -> None:
    """Fill in the missing masses of ``raw`` (from :func:`body_shape_and_mass`) from the
    [system] table ``st``: total minus the other body, or split by volume at equal density."""
    total = f.number(st, "system", "mass", positive=True)
    missing = [k for k in raw if raw[k]["mass"] is None]
    if not missing:
        if total is not None:
            s = raw["body1"]["mass"] + raw["body2"]["mass"]
            if abs(s - total) > 1e-9 * total:
                raise f.err(f"system.mass = {total!r} but body1 + body2 masses = {s!r}; "
                            "drop one of them")
        return
    if total is None:
        k = missing[0]
        raise f.err(f"missing field {k}.mass (or {k}.density with semi_axes, or system.mass)")
    if len(missing) == 1:
        k = missing[0]
        other = raw["body2" if k == "body1" else "body1"]["mass"]
        if not total > other:
            raise f.err(f"system.mass = {total!r} must exceed the other body's mass "
                        f"{other!r} to give {k}.mass")
        raw[k]["mass"] = total - other
        return
    vols = []
    for k in ("body1", "body2"):
        if raw[k]["volume"] is None:
            raise f.err(f"missing field {k}.mass: with system.mass alone, both bodies "
                        "need semi_axes, radius or shape (equal densities are assumed)")
        vols.append(raw[k]["volume"])
    rho = total / sum(vols)
    for k, vol in zip(("body1", "body2"), vols, strict=True):
        raw[k]["mass"] = rho * vol
        raw[k]["density"] = rho


def body_inertia(f: Reader, bt: dict, key: str, b: dict[str, Any]) -> tuple[np.ndarray, str]:
    """``(inertia tensor (3, 3), how it was given)`` of the body table ``bt``; ``b``: the
    body's shape and mass (with ``"shape"``, its :class:`Shape`, or None)."""
    default = ("polyhedron" if b["shape"] is not None
               else "ellipsoid" if b["semi_axes"] is not None else None)
    spec = bt.get("inertia", default)
    if spec is None:
        raise f.err(f"missing field {key}.inertia (or {key}.semi_axes / {key}.radius "
                    f"for a homogeneous ellipsoid, or {key}.shape)")
    if spec == "polyhedron":
        if b["shape"] is None:
            raise f.err(f"{key}.inertia = \"polyhedron\" needs {key}.shape")
        return b["shape"].integrals.I, "polyhedron"
    if isinstance(spec, str):
        if spec != "ellipsoid":
            raise f.err(f"{key}.inertia = {spec!r}: use \"ellipsoid\", \"polyhedron\", "
                        "[A, B, C] or a 3x3 matrix")
        if b["semi_axes"] is None:
            raise f.err(f"{key}.inertia = \"ellipsoid\" needs {key}.semi_axes or {key}.radius")
        return ellipsoid_inertia(b["mass"], b["semi_axes"]), "ellipsoid"
    if isinstance(spec, list) and len(spec) == 3 and all(isinstance(r, list) for r in spec):
        I = f.matrix(bt, key, "inertia")
        scale = np.max(np.abs(I))
        if np.max(np.abs(I - I.T)) > 1e-10 * scale:
            raise f.err(f"{key}.inertia must be symmetric, got {spec!r}")
        I = 0.5 * (I + I.T)
        kind = "matrix"
    elif isinstance(spec, list):
        I = np.diag(f.vector(bt, key, "inertia"))
        kind = "principal"
    else:
        raise f.err(f"{key}.inertia must be \"ellipsoid\", [A, B, C] or a 3x3 matrix, "
                    f"got {spec!r}")
    ev = np.linalg.eigvalsh(I)
    if not ev[0] > 0:
        raise f.err(f"{key}.inertia must be positive definite, got {spec!r}")
    if ev[0] + ev[1] < ev[2] * (1.0 - 1e-9):
        raise f.err(f"{key}.inertia is not a rigid body's: its principal moments "
                    f"{ev.tolist()} violate A + B >= C")
    return I, kind


def spin_spec(f: Reader, bt: dict, key: str, T: float) -> tuple[str, np.ndarray | None]:
    """``(kind, Omega or None)`` of the body table ``bt``: ``"vector"`` (spin, rad per time
    unit), ``"period"`` (period_hours about spin_axis; ``T``: seconds per time unit) or
    ``"synchronous"`` (Omega resolved from the orbit later)."""
    has_spin, has_period = "spin" in bt, "period_hours" in bt
    if has_spin and has_period:
        raise f.err(f"give only one of {key}.spin and {key}.period_hours")
    if "spin_axis" in bt and not has_period:
        raise f.err(f"{key}.spin_axis needs {key}.period_hours")
    if has_period:
        per = f.number(bt, key, "period_hours", positive=True)
        axis = f.vector(bt, key, "spin_axis") if "spin_axis" in bt else np.array([0, 0, 1.])
        n = np.linalg.norm(axis)
        if not n > 0:
            raise f.err(f"{key}.spin_axis must be non-zero, got {bt['spin_axis']!r}")
        return "period", 2.0 * math.pi / (per * 3600.0 / T) * axis / n
    if not has_spin:
        raise f.err(f"missing field {key}.spin (rad / time unit, or \"synchronous\"; or "
                    f"{key}.period_hours)")
    s = bt["spin"]
    if isinstance(s, str):
        if s != "synchronous":
            raise f.err(f"{key}.spin = {s!r}: use a vector [wx, wy, wz] or \"synchronous\"")
        return "synchronous", None
    return "vector", f.vector(bt, key, "spin")
