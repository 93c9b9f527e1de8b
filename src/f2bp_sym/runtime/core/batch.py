"""Many initial states integrated in one C call: :func:`simulate_batch`, :class:`BatchSolution`.

``simulate_batch(Z0, P, t_eval)`` integrates M states (``Z0`` (M, 21)) over the same output
times with one parameter row per state (or one shared) through the batched C driver
(:class:`~.batchstep.BatchStepper`, ``csrc/f2bp_batch.c``).  Each state takes exactly the steps
of ``simulate(Z0[i], P[i], t_eval, ...)`` with the same options (the same start time, t_end at
the last output, largest step the span, step limit), so its outputs are the same bytes; only
the per-state Python work (one Integrator, the chunked stepping loop, one Solution) is gone.
A state that fails (non-finite values, ``max_steps``, step too small, a collision at
``min_separation``) has its status recorded and NaN rows from the first output it did not
reach; the others are not affected.

With dop853 the states are stepped in lockstep (``csrc/f2bp_dop853_lockstep.c``) when the
generated code has the vectorised rhs with per-state parameters (``f2bp_oN_rhs_vecp``) and
``reconstruct`` is off: every state keeps its own steps, error control, outputs and events,
but the stage evaluations of all the states stepping are done in one call of the vectorised
kernel (the same values bit for bit, so still the bytes of ``simulate``).  gbs, rk4,
``reconstruct`` (no vectorised ``rhs_attitude``) and ``lockstep=False`` step the states one
after the other (:attr:`BatchSolution.path` says which ran).

One rhs kernel runs for the whole batch: the kernel for reflection-symmetric bodies
(``rhs_sym``) when every row of P allows it, else the general one.  So the bitwise identity
with ``simulate`` holds when all rows or none allow it (ensembles of one body model); in a batch
that mixes both, the symmetric rows run the general kernel (``simulate`` would run ``rhs_sym``)
and differ from ``simulate`` at round-off level.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import contract
from . import backends, cabi
from .batchstep import BatchStepper
from .checks import (
    ORTHOGONALITY_TOL,
    check_atol,
    check_max_steps,
    check_positive,
    check_state,
    check_times,
)
from .errors import F2BPExpansionWarning, F2BPInputError
from .integrator import (
    AUTO_COMPENSATED_BELOW,
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    RTOL_MIN_COMPENSATED,
    RTOL_MIN_PLAIN,
)
from .params import Params
from .steppers import EventSpec

__all__ = ["BATCH_METHODS", "BatchSolution", "simulate_batch"]

#: the methods of the batched driver
BATCH_METHODS = tuple(cabi.BATCH_METHODS)
_NZ = contract.NSTATE
_NY = contract.NSTATE_ATTITUDE
_GAMMA = contract.GAMMA
_PRECISIONS = tuple(cabi.DOP853_PRECISION)
_SEQUENCES = tuple(cabi.GBS_SEQUENCES)


@dataclass(frozen=True)
class BatchSolution:
    """The outputs of :func:`simulate_batch`.

    ``t`` (nout,): the output times; ``y`` (M, nout, n): state i's row at each output (n = 21,
    or 30 with ``reconstruct``: z then R1 row-major), NaN after the last output it reached;
    ``status`` (M,): the status names (:data:`f2bp_sym.contract.STATUS_CODES`, with
    ``"collision"`` for a stop at ``min_separation``); ``n_out`` (M,): outputs reached;
    ``stats``: ``nfev``, ``nsteps``, ``naccept``, ``nreject`` (M,) integer arrays and
    ``t_reached`` (M,); ``path``: ``"lockstep"`` or ``"per-state"`` (how the states were
    stepped, see the module docstring)."""

    t: np.ndarray
    y: np.ndarray
    status: np.ndarray
    n_out: np.ndarray
    stats: dict[str, np.ndarray]
    method: str
    path: str = "per-state"

    @property
    def z(self) -> np.ndarray:
        """(M, nout, 21): the reduced states."""
        return self.y[:, :, :_NZ]

    @property
    def R1(self) -> np.ndarray | None:
        """(M, nout, 3, 3): body 1's attitude with ``reconstruct``, else None."""
        if self.y.shape[2] < _NY:
            return None
        return self.y[:, :, contract.R1].reshape(self.y.shape[0], self.y.shape[1], 3, 3)

    def __len__(self) -> int:
        return self.y.shape[0]


def _check_rows(Z: np.ndarray) -> None:
    """:func:`~.checks.check_state` of every row of ``Z`` (M, 21), with its errors (naming
    ``Z0[i]``): the rows are screened all at once (finite, R orthogonal with det > 0, Gamma !=
    0), and :func:`check_state` runs on the rows the screen does not clear with a margin (any
    that fails there raises its own error), so the rows accepted are those it accepts."""
    M = Z.shape[0]
    if M == 0:
        return
    R = Z[:, contract.R].reshape(M, 3, 3)
    with np.errstate(invalid="ignore", over="ignore"):
        dev = np.max(np.abs(np.matmul(R.transpose(0, 2, 1), R) - np.eye(3)), axis=(1, 2))
        det = np.linalg.det(R)
        sep = np.linalg.norm(Z[:, _GAMMA], axis=1)
    clear = np.all(np.isfinite(Z), axis=1) & (dev <= 0.5 * ORTHOGONALITY_TOL) & (det > 0.5) \
        & (sep > 0.0)
    for i in np.flatnonzero(~clear):
        check_state(Z[i], f"Z0[{int(i)}]")


def _param_rows(P: Any, M: int) -> tuple[int, np.ndarray, list[Any]]:
    """(order, parameter rows (M, np) or (np,), the Params of each row for radii)."""
    if isinstance(P, Params) or (isinstance(P, np.ndarray) and P.ndim == 1):
        order, vec = backends.resolve_params(P)
        return order, np.ascontiguousarray(vec), [P] * M
    if isinstance(P, np.ndarray) and P.ndim == 2:
        rows = list(P)
    elif isinstance(P, list | tuple):
        rows = list(P)
        if rows and not isinstance(rows[0], Params) and np.ndim(rows[0]) == 0:
            order, vec = backends.resolve_params(np.asarray(P, dtype=np.float64))
            return order, np.ascontiguousarray(vec), [P] * M
    else:
        raise F2BPInputError(f"P must be a Params, a parameter vector, a sequence of Params or "
                             f"an (M, np) array, got {type(P).__name__}")
    if len(rows) != M:
        raise F2BPInputError(f"P: {len(rows)} parameter rows for {M} states (Z0 has {M} rows)")
    orders, vecs = [], []
    for i, row in enumerate(rows):
        try:
            order, vec = backends.resolve_params(row)
        except F2BPInputError as exc:
            raise F2BPInputError(f"P[{i}]: {exc}") from None
        orders.append(order)
        vecs.append(vec)
    if len(set(orders)) > 1:
        raise F2BPInputError(f"P: every row must be of the same order, got orders "
                             f"{sorted(set(orders))}")
    order = orders[0] if orders else 2
    if not vecs:
        return order, np.zeros((0, contract.nparams(order))), []
    return order, np.ascontiguousarray(np.stack(vecs)), rows


def simulate_batch(Z0: Any, P: Any, t_eval: Any, *, method: str = "dop853",
                   rtol: float | None = None, atol: Any = None, h: float | None = None,
                   t0: float | None = None, reconstruct: bool = False,
                   min_separation: float | None = None, precision: str = "auto",
                   sequence: str = "romberg", max_steps: int = 10_000_000,
                   lockstep: bool = True) -> BatchSolution:
    """Integrate the states ``Z0`` (M, 21) over ``t_eval`` in one C call per batch.

    ``P``: one :class:`~.params.Params` (or parameter vector) for all states, or M of them (a
    sequence, or an (M, NPARAMS) array), all of one order. ``method``: ``"dop853"``,
    ``"gbs"`` (``rtol``, ``atol``: default 1e-12 each) or ``"rk4"`` (step ``h``);
    ``t0`` (default ``t_eval[0]``), ``reconstruct`` (integrate R1 too, from the identity),
    ``min_separation`` (a distance: status ``"collision"`` where ``|Gamma|`` falls to it),
    ``precision``, ``sequence``, ``max_steps``: as :func:`f2bp_sym.simulate` (the state i's
    rows are bitwise those of ``simulate(Z0[i], P[i], t_eval, ...)``). ``lockstep``: step the
    states of dop853 in lockstep where it applies (module docstring; False: one after the
    other, the same results). Returns a
    :class:`BatchSolution`. Errors name the bad argument (``Z0[3]``, ``P[1]``, ...)."""
    if method not in BATCH_METHODS:
        raise F2BPInputError(f"method must be one of {BATCH_METHODS} for simulate_batch, got "
                             f"{method!r}")
    try:
        Z = np.array(Z0, dtype=np.float64)
    except (TypeError, ValueError):
        raise F2BPInputError(f"Z0 must be an (M, {_NZ}) array of numbers") from None
    if Z.ndim != 2 or Z.shape[1] != _NZ:
        raise F2BPInputError(f"Z0 must have shape (M, {_NZ}), got shape {Z.shape}")
    M = Z.shape[0]
    _check_rows(Z)
    order, prow, plist = _param_rows(P, M)
    t_eval, t0 = check_times(t_eval, t0)
    dim = _NY if reconstruct else _NZ
    if method == "rk4":
        if rtol is not None or atol is not None:
            raise F2BPInputError("method 'rk4' is a fixed-step method: it takes the step h, "
                                 "not tolerances (rtol/atol)")
        if h is None:
            raise F2BPInputError("method 'rk4' needs a step size h > 0, got h=None")
        h = check_positive("h", h)
        rtol_v, atol_v = 0.0, 0.0
    else:
        rtol_v = check_positive("rtol", DEFAULT_RTOL if rtol is None else rtol)
        atol_v = check_atol(DEFAULT_ATOL if atol is None else atol, dim)
        if precision not in _PRECISIONS:
            raise F2BPInputError(f"precision must be one of {_PRECISIONS}, got {precision!r}")
        if sequence not in _SEQUENCES:
            raise F2BPInputError(f"sequence must be one of {_SEQUENCES}, got {sequence!r}")
        compensated = method == "gbs" or precision == "compensated" or (
            precision == "auto" and rtol_v < AUTO_COMPENSATED_BELOW)
        floor = RTOL_MIN_COMPENSATED if compensated else RTOL_MIN_PLAIN
        if rtol_v < floor:
            raise F2BPInputError(f"rtol = {rtol_v!r} is below what {method} can reach: rtol "
                                 f"must be >= {floor:g}")
    limit = check_max_steps(max_steps)
    sep = np.linalg.norm(Z[:, _GAMMA], axis=1) if M else np.zeros(0)
    events: list[list[EventSpec]] = [[] for _ in range(M)]
    collision = None
    if min_separation is not None:
        min_sep = float(min_separation)
        if not (math.isfinite(min_sep) and min_sep >= 0.0):
            raise F2BPInputError(f"min_separation must be finite and >= 0, got "
                                 f"{min_separation!r}")
        low = np.flatnonzero(sep < min_sep)
        if low.size:
            raise F2BPInputError(f"Z0[{int(low[0])}]: the separation |Gamma| = "
                                 f"{float(sep[low[0]]):.6g} is already below min_separation "
                                 f"= {min_sep:.6g}")
        if min_sep > 0.0:
            collision = 0
            for evs in events:
                evs.append(EventSpec("separation", min_sep, direction=-1, terminal=True))
    contact = [None if getattr(p, "radii", None) is None else float(p.radii[0] + p.radii[1])
               for p in plist]
    watch = M > 0 and all(c is not None for c in contact) and not (
        collision is not None and all(float(min_separation) >= c for c in contact))
    if watch:
        for evs, c in zip(events, contact, strict=True):
            evs.append(EventSpec("separation", c, direction=-1, terminal=False))

    be = backends.get_backend(order, "c")
    if be.name != "c":
        raise F2BPInputError("simulate_batch needs a C compiler (none found)")
    # rhs: the kernel for reflection-symmetric bodies when every row of p allows it
    fn = be.rhs_attitude_ptr if reconstruct else be.system_ptr("rhs", prow)
    Y0 = np.concatenate([Z, np.tile(np.eye(3).ravel(), (M, 1))], axis=1) if reconstruct else Z
    setting = precision if method == "dop853" else sequence if method == "gbs" else None
    if not isinstance(lockstep, bool):
        raise F2BPInputError(f"lockstep must be True or False, got {lockstep!r}")
    # the lockstep stages: the vectorised form of the same kernel as fn (bit for bit)
    vec_fn = be.vecp_ptr(prow) if (
        lockstep and method == "dop853" and not reconstruct) else None
    bs = BatchStepper(be.lib, fn, prow, Y0, t0, method=method, rtol=rtol_v, atol=atol_v,
                      h=h or 0.0, setting=setting, events=events if events[0:1] and
                      events[0] else None, vec_fn=vec_fn)
    idx = np.arange(M)
    t_now, _ = bs.current()
    t_end = np.full(M, float(t_eval[-1]))
    hmax = np.where(t_end > t_now, t_end - t_now, 0.0) if method != "rk4" else np.zeros(M)
    yout = np.full((M, t_eval.size, dim), np.nan)
    done = np.zeros(M, dtype=np.int64)
    step_limit = bs.stats["nsteps"].astype(np.int64) + limit
    codes = bs.advance(idx, t_eval, np.full(M, t_eval.size, dtype=np.int64), yout, done,
                       t_end=t_end, hmax=np.ascontiguousarray(hmax), step_limit=step_limit)
    names = np.array([contract.STATUS_NAMES.get(int(c), str(int(c))) for c in codes],
                     dtype=object)
    below = []
    for i in range(M):
        hits = bs.take_events(i)
        if collision is not None and codes[i] == cabi.EVENT and hits \
                and hits[-1].index == collision:
            names[i] = "collision"
        if watch and any(hit.index == len(events[i]) - 1 for hit in hits):
            below.append(i)
    if watch and (below or np.any(sep < np.asarray(contact, dtype=float))):
        first = below[0] if below else int(np.flatnonzero(sep < np.asarray(contact))[0])
        warnings.warn(f"f2bp_sym: simulate_batch: the separation fell below r1 + r2 (the sum "
                      f"of the bounding radii) for {max(len(below), 1)} state(s), first Z0"
                      f"[{first}]: the order-{order} expansion of the mutual potential does "
                      f"not converge there; pass min_separation to stop at that distance",
                      F2BPExpansionWarning, stacklevel=2)
    t_reached, _ = bs.current()
    st = bs.stats
    stats = {k: st[k].astype(np.int64).copy() for k in ("nfev", "nsteps", "naccept", "nreject")}
    stats["t_reached"] = t_reached
    for i in range(M):  # rows a stopped state did not reach stay NaN
        yout[i, done[i]:] = np.nan
    return BatchSolution(t=t_eval, y=yout, status=names, n_out=done.copy(), stats=stats,
                         method=method, path="per-state" if vec_fn is None else "lockstep")
