"""The compiler-less fallback: SciPy's DOP853 stepped by hand on the generated NumPy code.

Without a C compiler (or with ``backend="numpy"``) the runtime integrates with
:class:`ScipyDop853`, a stepper with the interface of the C ``Dop853`` wrapper
(:mod:`.steppers`): ``advance(t_eval, yout, step_limit)`` / ``current()`` / ``reset(t, y)`` /
``take_events()``, cumulative ``stats``, writable ``t_end`` and ``hmax``.  Inside it,
:class:`scipy.integrate.DOP853` (Hairer's Dormand-Prince 8(5,3) pair with the 7th-order dense
output, Hairer, Norsett & Wanner, *Solving ODEs I*, Sec. II.5 and II.6) takes the steps, one
:meth:`~scipy.integrate.OdeSolver.step` at a time, and this module adds what the C loop does
around them (``csrc/f2bp_integrators.h``):

* outputs at ``t_eval`` from the dense output of the step that contains them (steps are never
  shortened to hit an output time; they never go beyond ``t_end``);
* step budgets: ``step_limit`` bounds the cumulative number of attempted steps
  (``stats.nsteps``; status ``max_steps``), and a run resumed after any return continues with
  the same steps, so the results do not depend on where the calls end;
* ``nonfinite`` when NaN/Inf appear (SciPy rejects such steps and shrinks h until its
  step-size floor; then the status is ``nonfinite`` rather than ``step_too_small``);
* events (:mod:`.events`): after every accepted step [ta, tb] each event function g is
  evaluated at the step end; a crossing, classified as in the C loop (``f2bp_events_step``,
  ``csrc/f2bp_common.c``): rising when g(ta) < 0 <= g(tb), falling when g(ta) > 0 >= g(tb),
  filtered by the event's ``direction`` (so a root exactly at ta, e.g. at the start of a run,
  is not a crossing, and one exactly at tb is found in that step), is located on the dense
  output with Brent's method (:func:`scipy.optimize.brentq`, to 4 eps |t|; time events at
  exactly their time); a terminal event stops the run at the event time with the state set to
  the interpolant there (status ``event``); when the run is resumed the g of the event that
  stopped it counts as 0 at the restart point, whatever it evaluates to there, so the same
  root does not fire again.

Same method as the C dop853, not the same numbers: SciPy's initial step and step-size
controller differ in details (C: Hairer's ``hinit`` and the factor bounds 0.333 .. 6 of
``dop853.f``; SciPy: its own ``select_initial_step`` and 0.2 .. 10), the arithmetic is never
compensated, and SciPy raises ``rtol`` below 100 eps (2.2e-14) to that value.  The trajectories
agree to the tolerance, not bitwise.  ``error_mask`` (error control on a block set) is not
offered.  The Python ports of the C steppers are no longer part of the runtime: they live in
``tests/oracles/pysteppers.py`` as the line-by-line reference the C is tested against.

SciPy is an optional dependency (the extra ``fallback``); it is imported when a stepper is
built, and its absence raises :class:`FallbackUnavailable`, naming both ways out.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ... import contract
from .errors import F2BPInputError
from .steppers import EventHit, EventSpec, StepStats

__all__ = ["FallbackUnavailable", "ScipyDop853"]

_SUCCESS = contract.STATUS_CODES["success"]
_MAX_STEPS = contract.STATUS_CODES["max_steps"]
_NONFINITE = contract.STATUS_CODES["nonfinite"]
_STEP_TOO_SMALL = contract.STATUS_CODES["step_too_small"]
_BAD_INPUT = contract.STATUS_CODES["bad_input"]
_EVENT = contract.STATUS_CODES["event"]

#: SciPy's floor on rtol (scipy.integrate._ivp.common.validate_tol): 100 eps
_RTOL_FLOOR = 100 * np.finfo(float).eps
_EPS = np.finfo(float).eps


class FallbackUnavailable(ImportError):
    """Neither of the two integrator paths is available: no C compiler and no SciPy."""


def _scipy() -> tuple[Any, Callable[..., float]]:
    """SciPy's DOP853 and brentq, or :class:`FallbackUnavailable` naming both ways out."""
    try:
        from scipy.integrate import DOP853  # noqa: PLC0415 - optional dependency
        from scipy.optimize import brentq  # noqa: PLC0415
    except ImportError:
        raise FallbackUnavailable(
            "f2bp_sym: without the C backend the integrators run SciPy's DOP853, and SciPy is "
            "not installed. Either install a C compiler (cc, gcc or clang on the PATH, or set "
            "CC) for the C integrators, or install SciPy (pip install 'f2bp-sym[fallback]') "
            "for the slower compiler-less fallback (dop853 only)."
        ) from None
    return DOP853, brentq


def _proposed_step(solver: Any) -> float:
    """The step SciPy would try next (``h_abs`` of its Runge-Kutta solvers; the last step's
    size, public ``step_size``, if that attribute is ever renamed)."""
    h = getattr(solver, "h_abs", None)
    if h is None:
        h = solver.step_size or 0.0
    return float(h)


def _dot3(u: Any, v: Any) -> float:
    """u . v summed left to right (as the C loop, so that g is the C's g for the same y)."""
    return float(u[0] * v[0] + u[1] * v[1] + u[2] * v[2])


class _EventFunction:
    """g(t, y) of one event (module docstring of :mod:`.events`; the sums in the order of
    ``ev_g`` in ``csrc/f2bp_common.c``), with its filters; the event is any object with the
    fields of :class:`~.steppers.EventSpec` (e.g. an :class:`~.events.Event`)."""

    def __init__(self, spec: EventSpec, dim: int, index: int) -> None:
        kind = spec.kind
        if kind not in contract.EVENT_KINDS:
            raise F2BPInputError(
                f"events[{index}]: kind must be one of {tuple(contract.EVENT_KINDS)}, "
                f"got {kind!r}"
            )
        direction = int(spec.direction)
        if direction not in (-1, 0, 1):
            raise F2BPInputError(f"events[{index}]: direction must be -1, 0 or +1, got "
                                 f"{spec.direction!r}")
        need = contract.NSTATE_ATTITUDE if kind == "half_plane" else contract.NSTATE
        if kind != "time" and dim < need:
            raise F2BPInputError(
                f"events[{index}] ({kind!r}) reads {need} state entries, the state has {dim}"
                + (" (needs the attitude: attitude=True / reconstruct=True)"
                   if kind == "half_plane" else "")
            )
        self.kind = kind
        self.value = float(spec.value)
        self.direction = direction
        self.terminal = bool(spec.terminal)
        if kind == "half_plane":
            if spec.normal is None or spec.inplane is None:
                raise F2BPInputError(f"events[{index}] ('half_plane') needs normal and inplane")
            self.normal = np.array(spec.normal, dtype=np.float64).reshape(3)
            self.inplane = np.array(spec.inplane, dtype=np.float64).reshape(3)

    def __call__(self, t: float, y: np.ndarray) -> float:
        kind = self.kind
        if kind == "separation":
            g = y[contract.GAMMA]
            return math.sqrt(float(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])) - self.value
        if kind == "radial_velocity":
            g, pp = y[contract.GAMMA], y[contract.P]
            return float(g[0] * pp[0] + g[1] * pp[1] + g[2] * pp[2])
        if kind == "half_plane":
            return _dot3(self.normal, self._r(y))
        return t - self.value

    def _r(self, y: np.ndarray) -> list[float]:
        """r = R1 Gamma, the separation vector in the inertial frame."""
        a, g = y[contract.R1], y[contract.GAMMA]
        return [float(a[3 * i] * g[0] + a[3 * i + 1] * g[1] + a[3 * i + 2] * g[2])
                for i in range(3)]

    def crossing(self, g0: float, g1: float) -> int:
        """The crossing over a step from g(ta) = g0 to g(tb) = g1, as ``f2bp_events_step``:
        +1 rising (g0 < 0 <= g1), -1 falling (g0 > 0 >= g1), 0 when neither (g0 = 0: a root
        exactly at the step's start is not a crossing) or the event does not look for that
        direction."""
        if g0 < 0.0 and g1 >= 0.0:
            d = 1
        elif g0 > 0.0 and g1 <= 0.0:
            d = -1
        else:
            return 0
        return d if self.direction in (0, d) else 0

    def counts(self, y: np.ndarray) -> bool:
        """The half-plane condition inplane . r > 0 at a root (always True for other kinds)."""
        return self.kind != "half_plane" or _dot3(self.inplane, self._r(y)) > 0.0


class ScipyDop853:
    """DOP853 of SciPy behind the interface of the C ``Dop853`` wrapper (module docstring).

    ``f(y) -> ydot`` is the autonomous right-hand side (e.g.
    ``NumpyBackend.rhs_fn(p)``) of dimension ``len(y0)``; ``rtol``, ``atol`` (scalar or one per
    component) the tolerances; ``h0`` the initial step (0: SciPy's automatic choice); ``hmax``
    the largest step (0: no limit); ``t_end``: steps never go beyond it (writable between calls,
    as ``hmax``); ``events``: objects with ``kind``, ``value``, ``direction``, ``terminal``,
    ``normal``, ``inplane`` (:class:`~.steppers.EventSpec`, :class:`~.events.Event`).
    ``error_mask`` is not supported (raises).  ``stats`` is a :class:`~.steppers.StepStats`,
    ``take_events()`` returns :class:`~.steppers.EventHit` objects.
    """

    def __init__(self, f: Callable[[np.ndarray], np.ndarray], y0: np.ndarray, t0: float, *,
                 rtol: float, atol: float | np.ndarray, h0: float = 0.0, hmax: float = 0.0,
                 t_end: float = math.inf, events: Sequence[EventSpec] = (),
                 error_mask: np.ndarray | None = None) -> None:
        if error_mask is not None:
            raise F2BPInputError(
                "error_mask (error control on a block set) needs the C backend: the SciPy "
                "fallback controls the error on every component"
            )
        self._DOP853, self._brentq = _scipy()
        self._f = f
        y = np.array(y0, dtype=np.float64).reshape(-1)
        self.dim = y.size
        self._t = float(t0)
        self._y = y
        self.rtol = float(rtol)
        if np.ndim(atol) > 0:
            self.atol: float | np.ndarray = np.array(atol, dtype=np.float64).reshape(-1)
            if self.atol.size != self.dim:
                raise ValueError(f"atol must be a scalar or have length {self.dim}")
        else:
            self.atol = float(atol)
        if self.rtol < _RTOL_FLOOR:
            warnings.warn(
                f"f2bp_sym: SciPy's DOP853 (the compiler-less fallback) raises rtol = "
                f"{self.rtol:.3g} to 100 eps = {_RTOL_FLOOR:.3g}",
                RuntimeWarning, stacklevel=2,
            )
        self._h0 = float(h0 or 0.0)
        self._hmax = float(hmax or 0.0)
        self.t_end = float(t_end)
        self._events = tuple(_EventFunction(e, self.dim, i) for i, e in enumerate(events))
        self._stats = StepStats(t=self._t)
        self._hits: list[EventHit] = []
        self._start(self._t, self._y)

    # ---- state

    def _start(self, t: float, y: np.ndarray) -> None:
        """Fresh start at (t, y): no solver yet (built at the first step), no last step."""
        self._t, self._y = float(t), y
        self._solver: Any = None
        self._h_next = 0.0  # 0: the initial step h0 or SciPy's automatic choice
        self._last_step = False  # a last accepted step whose dense output may be asked for
        self._t_old = self._t
        self._dense: Any = None
        self._failed: int | None = None
        self._nonfinite_seen = False
        with np.errstate(all="ignore"):
            self._g = [ev(self._t, self._y) for ev in self._events]

    @property
    def hmax(self) -> float:
        """Largest step (0: no limit); writable between calls."""
        return self._hmax

    @hmax.setter
    def hmax(self, value: float) -> None:
        self._hmax = float(value or 0.0)
        if self._solver is not None:
            self._solver.max_step = self._hmax if self._hmax > 0 else math.inf

    @property
    def stats(self) -> StepStats:
        """Cumulative counters (a copy)."""
        s = self._stats
        return StepStats(s.nfev, s.nsteps, s.naccept, s.nreject, s.nout, s.t, s.status)

    def current(self) -> tuple[float, np.ndarray]:
        """The time reached and the state there (a copy)."""
        return self._t, self._y.copy()

    def reset(self, t: float, y: np.ndarray) -> None:
        """Restart at (t, y): fresh step-size selection, no dense output of an old step, event
        memory cleared; the options and the cumulative stats are kept."""
        y = np.array(y, dtype=np.float64).reshape(-1)
        if y.size != self.dim:
            raise ValueError(f"y must have length {self.dim}, got {y.size}")
        self._start(float(t), y)
        self._stats.t = self._t

    def take_events(self) -> list[EventHit]:
        """The events found since the last call, in time order."""
        hits, self._hits = self._hits, []
        return hits

    # ---- SciPy

    def _fun(self, t: float, y: np.ndarray) -> np.ndarray:
        self._stats.nfev += 1
        out = self._f(y)
        if not np.isfinite(out).all():
            self._nonfinite_seen = True
        return out

    def _solver_for_step(self) -> Any:
        """The SciPy solver at the current point, bounded by the current ``t_end``."""
        s = self._solver
        if s is not None and s.t_bound == self.t_end:
            return s
        if s is not None:  # t_end changed: continue with the step size SciPy proposes
            self._h_next = _proposed_step(s)
            self._last_step = False  # the old solver (and its last step's dense output) goes
        h = self._h_next or self._h0
        hmax = self._hmax if self._hmax > 0 else math.inf
        first = min(h, hmax, self.t_end - self._t) if h > 0 else None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # rtol floor: warned in __init__
            s = self._DOP853(self._fun, self._t, self._y, self.t_end, max_step=hmax,
                             rtol=max(self.rtol, _RTOL_FLOOR), atol=self.atol, first_step=first)
        self._solver = s
        return s

    def _step(self) -> int:
        """One accepted step (SciPy retries rejected ones inside), or a failure status."""
        s = self._solver_for_step()
        st = self._stats
        n0 = st.nfev
        t_prev = self._t
        s.step()
        # each attempt evaluates the 11 stages after the first and f(y_new): n_stages calls
        attempts = (st.nfev - n0) // getattr(self._DOP853, "n_stages", 12)
        st.nsteps += attempts
        if s.status == "failed":
            st.nreject += attempts
            self._failed = _NONFINITE if self._nonfinite_seen else _STEP_TOO_SMALL
            return self._failed
        st.naccept += 1
        st.nreject += attempts - 1
        self._t_old, self._t, self._y = t_prev, float(s.t), s.y
        self._last_step = True
        self._dense = None
        self._nonfinite_seen = False
        if not (np.isfinite(self._y).all() and np.isfinite(s.f).all()):
            self._failed = _NONFINITE
            return _NONFINITE
        return _SUCCESS

    def _interp(self, t: float) -> np.ndarray:
        """The dense output of the last accepted step at t (3 extra evaluations per step)."""
        if t == self._t:
            return self._y.copy()
        if self._dense is None:
            self._dense = self._solver.dense_output()
        return np.asarray(self._dense(t), dtype=np.float64)

    # ---- events

    def _locate(self, ev: _EventFunction, g0: float, g1: float) -> float:
        a, b = self._t_old, self._t
        if ev.kind == "time":
            return min(max(ev.value, a), b)
        if g1 == 0.0:
            return b

        def g(t: float) -> float:
            if t <= a:
                return g0
            if t >= b:
                return g1
            return ev(t, self._interp(t))

        xtol = 4.0 * _EPS * max(abs(a), abs(b), 1e-300)
        return float(self._brentq(g, a, b, xtol=xtol, rtol=4.0 * _EPS, maxiter=200))

    def _find_events(self) -> EventHit | None:
        """Record the events of the last step; return the first terminal one (or None)."""
        if not self._events:
            return None
        g1 = [ev(self._t, self._y) for ev in self._events]
        found: list[tuple[float, int, int]] = []
        for j, ev in enumerate(self._events):
            d = ev.crossing(self._g[j], g1[j])
            if d:
                found.append((self._locate(ev, self._g[j], g1[j]), j, d))
        self._g = g1
        found.sort()
        for t_ev, j, d in found:
            y_ev = self._interp(t_ev)
            if not self._events[j].counts(y_ev):
                continue
            hit = EventHit(t_ev, j, d, y_ev)
            self._hits.append(hit)
            if self._events[j].terminal:
                return hit
        return None

    def _stop_at(self, hit: EventHit) -> None:
        """Terminal event: the state becomes (t_ev, y(t_ev)); at the restart the fired event's
        g counts as 0 whatever it evaluates to there (the C's event memory), so the root does
        not fire again (no crossing of that event in the first step after the restart)."""
        h_next = _proposed_step(self._solver)
        self._start(hit.t, hit.y.copy())
        self._h_next = h_next
        self._g[hit.index] = 0.0

    # ---- the loop

    def advance(self, t_eval: Any, yout: np.ndarray, step_limit: int = 0) -> int:
        """Write the states at the sorted times ``t_eval`` (all >= the current time, or inside
        the last step) into ``yout`` (shape ``(len(t_eval), dim)``); stop early on a step budget
        (``stats.nsteps >= step_limit``), a terminal event or a failure.  Returns the status
        code (:data:`f2bp_sym.contract.STATUS_CODES`); ``stats.nout`` counts the rows written."""
        t_eval = np.ascontiguousarray(t_eval, dtype=np.float64).reshape(-1)
        if yout.shape != (t_eval.size, self.dim):
            raise ValueError(f"yout must have shape {(t_eval.size, self.dim)}, got {yout.shape}")
        with np.errstate(all="ignore"):
            status = self._advance(t_eval, yout, int(step_limit or 0))
        self._stats.t = self._t
        self._stats.status = status
        return status

    def _advance(self, t_eval: np.ndarray, yout: np.ndarray, step_limit: int) -> int:
        st = self._stats
        lo = self._t_old if self._last_step else self._t
        if t_eval.size and not (np.isfinite(t_eval).all() and t_eval[0] >= lo
                                and np.all(np.diff(t_eval) >= 0) and t_eval[-1] <= self.t_end):
            return _BAD_INPUT
        i, n = 0, t_eval.size
        while i < n:
            te = float(t_eval[i])
            while te > self._t:
                if self._failed is not None:
                    return self._failed
                if step_limit and st.nsteps >= step_limit:
                    return _MAX_STEPS
                status = self._step()
                if status != _SUCCESS:
                    return status
                hit = self._find_events()
                if hit is not None:
                    while i < n and t_eval[i] <= hit.t:
                        yout[i] = hit.y if t_eval[i] == hit.t else self._interp(float(t_eval[i]))
                        st.nout += 1
                        i += 1
                    self._stop_at(hit)
                    return _EVENT
            if te == self._t:
                yout[i] = self._y
            elif self._last_step and te >= self._t_old:
                yout[i] = self._interp(te)
            else:
                return _BAD_INPUT
            st.nout += 1
            i += 1
        return _SUCCESS
