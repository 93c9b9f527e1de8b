"""The resumable integrator of the F2BP, :class:`Integrator`, and :func:`simulate` on top of it.

Methods (:data:`f2bp_sym.contract.METHODS`):

``"dop853"``
    Dormand-Prince 8(5,3) with Hairer's error estimator and step-size control and the
    7th-order dense output: outputs are interpolated at the requested times (steps are never
    shortened to hit output times, only the last step of a propagation ends exactly on its
    final time), so the trajectory does not depend on how many outputs are requested.
    Compensated arithmetic (hi + lo tableau, y and t carried with their rounding errors) for
    ``rtol < 1e-13`` (``precision="auto"``; ``"plain"`` and ``"compensated"`` force a mode).
``"gbs"``
    Gragg-Bulirsch-Stoer extrapolation (Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.9),
    adaptive order and step, compensated, with a degree <= 7 dense output whose error is
    checked (a step containing an output time may be shortened: with many outputs per orbit,
    about one step per output).  ``sequence``: ``"romberg"`` (default), ``"bulirsch"``,
    ``"harmonic"``, ``"odex"`` (n_j = 4j - 2: a dense output of degree 2k after Hairer &
    Ostermann on every step, its error estimate in the step-size control, so outputs never
    change the steps and cost interpolation only; its round-off floor is higher than
    romberg's, see docs/performance.md).  C backend only.
``"taylor"``
    Taylor-series method (``csrc/f2bp_taylor.c``) over the generated Taylor-coefficient
    functions ``f2bp_oN_taylor`` / ``_taylor_sym`` (Taylor-mode recurrences of the rhs
    program, codegen/taylor.py): order ``ceil(-ln(rtol)/2 + 1)`` (Jorba & Zou 2005), step from
    the last two coefficients with the componentwise scale ``atol + rtol |z_i|``, y and t
    compensated, outputs from the step's polynomial (they never change the steps).  Plain
    rhs only: no events, ``min_separation``, attitude, tides, Sun or variational equations;
    the expansion-limit warning is checked at the output times only.  C backend only, orders
    :data:`f2bp_sym.contract.TAYLOR_MODEL_ORDERS`.
``"rk4"``
    Classical fixed-step Runge-Kutta.  Output rule (also for ``"splitting"``): from the start of
    an output interval (the current time or the previous output time) to the next output the
    integrator takes ``k = ceil(dt / h - 1e-9)`` equal steps, so no step exceeds ``h`` and every
    output lies on the step grid.  C backend only.
``"splitting"``
    Symplectic Lie-group splitting (drift / free rigid rotations / potential kick, in inertial
    variables), Strang (``splitting_order=2``) or Yoshida (4); R1 and R2 are only ever multiplied
    by exact rotations.  Always carries R1.  C backend only.

The stepping loop runs in C; Python calls it once per chunk (a step budget tuned to about 0.1 s
of work), shows progress between chunks and catches Ctrl-C there (status ``"interrupted"``,
the outputs reached are kept).  Without a C compiler (``backend="numpy"``, or ``"c"`` with no
compiler found) ``dop853`` runs SciPy's DOP853 on the generated NumPy right-hand side
(:mod:`.fallback`, needs SciPy): same method and tolerances, not the same steps.

Events (:class:`~.events.Event`) are located by each stepper on its own interpolant (the
fixed-step methods after every step, by re-stepping); the ``min_separation`` keyword is a
terminal separation event whose stop is reported as ``status="collision"``.

Validity of the expansion: the order-N mutual potential is a series that converges only while
the bodies' bounding spheres are apart, ``|Gamma| > r1 + r2`` (force errors of several per cent
below it).  When the radii are known (``Params(..., radii=(r1, r2))``, ``Params.from_integrals``
with radii), an internal non-terminal separation event at ``r1 + r2`` issues one
:class:`~.errors.F2BPExpansionWarning` per integrator where the separation first falls below
it (located exactly, not only at output times); ``min_separation="radii"`` stops there instead
(``status="collision"``).

Variational equations (``variational=True``; dop853, gbs and rk4 on the C backend): the
state-transition matrix ``Phi(t) = dz(t)/dz(t0)`` obeys ``dPhi/dt = J(z) Phi``, ``Phi(t0) = I``
(J = d zdot/dz, the generated jacobian).  The C loop integrates ``y = [z, Phi]`` (462 doubles)
with the generated ``rhs_variational``; the error norm of dop853/gbs runs over z only
(``error_mask``), so the steps, and z itself, are those of the plain run bit for bit, and Phi is
the method's own discrete derivative of that step sequence (``Solution.stm``).  Assigning
``.z`` restarts Phi at the identity (the STM from the new state).  With
``sensitivities=("m2", ...)`` the parameter sensitivities ``S = dz(t)/dq`` (``dS/dt = J S +
d zdot/dq``, ``S(t0) = 0``) ride along (generated ``rhs_sensitivity``, state
``[z, Phi, k, sel, S]`` of :data:`f2bp_sym.contract.SENSITIVITY_BLOCKS`), also outside the
error norm; assigning ``.z`` restarts S at zero.

Solar gravity (``sun=Sun(...)``, :mod:`.sun`; dop853, gbs and rk4): the C loop integrates
``y = [z, R1, rb, vb, GMsun]`` (37 doubles, :data:`f2bp_sym.contract.SOLAR_BLOCKS`) with the
generated ``rhs_solar`` (derivation/solar.py): the barycentre's heliocentric Kepler orbit,
started from the Sun's elements at t0, and the Sun's Hill quadrupole on the mutual orbit and
on both attitudes.  R1 is carried (the Sun breaks the rotational symmetry; ``R1_0`` is body 1's
attitude in the frame of the elements).  The splitting method integrates the isolated pair and
refuses a Sun.  The right-hand side depends on time through the Sun: H, the Casimir and
``H + V_ext`` are not conserved (:class:`Solution`, docs/solar.md).

Tolerances: ``rtol``/``atol`` belong to the adaptive methods (dop853, gbs) only; rk4 and
splitting take the step ``h`` and refuse tolerances.  ``rtol`` below what double precision can
reach is refused (:data:`RTOL_MIN_PLAIN` for plain arithmetic, :data:`RTOL_MIN_COMPENSATED` for
the compensated path).  Without a tolerance floor such a run rejects steps until ``max_steps``.
"""

from __future__ import annotations

import inspect
import math
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ... import contract
from . import backends
from .checks import (
    check_atol,
    check_finite,
    check_max_steps,
    check_positive,
    check_rotation_matrix,
    check_state,
    check_times,
)
from .errors import F2BPExpansionWarning, F2BPInputError
from .events import Event, EventRecord
from .sensitivity import resolve_sensitivities
from .solution import Solution
from .sun import Sun
from .tides import Tides, tidal_parameters

__all__ = ["RTOL_MIN_COMPENSATED", "RTOL_MIN_PLAIN", "STATUSES", "VARIATIONAL_METHODS",
           "Integrator", "simulate"]

#: possible values of :attr:`Solution.status` and :attr:`Integrator.status`
STATUSES = ("success", "collision", "event", "interrupted", "max_steps", "nonfinite",
            "step_too_small")
_CODE = contract.STATUS_CODES
_ADAPTIVE = ("dop853", "gbs", "taylor")
_FIXED = ("rk4", "splitting")
_DOP853_PRECISIONS = ("auto", "plain", "compensated")
_GBS_SEQUENCES = ("romberg", "bulirsch", "harmonic", "odex")
_ZGAMMA = contract.GAMMA
_NZ = contract.NSTATE
_NY = contract.NSTATE_ATTITUDE
_NV = contract.NSTATE_VARIATIONAL
_PHI = contract.PHI
_NS = contract.NSTATE_SOLAR
#: methods that integrate the variational equations (``variational=True``)
VARIATIONAL_METHODS = ("dop853", "gbs", "rk4")
#: default tolerances of the adaptive methods (``rtol=None``/``atol=None`` select them)
DEFAULT_RTOL = 1e-12
DEFAULT_ATOL = 1e-12
#: smallest rtol accepted with plain double arithmetic (dop853 precision="plain", the SciPy
#: fallback): the machine epsilon.  The state itself is rounded to eps/2 relative at every step,
#: so a smaller relative local error cannot be held, whatever the error estimate says (the
#: estimate sees the truncation error only: measured on a Kepler-like orbit, m2/m1 = 1e-3,
#: e = 0.2 and 0.8, one period, atol = rtol, plain dop853 still "succeeds" down to rtol = 1e-20
#: with meaningless accuracy, and grinds to max_steps below 1e-21).
RTOL_MIN_PLAIN = float(np.finfo(np.float64).eps)
#: smallest rtol accepted on the compensated path (dop853 "auto" below 1e-13 or
#: "compensated", gbs): the state is carried as hi + lo, but the right-hand side is evaluated in
#: plain double.  Measured on the same orbits (steps for one period): gbs 89 at 1e-19, 2486 at
#: 1e-20, 95606 at 1e-21, max_steps (200000, 10 s) at 1e-22; compensated dop853 200 at 1e-19,
#: 7499 at 1e-20, max_steps at 1e-22 (at e = 0.2 already 57000 at 1e-19).  Below 1e-20 the runs
#: grind; rtol = 1e-30 used to run 30 s to max_steps.
RTOL_MIN_COMPENSATED = 1e-20
#: dop853 precision="auto" takes the compensated path below this rtol
#: (F2BP_DOP853_COMPENSATED_RTOL of csrc/f2bp_integrators.h)
AUTO_COMPENSATED_BELOW = 1e-13


def _caller_level() -> int:
    """``stacklevel`` of the first frame outside this module, for a warning issued here (the
    user's call of simulate, Integrator or a propagate method)."""
    frame = inspect.currentframe()
    level = 0
    while frame is not None and frame.f_code.co_filename == __file__:
        frame = frame.f_back
        level += 1
    return level


def _progress_printer(method: str) -> Callable[[float, float], None]:
    last = [0.0]

    def show(t: float, frac: float) -> None:
        now = time.monotonic()
        if now - last[0] >= 0.2 or frac >= 1.0:
            last[0] = now
            sys.stderr.write(f"\rf2bp_sym {method}: {100.0 * frac:5.1f}%  t = {t:.6g}")
            sys.stderr.flush()

    return show


def _check_taylor(order: int, attitude: bool, tides: Any, sun: Any, events: Sequence[Any],
                  min_separation: Any) -> None:
    """Refuse with method ``"taylor"`` what its Taylor-coefficient functions do not cover."""
    if order not in contract.TAYLOR_MODEL_ORDERS:
        raise F2BPInputError(f"method 'taylor': the generated code of order {order} has no "
                             f"Taylor-coefficient functions (orders "
                             f"{contract.TAYLOR_MODEL_ORDERS}); use 'dop853' or 'gbs'")
    refused = [what for what, on in (("attitude=True", attitude), ("tides=...", tides),
                                     ("sun=...", sun), ("events", tuple(events)),
                                     ("min_separation", min_separation)) if on]
    if refused:
        raise F2BPInputError(f"method 'taylor' integrates the plain rhs only (no events, "
                             f"attitude, tides or Sun); got {', '.join(refused)}: use method "
                             f"'dop853' or 'gbs' for these")


def _check_tides(tides: Any, method: str, attitude: bool, variational: bool) -> None:
    """Refuse ``tides=`` with what integrates the conservative equations only."""
    if not isinstance(tides, Tides):
        raise F2BPInputError(f"tides must be an f2bp_sym.Tides or None, got {tides!r}")
    if method == "splitting":
        raise F2BPInputError(
            "tides=...: method 'splitting' is a symplectic (Hamiltonian) splitting and cannot "
            "integrate the dissipative tidal torques; use 'dop853', 'gbs' or 'rk4'")
    if variational:
        raise F2BPInputError("tides=... cannot be combined with variational=True (the "
                             "variational equations are those of the conservative flow)")
    if attitude:
        raise F2BPInputError("tides=... cannot be combined with attitude=True (reconstruct): "
                             "the attitude-augmented equations are those of the conservative "
                             "flow")


# --------------------------------------------------------------------------------------------
# the integrator
# --------------------------------------------------------------------------------------------


class Integrator:
    """A resumable integrator of the F2BP with a writable state and events.

    ``Integrator(z0, p, method="dop853", rtol=None, atol=None, h=None, t0=0.0, attitude=False,
    events=())`` starts at ``(t0, z0)``; ``p`` is a :class:`Params` (or a parameter vector,
    validated as fully: :meth:`Params.from_vector`). ``propagate_until(t)`` advances to ``t``;
    ``propagate_grid(t_eval)`` advances through the sorted times ``t_eval`` (``t_eval[0] >=
    .t``) and returns a :class:`Solution` with the state there. ``.t``, ``.z`` (and with
    ``attitude=True`` the inertial attitude of body 1, ``.R1``, R1(t0) = ``R1_0`` or the
    identity) are the current time and state; assigning ``.z`` (or ``.R1``) between calls
    restarts the step control at the new state (e.g. after an impulse). ``.events`` lists the
    :class:`EventRecord` found so far; ``.stats`` the cumulative work; ``.status``/``.message``
    describe how the last call ended.

    Options: ``rtol``, ``atol`` (a scalar or one value per component of z; dop853/gbs only,
    default 1e-12 each; ``rtol`` must be >= :data:`RTOL_MIN_PLAIN` with plain arithmetic,
    >= :data:`RTOL_MIN_COMPENSATED` on the compensated path; rk4/splitting refuse them),
    ``h`` (the step of rk4/splitting, required; the initial step of dop853/gbs, optional),
    ``backend`` (``"c"``, or ``"numpy"``: the SciPy fallback), ``min_separation`` (a distance:
    a terminal separation event, status ``"collision"``, located after every step for every
    method; ``"radii"``: the sum of the bounding radii ``p.radii``, where the expansion stops
    converging), ``splitting_order`` (2 or 4),
    ``precision`` (dop853: ``"auto"``, ``"plain"``, ``"compensated"``), ``sequence`` (gbs:
    ``"romberg"``, ``"bulirsch"``, ``"harmonic"``, ``"odex"``), ``max_steps`` (per propagate call),
    ``variational`` (integrate the state-transition matrix with z: dop853, gbs, rk4 on the C
    backend, not with ``attitude=True``; ``.stm`` and ``Solution.stm``), ``tides`` (a
    :class:`~.tides.Tides`: integrate the generated ``rhs_tidal``, the constant-lag tidal
    torques and their back-reaction, docs/tides.md; dop853, gbs, rk4 and the SciPy fallback;
    refused with splitting, ``variational=True`` and ``attitude=True``), ``sun`` (a
    :class:`~.sun.Sun`: solar gravity, dop853/gbs/rk4, carries R1; a vector ``atol`` then has
    ``NSTATE_SOLAR`` = 37 entries, ``[z, R1, rb, vb, GMsun]``; ``.heliocentric`` and
    ``Solution.solar``), ``sensitivities``
    (with ``variational=True``: names of physical parameters, e.g. ``("m2", "I2", "T2_300")``,
    resolved by :func:`~f2bp_sym.runtime.core.sensitivity.resolve_sensitivities`; the
    sensitivities ``S = dz(t)/dq`` obey ``dS/dt = J S + d zdot/dq``, ``S(t0) = 0``, generated
    ``rhs_sensitivity``; ``.sensitivities``, ``Solution.sensitivities``; what each column holds
    fixed: :data:`f2bp_sym.contract.SENSITIVITY_LAYOUT`).

    Expansion limit: when ``p`` carries the bounding radii (``p.radii``) and ``min_separation``
    is not ``"radii"``, the first fall of ``|Gamma|`` below ``r1 + r2`` (an internal,
    non-terminal separation event, located exactly) issues one
    :class:`~.errors.F2BPExpansionWarning`; it is not listed in :attr:`events`.
    """

    def __init__(
        self,
        z0: Any,
        p: Any,
        method: str = "dop853",
        *,
        rtol: float | None = None,
        atol: Any = None,
        h: float | None = None,
        t0: float = 0.0,
        attitude: bool = False,
        events: Sequence[Event] = (),
        backend: str = "c",
        R1_0: Any = None,
        min_separation: float | str | None = None,
        splitting_order: int = 2,
        precision: str = "auto",
        sequence: str = "romberg",
        max_steps: int = 10_000_000,
        variational: bool = False,
        tides: Tides | None = None,
        sun: Sun | None = None,
        sensitivities: Sequence[str] | None = None,
    ) -> None:
        if method not in contract.METHODS:
            raise F2BPInputError(f"method must be one of {contract.METHODS}, got {method!r}")
        if backend not in contract.BACKENDS:
            raise F2BPInputError(f"backend must be one of {contract.BACKENDS}, got {backend!r}")
        self._order, self._pvec = backends.resolve_params(p)
        self._params = p
        z0 = check_state(z0)
        t0 = check_finite("t0", t0)
        self._method = method
        self._attitude = bool(attitude)
        if not isinstance(variational, bool):
            raise F2BPInputError(f"variational must be True or False, got {variational!r}")
        self._variational = variational
        self._sens_names: tuple[str, ...] = ()
        self._sens_index: tuple[int, ...] = ()
        if sensitivities is not None:
            if not variational:
                raise F2BPInputError("sensitivities=... needs variational=True (S = dz/dp is "
                                     "integrated with the state-transition matrix)")
            self._sens_names, self._sens_index = resolve_sensitivities(sensitivities,
                                                                       self._order)
        if variational:
            if method not in VARIATIONAL_METHODS:
                raise F2BPInputError(
                    f"variational=True: method {method!r} cannot integrate the variational "
                    f"equations; use one of {VARIATIONAL_METHODS}"
                )
            if self._attitude:
                raise F2BPInputError(
                    "variational=True cannot be combined with attitude=True (reconstruct): "
                    "the variational state is [z, Phi]; integrate R1 in a separate run"
                )
            if backend != "c":
                raise F2BPInputError(
                    f"variational=True needs backend='c' (the C loop), got backend={backend!r}"
                )
        if method == "taylor":
            _check_taylor(self._order, self._attitude, tides, sun, events, min_separation)
        self._tides = tides
        if tides is not None:
            _check_tides(tides, method, self._attitude, variational)
        if sun is not None and tides is not None:
            raise F2BPInputError("tides=... and sun=... cannot be combined yet (each has its own "
                                 "generated right-hand side: rhs_tidal, rhs_solar)")
        if sun is not None:
            if not isinstance(sun, Sun):
                raise F2BPInputError(f"sun must be an f2bp_sym.Sun (or None), got {sun!r}")
            if method == "splitting":
                raise F2BPInputError(
                    "sun=...: the splitting method integrates the isolated pair's Hamiltonian "
                    "(autonomous, rotation invariant) and cannot take the Sun's time-dependent "
                    "tide; use method 'dop853', 'gbs' or 'rk4'"
                )
            if variational:
                raise F2BPInputError("sun=... cannot be combined with variational=True")
            self._attitude = True
        self._sun = sun
        carries_R1 = self._attitude or method == "splitting"
        dim = _NY if self._attitude and method != "splitting" else _NZ
        if sun is not None:
            dim = _NS
        if method in _ADAPTIVE:
            rtol = check_positive("rtol", DEFAULT_RTOL if rtol is None else rtol)
            atol = check_atol(DEFAULT_ATOL if atol is None else atol, dim)
            h = None if h is None else check_positive("h", h)
        else:
            given = [f"{k}={v!r}" for k, v in (("rtol", rtol), ("atol", atol)) if v is not None]
            if given:
                raise F2BPInputError(
                    f"method {method!r} is a fixed-step method: it takes the step h, not "
                    f"tolerances (got {', '.join(given)}); pass h=... (or use an adaptive "
                    f"method, 'dop853' or 'gbs', for rtol/atol)"
                )
            if h is None:
                raise F2BPInputError(f"method {method!r} needs a step size h > 0, got h=None")
            h = check_positive("h", h)
        if precision not in _DOP853_PRECISIONS:
            raise F2BPInputError(f"precision must be one of {_DOP853_PRECISIONS}, got "
                                 f"{precision!r}")
        if sequence not in _GBS_SEQUENCES:
            raise F2BPInputError(f"sequence must be one of {_GBS_SEQUENCES}, got {sequence!r}")
        if splitting_order not in (2, 4):
            raise F2BPInputError(f"splitting_order must be 2 or 4, got {splitting_order!r}")
        if backend == "numpy" and method != "dop853":
            raise F2BPInputError(
                f"method {method!r} needs backend='c' (a C compiler); the NumPy backend runs "
                f"'dop853' only (SciPy's DOP853 on the generated NumPy code)"
            )
        self._max_steps = check_max_steps(max_steps)
        r1 = np.eye(3) if R1_0 is None else check_rotation_matrix(R1_0)

        evs = list(events)
        for k, ev in enumerate(evs):
            if not isinstance(ev, Event):
                raise F2BPInputError(f"events[{k}] must be an f2bp_sym.Event, got {ev!r}")
            if ev.needs_attitude and not carries_R1:
                raise F2BPInputError(
                    f"events[{k}] ({ev.name!r}, kind 'half_plane') needs body 1's attitude: "
                    f"pass attitude=True"
                )
        self._collision_index: int | None = None
        self._expansion_index: int | None = None
        self._expansion_warned = False
        self._min_sep = 0.0
        radii = getattr(p, "radii", None)
        self._contact = None if radii is None else float(radii[0] + radii[1])
        sep0 = float(np.linalg.norm(z0[_ZGAMMA]))
        if isinstance(min_separation, str):
            if min_separation != "radii":
                raise F2BPInputError(
                    f"min_separation must be a distance >= 0, \"radii\" or None, got "
                    f"{min_separation!r}"
                )
            if self._contact is None:
                raise F2BPInputError(
                    "min_separation=\"radii\" needs the bodies' bounding radii: pass a Params "
                    "with radii=(r1, r2) (Params(..., radii=...), Params.from_integrals(..., "
                    "radii=...)); a raw parameter vector carries none"
                )
            min_separation = self._contact
        if min_separation is not None:
            try:
                min_sep = float(min_separation)
            except (TypeError, ValueError):
                raise F2BPInputError(
                    f"min_separation must be a number >= 0, got {min_separation!r}"
                ) from None
            if not (math.isfinite(min_sep) and min_sep >= 0.0):
                raise F2BPInputError(
                    f"min_separation must be finite and >= 0, got {min_separation!r}"
                )
            if sep0 < min_sep:
                raise F2BPInputError(
                    f"z0: the separation |Gamma| = {sep0:.6g} is already below "
                    f"min_separation = {min_sep:.6g}"
                )
            if min_sep > 0.0:
                self._min_sep = min_sep
                self._collision_index = len(evs)
                evs.append(Event.separation(min_sep, direction=-1, terminal=True,
                                            name="min_separation"))
        if self._contact is not None and not (self._min_sep >= self._contact):
            if sep0 < self._contact:
                self._warn_expansion(self._contact, sep0, t0, "at the start")
            elif method == "taylor":  # no events: checked at the output times
                pass
            else:
                self._expansion_index = len(evs)
                evs.append(Event.separation(self._contact, direction=-1, terminal=False,
                                            name="expansion_limit"))
        self._events = tuple(evs)
        self._records: list[EventRecord] = []

        self._backend = backends.get_backend(self._order, backend)
        if self._backend.name != "c" and variational:
            raise F2BPInputError(
                "variational=True needs a C compiler (none found): the variational equations "
                "are integrated in the C loop only"
            )
        if self._backend.name != "c" and method != "dop853":
            raise F2BPInputError(
                f"method {method!r} needs a C compiler (none found); without one only "
                f"'dop853' runs (SciPy's DOP853 on the generated NumPy code)"
            )
        if method in _ADAPTIVE:
            compensated = self._backend.name == "c" and (
                method in ("gbs", "taylor") or precision == "compensated"
                or (precision == "auto" and rtol < AUTO_COMPENSATED_BELOW))
            floor = RTOL_MIN_COMPENSATED if compensated else RTOL_MIN_PLAIN
            if rtol < floor:
                path = ("the compensated path" if compensated else
                        "plain double precision" + (" (the SciPy fallback)"
                                                    if self._backend.name != "c" else ""))
                raise F2BPInputError(
                    f"rtol = {rtol!r} is below what {method} can reach with {path}: rtol "
                    f"must be >= {floor:g}"
                    + ("" if compensated or self._backend.name != "c" else
                       f" (>= {RTOL_MIN_COMPENSATED:g} with precision='compensated' or "
                       f"'auto')")
                )
        # [p, tide] for rhs_tidal (tides.sync_width=None: a fraction of z0's orbital rate)
        self._pstep = self._pvec if tides is None else tidal_parameters(p, tides, z0)
        y0 = np.concatenate([z0, r1.ravel()]) if dim == _NY else z0
        if sun is not None:
            rb, vb = sun.state(t0)
            y0 = np.concatenate([z0, r1.ravel(), rb, vb, [sun.GM]])
        if variational:
            y0 = np.concatenate([z0, np.eye(_NZ).ravel()])
            if self._sens_names:
                y0 = np.concatenate([y0, self._sens_tail()])
        self._stepper = self._make_stepper(method, y0, t0, rtol=rtol, atol=atol, h=h,
                                           r1=r1, splitting_order=splitting_order,
                                           precision=precision, sequence=sequence)
        self._carries_R1 = carries_R1
        self._stm_t0 = t0
        self.status = "success"
        self.message = "not started"

    def _sens_tail(self) -> np.ndarray:
        """``[k, sel (k), S = 0 (21 x k)]``: the sensitivity blocks at the start
        (:data:`f2bp_sym.contract.SENSITIVITY_BLOCKS`)."""
        k = len(self._sens_index)
        return np.concatenate([[float(k)], np.asarray(self._sens_index, dtype=np.float64),
                               np.zeros(_NZ * k)])

    def _warn_expansion(self, contact: float, sep: float, t: float, where: str) -> None:
        if self._expansion_warned:
            return
        self._expansion_warned = True
        warnings.warn(
            f"f2bp_sym: the separation |Gamma| = {sep:.6g} is below r1 + r2 = {contact:.6g} "
            f"(the sum of the bounding radii) {where} t = {t:.17g}: the order-{self._order} "
            f"expansion of the mutual potential does not converge there (forces off by per "
            f"cents); pass min_separation=\"radii\" to stop at that distance",
            F2BPExpansionWarning,
            stacklevel=_caller_level(),
        )

    def _system(self, n: int) -> str:
        """The generated right-hand side this run integrates (a system of
        :data:`f2bp_sym.contract.FUNCTIONS`) for a state of ``n`` entries; the constructor
        has refused the combinations that have none (tides with the Sun, the attitude or the
        variational equations; the Sun with the variational equations)."""
        if self._variational:
            return "rhs_sensitivity" if self._sens_names else "rhs_variational"
        if self._sun is not None:
            return "rhs_solar"
        if self._tides is not None:
            return "rhs_tidal"
        return "rhs_attitude" if n == _NY else "rhs"

    def _make_stepper(self, method: str, y0: np.ndarray, t0: float, *, rtol, atol, h, r1,
                      splitting_order: int, precision: str, sequence: str):
        be, p = self._backend, self._pstep
        evs = self._events
        # C rhs: the kernel specialised for p when it applies (rhs_sym), else the general one
        system = self._system(y0.size)
        if be.name == "c":
            system = be.select(system, p)
        self._kernel = system
        if be.name != "c":
            from .fallback import ScipyDop853  # noqa: PLC0415 - SciPy only without a compiler

            return ScipyDop853(be.system_fn(system, p), y0, t0, rtol=rtol, atol=atol,
                               h0=h or 0.0, events=evs)
        from . import steppers  # noqa: PLC0415 - loads ctypes wrappers only when integrating

        fn = be.system_ptr(system)
        mask = None
        if self._variational:
            # error control on z only: the steps are those of the plain run
            mask = np.zeros(y0.size, dtype=np.uint8)
            mask[:_NZ] = 1
            if np.ndim(atol) > 0:  # the entries of Phi (and S) are outside the norm: any value
                atol = np.concatenate([atol, np.ones(y0.size - _NZ)])
        if method == "dop853":
            return steppers.Dop853(be.lib, fn, p, y0, t0, rtol=rtol, atol=atol, h0=h or 0.0,
                                   precision=precision, events=evs, error_mask=mask)
        if method == "gbs":
            return steppers.Gbs(be.lib, fn, p, y0, t0, rtol=rtol, atol=atol, h0=h or 0.0,
                                sequence=sequence, events=evs, error_mask=mask)
        if method == "taylor":
            tf = next(f for f in contract.TAYLOR_FUNCTIONS.values() if f.rhs == system)
            return steppers.Taylor(be.lib, be.taylor_ptr(tf.name), p, y0, t0, rtol=rtol,
                                   atol=atol, nwork=be.taylor_nwork(tf.name), h0=h or 0.0)
        if method == "rk4":
            return steppers.Rk4(be.lib, fn, p, y0, t0, h=h, events=evs)
        return steppers.Splitting(be.lib, be.potential_ptr, p, y0, t0, h=h,
                                  order=splitting_order, R1_0=r1, events=evs)

    # ---- state ------------------------------------------------------------------------------

    @property
    def method(self) -> str:
        return self._method

    @property
    def kernel(self) -> str:
        """The generated right-hand side this run integrates: ``"rhs_sym"`` (C backend, the
        kernel for reflection-symmetric bodies,
        :func:`~f2bp_sym.runtime.core.backends.select_system`) or the general ``"rhs"``,
        ``"rhs_attitude"``, ``"rhs_variational"``, ... (these call the rhs kernel chosen by
        the same rule in C)."""
        return self._kernel

    @property
    def backend(self) -> str:
        """The backend in use (``"numpy"`` when ``"c"`` fell back for want of a compiler)."""
        return self._backend.name

    @property
    def t(self) -> float:
        """The current time."""
        return float(self._stepper.current()[0])

    @property
    def z(self) -> np.ndarray:
        """The current state (a copy, shape (21,)); assign to restart at a new state."""
        return self._stepper.current()[1][:_NZ].copy()

    @z.setter
    def z(self, value: Any) -> None:
        z = check_state(value, "z")
        t, y = self._stepper.current()
        y = np.array(y, dtype=np.float64)
        y[:_NZ] = z
        if self._variational:  # the STM of the new state starts at the identity
            y[_PHI] = np.eye(_NZ).ravel()
            if self._sens_names:  # and the sensitivities at zero
                y[_NV:] = self._sens_tail()
        if self._min_sep > 0.0 and float(np.linalg.norm(z[_ZGAMMA])) < self._min_sep:
            raise F2BPInputError(
                f"z: the separation |Gamma| = {float(np.linalg.norm(z[_ZGAMMA])):.6g} is below "
                f"min_separation = {self._min_sep:.6g}"
            )
        sep = float(np.linalg.norm(z[_ZGAMMA]))
        if self._expansion_index is not None and sep < self._events[self._expansion_index].value:
            self._warn_expansion(self._events[self._expansion_index].value, sep, t,
                                 "at the new state,")
        self._stepper.reset(t, y)
        self._stm_t0 = float(t)

    @property
    def tides(self) -> Tides | None:
        """The tide parameters (``tides=``), or None for the conservative flow."""
        return self._tides

    @property
    def sun(self) -> Sun | None:
        """The :class:`~.sun.Sun` of a solar-gravity run, else None."""
        return self._sun

    @property
    def heliocentric(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The barycentre's current heliocentric position and velocity (copies) with the Sun,
        else None."""
        if self._sun is None:
            return None
        y = self._stepper.current()[1]
        return y[contract.RB].copy(), y[contract.VB].copy()

    @property
    def variational(self) -> bool:
        """Whether the state-transition matrix is integrated (``variational=True``)."""
        return self._variational

    @property
    def stm(self) -> np.ndarray | None:
        """The state-transition matrix ``dz(t)/dz(t_s)`` (21 x 21 copy) from the start ``t_s``
        (t0, or the last assignment of ``.z``) to the current time; None unless
        ``variational=True``."""
        if not self._variational:
            return None
        return self._stepper.current()[1][_PHI].reshape(_NZ, _NZ).copy()

    @property
    def sensitivity_names(self) -> tuple[str, ...]:
        """One name per column of :attr:`sensitivities` (empty without ``sensitivities=``)."""
        return self._sens_names

    @property
    def sensitivities(self) -> np.ndarray | None:
        """``dz(t)/dq`` (21 x k copy) for the parameters :attr:`sensitivity_names`, from the
        same start as :attr:`stm`; None without ``sensitivities=``."""
        if not self._sens_names:
            return None
        return self._stepper.current()[1][self._sens_slice()].reshape(_NZ, -1).copy()

    def _sens_slice(self) -> slice:
        k = len(self._sens_index)
        start = contract.SENSITIVITY_BLOCKS[0].start + 1 + k
        return slice(start, start + _NZ * k)

    @property
    def R1(self) -> np.ndarray | None:
        """Body 1's inertial attitude (3x3 copy) when it is integrated, else None; assign to
        restart at a new attitude."""
        if not self._carries_R1:
            return None
        return self._stepper.current()[1][contract.R1].reshape(3, 3).copy()

    @R1.setter
    def R1(self, value: Any) -> None:
        if not self._carries_R1:
            raise F2BPInputError("R1 is only integrated with attitude=True (or splitting)")
        r1 = check_rotation_matrix(value, "R1")
        t, y = self._stepper.current()
        y = np.array(y, dtype=np.float64)
        y[contract.R1] = r1.ravel()
        self._stepper.reset(t, y)

    @property
    def events(self) -> list[EventRecord]:
        """The events found so far, in time order (a copy of the list)."""
        return list(self._records)

    @property
    def stats(self) -> dict[str, int]:
        """Cumulative work: ``nfev``, ``nsteps``, ``naccept``, ``nreject``."""
        st = self._stepper.stats
        return {"nfev": int(st.nfev), "nsteps": int(st.nsteps), "naccept": int(st.naccept),
                "nreject": int(st.nreject)}

    # ---- propagation ------------------------------------------------------------------------

    def propagate_until(self, t: float, *, progress: bool | Callable[[float, float], Any] = False,
                        max_steps: int | None = None) -> str:
        """Advance to time ``t`` (>= the current time) and return the status (``"success"``,
        ``"event"``/``"collision"`` at a terminal event, ``"interrupted"``, ...); the state
        reached is ``.t``, ``.z``."""
        target = check_finite("t", t)
        if target < self.t:
            raise F2BPInputError(
                f"t = {target!r} is before the current time {self.t!r}: time runs forward only"
            )
        out = np.array([target])
        self._propagate(out, progress, max_steps)
        return self.status

    def propagate_grid(self, t_eval: Any, *,
                       progress: bool | Callable[[float, float], Any] = False,
                       max_steps: int | None = None) -> Solution:
        """Advance through the sorted times ``t_eval`` (``t_eval[0] >=`` the current time) and
        return the :class:`Solution` with the state at each time reached (all of them unless
        a terminal event, a limit or Ctrl-C stopped the run; see ``Solution.status``)."""
        t_start = self.t
        t_eval, _ = check_times(t_eval, t_start)
        z_start = self.z
        y_start = np.array(self._stepper.current()[1], dtype=np.float64)
        before = self.stats
        nrec = len(self._records)
        yout, n, status, message = self._propagate(t_eval, progress, max_steps)
        after = self.stats
        rows = yout[:n]
        t_rows = t_eval[:n].copy()
        if n == 0 and status == "nonfinite":
            # nothing reached: keep the last finite state (the initial one) with the status
            t_now, y_now = self._stepper.current()
            rows = np.asarray(y_now, dtype=np.float64).reshape(1, -1).copy()
            t_rows = np.array([float(t_now)])
            n = 1
        R1 = None
        if self._attitude:  # rows are [z, R1] (splitting: always)
            R1 = np.ascontiguousarray(rows[:, contract.R1]).reshape(n, 3, 3)
        stm = None
        if self._variational:  # rows are [z, Phi]
            stm = np.ascontiguousarray(rows[:, _PHI]).reshape(n, _NZ, _NZ)
        sens = None
        if self._sens_names:
            sens = np.ascontiguousarray(rows[:, self._sens_slice()]).reshape(n, _NZ, -1)
        return Solution(
            t=t_rows,
            z=np.ascontiguousarray(rows[:, :_NZ]),
            status=status,
            message=message,
            method=self._method,
            backend=self._backend.name,
            nfev=after["nfev"] - before["nfev"],
            nsteps=after["nsteps"] - before["nsteps"],
            naccept=after["naccept"] - before["naccept"],
            nreject=after["nreject"] - before["nreject"],
            t_reached=self.t,
            params=self._params,
            z0=z_start,
            R1=R1,
            events=tuple(self._records[nrec:]),
            stm=stm,
            stm_t0=self._stm_t0 if self._variational else None,
            solar=(np.ascontiguousarray(rows[:, contract.NSTATE_ATTITUDE:_NS])
                   if self._sun is not None else None),
            solar0=y_start[contract.NSTATE_ATTITUDE:_NS] if self._sun is not None else None,
            R1_0=y_start[contract.R1].reshape(3, 3) if self._sun is not None else None,
            sensitivities=sens,
            sensitivity_names=self._sens_names if self._sens_names else None,
        )

    def _propagate(self, t_eval: np.ndarray, progress, max_steps: int | None
                   ) -> tuple[np.ndarray, int, str, str]:
        """Run the stepper through ``t_eval`` in chunks; returns (rows, outputs reached,
        status, message) and sets ``.status``/``.message``."""
        if not (progress is True or progress is False or progress is None or callable(progress)):
            raise F2BPInputError(f"progress must be a bool or a callable, got {progress!r}")
        limit_steps = self._max_steps if max_steps is None else check_max_steps(max_steps)
        st = self._stepper
        t_begin = float(st.current()[0])
        t_end = float(t_eval[-1])
        if self._method in _ADAPTIVE:
            st.t_end = t_end
            st.hmax = t_end - t_begin if t_end > t_begin else 0.0
        n_out = t_eval.size
        yout = np.empty((n_out, st.dim))
        show = _progress_printer(self._method) if progress is True else (progress or None)
        span = t_end - t_begin
        budget = 64 if self._backend.name == "c" else 4
        steps0 = int(st.stats.nsteps)
        out0 = int(st.stats.nout)
        done = 0
        code = _CODE["success"]
        interrupted = False
        try:
            while done < n_out:
                limit = min(steps0 + limit_steps, int(st.stats.nsteps) + budget)
                tic = time.perf_counter()
                code = st.advance(t_eval[done:], yout[done:], limit)
                elapsed = time.perf_counter() - tic
                done = int(st.stats.nout) - out0
                self._collect_events()
                if elapsed < 0.05:
                    budget = min(2 * budget, 1 << 24)
                elif elapsed > 0.2:
                    budget = max(budget // 2, 1)
                if show is not None:
                    t_now = float(st.stats.t)
                    frac = 1.0 if span <= 0 else min(1.0, max(0.0, (t_now - t_begin) / span))
                    if code == _CODE["success"]:
                        frac = 1.0
                    show(t_now, frac)
                if code == _CODE["max_steps"] and int(st.stats.nsteps) - steps0 < limit_steps:
                    continue
                if code != _CODE["success"]:
                    break
        except KeyboardInterrupt:
            interrupted = True
            self._collect_events()
        finally:
            if progress is True:
                sys.stderr.write("\n")
                sys.stderr.flush()
        done = min(int(st.stats.nout) - out0, n_out)
        if self._method == "taylor" and self._contact is not None and done:
            sep = np.linalg.norm(yout[:done, _ZGAMMA], axis=1)
            below = np.flatnonzero(sep < self._contact)
            if below.size:
                k = int(below[0])
                self._warn_expansion(self._contact, float(sep[k]), float(t_eval[k]),
                                     "at the output time")
        status, message = self._describe(code, interrupted, done, n_out, limit_steps)
        self.status, self.message = status, message
        return yout, done, status, message

    def _collect_events(self) -> None:
        for hit in self._stepper.take_events():
            ev = self._events[hit.index]
            y = np.asarray(hit.y, dtype=np.float64)
            if hit.index == self._expansion_index:  # internal: a warning, not a record
                self._warn_expansion(ev.value, float(np.linalg.norm(y[_ZGAMMA])),
                                     float(hit.t), "at")
                continue
            self._records.append(EventRecord(
                t=float(hit.t), z=y[:_NZ].copy(), kind=ev.kind, name=ev.name,
                index=int(hit.index), direction=int(hit.direction), terminal=ev.terminal,
                R1=y[contract.R1].reshape(3, 3).copy() if self._carries_R1 else None))

    def _describe(self, code: int, interrupted: bool, n: int, n_out: int, limit_steps: int
                  ) -> tuple[str, str]:
        t = self.t
        kept = f"{n} of {n_out} outputs kept"
        if interrupted:
            return "interrupted", (f"interrupted (a stop signal or KeyboardInterrupt) at "
                                   f"t = {t:.17g}; {kept}")
        name = contract.STATUS_NAMES.get(code)
        if name == "success":
            return "success", f"{self._method}: {n_out} outputs, {self._stepper.stats.nsteps} steps"
        if name == "event":
            last = next((r for r in reversed(self._records) if r.terminal), None)
            if last is not None and last.index == self._collision_index:
                sep = float(np.linalg.norm(last.z[_ZGAMMA]))
                return "collision", (
                    f"collision: |Gamma| = {sep:.6g} reached min_separation = "
                    f"{self._min_sep:.6g} at t = {t:.17g}; {kept}"
                )
            what = last.name if last is not None else "?"
            return "event", f"terminal event {what!r} at t = {t:.17g}; {kept}"
        if name == "max_steps":
            return "max_steps", f"max_steps = {limit_steps} reached at t = {t:.17g}; {kept}"
        if name == "nonfinite":
            first = " (the first step)" if n == 0 else ""
            kept = (kept if n else f"no output reached; the solution holds the last finite "
                    f"state, at t = {t:.17g}")
            return "nonfinite", (
                f"non-finite values (NaN/Inf) in the state or right-hand side after "
                f"t = {t:.17g}{first}: {self._nonfinite_cause()}; {kept}"
            )
        if name == "step_too_small":
            return "step_too_small", (
                f"step size too small (singularity?) at t = {t:.17g}; {kept}"
            )
        raise RuntimeError(
            f"internal error: the {self._method} stepper returned status {code} ({name})"
        )

    def _nonfinite_cause(self) -> str:
        """Which blocks of zdot are non-finite at the last finite state (or that the step,
        not the state, produced them)."""
        z = self._stepper.current()[1][:_NZ].copy()
        with np.errstate(all="ignore"):
            zdot = np.asarray(self._backend.evaluate("rhs", z, self._pvec), dtype=np.float64)
        bad = [b.name for b in contract.STATE_BLOCKS if not np.all(np.isfinite(zdot[b.slice]))]
        sep = float(np.linalg.norm(z[_ZGAMMA]))
        if bad:
            return (f"the right-hand side is non-finite at the state reached (d/dt of "
                    f"{', '.join(bad)}; |Gamma| = {sep:.6g})")
        if self._variational:
            phi = float(np.max(np.abs(self._stepper.current()[1][_PHI])))
            return (f"a step from the state reached (|Gamma| = {sep:.6g}) overflowed; with "
                    f"variational=True the state-transition matrix may have (max |Phi| = "
                    f"{phi:.3g} there): restart it by assigning Integrator.z")
        return (f"a step from the state reached (|Gamma| = {sep:.6g}) overflowed: the step "
                f"is too large for the dynamics there")

    def __repr__(self) -> str:
        return (f"Integrator(method={self._method!r}, backend={self.backend!r}, t={self.t:.6g}, "
                f"order={self._order}, attitude={self._attitude}, events={len(self._events)}, "
                f"status={self.status!r})")


def simulate(
    z0: Any,
    p: Any,
    t_eval: Any,
    *,
    method: str = "dop853",
    rtol: float | None = None,
    atol: Any = None,
    backend: str = "c",
    h: float | None = None,
    reconstruct: bool = False,
    min_separation: float | str | None = None,
    progress: bool | Callable[[float, float], Any] = False,
    t0: float | None = None,
    R1_0: Any = None,
    splitting_order: int = 2,
    max_steps: int = 10_000_000,
    events: Sequence[Event] = (),
    precision: str = "auto",
    sequence: str = "romberg",
    variational: bool = False,
    tides: Tides | None = None,
    sun: Sun | None = None,
    sensitivities: Sequence[str] | None = None,
) -> Solution:
    """Integrate the F2BP from ``z0`` at ``t0`` (default ``t_eval[0]``) and return the outputs
    at ``t_eval``: ``Integrator(z0, p, method, ..., attitude=reconstruct).propagate_grid(t_eval)``.

    ``reconstruct``: also integrate body 1's inertial attitude R1 (dR1/dt = R1 hat(Omega1), the
    generated attitude-augmented system; internal for splitting), in ``Solution.R1``.
    ``rtol``/``atol``: tolerances of dop853/gbs (default 1e-12 each; refused for rk4 and
    splitting, which take ``h``, and refused below the precision floor, see :class:`Integrator`).
    ``min_separation``: stop (``status="collision"``) where ``|Gamma|`` falls to it (every
    method, located after every step); ``"radii"``: at ``r1 + r2`` of ``p.radii``.
    Expansion limit: the order-N expansion of the mutual potential diverges when the bodies
    come closer than the sum of their bounding radii; when ``p.radii`` is known the first such
    approach issues one :class:`~f2bp_sym.F2BPExpansionWarning` (located exactly), unless
    ``min_separation="radii"`` stops the run there.
    A run whose first step already gives non-finite values returns one row, the initial
    state, with ``status="nonfinite"`` and a message naming the cause.
    ``progress``: True prints a progress line on stderr; a callable is called as
    ``progress(t, fraction)`` between chunks (raising KeyboardInterrupt there stops the run like
    Ctrl-C).  ``variational``: also integrate the state-transition matrix
    ``dz(t)/dz(t0)`` (``Solution.stm``, dop853/gbs/rk4, C backend); ``sensitivities``
    (with ``variational=True``): parameter names whose sensitivities ``dz(t)/dq`` are
    integrated too (``Solution.sensitivities``, :class:`Integrator`).  ``tides``: a
    :class:`~.tides.Tides`, the constant-lag tidal torques (``rhs_tidal``).  ``sun``: solar
    gravity (a :class:`~f2bp_sym.Sun`; dop853/gbs/rk4; ``Solution.R1`` and ``Solution.solar``).
    Other keywords: see :class:`Integrator`.
    """
    if method not in contract.METHODS:
        raise F2BPInputError(f"method must be one of {contract.METHODS}, got {method!r}")
    if backend not in contract.BACKENDS:
        raise F2BPInputError(f"backend must be one of {contract.BACKENDS}, got {backend!r}")
    backends.resolve_params(p)
    check_state(z0)
    t_eval, t0 = check_times(t_eval, t0)
    integ = Integrator(z0, p, method, rtol=rtol, atol=atol, h=h, t0=t0, attitude=reconstruct,
                       events=events, backend=backend, R1_0=R1_0,
                       min_separation=min_separation, splitting_order=splitting_order,
                       precision=precision, sequence=sequence, max_steps=max_steps,
                       variational=variational, sensitivities=sensitivities, tides=tides,
                       sun=sun)
    return integ.propagate_grid(t_eval, progress=progress)
