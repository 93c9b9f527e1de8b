"""TOML scenarios for the full two-body problem.

A scenario file describes two rigid bodies, their initial relative state and the integration
settings. :func:`load_scenario` reads one (a path, or the name of a shipped scenario such as
``didymos``) and returns a :class:`Scenario`; :meth:`Scenario.build` gives
``(z0, params, t_eval, simulate_kwargs)`` for :func:`f2bp_sym.simulate`.

Conventions (see ``docs/architecture.md`` for the state vector)
-----------------------------------------------------------------
* The reference frame is **body 1's principal frame at t0**: R1(t0) = Id, so "inertial" vectors at
  t0 are written in body-1 axes. Body 1 needs no attitude; everything else is given relative to it.
* ``z = [R (row-major), Pi1, Pi2, Gamma, P]`` with ``R = R1^T R2`` (columns: body-2 axes in
  body-1 axes), ``Pi1 = I1 Omega1 + Gamma x P``, ``Pi2 = I2 Omega2``, ``Gamma`` = from body 1's
  centre to body 2's centre in body-1 axes, ``P = m (Gammadot + Omega1 x Gamma)`` = reduced mass
  times the *inertial* relative velocity written in body-1 axes.
* Spins are angular velocities in each body's own frame: Omega1 in body-1 axes, Omega2 in body-2
  axes.
* Angles in scenario files are in degrees (keys end in ``_deg``); spin vectors in rad per time
  unit; rotation periods in hours (``period_hours``).

File format (every table and key; ``?`` = optional, with its default)
--------------------------------------------------------------------
::

    name = "example"            # ? file stem
    description = "..."         # ? ""
    order = 2                   # ? 2: order N of the mutual-potential expansion; N >= 3 uses
                                #   the inertia integrals of homogeneous ellipsoids (semi_axes)
                                #   or polyhedra (shape)

    [units]                     # ? SI. All dimensional numbers in the file are in these units,
    length = "m"                #   and the simulation runs in them: "m" | "km" | metres per unit
    mass = "kg"                 #   "kg" | "g" | "t" | kilograms per unit
    time = "s"                  #   "s" | "min" | "h" | "day" | seconds per unit
    G = 6.6743e-11              # ? CODATA 2018 G converted to these units (set 1 for G = 1)

    [system]                    # ?
    mass = 5.56e11              # ? total mass: a body with neither mass nor density gets
                                #   total - other (or, both missing, equal bulk densities)

    [body1]                     # and [body2], same keys
    name = "Didymos"            # ? "body1"
    mass = 5.2e11               # one of mass | density (with semi_axes/radius) | [system].mass
    density = 2400.0            #   (mass per length unit^3)
    semi_axes = [a, b, c]       # ? ellipsoid semi-axes along the body x, y, z axes
    radius = 380.0              # ? sphere: semi_axes = [r, r, r]
    shape = "model.obj"         # ? homogeneous polyhedron instead: a closed triangle-mesh OBJ
                                #   file, or a folder with the vertex/facet CSV pair of the
                                #   Didymos model (paths relative to the scenario file); its
                                #   inertia tensor and integrals, about its centre of mass, in
                                #   the mesh's axes (a shifted mesh is reported, never rotated)
    inertia = "ellipsoid"       # ? "ellipsoid" (default when semi-axes are given):
                                #   I = m/5 diag(b^2+c^2, a^2+c^2, a^2+b^2) (homogeneous);
                                #   or [A, B, C] principal moments; or a symmetric 3x3 (rows)
    spin = [0.0, 0.0, 7.7e-4]   # one of: spin vector (rad / time unit, own body axes),
    spin = "synchronous"        #   "synchronous" (the angular velocity of the line of centres
                                #   at t0, |Gamma x v| / |Gamma|^2 about the orbit normal),
    period_hours = 2.26         #   or a rotation period in hours about
    spin_axis = [0, 0, 1]       #   spin_axis (? [0, 0, 1], own body axes)

    [attitude]                  # ? identity: R = R1^T R2 at t0, exactly one of:
    matrix = [[...], [...], [...]]  # rows; orthonormal to 1e-6, re-orthonormalised
    quaternion = [w, x, y, z]   # scalar first, Hamilton, active (v_body1 = R v_body2); normalised
    euler313_deg = [phi, theta, psi]  # R = Rz(phi) Rx(theta) Rz(psi) (intrinsic z-x'-z'')
    euler123_deg = [phi, theta, psi]  # R = Rx(phi) Ry(theta) Rz(psi) (intrinsic x-y'-z'')
    locked = true               # body-2 x axis towards body 1, z axis along the orbit normal
    offset_deg = 0.0            # ? with locked: then rotated by this angle about the orbit normal

    [orbit]                     # type = "state" | "circular" | "keplerian"
    type = "state"
    position = [x, y, z]        # Gamma (length units, body-1 axes)
    velocity = [vx, vy, vz]     # length / time unit
    velocity_frame = "inertial" # ? "inertial": R1 (Gammadot + Omega1 x Gamma) in body-1 axes
                                #   (= P/m); "body1": Gammadot, the rate seen in the rotating frame

    type = "circular"
    separation = 1200.0         # radius (length units)
    inclination_deg = 0.0       # ? orbit plane: Q = Rz(raan) Rx(inclination) about body-1 axes
    raan_deg = 0.0              # ?
    phase_deg = 0.0             # ? argument of latitude of body 2 at t0
    speed = "order2_mean"       # ? "order2": the speed balancing the radial force of the
                                #   second-order mutual potential at t0 (point masses plus
                                #   MacCullagh terms, exact for spheres); "order2_mean" (default):
                                #   the same with the terms of non-synchronous bodies averaged
                                #   over their rotation about the orbit normal (closest to
                                #   circular for a spinning triaxial primary; equal to "order2"
                                #   for synchronous or axisymmetric bodies); "point_mass":
                                #   sqrt(G (m1 + m2) / a)

    type = "keplerian"          # two-body (point-mass) osculating elements, mu = G (m1 + m2),
    a = 1200.0                  #   reference plane: body-1 x-y plane, x axis: body-1 x axis
    e = 0.1                     #   0 <= e < 1
    i_deg = 0.0                 # ? inclination
    raan_deg = 0.0              # ? right ascension (longitude) of the ascending node
    argp_deg = 0.0              # ? argument of periapsis
    true_anomaly_deg = 0.0      # ?

    [time]
    duration = 10.0             # > 0, in `unit`
    unit = "orbits"             # ? "time_units": "s" | "min" | "hours" | "days" | "orbits"
                                #   | "time_units"; "orbits": the orbital period at t0 (circular:
                                #   2 pi a / v; otherwise the osculating Keplerian period)
    outputs_per_orbit = 200     # ? one of outputs_per_orbit | n_outputs | output_step (in `unit`);
                                #   default n_outputs = 1001 (t0 and the end included)

    [integrator]                # ?
    method = "dop853"           # ? "dop853" | "gbs" | "rk4" | "splitting"
    rtol = 1e-12                # ? > 0 (dop853, gbs)
    atol = 1e-12                # ? > 0 (dop853, gbs), absolute, in the state's units; or a list of
                                #   21 values (one per component of z); or "scaled": rtol times
                                #   each block's size at t0 (R: 1, |Pi1|, |Pi2| (at least
                                #   tr(I2)/3 times the orbital rate), |Gamma|, |P|), i.e. a
                                #   tolerance relative to each block rather than to each component
                                #   (advisable in SI units when a component is analytically zero,
                                #   e.g. the torque between spheres: a scalar 1e-12 then sits
                                #   below its round-off noise and forces tiny steps)
    h = 60.0                    # step (time units): required for rk4 / splitting, or
    steps_per_orbit = 1000      #   this many steps per orbital period
    backend = "c"               # ? "c" | "numpy"
    min_separation = "bounding" # ? stop as a collision below this separation (length units);
                                #   "bounding" (default when both bodies have semi-axes): the sum
                                #   of the largest semi-axes; false: never

    [output]                    # ?
    reconstruct = true          # ? also integrate R1(t) (body-1 inertial attitude)
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import F2BPInputError

__all__ = [
    "G_SI",
    "Body",
    "Scenario",
    "load_scenario",
    "loads_scenario",
    "shipped_scenarios",
    "resolve_scenario",
    "ellipsoid_inertia",
    "ellipsoid_integrals",
    "elements_to_state",
    "state_to_elements",
    "rotation_from_quaternion",
    "rotation_from_euler",
    "circular_speed",
]

#: Newtonian constant of gravitation, CODATA 2018, m^3 kg^-1 s^-2
G_SI = 6.67430e-11

LENGTH_UNITS = {"m": 1.0, "km": 1.0e3, "cm": 1.0e-2, "au": 1.495978707e11}
MASS_UNITS = {"kg": 1.0, "g": 1.0e-3, "t": 1.0e3}
TIME_UNITS = {
    "s": 1.0, "min": 60.0, "h": 3600.0, "hour": 3600.0, "hours": 3600.0,
    "day": 86400.0, "days": 86400.0, "d": 86400.0,
}
DURATION_UNITS = {
    "s": 1.0, "seconds": 1.0, "min": 60.0, "minutes": 60.0, "h": 3600.0, "hours": 3600.0,
    "d": 86400.0, "days": 86400.0,
}
METHODS = ("dop853", "gbs", "rk4", "splitting")  # = integrate.METHODS (tested)
FIXED_STEP = ("rk4", "splitting")
DEFAULT_N_OUTPUTS = 1001

_TOP_KEYS = {"name", "description", "order", "units", "system", "body1", "body2", "attitude",
             "orbit", "time", "integrator", "output"}
_TABLE_KEYS = {
    "units": {"length", "mass", "time", "G"},
    "system": {"mass"},
    "body": {"name", "mass", "density", "semi_axes", "radius", "shape", "inertia", "spin",
             "period_hours", "spin_axis"},
    "attitude": {"matrix", "quaternion", "euler313_deg", "euler123_deg", "locked", "offset_deg"},
    "time": {"duration", "unit", "outputs_per_orbit", "n_outputs", "output_step"},
    "integrator": {"method", "rtol", "atol", "h", "steps_per_orbit", "backend",
                   "min_separation"},
    "output": {"reconstruct"},
}
_ORBIT_KEYS = {
    "state": {"type", "position", "velocity", "velocity_frame"},
    "circular": {"type", "separation", "inclination_deg", "raan_deg", "phase_deg", "speed"},
    "keplerian": {"type", "a", "e", "i_deg", "raan_deg", "argp_deg", "true_anomaly_deg"},
}


# --------------------------------------------------------------------------------------------
# small geometry helpers (public: used by tests, `f2bp show` and the plots)
# --------------------------------------------------------------------------------------------

def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def rotation_from_quaternion(q) -> np.ndarray:
    """Rotation matrix of the quaternion ``q = [w, x, y, z]`` (scalar first, Hamilton
    convention, active: ``v' = R v``). ``q`` is normalised first."""
    q = np.asarray(q, float)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rotation_from_euler(angles_deg, sequence: str) -> np.ndarray:
    """Intrinsic Euler angles in degrees: ``"313"``: ``Rz(phi) Rx(theta) Rz(psi)``;
    ``"123"``: ``Rx(phi) Ry(theta) Rz(psi)`` (elementary rotations are active, right-handed)."""
    a, b, c = (math.radians(float(v)) for v in angles_deg)
    if sequence == "313":
        return _rz(a) @ _rx(b) @ _rz(c)
    if sequence == "123":
        return _rx(a) @ _ry(b) @ _rz(c)
    raise ValueError(f"unknown Euler sequence {sequence!r}")


def ellipsoid_inertia(mass: float, semi_axes) -> np.ndarray:
    """Principal inertia tensor of a homogeneous ellipsoid with semi-axes (a, b, c) along x, y, z:
    ``m/5 diag(b^2 + c^2, a^2 + c^2, a^2 + b^2)``."""
    a, b, c = (float(v) for v in semi_axes)
    return mass / 5.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def ellipsoid_integrals(mass: float, semi_axes, degree: int) -> dict[tuple[int, int, int], float]:
    """Inertia integrals ``T_ijk = int x^i y^j z^k dm`` (i + j + k = degree) of a homogeneous
    ellipsoid centred at the origin with its axes along x, y, z. Odd powers vanish; for even
    powers ``(2p, 2q, 2r)``: ``m a^2p b^2q c^2r * 3 G(p+1/2) G(q+1/2) G(r+1/2) /
    (2 pi (2n + 3) G(n + 3/2))`` with n = p + q + r (G = Gamma function). Keys are ordered as in
    the parameter vector (i = n..0, j = n-i..0)."""
    a, b, c = (float(v) for v in semi_axes)
    out: dict[tuple[int, int, int], float] = {}
    for i in range(degree, -1, -1):
        for j in range(degree - i, -1, -1):
            k = degree - i - j
            if i % 2 or j % 2 or k % 2:
                out[(i, j, k)] = 0.0
                continue
            p, q, r = i // 2, j // 2, k // 2
            n = p + q + r
            ball = (2.0 * math.gamma(p + 0.5) * math.gamma(q + 0.5) * math.gamma(r + 0.5)
                    / math.gamma(n + 1.5) / (2 * n + 3))
            out[(i, j, k)] = mass * a**i * b**j * c**k * ball / (4.0 * math.pi / 3.0)
    return out


def elements_to_state(mu: float, a: float, e: float, i_deg: float = 0.0, raan_deg: float = 0.0,
                      argp_deg: float = 0.0, nu_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity of an elliptic Keplerian orbit (``0 <= e < 1``, ``a > 0``).
    Angles in degrees; rotation ``Rz(raan) Rx(i) Rz(argp)`` from the perifocal frame."""
    nu = math.radians(nu_deg)
    p = a * (1.0 - e * e)
    r = p / (1.0 + e * math.cos(nu))
    r_pf = np.array([r * math.cos(nu), r * math.sin(nu), 0.0])
    v_pf = math.sqrt(mu / p) * np.array([-math.sin(nu), e + math.cos(nu), 0.0])
    Q = _rz(math.radians(raan_deg)) @ _rx(math.radians(i_deg)) @ _rz(math.radians(argp_deg))
    return Q @ r_pf, Q @ v_pf


def state_to_elements(mu: float, r, v) -> dict[str, float]:
    """Osculating Keplerian elements of (r, v): ``a, e, i_deg, raan_deg, argp_deg,
    true_anomaly_deg`` (plus ``period``, ``inf`` if unbound). For circular or equatorial orbits
    the undefined angles are set to 0 and the remaining angle measured from the x axis."""
    r = np.asarray(r, float)
    v = np.asarray(v, float)
    rn, vn = np.linalg.norm(r), np.linalg.norm(v)
    h = np.cross(r, v)
    hn = np.linalg.norm(h)
    energy = 0.5 * vn * vn - mu / rn
    a = -mu / (2.0 * energy) if energy != 0 else math.inf
    ev = np.cross(v, h) / mu - r / rn
    e = float(np.linalg.norm(ev))
    i = math.acos(max(-1.0, min(1.0, h[2] / hn)))
    nvec = np.cross([0.0, 0.0, 1.0], h)
    nn = np.linalg.norm(nvec)
    tol = 1e-11
    if nn > tol * hn:
        raan = math.atan2(nvec[1], nvec[0])
        node = nvec / nn
    else:
        raan = 0.0
        node = np.array([1.0, 0.0, 0.0])
    hhat = h / hn
    if e > tol:
        argp = math.atan2(np.dot(np.cross(node, ev), hhat), np.dot(node, ev))
        nu = math.atan2(np.dot(np.cross(ev, r), hhat), np.dot(ev, r))
    else:
        argp = 0.0
        nu = math.atan2(np.dot(np.cross(node, r), hhat), np.dot(node, r))
    period = 2.0 * math.pi * math.sqrt(a**3 / mu) if energy < 0 else math.inf
    return {"a": a, "e": e, "i_deg": math.degrees(i), "raan_deg": math.degrees(raan) % 360.0,
            "argp_deg": math.degrees(argp) % 360.0, "true_anomaly_deg": math.degrees(nu) % 360.0,
            "period": period}


def circular_speed(G: float, m1: float, m2: float, I1, I2_in_body1, u, r: float,
                   model: str = "order2", normal=None, average=(False, False)) -> float:
    """Speed of a circular relative orbit of radius r in direction u (body-1 axes).

    ``"point_mass"``: ``sqrt(G (m1 + m2) / r)``. ``"order2"``: balances the radial force of the
    second-order mutual potential ``V = -G m1 m2 / r - G / (2 r^3) (m2 X1 + m1 X2)`` with
    ``Xk = tr Ik - 3 u.Ik u`` (Ik in body-1 axes):
    ``v^2 = G (m1 + m2) / r (1 + 3 / (2 r^2) (X1 / m1 + X2 / m2))``.
    ``"order2_mean"``: the same, but for body k with ``average[k]`` true, ``Xk`` is averaged over
    the body's rotation relative to the line of centres about the orbit ``normal`` n:
    ``Xk = 3/2 n.Ik n - tr Ik / 2`` (a body spinning fast relative to the orbit)."""
    v2 = G * (m1 + m2) / r
    if model in ("order2", "order2_mean"):
        u = np.asarray(u, float) / np.linalg.norm(u)
        X = []
        for k, I in enumerate((np.asarray(I1, float), np.asarray(I2_in_body1, float))):
            if model == "order2_mean" and average[k]:
                n = np.asarray(normal, float) / np.linalg.norm(normal)
                X.append(1.5 * n @ I @ n - 0.5 * np.trace(I))
            else:
                X.append(np.trace(I) - 3.0 * u @ I @ u)
        v2 *= 1.0 + 1.5 / (r * r) * (X[0] / m1 + X[1] / m2)
    elif model != "point_mass":
        raise ValueError(f"unknown circular-speed model {model!r}")
    if not v2 > 0:
        raise ValueError("no circular orbit: the radial force is not attractive")
    return math.sqrt(v2)


# --------------------------------------------------------------------------------------------
# data classes
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Shape:
    """A homogeneous polyhedral body model read from ``shape = ...``."""

    path: str
    vertices: np.ndarray = field(repr=False)
    facets: np.ndarray = field(repr=False)
    volume: float
    radius: float  # largest vertex distance from the centre of mass

    def integrals(self, mass: float, order: int):
        """Inertia integrals up to ``order`` (exact, tetrahedra) about the centre of mass."""
        from ..bodies.shapes import polyhedron_integrals  # noqa: PLC0415 (lazy: import time)

        return polyhedron_integrals(self.vertices, self.facets, order=order, mass=mass,
                                    name=self.path)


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
    """A validated scenario; all quantities in the scenario's units (``units``)."""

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

    @property
    def m(self) -> float:
        """Reduced mass m1 m2 / (m1 + m2)."""
        return self.body1.mass * self.body2.mass / (self.body1.mass + self.body2.mass)

    @property
    def mu(self) -> float:
        return self.G * (self.body1.mass + self.body2.mass)

    def params_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for :class:`f2bp_sym.Params` (order 2: inertia tensors)."""
        return {"G": self.G, "m1": self.body1.mass, "m2": self.body2.mass,
                "I1": self.body1.inertia.copy(), "I2": self.body2.inertia.copy(),
                "order": self.order}

    def integrals(self) -> tuple[dict, dict]:
        """Inertia integrals of degrees 3..order of both bodies (homogeneous ellipsoids):
        dicts ``{(i, j, k): T_ijk}`` in the parameter-vector order."""
        out = []
        for key, body in (("body1", self.body1), ("body2", self.body2)):
            T: dict = {}
            if body.shape is not None:
                from ..core.params import integral_indices  # noqa: PLC0415

                Ti = body.shape.integrals(body.mass, self.order)
                for n in range(3, self.order + 1):
                    for e in integral_indices(n):
                        T[e] = float(Ti[e])
                out.append(T)
                continue
            if body.semi_axes is None:
                raise F2BPInputError(
                    f"{self.source}: order = {self.order} needs the shape of {key} "
                    f"(semi_axes, radius or shape) for its inertia integrals of degree >= 3")
            for n in range(3, self.order + 1):
                T.update(ellipsoid_integrals(body.mass, body.semi_axes, n))
            out.append(T)
        return out[0], out[1]

    def params(self):
        """The :class:`f2bp_sym.Params` of this scenario (imports the runtime core lazily). For
        order >= 3 the degree-3..N inertia integrals are those of homogeneous ellipsoids."""
        from ..core.params import Params  # noqa: PLC0415 (lazy by design)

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
            z = self.z0
            h = np.linalg.norm(np.cross(self.Gamma, self.velocity))
            n = float(h / (self.Gamma @ self.Gamma))  # orbital angular rate
            pi2 = max(float(np.linalg.norm(z[12:15])), np.trace(self.body2.inertia) / 3.0 * n)
            sizes = [1.0, float(np.linalg.norm(z[9:12])), pi2, float(np.linalg.norm(z[15:18])),
                     float(np.linalg.norm(z[18:21]))]
            reps = (9, 3, 3, 3, 3)
            vec = np.repeat([x if x > 0 else 1.0 for x in sizes], reps)
            return self.rtol * vec
        if isinstance(self.atol, tuple):
            return np.array(self.atol, dtype=float)
        return self.atol

    def simulate_kwargs(self) -> dict[str, Any]:
        kw: dict[str, Any] = {"method": self.method, "backend": self.backend,
                              "reconstruct": self.reconstruct,
                              "min_separation": self.min_separation}
        if self.method in FIXED_STEP:
            kw["h"] = self.h
        else:
            kw["rtol"] = self.rtol
            kw["atol"] = self.atol_value()
        return kw

    def build(self):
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
        for name, sl in (("R", slice(0, 9)), ("Pi1", slice(9, 12)), ("Pi2", slice(12, 15)),
                         ("Gamma", slice(15, 18)), ("P", slice(18, 21))):
            lines.append(f"  {name:<9} " + _vec(self.z0[sl]))
        return "\n".join(lines)


def _vec(v) -> str:
    return "[" + ", ".join(f"{x: .10e}" for x in np.asarray(v, float).ravel()) + "]"


# --------------------------------------------------------------------------------------------
# loading
# --------------------------------------------------------------------------------------------

def _shipped_dir():
    return resources.files("f2bp_sym.runtime.app").joinpath("scenarios")


def shipped_scenarios() -> dict[str, str]:
    """``{name: description}`` of the scenarios shipped with the package."""
    out: dict[str, str] = {}
    folder = _shipped_dir()
    if not folder.is_dir():
        return out
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            name = entry.name[:-5]
            try:
                data = tomllib.loads(entry.read_text(encoding="utf-8"))
                out[name] = str(data.get("description", ""))
            except (tomllib.TOMLDecodeError, OSError, UnicodeDecodeError):
                out[name] = "(unreadable)"
    return out


def resolve_scenario(spec: str | Path) -> tuple[str, str]:
    """``(text, source)`` of a scenario given as a path to a .toml file or a shipped name."""
    path = Path(spec)
    if path.is_file():
        try:
            return path.read_text(encoding="utf-8"), str(path)
        except (OSError, UnicodeDecodeError) as exc:
            raise F2BPInputError(f"{path}: cannot read scenario file: {exc}") from None
    name = str(spec)
    if "/" not in name and "\\" not in name and not name.endswith(".toml"):
        entry = _shipped_dir().joinpath(f"{name}.toml")
        if entry.is_file():
            return entry.read_text(encoding="utf-8"), f"{name} (shipped: {entry})"
    names = ", ".join(shipped_scenarios()) or "none"
    raise F2BPInputError(f"scenario {str(spec)!r}: no such file and not a shipped scenario "
                         f"(shipped: {names})")


def load_scenario(spec: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Load and validate a scenario: a path to a TOML file or a shipped name (``"didymos"``).

    ``overrides``: ``{"table.key": value}`` (or ``{"order": 3}``) applied before validation, e.g.
    ``{"integrator.method": "rk4", "integrator.h": 10.0}``."""
    text, source = resolve_scenario(spec)
    name = Path(str(spec)).stem
    return loads_scenario(text, source=source, overrides=overrides, default_name=name)


def loads_scenario(text: str, source: str = "<string>", overrides: dict[str, Any] | None = None,
                   default_name: str = "scenario") -> Scenario:
    """Validate a scenario given as TOML text; ``source`` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise F2BPInputError(f"{source}: invalid TOML: {exc}") from None
    for key, value in (overrides or {}).items():
        parts = key.split(".")
        target = data
        for p in parts[:-1]:
            nxt = target.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise F2BPInputError(f"{source}: cannot override {key!r}: {p!r} is not a table")
            target = nxt
        if value is None:
            target.pop(parts[-1], None)
        else:
            target[parts[-1]] = value
    return _Builder(data, source, text, default_name).build()


class _Builder:
    def __init__(self, data: dict, source: str, text: str, default_name: str):
        self.data = data
        self.source = source
        self.text = text
        self.default_name = default_name

    # -- validation helpers ------------------------------------------------------------------
    def err(self, msg: str) -> F2BPInputError:
        return F2BPInputError(f"{self.source}: {msg}")

    def table(self, key: str, required: bool, allowed: set[str] | None = None) -> dict:
        if key not in self.data:
            if required:
                raise self.err(f"missing table [{key}]")
            return {}
        t = self.data[key]
        if not isinstance(t, dict):
            raise self.err(f"{key} must be a table ([{key}]), got {t!r}")
        if allowed is not None:
            self.check_keys(t, key, allowed)
        return t

    @staticmethod
    def f(where: str, key: str) -> str:
        return key if not where else f"{where}.{key}"

    def check_keys(self, t: dict, where: str, allowed: set[str]) -> None:
        for k in t:
            if k not in allowed:
                place = f"in [{where}]" if where else "at top level"
                raise self.err(f"unknown field {self.f(where, k)} (allowed {place}: "
                               f"{', '.join(sorted(allowed))})")

    def number(self, t: dict, where: str, key: str, default=None, *, positive=False,
               nonneg=False, required=False) -> float | None:
        if key not in t:
            if required:
                raise self.err(f"missing field {self.f(where, key)}")
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.err(f"{self.f(where, key)} must be a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self.err(f"{self.f(where, key)} must be finite, got {v!r}")
        if positive and not v > 0:
            raise self.err(f"{self.f(where, key)} must be > 0, got {v!r}")
        if nonneg and v < 0:
            raise self.err(f"{self.f(where, key)} must be >= 0, got {v!r}")
        return v

    def integer(self, t: dict, where: str, key: str, default=None, *, minimum=None) -> int | None:
        if key not in t:
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(f"{self.f(where, key)} must be an integer, got {v!r}")
        if minimum is not None and v < minimum:
            raise self.err(f"{self.f(where, key)} must be >= {minimum}, got {v!r}")
        return v

    def string(self, t: dict, where: str, key: str, default=None, choices=None) -> str | None:
        if key not in t:
            return default
        v = t[key]
        if not isinstance(v, str):
            raise self.err(f"{self.f(where, key)} must be a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.err(f"{self.f(where, key)} = {v!r} is not one of "
                           f"{', '.join(map(repr, choices))}")
        return v

    def vector(self, t: dict, where: str, key: str, n: int = 3) -> np.ndarray:
        v = t[key]
        if (not isinstance(v, list) or len(v) != n
                or any(isinstance(x, bool) or not isinstance(x, int | float) for x in v)):
            raise self.err(f"{self.f(where, key)} must be a list of {n} numbers, got {v!r}")
        arr = np.array(v, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise self.err(f"{self.f(where, key)} must be finite, got {v!r}")
        return arr

    def matrix(self, t: dict, where: str, key: str) -> np.ndarray:
        v = t[key]
        if not (isinstance(v, list) and len(v) == 3 and all(
                isinstance(r, list) and len(r) == 3
                and all(not isinstance(x, bool) and isinstance(x, int | float) for x in r)
                for r in v)):
            raise self.err(f"{self.f(where, key)} must be a 3x3 matrix (a list of 3 rows of 3 "
                           f"numbers), got {v!r}")
        arr = np.array(v, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise self.err(f"{self.f(where, key)} must be finite, got {v!r}")
        return arr

    def unit(self, t: dict, key: str, names: dict[str, float], default: str) -> tuple[str, float]:
        if key not in t:
            return default, names[default]
        v = t[key]
        if isinstance(v, str):
            if v not in names:
                raise self.err(f"units.{key} = {v!r} is not one of "
                               f"{', '.join(map(repr, names))} (or a positive number)")
            return v, names[v]
        x = self.number(t, "units", key, positive=True)
        return f"({x:g} SI)", x

    # -- build ----------------------------------------------------------------------------------
    def build(self) -> Scenario:
        d = self.data
        self.check_keys(d, "", _TOP_KEYS)
        for k in _TOP_KEYS - {"name", "description", "order"}:
            if k in d and not isinstance(d[k], dict):
                raise self.err(f"{k} must be a table ([{k}]), got {d[k]!r}")
        name = self.string(d, "", "name", self.default_name)
        description = self.string(d, "", "description", "")
        order = self.integer(d, "", "order", 2, minimum=2)

        # units
        ut = self.table("units", False, _TABLE_KEYS["units"])
        lname, L = self.unit(ut, "length", LENGTH_UNITS, "m")
        mname, M = self.unit(ut, "mass", MASS_UNITS, "kg")
        tname, T = self.unit(ut, "time", TIME_UNITS, "s")
        G = self.number(ut, "units", "G", G_SI * M * T * T / L**3, positive=True)
        units = {"length": lname, "mass": mname, "time": tname, "length_m": L, "mass_kg": M,
                 "time_s": T}

        # bodies: masses and shapes first (a body may need the other's mass)
        raw = {}
        for key in ("body1", "body2"):
            bt = self.table(key, True, _TABLE_KEYS["body"])
            raw[key] = self.shape_and_mass(bt, key)
        self.resolve_masses(raw)
        inertia = {key: self.inertia(self.data[key], key, raw[key]) for key in raw}

        # orbit direction, plane and attitude, then speed
        ot = self.table("orbit", True)
        otype = self.string(ot, "orbit", "type", None, choices=tuple(_ORBIT_KEYS))
        if otype is None:
            raise self.err("missing field orbit.type (\"state\", \"circular\" or \"keplerian\")")
        self.check_keys(ot, "orbit", _ORBIT_KEYS[otype])
        m1, m2 = raw["body1"]["mass"], raw["body2"]["mass"]
        mu = G * (m1 + m2)
        I1, I2 = inertia["body1"][0], inertia["body2"][0]

        spins = {key: self.spin_spec(self.data[key], key, T) for key in raw}
        at = self.table("attitude", False, _TABLE_KEYS["attitude"])

        orbit_info: dict[str, Any] = {"type": otype}
        period = None
        if otype == "circular":
            a = self.number(ot, "orbit", "separation", required=True, positive=True)
            inc = self.number(ot, "orbit", "inclination_deg", 0.0)
            raan = self.number(ot, "orbit", "raan_deg", 0.0)
            phase = self.number(ot, "orbit", "phase_deg", 0.0)
            model = self.string(ot, "orbit", "speed", "order2_mean",
                                choices=("order2", "order2_mean", "point_mass"))
            Q = _rz(math.radians(raan)) @ _rx(math.radians(inc))
            ph = math.radians(phase)
            u = Q @ np.array([math.cos(ph), math.sin(ph), 0.0])
            tdir = Q @ np.array([-math.sin(ph), math.cos(ph), 0.0])
            Gamma = a * u
            R = self.attitude(at, Gamma, Q[:, 2])
            try:
                avg = tuple(spins[k][0] != "synchronous" for k in ("body1", "body2"))
                v = circular_speed(G, m1, m2, I1, R @ I2 @ R.T, u, a, model, normal=Q[:, 2],
                                   average=avg)
            except ValueError as exc:
                raise self.err(f"orbit: separation = {a!r}: {exc}") from None
            vel = v * tdir
            period = 2.0 * math.pi * a / v
            orbit_info.update(separation=a, inclination_deg=inc, raan_deg=raan, phase_deg=phase,
                              speed=model, circular_speed=v)
        elif otype == "keplerian":
            a = self.number(ot, "orbit", "a", required=True, positive=True)
            e = self.number(ot, "orbit", "e", required=True, nonneg=True)
            if e >= 1.0:
                raise self.err(f"orbit.e must be < 1 (elliptic orbits only), got {e!r}")
            ang = {k: self.number(ot, "orbit", k, 0.0)
                   for k in ("i_deg", "raan_deg", "argp_deg", "true_anomaly_deg")}
            Gamma, vel = elements_to_state(mu, a, e, ang["i_deg"], ang["raan_deg"],
                                           ang["argp_deg"], ang["true_anomaly_deg"])
            R = self.attitude(at, Gamma, np.cross(Gamma, vel))
            period = 2.0 * math.pi * math.sqrt(a**3 / mu)
            orbit_info.update(a=a, e=e, **ang)
        else:
            for k in ("position", "velocity"):
                if k not in ot:
                    raise self.err(f"missing field orbit.{k}")
            Gamma = self.vector(ot, "orbit", "position")
            vgiven = self.vector(ot, "orbit", "velocity")
            frame = self.string(ot, "orbit", "velocity_frame", "inertial",
                                choices=("inertial", "body1"))
            if not np.linalg.norm(Gamma) > 0:
                raise self.err(f"orbit.position must be non-zero, got {ot['position']!r}")
            if frame == "body1":
                if spins["body1"][0] == "synchronous":
                    raise self.err("body1.spin = \"synchronous\" needs orbit.velocity_frame = "
                                   "\"inertial\" (the spin would depend on itself)")
                vel = vgiven + np.cross(spins["body1"][1], Gamma)
            else:
                vel = vgiven
            R = self.attitude(at, Gamma, np.cross(Gamma, vel))
            el = state_to_elements(mu, Gamma, vel)
            period = el["period"] if math.isfinite(el["period"]) else None
            orbit_info.update(position=Gamma.tolist(), velocity=vgiven.tolist(),
                              velocity_frame=frame)

        # spins
        r2 = float(Gamma @ Gamma)
        n_vec = np.cross(Gamma, vel) / r2  # angular velocity of the line of centres
        omegas = {}
        for key in ("body1", "body2"):
            kind, w = spins[key]
            if kind == "synchronous":
                if not np.linalg.norm(n_vec) > 0:
                    raise self.err(f"{key}.spin = \"synchronous\": the initial orbit has no "
                                   "angular velocity (radial motion)")
                w = n_vec.copy() if key == "body1" else R.T @ n_vec
            omegas[key] = (kind, w)

        bodies = {}
        for key in ("body1", "body2"):
            b = raw[key]
            bodies[key] = Body(name=b["name"], mass=b["mass"], inertia=inertia[key][0],
                               semi_axes=b["semi_axes"], density=b["density"],
                               omega=np.asarray(omegas[key][1], float),
                               inertia_from=inertia[key][1], spin_from=omegas[key][0],
                               shape=b["shape"])

        # time grid
        duration, t_eval = self.time_grid(period, T)

        # integrator
        it = self.table("integrator", False, _TABLE_KEYS["integrator"])
        method = self.string(it, "integrator", "method", "dop853", choices=METHODS)
        rtol = self.number(it, "integrator", "rtol", 1e-12, positive=True)
        atol = self.atol(it)
        h = self.number(it, "integrator", "h", None, positive=True)
        spo = self.integer(it, "integrator", "steps_per_orbit", None, minimum=1)
        if h is not None and spo is not None:
            raise self.err("give only one of integrator.h and integrator.steps_per_orbit")
        if spo is not None:
            if period is None:
                raise self.err("integrator.steps_per_orbit needs a bound orbit (no period)")
            h = period / spo
        if method in FIXED_STEP and h is None:
            raise self.err(f"integrator.method = {method!r} needs a step: integrator.h (time "
                           "units) or integrator.steps_per_orbit")
        backend = self.string(it, "integrator", "backend", "c", choices=("c", "numpy"))
        min_sep = self.min_separation(it, bodies)
        sep0 = float(np.linalg.norm(Gamma))
        if min_sep is not None and sep0 <= min_sep:
            raise self.err(f"initial separation {sep0:.6g} is not above the collision distance "
                           f"integrator.min_separation = {min_sep:.6g}")

        outt = self.table("output", False, _TABLE_KEYS["output"])
        reconstruct = outt.get("reconstruct", True)
        if not isinstance(reconstruct, bool):
            raise self.err(f"output.reconstruct must be true or false, got {reconstruct!r}")

        # state vector
        m = m1 * m2 / (m1 + m2)
        P = m * vel
        Pi1 = I1 @ bodies["body1"].omega + np.cross(Gamma, P)
        Pi2 = I2 @ bodies["body2"].omega
        z0 = np.concatenate([R.reshape(9), Pi1, Pi2, Gamma, P])

        return Scenario(
            name=name, description=description, source=self.source, text=self.text,
            units=units, G=G, order=order, body1=bodies["body1"], body2=bodies["body2"], R=R,
            Gamma=np.asarray(Gamma, float), velocity=np.asarray(vel, float), orbit=orbit_info,
            period=period, duration=duration, t_eval=t_eval, method=method, rtol=rtol, atol=atol,
            h=h, backend=backend, min_separation=min_sep, reconstruct=reconstruct, z0=z0)

    # -- pieces ---------------------------------------------------------------------------------
    def shape_and_mass(self, bt: dict, key: str) -> dict:
        bname = self.string(bt, key, "name", key)
        semi = None
        given = [k for k in ("semi_axes", "radius", "shape") if k in bt]
        if len(given) > 1:
            raise self.err(f"give only one of {key}.{given[0]} and {key}.{given[1]}")
        shape = self.shape(bt, key) if "shape" in bt else None
        if "semi_axes" in bt:
            semi = self.vector(bt, key, "semi_axes")
            if not np.all(semi > 0):
                raise self.err(f"{key}.semi_axes must be positive, got {bt['semi_axes']!r}")
            semi = tuple(float(x) for x in semi)
        elif "radius" in bt:
            r = self.number(bt, key, "radius", positive=True)
            semi = (r, r, r)
        mass = self.number(bt, key, "mass", positive=True)
        density = self.number(bt, key, "density", positive=True)
        if mass is not None and density is not None:
            raise self.err(f"give only one of {key}.mass and {key}.density")
        volume = shape.volume if shape is not None else (
            None if semi is None else 4.0 / 3.0 * math.pi * semi[0] * semi[1] * semi[2])
        if density is not None:
            if volume is None:
                raise self.err(f"{key}.density needs {key}.semi_axes, {key}.radius or "
                               f"{key}.shape")
            mass = volume * density
        return {"name": bname, "mass": mass, "density": density, "semi_axes": semi,
                "shape": shape, "volume": volume}

    def shape(self, bt: dict, key: str) -> Shape:
        """Read and validate ``key.shape``: an OBJ file or a Didymos-style CSV folder."""
        from ..bodies import mesh  # noqa: PLC0415 (lazy: import time)

        spec = bt["shape"]
        if not isinstance(spec, str) or not spec:
            raise self.err(f"{key}.shape must be a path (OBJ file or CSV folder), got {spec!r}")
        path = Path(spec).expanduser()
        if not path.is_absolute():
            src = Path(self.source.split(" (shipped: ")[-1].rstrip(")"))
            base = src.parent if src.suffix == ".toml" else Path.cwd()
            path = base / path
        try:
            if path.is_dir():
                v, f = mesh.read_didymos(path)
            elif path.is_file():
                v, f = mesh.read_obj(path)
            else:
                raise self.err(f"{key}.shape = {spec!r}: no such file or folder ({path})")
            v, f = mesh.validate_mesh(v, f, name=f"{key}.shape {spec}")
        except F2BPInputError as exc:
            if str(exc).startswith(self.source):
                raise
            raise self.err(f"{key}.shape = {spec!r}: {exc}") from None
        except (OSError, ValueError) as exc:
            raise self.err(f"{key}.shape = {spec!r}: {exc}") from None
        vol = float(mesh.mesh_volume(v, f))
        import warnings  # noqa: PLC0415

        from ..bodies.shapes import polyhedron_integrals  # noqa: PLC0415

        with warnings.catch_warnings():  # the shift is reported when the integrals are made
            warnings.simplefilter("ignore")
            com = polyhedron_integrals(v, f, order=2, mass=1.0, name=str(spec)).com
        radius = float(np.max(np.linalg.norm(v - com, axis=1)))
        return Shape(path=str(spec), vertices=v, facets=f, volume=vol, radius=radius)

    def resolve_masses(self, raw: dict) -> None:
        st = self.table("system", False, _TABLE_KEYS["system"])
        total = self.number(st, "system", "mass", positive=True)
        missing = [k for k in raw if raw[k]["mass"] is None]
        if not missing:
            if total is not None:
                s = raw["body1"]["mass"] + raw["body2"]["mass"]
                if abs(s - total) > 1e-9 * total:
                    raise self.err(f"system.mass = {total!r} but body1 + body2 masses = {s!r}; "
                                   "drop one of them")
            return
        if total is None:
            k = missing[0]
            raise self.err(f"missing field {k}.mass (or {k}.density with semi_axes, or "
                           "system.mass)")
        if len(missing) == 1:
            k = missing[0]
            other = raw["body2" if k == "body1" else "body1"]["mass"]
            if not total > other:
                raise self.err(f"system.mass = {total!r} must exceed the other body's mass "
                               f"{other!r} to give {k}.mass")
            raw[k]["mass"] = total - other
            return
        vols = []
        for k in ("body1", "body2"):
            if raw[k]["volume"] is None:
                raise self.err(f"missing field {k}.mass: with system.mass alone, both bodies "
                               "need semi_axes, radius or shape (equal densities are assumed)")
            vols.append(raw[k]["volume"])
        rho = total / sum(vols)
        for k, vol in zip(("body1", "body2"), vols, strict=True):
            raw[k]["mass"] = rho * vol
            raw[k]["density"] = rho

    def inertia(self, bt: dict, key: str, b: dict) -> tuple[np.ndarray, str]:
        default = ("polyhedron" if b["shape"] is not None
                   else "ellipsoid" if b["semi_axes"] is not None else None)
        spec = bt.get("inertia", default)
        if spec is None:
            raise self.err(f"missing field {key}.inertia (or {key}.semi_axes / {key}.radius "
                           f"for a homogeneous ellipsoid, or {key}.shape)")
        if spec == "polyhedron":
            if b["shape"] is None:
                raise self.err(f"{key}.inertia = \"polyhedron\" needs {key}.shape")
            return b["shape"].integrals(b["mass"], 2).I, "polyhedron"
        if isinstance(spec, str):
            if spec != "ellipsoid":
                raise self.err(f"{key}.inertia = {spec!r}: use \"ellipsoid\", \"polyhedron\", "
                               "[A, B, C] or a 3x3 matrix")
            if b["semi_axes"] is None:
                raise self.err(f"{key}.inertia = \"ellipsoid\" needs {key}.semi_axes or "
                               f"{key}.radius")
            return ellipsoid_inertia(b["mass"], b["semi_axes"]), "ellipsoid"
        if isinstance(spec, list) and len(spec) == 3 and all(isinstance(r, list) for r in spec):
            I = self.matrix(bt, key, "inertia")
            scale = np.max(np.abs(I))
            if np.max(np.abs(I - I.T)) > 1e-10 * scale:
                raise self.err(f"{key}.inertia must be symmetric, got {spec!r}")
            I = 0.5 * (I + I.T)
            kind = "matrix"
        elif isinstance(spec, list):
            I = np.diag(self.vector(bt, key, "inertia"))
            kind = "principal"
        else:
            raise self.err(f"{key}.inertia must be \"ellipsoid\", [A, B, C] or a 3x3 matrix, "
                           f"got {spec!r}")
        ev = np.linalg.eigvalsh(I)
        if not ev[0] > 0:
            raise self.err(f"{key}.inertia must be positive definite, got {spec!r}")
        if ev[0] + ev[1] < ev[2] * (1.0 - 1e-9):
            raise self.err(f"{key}.inertia is not a rigid body's: its principal moments "
                           f"{ev.tolist()} violate A + B >= C")
        return I, kind

    def spin_spec(self, bt: dict, key: str, T: float) -> tuple[str, np.ndarray | None]:
        has_spin, has_period = "spin" in bt, "period_hours" in bt
        if has_spin and has_period:
            raise self.err(f"give only one of {key}.spin and {key}.period_hours")
        if "spin_axis" in bt and not has_period:
            raise self.err(f"{key}.spin_axis needs {key}.period_hours")
        if has_period:
            per = self.number(bt, key, "period_hours", positive=True)
            axis = self.vector(bt, key, "spin_axis") if "spin_axis" in bt else np.array([0, 0, 1.])
            n = np.linalg.norm(axis)
            if not n > 0:
                raise self.err(f"{key}.spin_axis must be non-zero, got {bt['spin_axis']!r}")
            return "period", 2.0 * math.pi / (per * 3600.0 / T) * axis / n
        if not has_spin:
            raise self.err(f"missing field {key}.spin (rad / time unit, or \"synchronous\"; or "
                           f"{key}.period_hours)")
        s = bt["spin"]
        if isinstance(s, str):
            if s != "synchronous":
                raise self.err(f"{key}.spin = {s!r}: use a vector [wx, wy, wz] or "
                               "\"synchronous\"")
            return "synchronous", None
        return "vector", self.vector(bt, key, "spin")

    def attitude(self, at: dict, Gamma: np.ndarray, normal: np.ndarray) -> np.ndarray:
        given = [k for k in ("matrix", "quaternion", "euler313_deg", "euler123_deg", "locked")
                 if k in at]
        if len(given) > 1:
            raise self.err(f"give only one of attitude.{', attitude.'.join(given)}")
        if "offset_deg" in at and given != ["locked"]:
            raise self.err("attitude.offset_deg needs attitude.locked = true")
        if not given:
            return np.eye(3)
        k = given[0]
        if k == "matrix":
            R = self.matrix(at, "attitude", "matrix")
            if np.max(np.abs(R.T @ R - np.eye(3))) > 1e-6 or np.linalg.det(R) < 0:
                raise self.err(f"attitude.matrix must be a rotation (orthonormal to 1e-6, det "
                               f"+1), got {at['matrix']!r}")
            U, _, Vt = np.linalg.svd(R)
            return U @ Vt
        if k == "quaternion":
            q = self.vector(at, "attitude", "quaternion", 4)
            if not np.linalg.norm(q) > 0:
                raise self.err(f"attitude.quaternion must be non-zero, got {at['quaternion']!r}")
            return rotation_from_quaternion(q)
        if k in ("euler313_deg", "euler123_deg"):
            return rotation_from_euler(self.vector(at, "attitude", k), k[5:8])
        if at["locked"] is not True:
            raise self.err(f"attitude.locked must be true (or absent), got {at['locked']!r}")
        nn = np.linalg.norm(normal)
        if not nn > 0:
            raise self.err("attitude.locked: the initial orbit has no plane (radial motion)")
        a3 = normal / nn
        a1 = -Gamma / np.linalg.norm(Gamma)
        a1 = a1 - (a1 @ a3) * a3
        a1 /= np.linalg.norm(a1)
        R = np.column_stack([a1, np.cross(a3, a1), a3]) + 0.0  # no negative zeros
        off = self.number(at, "attitude", "offset_deg", 0.0)
        return _axis_angle(a3, math.radians(off)) @ R if off else R

    def time_grid(self, period: float | None, T: float) -> tuple[float, np.ndarray]:
        tt = self.table("time", True, _TABLE_KEYS["time"])
        dur = self.number(tt, "time", "duration", required=True)
        if not dur > 0:
            raise self.err(f"time.duration must be > 0, got {tt['duration']!r}")
        unit = self.string(tt, "time", "unit", "time_units",
                           choices=(*DURATION_UNITS, "orbits", "time_units"))
        if unit == "orbits":
            if period is None:
                raise self.err("time.unit = \"orbits\" needs a bound initial orbit")
            scale = period
        elif unit == "time_units":
            scale = 1.0
        else:
            scale = DURATION_UNITS[unit] / T
        duration = dur * scale
        given = [k for k in ("outputs_per_orbit", "n_outputs", "output_step") if k in tt]
        if len(given) > 1:
            raise self.err(f"give only one of time.{', time.'.join(given)}")
        if "outputs_per_orbit" in tt:
            k = self.integer(tt, "time", "outputs_per_orbit", minimum=1)
            if period is None:
                raise self.err("time.outputs_per_orbit needs a bound initial orbit")
            n = max(2, int(math.ceil(duration / period * k - 1e-9)) + 1)
        elif "output_step" in tt:
            step = self.number(tt, "time", "output_step", positive=True) * scale
            if step > duration:
                raise self.err(f"time.output_step = {tt['output_step']!r} exceeds the duration")
            n = int(math.floor(duration / step * (1.0 + 1e-12))) + 1
            t = np.arange(n) * step
            if duration - t[-1] > 1e-9 * step:
                t = np.append(t, duration)
            return duration, t
        else:
            n = self.integer(tt, "time", "n_outputs", DEFAULT_N_OUTPUTS, minimum=2)
        if n > 50_000_000:
            raise self.err(f"too many outputs ({n}); raise time.output_step")
        return duration, np.linspace(0.0, duration, n)

    def atol(self, it: dict):
        v = it.get("atol", 1e-12)
        if isinstance(v, str):
            if v != "scaled":
                raise self.err(f"integrator.atol = {v!r}: use a number, 21 numbers or \"scaled\"")
            return v
        if isinstance(v, list):
            arr = self.vector(it, "integrator", "atol", 21)
            if not np.all(arr > 0):
                raise self.err(f"integrator.atol must be positive, got {v!r}")
            return tuple(float(x) for x in arr)
        return self.number(it, "integrator", "atol", 1e-12, positive=True)

    def min_separation(self, it: dict, bodies: dict) -> float | None:
        v = it.get("min_separation", "bounding")
        r1, r2 = bodies["body1"].bounding_radius, bodies["body2"].bounding_radius
        if v is False:
            return None
        if v == "bounding":
            if r1 is None or r2 is None:
                if "min_separation" in it:
                    raise self.err("integrator.min_separation = \"bounding\" needs semi_axes, "
                                   "radius or shape for both bodies")
                return None
            return r1 + r2
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.err(f"integrator.min_separation must be a distance, \"bounding\" or "
                           f"false, got {v!r}")
        return self.number(it, "integrator", "min_separation", nonneg=True) or None
