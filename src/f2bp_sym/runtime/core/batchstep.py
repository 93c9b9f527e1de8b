"""Python wrapper of the batched C driver (``csrc/f2bp_batch.c``): :class:`BatchStepper`.

M independent states of one method (dop853, gbs or rk4) and one right-hand side, each with
its own parameter row, events and counters, kept in one (M, work size) array of C work
buffers.  :meth:`BatchStepper.advance` moves any subset of them through shared output times
in one C call (plus one more call for the few states whose event-hit buffer filled up), and
each state takes exactly the steps a single :class:`~.steppers.Dop853` / :class:`~.steppers.Gbs`
/ :class:`~.steppers.Rk4` with the same options takes, so the outputs are the same bytes.
Statuses are the codes of :data:`f2bp_sym.contract.STATUS_CODES`, one per state; a failing
state never stops the others.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from typing import Any

import numpy as np

from . import cabi
from .errors import F2BPInputError
from .steppers import EventHit, event_array
from .steppers import array_address as _addr

__all__ = ["BatchStepper"]

_SETTINGS = {"dop853": cabi.DOP853_PRECISION, "gbs": cabi.GBS_SEQUENCES}
#: the single steppers' defaults (Dop853 precision, Gbs sequence)
_DEFAULT_SETTING = {"dop853": "auto", "gbs": "romberg"}


class BatchStepper:
    """M states of ``method`` advanced by ``f2bp_batch_run``.

    ``lib``: a library with the integrators (``CBackend.lib``); ``fn``: the right-hand side's
    address; ``P``: (M, np) parameter rows or one (np,) row shared by all; ``Y0`` (M, n) and
    ``t0`` (M,) or a scalar: the initial states; ``rtol``, ``atol`` (scalar, (n,) or (M, n)), ``h0``
    (dop853/gbs) or ``h`` (rk4); ``setting``: the dop853 precision (``"auto"``, ``"plain"``,
    ``"compensated"``) or the gbs sequence (``"romberg"``, ...); ``events``: None, or M
    sequences of the same length of objects with the fields of :class:`~.steppers.EventSpec`
    (state i's events; the same kinds and ``terminal`` flags for every state); ``vec_fn``
    (dop853 only): the address of the same right-hand side vectorised across states with one
    parameter row per state (``f2bp_oN_rhs_vecp``, ``CBackend.rhs_vecp_ptr``): the states are
    then stepped in lockstep by ``f2bp_batch_run_vec`` (the stage evaluations of all of them in
    one call of ``vec_fn``; the same bytes as one state at a time), else one after the other."""

    def __init__(self, lib: ctypes.CDLL, fn: int, P: Any, Y0: Any, t0: Any, *, method: str,
                 rtol: float = 0.0, atol: Any = 0.0, h0: float = 0.0, h: float = 0.0,
                 setting: str | None = None,
                 events: Sequence[Sequence[Any]] | None = None,
                 vec_fn: int | None = None) -> None:
        if method not in cabi.BATCH_METHODS:
            raise F2BPInputError(f"method must be one of {tuple(cabi.BATCH_METHODS)} for the "
                                 f"batched driver, got {method!r}")
        self._lib = cabi.declare(lib)
        self.method = method
        self._code = cabi.BATCH_METHODS[method]
        Y0 = np.ascontiguousarray(Y0, dtype=np.float64)
        if Y0.ndim != 2:
            raise ValueError(f"Y0 must have shape (M, n), got {Y0.shape}")
        self.size, self.dim = Y0.shape
        P = np.ascontiguousarray(P, dtype=np.float64)
        if P.ndim == 1:
            self._p_stride = 0
        elif P.ndim == 2 and P.shape[0] == self.size:
            self._p_stride = P.shape[1]
        else:
            raise ValueError(f"P must have shape (np,) or ({self.size}, np), got {P.shape}")
        self._P = P
        self._fn = fn
        if vec_fn is not None and method != "dop853":
            raise ValueError(f"vec_fn (lockstep stepping) is for dop853 only, got {method!r}")
        #: the vectorised rhs of the lockstep path, or None (states stepped one by one)
        self.vec_fn = vec_fn
        self._wsize = int(self._lib.f2bp_batch_work_size(self._code, self.dim))
        self._work = np.zeros((self.size, max(self._wsize, 1)))
        #: the f2bp_stats of every state (a structured array with the C struct's layout)
        self.stats = np.zeros(self.size, dtype=np.dtype(cabi.Stats))
        self.stats["t"] = np.nan
        self.stats["status"] = cabi.SUCCESS
        opt = cabi.Options()
        opt.rtol, opt.atol, opt.h, opt.t_end = float(rtol), 0.0, 0.0, np.inf
        self._atol_vec = None
        self._atol_stride = 0
        if np.ndim(atol) > 0:  # (n,) shared or (M, n): one row per state
            av = np.ascontiguousarray(atol, dtype=np.float64)
            if av.shape not in ((self.dim,), (self.size, self.dim)):
                raise ValueError(f"atol must be a scalar or have shape ({self.dim},) or "
                                 f"({self.size}, {self.dim}), got {av.shape}")
            self._atol_stride = self.dim if av.ndim == 2 else 0
            self._atol_vec = av
            opt.atol_vec = _addr(av)
        else:
            opt.atol = float(atol)
        opt.h = float(h if method == "rk4" else (h0 or 0.0))
        self._opt = opt
        table = _SETTINGS.get(method)
        if table is not None and (setting or _DEFAULT_SETTING[method]) not in table:
            raise ValueError(f"setting must be one of {tuple(table)} for {method}, got "
                             f"{setting!r}")
        self._setting = 0 if table is None else table[setting or _DEFAULT_SETTING[method]]
        self._setup_events(events)
        self._hits: list[list[EventHit]] = [[] for _ in range(self.size)]
        self.reset(np.arange(self.size), np.broadcast_to(np.asarray(t0, dtype=np.float64),
                                                           (self.size,)), Y0)

    def _setup_events(self, events: Sequence[Sequence[Any]] | None) -> None:
        nev = 0 if not events else len(events[0])
        if events and len(events) != self.size:
            raise ValueError(f"events must hold {self.size} sequences, got {len(events)}")
        if events and any(len(e) != nev for e in events):
            raise ValueError("every state must have the same number of events")
        self._opt.nevents = nev
        self._events = None
        self._terminal: list[bool] = []
        if not nev:
            return
        assert events is not None
        self._events = event_array([ev for evs in events for ev in evs])
        self._terminal = [bool(getattr(ev, "terminal", False)) for ev in events[0]]
        cap = max(16, 2 * nev)  # >= nevents (the C loop requires it), as the single stepper
        self._opt.max_hits = cap
        self._hit_buf = np.zeros((self.size, cap), dtype=np.dtype(cabi.EventHit))
        self._hit_y = np.zeros((self.size, cap, self.dim))

    # ---- state ------------------------------------------------------------------------------
    def reset(self, idx: Any, t: Any, Y: Any) -> np.ndarray:
        """Restart the states ``idx`` at (``t[i]``, ``Y[i]``) (``t`` (M,), ``Y`` (M, n), rows
        outside ``idx`` ignored): a fresh step selection with the same options, event memory
        cleared, the counters kept; returns the init status of each state of ``idx``."""
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        t = np.ascontiguousarray(t, dtype=np.float64)
        Y = np.ascontiguousarray(Y, dtype=np.float64)
        if t.shape != (self.size,) or Y.shape != (self.size, self.dim):
            raise ValueError(f"reset: t must have shape ({self.size},) and Y ({self.size}, "
                             f"{self.dim}), got {t.shape} and {Y.shape}")
        status = np.zeros(self.size, dtype=np.intc)
        st = self._lib.f2bp_batch_init(self._code, self.dim, idx.size, _addr(idx),
                                       _addr(self._work), self._wsize, _addr(t), _addr(Y),
                                       self._setting, _addr(status))
        if st != cabi.SUCCESS:
            raise RuntimeError(f"internal error: f2bp_batch_init returned {st}")
        self.stats["t"][idx] = t[idx]
        return status[idx]

    def current(self, idx: Any | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(t (M,), Y (M, n)): the time and state reached by the states ``idx`` (default
        all; other rows NaN)."""
        idx = np.arange(self.size) if idx is None else np.ascontiguousarray(idx, np.int64)
        t = np.full(self.size, np.nan)
        Y = np.full((self.size, self.dim), np.nan)
        self._lib.f2bp_batch_current(self._code, self.dim, idx.size, _addr(idx),
                                     _addr(self._work), self._wsize, _addr(t), _addr(Y))
        return t, Y

    def take_events(self, i: int) -> list[EventHit]:
        """State ``i``'s event hits recorded since the last call, in time order."""
        out, self._hits[i] = self._hits[i], []
        return out

    # ---- stepping ---------------------------------------------------------------------------
    def advance(self, idx: Any, t_eval: np.ndarray, nout: np.ndarray, yout: np.ndarray,
                done: np.ndarray, *, t_end: np.ndarray, hmax: np.ndarray,
                step_limit: np.ndarray) -> np.ndarray:
        """Advance the states ``idx``: state i through its sorted times ``t_eval[i, :nout[i]]``
        (``t_eval`` (M, k), or (k,) shared by all) from output ``done[i]`` on (``done``
        updated in place), rows into ``yout[i]`` ((M, rows, n), rows >= nout[i]); its steps
        never pass ``t_end[i]``, are at most ``hmax[i]`` (0 = no limit), and its cumulative
        steps at most ``step_limit[i]`` (0 = none). Returns the status of each state of
        ``idx`` (a full hit buffer is drained and the state resumed here)."""
        t_eval = np.ascontiguousarray(t_eval, dtype=np.float64)
        if t_eval.ndim not in (1, 2) or (t_eval.ndim == 2 and t_eval.shape[0] != self.size):
            raise ValueError(f"t_eval must have shape (k,) or ({self.size}, k), got "
                             f"{t_eval.shape}")
        t_stride = t_eval.shape[1] if t_eval.ndim == 2 else 0
        if yout.ndim != 3 or yout.shape[0] != self.size or yout.shape[2] != self.dim \
                or yout.dtype != np.float64 or not yout.flags.c_contiguous:
            raise ValueError(f"yout must be C-contiguous float64 of shape ({self.size}, rows, "
                             f"{self.dim}), got {yout.dtype} {yout.shape}")
        for name, arr, dtype in (("nout", nout, np.int64), ("done", done, np.int64),
                                 ("t_end", t_end, np.float64), ("hmax", hmax, np.float64),
                                 ("step_limit", step_limit, np.int64)):
            if arr.shape != (self.size,) or arr.dtype != dtype or not arr.flags.c_contiguous:
                raise ValueError(f"{name} must be a C-contiguous {np.dtype(dtype)} array of "
                                 f"shape ({self.size},)")
        todo = np.ascontiguousarray(idx, dtype=np.int64)
        ev = self._events is not None
        if np.unique(todo).size != todo.size:
            raise ValueError("idx: every state may appear only once")
        while todo.size:
            common = (_addr(self._work), self._wsize, self._fn)
            rest = (_addr(self._P), self._p_stride, self._atol_stride, _addr(t_eval),
                    t_stride, _addr(nout), _addr(yout), yout.shape[1], _addr(done),
                    _addr(t_end), _addr(hmax), _addr(step_limit), ctypes.byref(self._opt),
                    ctypes.addressof(self._events) if ev else None,
                    _addr(self._hit_buf) if ev else None, _addr(self._hit_y) if ev else None,
                    _addr(self.stats))
            if self.vec_fn is not None:
                name = "f2bp_batch_run_vec"
                st = self._lib.f2bp_batch_run_vec(self.dim, todo.size, _addr(todo), *common,
                                                  self.vec_fn, *rest)
            else:
                name = "f2bp_batch_run"
                st = self._lib.f2bp_batch_run(self._code, self.dim, todo.size, _addr(todo),
                                              *common, *rest)
            if st != cabi.SUCCESS:
                raise RuntimeError(f"internal error: {name} returned {st}")
            if not ev:
                break
            todo = self._drain(todo)
        idx = np.asarray(idx, dtype=np.int64)
        return self.stats["status"][idx].astype(int)

    def _drain(self, idx: np.ndarray) -> np.ndarray:
        """Move the hits of the states ``idx`` to their lists; the states to resume (status
        event with a non-terminal last hit: the buffer was full)."""
        nh = self.stats["nhits"]
        again = []
        for i in idx[nh[idx] > 0].tolist():
            n = int(nh[i])
            rows = self._hit_buf[i, :n]
            hits = self._hits[i]
            for k in range(n):
                hits.append(EventHit(float(rows["t"][k]), int(rows["index"][k]),
                                     int(rows["direction"][k]), self._hit_y[i, k].copy()))
            nh[i] = 0
            if self.stats["status"][i] == cabi.EVENT \
                    and not self._terminal[int(rows["index"][n - 1])]:
                again.append(i)
        return np.asarray(again, dtype=np.int64)
