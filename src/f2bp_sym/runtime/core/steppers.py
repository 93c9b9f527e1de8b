"""Python wrappers of the C steppers (``csrc/``): :class:`Dop853`, :class:`Gbs`, :class:`Rk4`,
:class:`Splitting`, :class:`Taylor`.

Every stepper owns its C work buffer (the whole integrator state), so it is resumable after any
return: ``advance(t_eval, yout, step_limit)`` writes the rows for the sorted times ``t_eval``
(all >= the current time) into ``yout`` and returns a status code of
:data:`f2bp_sym.contract.STATUS_CODES`; ``step_limit`` (> 0) bounds the cumulative number of
steps (status ``max_steps``: call again with the remaining times to continue).  ``stats`` holds
the cumulative counters (:class:`StepStats`), ``current()`` the time and state reached,
``reset(t, y)`` restarts cleanly at a new state and ``take_events()`` returns the event hits
recorded since the last call.

``fn`` is the address of a C function ``void f(const double *y, const double *p, double *out)``
(``CBackend.rhs_ptr``, ``rhs_attitude_ptr``, ``potential_ptr``, or
:func:`~f2bp_sym.runtime.core.cabi.function_pointer` of a library's symbol); ``lib`` is a loaded
library that holds the integrators (``CBackend.lib``, or
:func:`build_integrator_library`).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ... import contract
from . import cabi, cbuild
from .errors import F2BPInputError

__all__ = [
    "CSRC",
    "Dop853",
    "EventHit",
    "EventSpec",
    "Gbs",
    "gbs_dense_step",
    "gbs_step",
    "Rk4",
    "Splitting",
    "StepStats",
    "Taylor",
    "taylor_order",
    "array_address",
    "build_integrator_library",
    "contract_header",
    "event_array",
    "integrator_sources",
]

#: folder of the C sources and headers of the steppers
CSRC = Path(__file__).resolve().parent / "csrc"
GENERATED_PACKAGE = "f2bp_sym._generated"
#: the generated header with the contract's numbers, included by f2bp_integrators.h
CONTRACT_HEADER = "f2bp_contract.h"


def integrator_sources() -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """(sources, headers) of the integrators as ``(file name, text)`` pairs: every ``*.c`` and
    every ``*.h`` of :data:`CSRC`, sorted by name."""
    return cbuild.c_folder_sources(CSRC)


def contract_header() -> tuple[str, str]:
    """``("f2bp_contract.h", text)``: the generated contract header that f2bp_integrators.h
    includes (state offsets, status codes, event kinds), from the package
    ``f2bp_sym._generated``."""
    path = cbuild.package_folder(GENERATED_PACKAGE) / CONTRACT_HEADER
    if not path.is_file():
        raise FileNotFoundError(f"{CONTRACT_HEADER} not found in {GENERATED_PACKAGE}: run "
                                f"`make derive`")
    return CONTRACT_HEADER, path.read_text()


def build_integrator_library(
    name: str,
    extra_sources: Sequence[tuple[str, str]] = (),
    extra_headers: Sequence[tuple[str, str]] = (),
) -> ctypes.CDLL:
    """Compile the integrators with extra sources (e.g. a test right-hand side), load the
    library and declare its entry points (:func:`cabi.declare`); the generated contract
    header is added unless ``extra_headers`` has one."""
    src, hdr = integrator_sources()
    if not any(name_ == CONTRACT_HEADER for name_, _ in extra_headers):
        hdr.append(contract_header())
    lib = cbuild.load_built_library(name, [*src, *extra_sources], headers=[*hdr, *extra_headers])
    return cabi.declare(lib)


@dataclass
class StepStats:
    """Cumulative counters of a stepper: right-hand side evaluations, attempted, accepted and
    rejected steps, outputs written; ``t`` the time reached, ``status`` the last status code."""

    nfev: int = 0
    nsteps: int = 0
    naccept: int = 0
    nreject: int = 0
    nout: int = 0
    t: float = math.nan
    status: int = cabi.SUCCESS


@dataclass(frozen=True)
class EventSpec:
    """An event for the C loop (the fields of ``f2bp_event``).

    ``kind``: ``"separation"`` (g = |Gamma| - value), ``"radial_velocity"`` (g = Gamma . P:
    periapsis rising, apoapsis falling), ``"half_plane"`` (g = normal . (R1 Gamma), counted
    where inplane . (R1 Gamma) > 0; needs the attitude-augmented state) or ``"time"``
    (g = t - value).  ``direction``: +1 rising crossings only, -1 falling only, 0 both.
    ``terminal``: stop the run at the event (status ``event``)."""

    kind: str
    value: float = 0.0
    direction: int = 0
    terminal: bool = False
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    inplane: tuple[float, float, float] = (1.0, 0.0, 0.0)


@dataclass
class EventHit:
    """A located event: time ``t``, ``index`` into the stepper's events, ``direction`` of the
    crossing (+1 rising, -1 falling) and ``y`` the state at ``t`` from the method's
    interpolant."""

    t: float
    index: int
    direction: int
    y: np.ndarray = field(repr=False)


def array_address(arr: np.ndarray | None) -> int | None:
    """Address of a C-contiguous array (the caller keeps ``arr`` alive); None for None."""
    if arr is None:
        return None
    if not arr.flags.c_contiguous:
        raise TypeError("internal error: expected a C-contiguous array")
    return arr.ctypes.data


_addr = array_address  # the short name of this module's many calls



def event_array(events: Sequence[Any]) -> ctypes.Array | None:
    """The events as a ctypes array of :class:`cabi.Event` (``kind`` a name of
    :data:`cabi.EVENT_KINDS` or its code; any object with the fields of :class:`EventSpec`)."""
    if not events:
        return None
    arr = (cabi.Event * len(events))()
    for i, ev in enumerate(events):
        kind = ev.kind
        code = cabi.EVENT_KINDS.get(kind, kind) if isinstance(kind, str) else int(kind)
        if code not in cabi.EVENT_KINDS.values():
            raise F2BPInputError(f"event kind must be one of {tuple(cabi.EVENT_KINDS)}, "
                                 f"got {kind!r}")
        direction = int(getattr(ev, "direction", 0))
        if direction not in (-1, 0, 1):
            raise F2BPInputError(f"event direction must be -1, 0 or +1, got {direction!r}")
        value = float(getattr(ev, "value", 0.0) or 0.0)
        if not math.isfinite(value):
            raise F2BPInputError(f"event value must be finite, got {value!r}")
        arr[i].kind = code
        arr[i].direction = direction
        arr[i].terminal = 1 if getattr(ev, "terminal", False) else 0
        arr[i].value = value
        for name in ("normal", "inplane"):
            vec = getattr(ev, name, None)
            if vec is None:  # only half-plane events use them
                vec = EventSpec.__dataclass_fields__[name].default
            if isinstance(vec, tuple) and vec == EventSpec.__dataclass_fields__[name].default:
                getattr(arr[i], name)[:] = vec
                continue
            vec = np.asarray(vec, dtype=np.float64).reshape(-1)
            if vec.size != 3 or not np.all(np.isfinite(vec)):
                raise F2BPInputError(f"event {name} must be 3 finite numbers, got {vec}")
            getattr(arr[i], name)[:] = vec.tolist()
    return arr


class _Stepper:
    """Common part of the wrappers: options, stats, event buffers, the advance loop."""

    dim: int
    _run_fn: Any

    def __init__(self, lib: ctypes.CDLL, fn: int, p: Any, events: Sequence[Any]) -> None:
        self._lib = cabi.declare(lib)
        self._fnp = fn
        self._p = np.ascontiguousarray(p, dtype=np.float64)
        self._stats = cabi.Stats()
        self._stats.t = math.nan
        self._opt = cabi.Options()
        self._opt.t_end = math.inf
        events = tuple(events)
        self._events = event_array(events)
        self._terminal = [bool(getattr(ev, "terminal", False)) for ev in events]
        self._hits: list[EventHit] = []

    def _setup_events(self) -> None:
        n_ev = 0 if self._events is None else len(self._events)
        self._opt.nevents = n_ev
        if n_ev:
            self._hit_buf = (cabi.EventHit * max(16, 2 * n_ev))()  # >= n_ev (C requires it)
            self._hit_y = np.zeros((len(self._hit_buf), self.dim))
            self._opt.events = ctypes.addressof(self._events)
            self._opt.hits = ctypes.addressof(self._hit_buf)
            self._opt.hit_y = _addr(self._hit_y)
            self._opt.max_hits = len(self._hit_buf)

    @property
    def stats(self) -> StepStats:
        """Cumulative counters (a copy)."""
        s = self._stats
        return StepStats(s.nfev, s.nsteps, s.naccept, s.nreject, s.nout, s.t, s.status)

    def _drain(self) -> bool:
        """Move the hits of the C buffer to the Python list; True when the last one was a
        terminal event."""
        n = int(self._stats.nhits)
        term = False
        for i in range(n):
            h = self._hit_buf[i]
            self._hits.append(EventHit(float(h.t), int(h.index), int(h.direction),
                                       self._hit_y[i].copy()))
            term = self._terminal[int(h.index)]
        self._stats.nhits = 0
        return term

    def take_events(self) -> list[EventHit]:
        """The event hits recorded since the last call, in time order."""
        out, self._hits = self._hits, []
        return out

    def advance(self, t_eval: Any, yout: np.ndarray, step_limit: int = 0) -> int:
        """Write the rows for the sorted times ``t_eval`` into ``yout`` (shape
        ``(len(t_eval), dim)``) and return a status code; ``step_limit`` > 0 bounds the
        cumulative number of steps."""
        t_eval = np.ascontiguousarray(t_eval, dtype=np.float64).reshape(-1)
        if yout.shape != (t_eval.size, self.dim) or yout.dtype != np.float64:
            raise ValueError(f"yout must be float64 of shape {(t_eval.size, self.dim)}, got "
                             f"{yout.dtype} {yout.shape}")
        if not (yout.flags.c_contiguous and yout.flags.writeable):
            raise ValueError("yout must be C-contiguous and writeable")
        self._opt.max_steps = int(step_limit) if step_limit else 0
        start = int(self._stats.nout)
        while True:
            k = int(self._stats.nout) - start
            status = self._call(t_eval[k:], yout[k:])
            if self._events is None:
                return status
            terminal = self._drain()
            if status == cabi.EVENT and not terminal:
                continue  # the hit buffer was full: drained, resume
            return status

    def _call(self, t_eval: np.ndarray, yout: np.ndarray) -> int:
        return self._run_fn(_addr(self._work), self._fnp, _addr(self._p), self.dim,
                            _addr(t_eval), t_eval.size, _addr(yout), ctypes.byref(self._opt),
                            ctypes.byref(self._stats))

    def current(self) -> tuple[float, np.ndarray]:
        """The time reached and the state there (a copy)."""
        t = ctypes.c_double()
        y = np.empty(self.dim)
        self._current_fn(_addr(self._work), self.dim, ctypes.addressof(t), _addr(y))
        return t.value, y

    def _check_y(self, y: Any, what: str = "y0") -> np.ndarray:
        y = np.ascontiguousarray(y, dtype=np.float64).reshape(-1)
        if hasattr(self, "dim") and y.size != self.dim:
            raise ValueError(f"{what} must have {self.dim} entries, got {y.size}")
        return y


class _Adaptive(_Stepper):
    """dop853 and gbs: tolerances, error mask, t_end and hmax."""

    _work_size_fn: Any
    _init_fn: Any

    def __init__(self, lib, fn, p, y0, t0, *, rtol, atol, h0, hmax, t_end, events,
                 error_mask) -> None:
        super().__init__(lib, fn, p, events)
        y0 = self._check_y(y0)
        self.dim = y0.size
        self._bind()
        self._work = np.zeros(self._work_size_fn(self.dim))
        self._atol_vec = None
        if np.ndim(atol) > 0:  # per-component absolute tolerances
            self._atol_vec = np.ascontiguousarray(atol, dtype=np.float64).reshape(-1)
            if self._atol_vec.size != self.dim:
                raise ValueError(f"atol must be a scalar or have length {self.dim}")
            atol = 0.0
        self._mask = None
        if error_mask is not None:
            self._mask = np.ascontiguousarray(error_mask, dtype=np.uint8).reshape(-1)
            if self._mask.size != self.dim:
                raise ValueError(f"error_mask must have length {self.dim}")
            if not self._mask.any():
                raise ValueError("error_mask selects no component")
        o = self._opt
        o.rtol = float(rtol)
        o.atol = float(atol)
        o.h = float(h0 or 0.0)
        o.hmax = float(hmax or 0.0)
        o.t_end = float(t_end)
        o.atol_vec = _addr(self._atol_vec)
        o.error_mask = _addr(self._mask)
        self._setup_events()
        self.reset(t0, y0)

    def _bind(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _configure(self) -> None:
        """Apply the per-method setting (precision, sequence) after an init."""

    @property
    def t_end(self) -> float:
        """Steps never pass t_end (writable between advance calls)."""
        return float(self._opt.t_end)

    @t_end.setter
    def t_end(self, value: float) -> None:
        self._opt.t_end = float(value)

    @property
    def hmax(self) -> float:
        """Largest step, 0 = no limit (writable between advance calls)."""
        return float(self._opt.hmax)

    @hmax.setter
    def hmax(self, value: float) -> None:
        self._opt.hmax = float(value or 0.0)

    def reset(self, t: float, y: Any) -> None:
        """Restart at (t, y): fresh step-size selection (as at the start, same options), no
        dense output of an old step, event memory cleared; the stats are kept."""
        y = self._check_y(y, "y")
        self._init_fn(_addr(self._work), self.dim, float(t), _addr(y))
        self._configure()
        self._stats.t = float(t)


class Dop853(_Adaptive):
    """DOP853 (Dormand-Prince 8(5,3), Hairer's step control, 7th-order dense output) in C.

    ``atol``: a scalar or one absolute tolerance per component; ``h0``: initial step (0 =
    automatic); ``hmax``: largest step (0 = none); ``t_end``: steps never pass it;
    ``precision``: ``"auto"`` (compensated arithmetic for rtol < 1e-13, else plain double),
    ``"plain"`` or ``"compensated"`` (same method and steps); ``error_mask``: n flags, the
    components that enter the error norm (None = all)."""

    def __init__(self, lib: ctypes.CDLL, fn: int, p: Any, y0: Any, t0: float, *, rtol: float,
                 atol: float | np.ndarray, h0: float = 0.0, hmax: float = 0.0,
                 t_end: float = math.inf, precision: str = "auto",
                 events: Sequence[Any] = (), error_mask: np.ndarray | None = None) -> None:
        if precision not in cabi.DOP853_PRECISION:
            raise ValueError(f"precision must be one of {tuple(cabi.DOP853_PRECISION)}, "
                             f"got {precision!r}")
        self.precision = precision
        super().__init__(lib, fn, p, y0, t0, rtol=rtol, atol=atol, h0=h0, hmax=hmax,
                         t_end=t_end, events=events, error_mask=error_mask)

    def _bind(self) -> None:
        lib = self._lib
        self._work_size_fn = lib.f2bp_dop853_work_size
        self._init_fn = lib.f2bp_dop853_init
        self._run_fn = lib.f2bp_dop853_run
        self._current_fn = lib.f2bp_dop853_current

    def _configure(self) -> None:
        mode = cabi.DOP853_PRECISION[self.precision]
        if self._lib.f2bp_dop853_set_precision(_addr(self._work), mode) != cabi.SUCCESS:
            raise RuntimeError(f"internal error: f2bp_dop853_set_precision({mode}) failed")


class Gbs(_Adaptive):
    """Gragg-Bulirsch-Stoer extrapolation in C (options as :class:`Dop853`); ``sequence``: the
    step-number sequence, ``"romberg"`` (2, 4, 8, ...; default), ``"bulirsch"`` (2, 4, 6, 8,
    12, ...), ``"harmonic"`` (2, 4, 6, 8, ...) or ``"odex"`` (2, 6, 10, 14, ...: the
    Hairer-Ostermann dense output on every step with its error in the step-size control, so
    the steps do not depend on the output times)."""

    def __init__(self, lib: ctypes.CDLL, fn: int, p: Any, y0: Any, t0: float, *, rtol: float,
                 atol: float | np.ndarray, h0: float = 0.0, hmax: float = 0.0,
                 t_end: float = math.inf, sequence: str = "romberg",
                 events: Sequence[Any] = (), error_mask: np.ndarray | None = None) -> None:
        if sequence not in cabi.GBS_SEQUENCES:
            raise ValueError(f"sequence must be one of {tuple(cabi.GBS_SEQUENCES)}, "
                             f"got {sequence!r}")
        self.sequence = sequence
        super().__init__(lib, fn, p, y0, t0, rtol=rtol, atol=atol, h0=h0, hmax=hmax,
                         t_end=t_end, events=events, error_mask=error_mask)

    def _bind(self) -> None:
        lib = self._lib
        self._work_size_fn = lib.f2bp_gbs_work_size
        self._init_fn = lib.f2bp_gbs_init
        self._run_fn = lib.f2bp_gbs_run
        self._current_fn = lib.f2bp_gbs_current

    def _configure(self) -> None:
        seq = cabi.GBS_SEQUENCES[self.sequence]
        if self._lib.f2bp_gbs_set_sequence(_addr(self._work), seq) != cabi.SUCCESS:
            raise RuntimeError(f"internal error: f2bp_gbs_set_sequence({seq}) failed")


def gbs_step(lib: ctypes.CDLL, fn: int, p: Any, y: Any, H: float, k: int,
             sequence: str = "romberg") -> tuple[np.ndarray, int]:
    """One extrapolated midpoint step ``T_kk`` of the GBS method without error control
    (``f2bp_gbs_step``: the midpoint chain and the Aitken-Neville tableau of :class:`Gbs`):
    from ``y`` over ``H`` with rows ``1..k`` of ``sequence``; returns ``(y_new, nfev)``.
    ``T_kk`` is of order ``2k`` (Hairer, Norsett & Wanner, Solving ODEs I, Thm. II.9.1)."""
    if sequence not in cabi.GBS_SEQUENCES:
        raise ValueError(f"sequence must be one of {tuple(cabi.GBS_SEQUENCES)}, "
                         f"got {sequence!r}")
    lib = cabi.declare(lib)
    y = np.ascontiguousarray(y, dtype=np.float64).ravel()
    pv = np.ascontiguousarray(p, dtype=np.float64)
    work = np.zeros(lib.f2bp_gbs_step_work_size(y.size, int(k)))
    out = np.empty_like(y)
    nfev = ctypes.c_long(0)
    status = lib.f2bp_gbs_step(fn, _addr(pv), y.size, _addr(y), float(H), int(k),
                               cabi.GBS_SEQUENCES[sequence], _addr(work), _addr(out),
                               ctypes.byref(nfev))
    if status != cabi.SUCCESS:
        raise ValueError(f"f2bp_gbs_step: status {cabi.STATUS_NAMES.get(status, status)} "
                         f"(k = {k}, H = {H!r})")
    return out, int(nfev.value)


def gbs_dense_step(lib: ctypes.CDLL, fn: int, p: Any, y: Any, H: float, k: int,
                   theta: float) -> tuple[np.ndarray, int]:
    """The dense output at ``theta`` in [0, 1] of one ``"odex"``-sequence step (rows ``1..k``,
    no error control) from ``y`` over ``H`` (``f2bp_gbs_dense_step``: the Hairer-Ostermann
    interpolant :class:`Gbs` builds with that sequence, HNW Solving ODEs I, Sec. II.9,
    "Dense output"); returns ``(y(theta H), nfev)``."""
    lib = cabi.declare(lib)
    y = np.ascontiguousarray(y, dtype=np.float64).ravel()
    pv = np.ascontiguousarray(p, dtype=np.float64)
    work = np.zeros(lib.f2bp_gbs_dense_step_work_size(y.size, int(k)))
    out = np.empty_like(y)
    nfev = ctypes.c_long(0)
    status = lib.f2bp_gbs_dense_step(fn, _addr(pv), y.size, _addr(y), float(H), int(k),
                                     float(theta), _addr(work), _addr(out), ctypes.byref(nfev))
    if status != cabi.SUCCESS:
        raise ValueError(f"f2bp_gbs_dense_step: status {cabi.STATUS_NAMES.get(status, status)} "
                         f"(k = {k}, H = {H!r}, theta = {theta!r})")
    return out, int(nfev.value)


def taylor_order(tol: float) -> int:
    """Taylor order for the tolerance ``tol``: ``ceil(-ln(tol)/2 + 1)`` (A. Jorba & M. Zou,
    Experimental Mathematics 14 (2005) 99-117, sec. 3.2.1: the order that minimises the work
    per unit time for coefficients of geometric growth), clipped to
    ``2 .. contract.TAYLOR_MAX_ORDER``; 19 for 1e-15, 15 for 1e-12."""
    if not (tol > 0.0) or not math.isfinite(tol):
        raise ValueError(f"tol must be positive and finite, got {tol!r}")
    p = math.ceil(-math.log(tol) / 2.0 + 1.0)
    return max(2, min(contract.TAYLOR_MAX_ORDER, p))


class Taylor(_Adaptive):
    """Taylor-series method in C (``csrc/f2bp_taylor.c``) over a generated Taylor-coefficient
    function (``fn``: the address of ``f2bp_oN_taylor`` or ``f2bp_oN_taylor_sym``, ``nwork``
    its ``F2BP_ON_TAYLOR*_NWORK``).  ``order``: the Taylor order (default
    :func:`taylor_order` of ``rtol``); other options as :class:`Dop853` (``h0`` caps the
    first step); no events."""

    def __init__(self, lib: ctypes.CDLL, fn: int, p: Any, y0: Any, t0: float, *, rtol: float,
                 atol: float | np.ndarray, nwork: int, order: int | None = None,
                 h0: float = 0.0, hmax: float = 0.0, t_end: float = math.inf,
                 events: Sequence[Any] = (), error_mask: np.ndarray | None = None) -> None:
        if tuple(events):
            raise F2BPInputError("method 'taylor' has no events; use method 'dop853' or "
                                 "'gbs' for events")
        order = taylor_order(rtol) if order is None else order
        if isinstance(order, bool) or not isinstance(order, int) or \
                not 2 <= order <= contract.TAYLOR_MAX_ORDER:
            raise F2BPInputError(f"taylor: order must be an integer in 2..."
                                 f"{contract.TAYLOR_MAX_ORDER}, got {order!r}")
        self.order = order
        self.nwork = int(nwork)
        super().__init__(lib, fn, p, y0, t0, rtol=rtol, atol=atol, h0=h0, hmax=hmax,
                         t_end=t_end, events=(), error_mask=error_mask)

    def _bind(self) -> None:
        lib, order, nwork = self._lib, self.order, self.nwork
        self._work_size_fn = lambda n: lib.f2bp_taylor_work_size(n, order, nwork)
        self._init_fn = lambda w, n, t, y: lib.f2bp_taylor_init(w, n, order, nwork, t, y)
        self._run_fn = lib.f2bp_taylor_run
        self._current_fn = lib.f2bp_taylor_current


class Rk4(_Stepper):
    """Classical fixed-step RK4 in C (step ``h``; output rule in f2bp_integrators.h: each
    output interval is divided into equal steps <= h)."""

    def __init__(self, lib: ctypes.CDLL, fn: int, p: Any, y0: Any, t0: float, *, h: float,
                 events: Sequence[Any] = ()) -> None:
        super().__init__(lib, fn, p, events)
        y0 = self._check_y(y0)
        self.dim = y0.size
        lib = self._lib
        self._run_fn = lib.f2bp_rk4_run
        self._current_fn = lib.f2bp_rk4_current
        self._work = np.zeros(lib.f2bp_rk4_work_size(self.dim))
        self._opt.h = float(h)
        self._setup_events()
        self.reset(t0, y0)

    def reset(self, t: float, y: Any) -> None:
        """Restart at (t, y) (a fresh step grid, event memory cleared); the stats are kept."""
        y = self._check_y(y, "y")
        self._lib.f2bp_rk4_init(_addr(self._work), self.dim, float(t), _addr(y))
        self._stats.t = float(t)


class Splitting(_Stepper):
    """Lie-group splitting of the F2BP in C; ``potential_fn`` is the address of the generated
    potential function (19 outputs).  The state has 30 entries: z (21) then R1 (9, row-major),
    R1(t0) = ``R1_0`` (None: identity); ``order`` 2 (Strang) or 4 (Yoshida)."""

    dim = contract.NSTATE_ATTITUDE

    def __init__(self, lib: ctypes.CDLL, potential_fn: int, p: Any, z0: Any, t0: float, *,
                 h: float, order: int = 2, R1_0: Any = None,
                 events: Sequence[Any] = ()) -> None:
        super().__init__(lib, potential_fn, p, events)
        lib = self._lib
        self._work = np.zeros(lib.f2bp_splitting_work_size())
        self._opt.h = float(h)
        self._opt.order = int(order)
        self._setup_events()
        z0 = np.ascontiguousarray(z0, dtype=np.float64).reshape(-1)
        if z0.size == self.dim and R1_0 is None:  # [z, R1] given
            self.reset(t0, z0)
        else:
            r1 = np.eye(3) if R1_0 is None else np.asarray(R1_0, dtype=np.float64)
            self.reset(t0, np.concatenate([z0, r1.reshape(-1)]))

    def reset(self, t: float, y: Any) -> None:
        """Restart at (t, y30 = [z, R1]) (a fresh step grid, event memory cleared); the stats
        are kept.  Raises F2BPInputError when the inertial state cannot be set up."""
        y = self._check_y(y, "y")
        z = np.ascontiguousarray(y[: contract.NSTATE])
        r1 = np.ascontiguousarray(y[contract.R1])
        st = self._lib.f2bp_splitting_init(_addr(self._work), _addr(z), _addr(r1),
                                           _addr(self._p), float(t))
        if st != cabi.SUCCESS:
            raise F2BPInputError(
                f"splitting: cannot set up the inertial state ({cabi.STATUS_NAMES[st]}): "
                f"check z0, the masses and the inertia tensors"
            )
        self._stats.t = float(t)

    def _call(self, t_eval: np.ndarray, yout: np.ndarray) -> int:
        return self._lib.f2bp_splitting_run(
            _addr(self._work), self._fnp, _addr(self._p), _addr(t_eval), t_eval.size,
            _addr(yout), ctypes.byref(self._opt), ctypes.byref(self._stats))

    def current(self) -> tuple[float, np.ndarray]:
        """The time reached and the state [z, R1] there."""
        t = ctypes.c_double()
        y = np.empty(self.dim)
        self._lib.f2bp_splitting_current(_addr(self._work), ctypes.addressof(t), _addr(y))
        return t.value, y
