"""TOML scenarios for the full two-body problem.

Modules: :mod:`.fields` (typed reading of tables, errors naming the field), :mod:`.geometry`
(rotations, Euler angles and quaternions, the initial attitude), :mod:`.orbits` (Keplerian
elements <-> state, the circular speed, the [orbit] table), :mod:`.system` (bodies, masses,
inertia from shapes, the :class:`Scenario` record and its ``params()``), :mod:`.settings` (time
grid, integrator and output settings), :mod:`.loader` (TOML reading, validation,
:func:`load_scenario`, :func:`loads_scenario`, :func:`shipped_scenarios`,
:func:`resolve_scenario`).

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
    method = "dop853"           # ? "dop853" | "gbs" | "rk4" | "splitting" | "taylor"
    rtol = 1e-12                # ? > 0 (dop853, gbs, taylor)
    atol = 1e-12                # ? > 0 (adaptive), absolute, in the state's units; or a list of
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

from .geometry import rotation_from_euler, rotation_from_quaternion
from .loader import (
    LENGTH_UNITS,
    MASS_UNITS,
    TIME_UNITS,
    load_scenario,
    loads_scenario,
    resolve_scenario,
    resolve_scenario_file,
    shipped_scenarios,
)
from .orbits import circular_speed, elements_to_state, state_to_elements
from .settings import DEFAULT_N_OUTPUTS, DURATION_UNITS, FIXED_STEP, METHODS
from .system import G_SI, Body, Scenario, Shape, ellipsoid_inertia

__all__ = [
    "DEFAULT_N_OUTPUTS",
    "DURATION_UNITS",
    "FIXED_STEP",
    "G_SI",
    "LENGTH_UNITS",
    "MASS_UNITS",
    "METHODS",
    "TIME_UNITS",
    "Body",
    "Scenario",
    "Shape",
    "circular_speed",
    "elements_to_state",
    "ellipsoid_inertia",
    "load_scenario",
    "loads_scenario",
    "resolve_scenario",
    "resolve_scenario_file",
    "rotation_from_euler",
    "rotation_from_quaternion",
    "shipped_scenarios",
    "state_to_elements",
]
