"""The interface contract between the code generator and the runtime: one source of truth.

Pure Python (no NumPy, no SymPy), imported by :mod:`f2bp_sym.codegen` (which prints these
numbers into the generated headers and modules) and by the runtime (which slices with them).
docs/architecture.md explains the layouts; nothing else in the package writes them down.

State ``z`` (:data:`NSTATE` doubles), blocks in order (:data:`STATE_BLOCKS`)::

    R (9, row-major, R = R1^T R2) | Pi1 (3) | Pi2 (3) | Gamma (3) | P (3)

The attitude-augmented state ``y = [z, R1 (9, row-major)]`` has :data:`NSTATE_ATTITUDE`
doubles; the variational state ``y = [z, Phi (21 x 21, row-major)]`` of ``rhs_variational``
has :data:`NSTATE_VARIATIONAL`.  Parameter vector ``p`` (:func:`nparams` doubles)::

    G | m1 | m2 | I1 (9) | I2 (9) | I1^-1 (9) | I2^-1 (9) | T1_ijk (degrees 3..N) | T2_ijk

Use the slices (``z[..., GAMMA]``) and :func:`block_shape`, never literal numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "ATTITUDE_BLOCKS",
    "BACKENDS",
    "DP",
    "EVENT_KINDS",
    "FUNCTIONS",
    "TAYLOR_FUNCTIONS",
    "TAYLOR_MAX_ORDER",
    "TAYLOR_MODEL_ORDERS",
    "TaylorFunction",
    "GAMMA",
    "GM_SUN",
    "IMPACT_BLOCKS",
    "NIN_IMPACT",
    "METHODS",
    "NSTATE",
    "NSTATE_ATTITUDE",
    "NSTATE_SOLAR",
    "NSTATE_VARIATIONAL",
    "NSTATE_SENSITIVITY",
    "NIN_PARAM_JACOBIAN",
    "DENSE_PARAM_JACOBIAN",
    "SENSITIVITY_BLOCKS",
    "SENSITIVITY_LAYOUT",
    "SENSITIVITY_MAX",
    "nstate_sensitivity",
    "sensitivity_parameters",
    "PHI",
    "P",
    "PARAM_BLOCKS",
    "PARAM_FIXED",
    "PI1",
    "PI2",
    "POTENTIAL_BLOCKS",
    "R",
    "R1",
    "RB",
    "R_IMP",
    "SOLAR_BLOCKS",
    "STATE_BLOCKS",
    "STATUS_CODES",
    "STATUS_NAMES",
    "TIDE_BLOCKS",
    "NTIDE",
    "VARIATIONAL_BLOCKS",
    "VB",
    "VELOCITY_BLOCKS",
    "Block",
    "Function",
    "block",
    "integral_indices",
    "integral_offsets",
    "n_integrals",
    "nparams",
    "output_block",
    "param_block",
    "param_multi_indices",
    "reflection_zero_params",
    "tide_block",
    "tide_offset",
]


@dataclass(frozen=True)
class Block:
    """A named block of a flat vector: entries ``start .. start + size - 1``, viewed as
    ``shape`` (row-major)."""

    name: str
    start: int
    shape: tuple[int, ...]

    @property
    def size(self) -> int:
        n = 1
        for d in self.shape:
            n *= d
        return n

    @property
    def stop(self) -> int:
        return self.start + self.size

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)


def _blocks(spec: tuple[tuple[str, tuple[int, ...]], ...], start: int = 0) -> tuple[Block, ...]:
    out = []
    k = start
    for name, shape in spec:
        b = Block(name, k, shape)
        out.append(b)
        k = b.stop
    return tuple(out)


#: blocks of the reduced state z
STATE_BLOCKS: tuple[Block, ...] = _blocks(
    (("R", (3, 3)), ("Pi1", (3,)), ("Pi2", (3,)), ("Gamma", (3,)), ("P", (3,)))
)
NSTATE: int = STATE_BLOCKS[-1].stop
#: blocks appended to z in the attitude-augmented state y = [z, R1]
ATTITUDE_BLOCKS: tuple[Block, ...] = _blocks((("R1", (3, 3)),), NSTATE)
NSTATE_ATTITUDE: int = ATTITUDE_BLOCKS[-1].stop

_BY_NAME = {b.name: b for b in STATE_BLOCKS + ATTITUDE_BLOCKS}

#: blocks appended to z in the variational state y = [z, Phi] read by ``rhs_variational``:
#: the state-transition matrix Phi = dz(t)/dz(t0) (NSTATE x NSTATE, row-major)
VARIATIONAL_BLOCKS: tuple[Block, ...] = _blocks((("Phi", (NSTATE, NSTATE)),), NSTATE)
NSTATE_VARIATIONAL: int = VARIATIONAL_BLOCKS[-1].stop
#: slice of Phi in the variational state
PHI: slice = VARIATIONAL_BLOCKS[0].slice

#: parameter sensitivities S = dz(t)/dp_sel (NSTATE x k, k <= SENSITIVITY_MAX selected physical
#: parameters, see :data:`SENSITIVITY_LAYOUT`) integrated with z and Phi by ``rhs_sensitivity``
SENSITIVITY_MAX: int = 24
#: blocks appended to [z, Phi] in the sensitivity state read by ``rhs_sensitivity``, drawn at
#: their largest (k = SENSITIVITY_MAX): ``y = [z, Phi, k, sel (k), S (NSTATE x k, row-major)]``
#: with ``k`` and the selected parameter indices ``sel_c`` (entries of p) stored as doubles
#: (integers; their derivatives are 0, so every stepper keeps them exactly); with k columns y
#: has :func:`nstate_sensitivity` ``(k)`` entries and S starts at ``PHI.stop + 1 + k``
SENSITIVITY_BLOCKS: tuple[Block, ...] = _blocks(
    (("k", ()), ("sel", (SENSITIVITY_MAX,)), ("S", (NSTATE, SENSITIVITY_MAX))), NSTATE_VARIATIONAL)
#: the largest sensitivity state (k = SENSITIVITY_MAX), the ``nin`` of ``rhs_sensitivity``
NSTATE_SENSITIVITY: int = SENSITIVITY_BLOCKS[-1].stop
#: name of the dense parameter Jacobian a derivation spec gives (``out[i * nparams(order) + q]
#: = d zdot_i / d p[q]`` per :data:`SENSITIVITY_LAYOUT`); generated as a function of its own
#: (C ``f2bp_oN_dzdot_dp``) that ``param_jacobian`` and ``rhs_sensitivity`` call
DENSE_PARAM_JACOBIAN: str = "dzdot_dp"
#: input of ``param_jacobian``: x = [z, k, sel (k)] (at most this many entries)
NIN_PARAM_JACOBIAN: int = NSTATE + 1 + SENSITIVITY_MAX
#: what a sensitivity column is (``param_jacobian``, ``rhs_sensitivity``, derivation/sensitivity.py)
SENSITIVITY_LAYOUT: str = (
    "column c is d/dq for the physical parameter q read at p[sel_c], all other physical "
    "parameters (G, m1, m2, I1, I2 upper triangle, T1_ijk, T2_ijk) held fixed; an inertia "
    "entry I_ab (a <= b, its row-major slot) moves I_ab and I_ba together and includes the chain "
    "rule through I^-1 (dK = -K dI K); the lower-triangle slots of I1/I2 and the slots of "
    "I1^-1/I2^-1 are not parameters (zero columns)"
)


def nstate_sensitivity(k: int) -> int:
    """Entries of the sensitivity state ``[z, Phi, k, sel (k), S (NSTATE x k)]``."""
    if not 0 <= k <= SENSITIVITY_MAX:
        raise ValueError(f"k must be in 0..{SENSITIVITY_MAX}, got {k!r}")
    return NSTATE_VARIATIONAL + 1 + k + NSTATE * k


#: blocks appended to y = [z, R1] in the input x = [z, R1, dp, r_imp] of the generated
#: ``impact``: an impulse on body 2 (inertial frame) at a point of body 2 (body-2 frame)
IMPACT_BLOCKS: tuple[Block, ...] = _blocks((("dp", (3,)), ("r_imp", (3,))), NSTATE_ATTITUDE)
NIN_IMPACT: int = IMPACT_BLOCKS[-1].stop
#: slices of the impulse and its point in x
DP: slice = IMPACT_BLOCKS[0].slice
R_IMP: slice = IMPACT_BLOCKS[1].slice

#: blocks appended to y = [z, R1] in the solar state y = [z, R1, rb, vb, GMsun] read by
#: ``rhs_solar`` and ``energy_solar`` (derivation/solar.py): the barycentre's heliocentric
#: position (from the Sun) and velocity, inertial frame, and the Sun's G M_sun (constant)
SOLAR_BLOCKS: tuple[Block, ...] = _blocks(
    (("rb", (3,)), ("vb", (3,)), ("GMsun", ())), NSTATE_ATTITUDE
)
NSTATE_SOLAR: int = SOLAR_BLOCKS[-1].stop
#: slices of the heliocentric position, velocity and G M_sun in the solar state
RB: slice = SOLAR_BLOCKS[0].slice
VB: slice = SOLAR_BLOCKS[1].slice
GM_SUN: slice = SOLAR_BLOCKS[2].slice


def block(name: str) -> Block:
    """The state block called ``name`` (``"R"``, ``"Pi1"``, ``"Pi2"``, ``"Gamma"``, ``"P"``,
    ``"R1"``)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"no state block {name!r}; blocks: {sorted(_BY_NAME)}") from None


R: slice = block("R").slice
PI1: slice = block("Pi1").slice
PI2: slice = block("Pi2").slice
GAMMA: slice = block("Gamma").slice
P: slice = block("P").slice
R1: slice = block("R1").slice

#: fixed part of the parameter vector p, before the inertia integrals
PARAM_BLOCKS: tuple[Block, ...] = _blocks(
    (
        ("G", ()),
        ("m1", ()),
        ("m2", ()),
        ("I1", (3, 3)),
        ("I2", (3, 3)),
        ("I1_inv", (3, 3)),
        ("I2_inv", (3, 3)),
    )
)
PARAM_FIXED: int = PARAM_BLOCKS[-1].stop
_PARAM_BY_NAME = {b.name: b for b in PARAM_BLOCKS}


def param_block(name: str) -> Block:
    """The parameter block called ``name`` (``"G"``, ``"m1"``, ``"m2"``, ``"I1"``, ``"I2"``,
    ``"I1_inv"``, ``"I2_inv"``)."""
    try:
        return _PARAM_BY_NAME[name]
    except KeyError:
        raise KeyError(f"no parameter block {name!r}; blocks: {sorted(_PARAM_BY_NAME)}") from None


def integral_indices(n: int) -> list[tuple[int, int, int]]:
    """Index triples (i, j, k), i + j + k = n, in the contract order (i = n..0, j = n-i..0):
    (n,0,0), (n-1,1,0), (n-1,0,1), (n-2,2,0), ..."""
    return [(i, j, n - i - j) for i in range(n, -1, -1) for j in range(n - i, -1, -1)]


def n_integrals(order: int) -> int:
    """Number of inertia integrals of one body for degrees 3..order."""
    return sum((n + 1) * (n + 2) // 2 for n in range(3, order + 1))


def nparams(order: int) -> int:
    """Length of the parameter vector for a mutual potential of the given order."""
    return PARAM_FIXED + 2 * n_integrals(order)


def integral_offsets(order: int) -> tuple[int, int]:
    """Offsets in p of body 1's and body 2's inertia integrals (degree 3 first)."""
    return PARAM_FIXED, PARAM_FIXED + n_integrals(order)


def param_multi_indices(order: int) -> dict[int, tuple[int, int, int]]:
    """The moment of the mass distribution each entry of p is built from, as the multi-index
    ``(i, j, k)`` of ``mu[x^i y^j z^k]`` in its body's frame: ``T_ijk`` its own index; the
    inertia tensor's slot (a, b) and the same slot of its inverse, ``e_a + e_b`` (for a != b,
    ``I_ab = -mu[x_a x_b]``; a diagonal entry holds only even second moments, and the inverse
    of a diagonal tensor is diagonal). G and the masses (degree 0) are left out."""
    out: dict[int, tuple[int, int, int]] = {}
    for name in ("I1", "I2", "I1_inv", "I2_inv"):
        base = param_block(name).start
        for a in range(3):
            for b in range(3):
                e = [0, 0, 0]
                e[a] += 1
                e[b] += 1
                out[base + 3 * a + b] = (e[0], e[1], e[2])
    k = PARAM_FIXED
    for _body in (1, 2):
        for n in range(3, order + 1):
            for e3 in integral_indices(n):
                out[k] = e3
                k += 1
    return out


def reflection_zero_params(order: int) -> tuple[int, ...]:
    """Entries of p that vanish when both bodies are symmetric under the three reflections
    ``x_a -> -x_a`` of their body frames (ellipsoids and boxes in principal axes, any body with
    its three mirror planes on its axes): a moment ``mu[x^i y^j z^k]`` with an odd exponent
    changes sign under the reflection of that axis, so it is zero
    (:func:`param_multi_indices`). The generated ``rhs_sym`` reads these entries as 0."""
    return tuple(k for k, e in sorted(param_multi_indices(order).items())
                 if any(x % 2 for x in e))


#: the tide parameters of ``rhs_tidal``, appended to p (offsets relative to
#: :func:`tide_offset`): Love numbers k2, lag angles (rad), radii of body 1 and body 2, and the
#: width (rad/s) of the smooth sign at synchronous rotation (derivation/tides.py)
TIDE_BLOCKS: tuple[Block, ...] = _blocks(
    (("k2", (2,)), ("lag", (2,)), ("radius", (2,)), ("sync_width", ()))
)
NTIDE: int = TIDE_BLOCKS[-1].stop
_TIDE_BY_NAME = {b.name: b for b in TIDE_BLOCKS}


def tide_block(name: str) -> Block:
    """The tide-parameter block called ``name`` (``"k2"``, ``"lag"``, ``"radius"``,
    ``"sync_width"``), offsets relative to :func:`tide_offset`."""
    try:
        return _TIDE_BY_NAME[name]
    except KeyError:
        raise KeyError(f"no tide block {name!r}; blocks: {sorted(_TIDE_BY_NAME)}") from None


def tide_offset(order: int) -> int:
    """First entry of the tide block in the parameter vector ``[p, tide]`` read by
    ``rhs_tidal``: right after the order's ``nparams(order)`` entries."""
    return nparams(order)


def sensitivity_parameters(order: int) -> dict[str, int]:
    """The physical parameters a sensitivity may be taken in (:data:`SENSITIVITY_LAYOUT`), by
    name, with the entry of p their column reads: ``"G"``, ``"m1"``, ``"m2"``, ``"I1[a,b]"`` and
    ``"I2[a,b]"`` (a <= b, the row-major slot), ``"T1_ijk"`` / ``"T2_ijk"`` (degree 3..order)."""
    out = {name: param_block(name).start for name in ("G", "m1", "m2")}
    for name in ("I1", "I2"):
        base = param_block(name).start
        for a in range(3):
            for b in range(a, 3):
                out[f"{name}[{a},{b}]"] = base + 3 * a + b
    k = PARAM_FIXED
    for body in (1, 2):
        for n in range(3, order + 1):
            for e in integral_indices(n):
                out[f"T{body}_{e[0]}{e[1]}{e[2]}"] = k
                k += 1
    return out


@dataclass(frozen=True)
class Function:
    """A generated function ``f(y, p, out)``: reads ``nin`` doubles of state, writes
    ``shape`` (row-major) per state."""

    name: str
    nin: int
    shape: tuple[int, ...]
    description: str
    #: entries of p read after the order's ``nparams(order)`` (``rhs_tidal``: the tide block)
    p_extra: int = 0

    @property
    def nout(self) -> int:
        n = 1
        for d in self.shape:
            n *= d
        return n


#: the generated functions, in the order they are generated
FUNCTIONS: dict[str, Function] = {
    f.name: f
    for f in (
        Function("rhs", NSTATE, (NSTATE,), "zdot = {z, H}"),
        Function("jacobian", NSTATE, (NSTATE, NSTATE), "out[i*21 + j] = d zdot_i / d z_j"),
        Function("energy", NSTATE, (), "H"),
        Function("casimir", NSTATE, (), "C = |Pi1 + R Pi2|^2"),
        Function(
            "potential",
            NSTATE,
            (19,),
            "[V, dV/dGamma (3), dV/dR row-major (9), {Pi1, V} (3), {Pi2, V} (3)]",
        ),
        Function("velocities", NSTATE, (9,), "[Omega1 (3), Omega2 (3), Gammadot (3)]"),
        Function(
            "rhs_attitude",
            NSTATE_ATTITUDE,
            (NSTATE_ATTITUDE,),
            "ydot = [zdot, R1 hat(Omega1)] for y = [z, R1 (9, row-major)]",
        ),
        Function(
            "impact",
            NIN_IMPACT,
            (NSTATE,),
            "z after an impulse dp (inertial) at r_imp (body-2 frame) on body 2, "
            "x = [z, R1, dp, r_imp]",
        ),
        Function(
            "rhs_variational",
            NSTATE_VARIATIONAL,
            (NSTATE_VARIATIONAL,),
            "ydot = [zdot, J(z) Phi] for y = [z, Phi (21x21, row-major)], J = jacobian",
        ),
        Function(
            "rhs_tidal",
            NSTATE,
            (NSTATE,),
            "zdot = {z, H} plus the constant-lag tidal torques and their back-reaction, "
            "p = [p, k2 (2), lag (2), radius (2), sync_width]",
            p_extra=NTIDE,
        ),
        Function(
            "rhs_solar",
            NSTATE_SOLAR,
            (NSTATE_SOLAR,),
            "ydot for y = [z, R1, rb, vb, GMsun] with the Sun's Hill quadrupole "
            "(derivation/solar.py)",
        ),
        Function(
            "energy_solar",
            NSTATE_SOLAR,
            (),
            "H + V_ext (not conserved: the Sun moves) for y = [z, R1, rb, vb, GMsun]",
        ),
        Function(
            "energy_gradient", NSTATE, (NSTATE,), "out[l] = dH/dz_l (ambient, all 21 slots)"),
        Function(
            "energy_hessian", NSTATE, (NSTATE, NSTATE), "out[l*21 + j] = d2H / dz_l dz_j"),
        Function(
            "casimir_gradient", NSTATE, (NSTATE,), "out[l] = dC/dz_l, C = |Pi1 + R Pi2|^2"),
        Function(
            "casimir_hessian", NSTATE, (NSTATE, NSTATE), "out[l*21 + j] = d2C / dz_l dz_j"),
        Function(
            "param_jacobian",
            NIN_PARAM_JACOBIAN,
            (NSTATE, SENSITIVITY_MAX),
            f"out[i*{SENSITIVITY_MAX} + c] = d zdot_i / d p[sel_c] for x = [z, k, sel (k)], "
            f"c < k (else 0)",
        ),
        Function(
            "rhs_sensitivity",
            NSTATE_SENSITIVITY,
            (NSTATE_SENSITIVITY,),
            "ydot = [zdot, J Phi, 0 (1 + k), J S + dzdot/dp[:, sel]] for "
            "y = [z, Phi, k, sel (k), S (21 x k)]",
        ),
        Function(
            "rhs_sym",
            NSTATE,
            (NSTATE,),
            "zdot = {z, H} for reflection-symmetric bodies: the entries "
            "reflection_zero_params(N) of p are taken as 0 (not read)",
        ),
    )
}

@dataclass(frozen=True)
class TaylorFunction:
    """A generated Taylor-coefficient function ``f(order, z, p, work, coef)``: the normalised
    Taylor coefficients ``coef[k*NSTATE + i] = z_i^[k]`` (k = 0..order) of the solution of
    ``zdot = rhs(z)`` through z, from the Taylor-mode program of the contract function
    ``rhs`` (codegen/taylor.py)."""

    name: str
    rhs: str
    description: str


#: the generated Taylor-coefficient functions (a different signature from :data:`FUNCTIONS`)
TAYLOR_FUNCTIONS: dict[str, TaylorFunction] = {
    f.name: f
    for f in (
        TaylorFunction("taylor", "rhs", "Taylor coefficients of the solution of zdot = rhs(z)"),
        TaylorFunction("taylor_sym", "rhs_sym",
                       "Taylor coefficients of the solution of zdot = rhs_sym(z)"),
    )
}
#: highest Taylor (coefficient) order the Taylor-coefficient functions accept
TAYLOR_MAX_ORDER = 40
#: orders of the mutual potential whose generated code has the Taylor-coefficient functions
#: (at order 6 they alone take ~300 s to compile with -O3, +48% on the order-6 library's 627 s;
#: method "taylor" is refused at the other orders)
TAYLOR_MODEL_ORDERS: tuple[int, ...] = (2, 3, 4)


#: blocks of the ``velocities`` output (body-1 spin in body-1 axes, body-2 spin in body-2 axes,
#: the rate of Gamma seen in body-1 axes)
VELOCITY_BLOCKS: tuple[Block, ...] = _blocks(
    (("Omega1", (3,)), ("Omega2", (3,)), ("Gammadot", (3,)))
)

#: blocks of the ``potential`` output: the potential, its gradient in Gamma, its derivative in R
#: (row-major) and the brackets {Pi1, V}, {Pi2, V} (the potential torques in body-1 and body-2 axes)
POTENTIAL_BLOCKS: tuple[Block, ...] = _blocks(
    (("V", ()), ("dV_dGamma", (3,)), ("dV_dR", (3, 3)), ("Pi1_V", (3,)), ("Pi2_V", (3,)))
)
_OUTPUT_BLOCKS = {
    "potential": {b.name: b for b in POTENTIAL_BLOCKS},
    "velocities": {b.name: b for b in VELOCITY_BLOCKS},
}


def output_block(function: str, name: str) -> Block:
    """The block called ``name`` of the output of the generated ``function`` (``"potential"``:
    ``"V"``, ``"dV_dGamma"``, ``"dV_dR"``, ``"Pi1_V"``, ``"Pi2_V"``; ``"velocities"``:
    ``"Omega1"``, ``"Omega2"``, ``"Gammadot"``)."""
    try:
        blocks = _OUTPUT_BLOCKS[function]
    except KeyError:
        known = sorted(_OUTPUT_BLOCKS)
        raise KeyError(f"no output blocks for {function!r}; known: {known}") from None
    try:
        return blocks[name]
    except KeyError:
        raise KeyError(
            f"no block {name!r} in the output of {function!r}; blocks: {sorted(blocks)}"
        ) from None


#: integration methods of the runtime
METHODS: tuple[str, ...] = ("dop853", "gbs", "rk4", "splitting", "taylor")
#: right-hand side backends of the runtime
BACKENDS: tuple[str, ...] = ("c", "numpy")

#: status codes of the C steppers (printed into f2bp_integrators.h's companion header)
STATUS_CODES: dict[str, int] = {
    "success": 0,
    "collision": 1,
    "max_steps": 2,
    "nonfinite": 3,
    "step_too_small": 4,
    "bad_input": 5,
    "event": 6,
}
STATUS_NAMES: dict[int, str] = {v: k for k, v in STATUS_CODES.items()}

#: event kinds of the steppers (C codes)
EVENT_KINDS: dict[str, int] = {
    "separation": 0,
    "radial_velocity": 1,
    "half_plane": 2,
    "time": 3,
}
