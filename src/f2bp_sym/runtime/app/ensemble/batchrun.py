"""A chunk's samples integrated together: the batched C stepping of the ensemble tasks.

:func:`run_samples` runs the samples of a chunk like :func:`~..impacts.run_scenario` runs one
(the same phases, steps, events and impulses, so the same bytes), but every integration
phase of all the samples is one call of the batched C driver
(:class:`~...core.batchstep.BatchStepper`): the outputs up to the impact, the approach to the
impact time, the impulse (:func:`~..impacts.impact_after`, per sample), the outputs after it.
Each sample's control flow is :func:`~..impacts.run_with_impacts`'s, written as a generator
that yields what it needs integrated (:func:`_program`); the driver gathers the requests of
all samples and runs each kind in one call.

The batch takes samples integrated by dop853 or gbs on the C backend whose impacts are at
given times (``time``/``after_orbits``) and that have no tides or Sun; the others (event-
triggered impacts, fixed-step methods, ...) are returned as None for the caller to run one
by one (:func:`~.outputs.run_sample`). A failing sample has its status, never an exception.
"""

from __future__ import annotations

import warnings
from collections.abc import Generator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .... import contract
from ...core import backends
from ...core.batchstep import BatchStepper
from ...core.checks import check_atol, check_state, check_times
from ...core.errors import F2BPExpansionWarning, F2BPInputError
from ...core.events import Event, EventRecord
from ...core.integrator import DEFAULT_ATOL, DEFAULT_RTOL, Integrator
from ...core.orbit import sidereal_event
from ...core.solution import Solution
from ..impacts import AppliedImpact, impact_after
from .spec import Ensemble

__all__ = ["BATCH_METHODS", "SampleRun", "run_samples"]

#: the methods integrated in batches (the others run sample by sample)
BATCH_METHODS = ("dop853", "gbs")
#: the keywords of Scenario.simulate_kwargs the batch reproduces
_KWARGS = frozenset({"method", "backend", "reconstruct", "min_separation", "rtol", "atol"})
_NZ = contract.NSTATE
_NY = contract.NSTATE_ATTITUDE
_GAMMA = contract.GAMMA
#: Integrator's default step limit (simulate_kwargs passes none)
_MAX_STEPS = 10_000_000
_CODE = contract.STATUS_CODES


@dataclass
class SampleRun:
    """One sample's outcome: ``failure`` (``"invalid_input"`` or ``"error"``, as
    :func:`~.outputs.run_sample` records them) or the joined ``sol``, the impacts ``applied``
    and the sample's ``params``."""

    failure: str | None = None
    sol: Solution | None = None
    applied: list[AppliedImpact] = field(default_factory=list)
    params: Any = None


@dataclass
class _Run:
    """The Integrator-like state of one sample in the batch (index ``k`` in the stepper)."""

    k: int
    z0: np.ndarray
    params: Any
    t_eval: np.ndarray
    impacts: tuple
    attitude: bool
    events: tuple[Event, ...]
    collision: int | None
    expansion: int | None
    min_sep: float
    records: list[EventRecord] = field(default_factory=list)
    pieces: list[Solution] = field(default_factory=list)
    applied: list[AppliedImpact] = field(default_factory=list)
    status: str = "success"
    warned: bool = False


def _config(kwargs: dict[str, Any], scen: Any) -> tuple | None:
    """What must be equal for samples to share a batch, or None when the batch cannot
    reproduce the run."""
    if set(kwargs) - _KWARGS or kwargs.get("method") not in BATCH_METHODS \
            or kwargs.get("backend", "c") != "c":
        return None
    if any(spec.at is not None for spec in scen.impacts):
        return None
    return (kwargs["method"], bool(kwargs.get("reconstruct", False)), kwargs.get("rtol"),
            len(scen.impacts))


def _prepare(k: int, scen: Any, z0: Any, params: Any, t_eval: Any,
             kwargs: dict[str, Any]) -> _Run:
    """The events and checks of ``Integrator(...)`` in :func:`run_with_impacts` for one sample
    (F2BPInputError for what it refuses)."""
    z0 = check_state(np.asarray(z0, dtype=float))
    t_eval = np.asarray(t_eval, dtype=float)
    attitude = bool(kwargs.get("reconstruct", False))
    backends.resolve_params(params)
    evs: list[Event] = [sidereal_event(z0)] if attitude else []
    radii = getattr(params, "radii", None)
    contact = None if radii is None else float(radii[0] + radii[1])
    sep0 = float(np.linalg.norm(z0[_GAMMA]))
    min_sep = 0.0
    collision = expansion = None
    ms = kwargs.get("min_separation")
    if ms is not None:
        ms = float(ms)
        if sep0 < ms:
            raise F2BPInputError(f"z0: the separation |Gamma| = {sep0:.6g} is already below "
                                 f"min_separation = {ms:.6g}")
        if ms > 0.0:
            min_sep, collision = ms, len(evs)
            evs.append(Event.separation(ms, direction=-1, terminal=True, name="min_separation"))
    run = _Run(k=k, z0=z0, params=params, t_eval=t_eval, impacts=tuple(scen.impacts),
               attitude=attitude, events=(), collision=collision, expansion=None,
               min_sep=min_sep)
    if contact is not None and not (min_sep >= contact):
        if sep0 < contact:
            _warn(run, contact, sep0, float(t_eval[0]), "at the start")
        else:
            expansion = len(evs)
            evs.append(Event.separation(contact, direction=-1, terminal=False,
                                        name="expansion_limit"))
    run.events, run.expansion = tuple(evs), expansion
    return run


def _warn(run: _Run, contact: float, sep: float, t: float, where: str) -> None:
    """The Integrator's expansion-limit warning (once per sample)."""
    if run.warned:
        return
    run.warned = True
    order = backends.resolve_params(run.params)[0]
    warnings.warn(
        f"f2bp_sym: the separation |Gamma| = {sep:.6g} is below r1 + r2 = {contact:.6g} (the "
        f"sum of the bounding radii) {where} t = {t:.17g}: the order-{order} expansion of the "
        f"mutual potential does not converge there (forces off by per cents); pass "
        f"min_separation=\"radii\" to stop at that distance", F2BPExpansionWarning,
        stacklevel=3)


class _Batch:
    """The samples of one batch and their stepper: the Integrator operations, batched."""

    def __init__(self, runs: list[_Run], method: str, rtol: float, atol: list[Any]) -> None:
        self.runs = runs
        self.method = method
        attitude = runs[0].attitude
        self.dim = _NY if attitude else _NZ
        order = backends.resolve_params(runs[0].params)[0]
        be = backends.get_backend(order, "c")
        self.backend = be.name
        P = np.stack([backends.resolve_params(r.params)[1] for r in runs])
        # the kernel of the per-sample path (Integrator): rhs_sym when every row allows it
        fn = be.rhs_attitude_ptr if attitude else be.system_ptr("rhs", P)
        Y0 = np.stack([np.concatenate([r.z0, np.eye(3).ravel()]) if attitude else r.z0
                       for r in runs])
        t0 = np.array([float(r.t_eval[0]) for r in runs])
        if all(np.ndim(a) == 0 for a in atol) and len({float(a) for a in atol}) == 1:
            atol_arg: Any = float(atol[0])
        else:
            atol_arg = np.stack([np.broadcast_to(np.asarray(a, dtype=float), (self.dim,))
                                 for a in atol])
        events = [list(r.events) for r in runs] if runs[0].events else None
        # dop853 without attitude: the samples stepped in lockstep through the vectorised rhs
        vec_fn = be.vecp_ptr(P) if method == "dop853" and not attitude else None
        self.bs = BatchStepper(be.lib, fn, P, Y0, t0, method=method, rtol=rtol, atol=atol_arg,
                               setting="auto" if method == "dop853" else "romberg",
                               events=events, vec_fn=vec_fn)

    def t(self, run: _Run) -> float:
        return float(self.bs.current([run.k])[0][run.k])

    def counters(self) -> dict[str, np.ndarray]:
        st = self.bs.stats
        return {k: st[k].astype(np.int64).copy() for k in ("nfev", "nsteps", "naccept",
                                                              "nreject")}

    def propagate(self, jobs: dict[int, np.ndarray]) -> dict[int, tuple]:
        """``Integrator._propagate`` for every run ``k`` of ``jobs`` (its output times) in one
        batched call: ``k -> (rows, outputs reached, status, message)``."""
        M, bs = len(self.runs), self.bs
        idx = np.array(sorted(jobs), dtype=np.int64)
        width = max(len(jobs[k]) for k in jobs)
        T = np.zeros((M, width))
        nout = np.zeros(M, dtype=np.int64)
        t_end = np.zeros(M)
        for k, times in jobs.items():
            T[k, : times.size] = times
            nout[k] = times.size
            t_end[k] = float(times[-1])
        t_now, _ = bs.current(idx)
        hmax = np.zeros(M)
        sel = t_end[idx] > t_now[idx]
        hmax[idx[sel]] = t_end[idx[sel]] - t_now[idx[sel]]
        step_limit = bs.stats["nsteps"].astype(np.int64) + _MAX_STEPS
        yout = np.empty((M, width, self.dim))
        done = np.zeros(M, dtype=np.int64)
        codes = bs.advance(idx, T, nout, yout, done, t_end=t_end, hmax=hmax,
                           step_limit=step_limit)
        out = {}
        for k, code in zip(idx.tolist(), codes.tolist(), strict=True):
            run = self.runs[k]
            self._collect(run)
            n = min(int(done[k]), int(nout[k]))
            status, message = self._describe(run, code, n, int(nout[k]))
            out[k] = (yout[k], n, status, message)
        return out

    def _collect(self, run: _Run) -> None:
        for hit in self.bs.take_events(run.k):
            ev = run.events[hit.index]
            y = np.asarray(hit.y, dtype=np.float64)
            if hit.index == run.expansion:
                _warn(run, ev.value, float(np.linalg.norm(y[_GAMMA])), float(hit.t), "at")
                continue
            run.records.append(EventRecord(
                t=float(hit.t), z=y[:_NZ].copy(), kind=ev.kind, name=ev.name,
                index=int(hit.index), direction=int(hit.direction), terminal=ev.terminal,
                R1=y[contract.R1].reshape(3, 3).copy() if run.attitude else None))

    def _describe(self, run: _Run, code: int, n: int, n_out: int) -> tuple[str, str]:
        """The status names of ``Integrator._describe`` (shorter messages)."""
        name = contract.STATUS_NAMES.get(code)
        kept = f"{n} of {n_out} outputs kept (batched)"
        if name == "event":
            last = next((r for r in reversed(run.records) if r.terminal), None)
            if last is not None and last.index == run.collision:
                return "collision", f"collision at min_separation = {run.min_sep:.6g}; {kept}"
            return "event", f"terminal event; {kept}"
        if name in ("success", "max_steps", "nonfinite", "step_too_small"):
            return name, f"{name}; {kept}"
        raise RuntimeError(f"internal error: the {self.method} batch returned status {code} "
                           f"({name})")

    def grid(self, jobs: dict[int, np.ndarray]) -> dict[int, Solution]:
        """``Integrator.propagate_grid`` for every run of ``jobs`` (grids already checked by
        :meth:`check_grid`): k -> its Solution."""
        idx = sorted(jobs)
        t_start, y_start = self.bs.current(idx)
        before = self.counters()
        nrec = {k: len(self.runs[k].records) for k in idx}
        res = self.propagate(jobs)
        after = self.counters()
        t_reached, y_now = self.bs.current(idx)
        out = {}
        for k in idx:
            run = self.runs[k]
            rows_all, n, status, message = res[k]
            rows, t_rows = rows_all[:n], jobs[k][:n].copy()
            if n == 0 and status == "nonfinite":  # keep the last finite state
                rows = y_now[k].reshape(1, -1).copy()
                t_rows = np.array([float(t_reached[k])])
                n = 1
            R1 = (np.ascontiguousarray(rows[:, contract.R1]).reshape(n, 3, 3)
                  if run.attitude else None)
            d = {c: int(after[c][k] - before[c][k]) for c in after}
            out[k] = Solution(t=t_rows, z=np.ascontiguousarray(rows[:, :_NZ]), status=status,
                              message=message, method=self.method, backend=self.backend,
                              nfev=d["nfev"], nsteps=d["nsteps"], naccept=d["naccept"],
                              nreject=d["nreject"], t_reached=float(t_reached[k]),
                              params=run.params, z0=y_start[k, :_NZ].copy(), R1=R1,
                              events=tuple(run.records[nrec[k]:]))
        return out

    def check_grid(self, k: int, times: np.ndarray) -> np.ndarray:
        """The checks of ``propagate_grid`` (F2BPInputError for a bad grid)."""
        return check_times(times, self.t(self.runs[k]))[0]

    def check_until(self, k: int, target: float) -> float:
        """The checks of ``propagate_until`` (F2BPInputError for a time in the past)."""
        if target < self.t(self.runs[k]):
            raise F2BPInputError(f"t = {target!r} is before the current time: time runs "
                                 f"forward only")
        return target

    def until(self, jobs: dict[int, float]) -> dict[int, str]:
        """``Integrator.propagate_until`` for every run of ``jobs``: k -> status."""
        res = self.propagate({k: np.array([t]) for k, t in jobs.items()})
        return {k: r[2] for k, r in res.items()}

    def apply(self, run: _Run, spec: Any) -> None:
        """``_apply`` of run_with_impacts: the impulse, then the restart at the new state (the
        checks of ``Integrator.z = ...``)."""
        t_arr, Y = self.bs.current([run.k])
        y_now = Y[run.k]
        z = y_now[:_NZ].copy()
        y = z if not run.attitude else np.concatenate([z, y_now[contract.R1]])
        after = impact_after(spec, y, run.params)
        znew = check_state(after[:_NZ], "z")
        ynew = np.array(y_now, dtype=np.float64)
        ynew[:_NZ] = znew
        sep = float(np.linalg.norm(znew[_GAMMA]))
        if run.min_sep > 0.0 and sep < run.min_sep:
            raise F2BPInputError(f"z: the separation |Gamma| = {sep:.6g} is below "
                                 f"min_separation = {run.min_sep:.6g}")
        t = float(t_arr[run.k])
        if run.expansion is not None and sep < run.events[run.expansion].value:
            _warn(run, run.events[run.expansion].value, sep, t, "at the new state,")
        Yr = np.zeros((len(self.runs), self.dim))
        Yr[run.k] = ynew
        tr = np.zeros(len(self.runs))
        tr[run.k] = t
        self.bs.reset([run.k], tr, Yr)
        run.applied.append(AppliedImpact(spec=spec, t=self.t(run), before=y, after=after))


def _program(b: _Batch, run: _Run) -> Generator[tuple[str, Any], Any, None]:
    """run_with_impacts's control flow for one sample with impacts at given times: yields
    ``("grid", times)`` (receives the Solution) and ``("until", t)`` (receives the status)."""
    grid = run.t_eval
    pending = list(run.impacts)
    status = "success"
    while True:
        if pending:
            spec = pending[0]
            part = grid[grid <= spec.time]
            if part.size:
                sol = yield "grid", part
                run.pieces.append(sol)
                grid = grid[sol.t.size:]
                if sol.status not in ("success", "event"):
                    status = sol.status
                    break
                if sol.status == "event" and sol.t.size < part.size:
                    continue
            if b.t(run) < spec.time:
                st = yield "until", spec.time
                if st not in ("success", "event"):
                    status = st
                    break
                if b.t(run) < spec.time:
                    continue
            b.apply(run, spec)
            pending.pop(0)
            continue
        if not grid.size:
            break
        sol = yield "grid", grid
        run.pieces.append(sol)
        grid = grid[sol.t.size:]
        if sol.status != "event":
            status = sol.status
            break
    run.status = status


def _join(b: _Batch, run: _Run) -> Solution:
    """The pieces of one sample joined like run_with_impacts joins them."""
    pieces = run.pieces
    t = np.concatenate([s.t for s in pieces]) if pieces else np.empty(0)
    z = np.concatenate([s.z for s in pieces]) if pieces else np.empty((0, _NZ))
    R1 = None
    if pieces and pieces[0].R1 is not None:
        R1 = np.concatenate([s.R1 for s in pieces])
    last = pieces[-1] if pieces else None
    return Solution(
        t=t, z=z, status="success" if run.status == "event" else run.status,
        message="" if last is None else last.message, method=b.method,
        backend=last.backend if last else "",
        nfev=sum(s.nfev for s in pieces), nsteps=sum(s.nsteps for s in pieces),
        naccept=sum(s.naccept for s in pieces), nreject=sum(s.nreject for s in pieces),
        t_reached=b.t(run), params=run.params, z0=run.z0, R1=R1, events=list(run.records))


_FAILURES: tuple[tuple[type[BaseException] | tuple[type[BaseException], ...], str], ...] = (
    (F2BPInputError, "invalid_input"), ((ArithmeticError, ValueError, RuntimeError), "error"))


def _failure(exc: BaseException) -> str:
    for kinds, name in _FAILURES:
        if isinstance(exc, kinds):
            return name
    raise exc


def run_samples(ens: Ensemble, indices: Sequence[int]) -> list[SampleRun | None]:
    """The samples ``indices`` of ``ens`` integrated in batches (module docstring): one
    :class:`SampleRun` per sample, or None for a sample the batch does not take."""
    out: list[SampleRun | None] = [None] * len(indices)
    runs: list[_Run] = []
    slots: list[int] = []
    atol: list[Any] = []
    key = layout = None
    for j, i in enumerate(indices):
        try:
            scen = ens.scenario(i)
            z0, params, t_eval, kwargs = scen.build()
        except F2BPInputError:
            out[j] = SampleRun(failure="invalid_input")
            continue
        cfg = _config(kwargs, scen)
        if cfg is None or (key is not None and cfg != key):
            continue
        try:
            if key is None:  # the options' checks, once per batch: the Integrator itself
                Integrator(z0, params, kwargs["method"], rtol=kwargs.get("rtol"),
                           atol=kwargs.get("atol"), t0=float(np.asarray(t_eval)[0]),
                           attitude=cfg[1], min_separation=kwargs.get("min_separation"))
            run = _prepare(len(runs), scen, z0, params, t_eval, kwargs)
            dim = _NY if run.attitude else _NZ
            a = check_atol(DEFAULT_ATOL if kwargs.get("atol") is None else kwargs["atol"], dim)
        except F2BPInputError:
            if key is None:
                continue  # the reference path names the error
            out[j] = SampleRun(failure="invalid_input")
            continue
        lay = tuple((e.kind, e.terminal) for e in run.events)
        if layout is not None and lay != layout:
            continue
        key, layout = cfg, lay
        runs.append(run)
        slots.append(j)
        atol.append(a)
    if not runs:
        return out
    rtol = key[2] if key[2] is not None else DEFAULT_RTOL
    b = _Batch(runs, key[0], float(rtol), atol)
    progs = {run.k: _program(b, run) for run in runs}
    failed: dict[int, str] = {}
    requests: dict[int, tuple[str, Any]] = {}

    def step(k: int, value: Any) -> None:
        try:
            requests[k] = progs[k].send(value)
        except StopIteration:
            pass
        except Exception as exc:  # noqa: BLE001 - sorted by _failure (re-raised if unknown)
            failed[k] = _failure(exc)

    for k in progs:
        step(k, None)
    while requests:
        jobs: dict[str, dict[int, Any]] = {"grid": {}, "until": {}}
        for k, (kind, arg) in requests.items():
            try:
                jobs[kind][k] = (b.check_grid if kind == "grid" else b.check_until)(k, arg)
            except F2BPInputError as exc:
                failed[k] = _failure(exc)
        requests = {}
        if jobs["grid"]:
            for k, sol in b.grid(jobs["grid"]).items():
                step(k, sol)
        if jobs["until"]:
            for k, st in b.until(jobs["until"]).items():
                step(k, st)
    for run, j in zip(runs, slots, strict=True):
        if run.k in failed:
            out[j] = SampleRun(failure=failed[run.k])
        else:
            out[j] = SampleRun(sol=_join(b, run), applied=run.applied, params=run.params)
    return out
