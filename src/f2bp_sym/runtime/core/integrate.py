"""Time integration of the F2BP: :func:`simulate` and :class:`Solution`.

Methods (:data:`METHODS`):

``"dop853"``
    Dormand-Prince 8(5,3) with Hairer's error estimator and step-size control and the
    7th-order dense output: outputs are interpolated at ``t_eval`` (steps are never shortened to
    hit output times, only the very last step ends exactly at ``t_eval[-1]``), so the trajectory
    does not depend on how many outputs are requested.
``"gbs"``
    Gragg-Bulirsch-Stoer extrapolation (Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.9):
    Gragg's midpoint rule with 2, 4, 8, 16, ... substeps (Romberg's sequence, the default: the
    most reliable at tight tolerances; Bulirsch's and the harmonic one for tests/benchmarks),
    Aitken-Neville extrapolation in h^2, adaptive order and step size from ``rtol``/``atol``
    (the error estimate of the last column is enlarged when the tableau is outside its
    asymptotic regime), y and t carried with their rounding errors.  Dense output at
    ``t_eval``: a degree <= 7 interpolant from the midpoint values of the tableau rows, with an
    error estimate; when an output falls inside a step and the estimate is above the tolerance
    (floor: 4 eps relative), the step is shortened or ends exactly on the output time, so the
    outputs are as accurate as the steps but the steps depend on ``t_eval`` (with many outputs
    per orbit: about one step per output).  ``backend="c"`` only.  Few, long, high-order steps:
    the method for tight tolerances; its tolerance is per step, so long runs may need rtol
    below 1e-15 (meaningful: the arithmetic is compensated).
``"rk4"``
    Classical fixed-step Runge-Kutta.  Output rule (also for ``"splitting"``): from one output
    time to the next the integrator takes ``k = ceil((t_{i+1} - t_i) / h - 1e-9)`` equal steps, so
    no step exceeds ``h`` and every output lies on the step grid; with ``t_eval`` on multiples of
    ``h`` every step is exactly ``h``.
``"splitting"``
    Symplectic Lie-group splitting (drift / free rigid rotations about the principal axes /
    potential kick, in inertial variables), Strang (``splitting_order=2``) or Yoshida triple jump
    (``splitting_order=4``); R1 and R2 are only ever multiplied by exact rotations, so R stays on
    SO(3) to round-off.

With ``backend="c"`` the stepping loop runs in C; Python calls it once per chunk (a step budget
tuned to about 0.1 s of work), shows progress between chunks and catches Ctrl-C there
(``status="interrupted"``, the outputs reached are kept).  ``backend="numpy"`` (or ``"c"``
without a C compiler) runs SciPy's DOP853 on the generated NumPy code (:mod:`.fallback`,
``method="dop853"`` only): same method and tolerances, not the same steps, much slower.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ...contract import STATUS_CODES
from . import backends as B
from .errors import F2BPInputError
from .solution import Solution
from .steppers import Dop853, EventSpec, Gbs, Rk4, Splitting

__all__ = ["METHODS", "ORTHOGONALITY_TOL", "STATUSES", "Solution", "simulate"]

METHODS = ("dop853", "gbs", "rk4", "splitting")
#: tolerance on max |R^T R - I| (and |det R - 1|) accepted for the initial attitude(s)
ORTHOGONALITY_TOL = 1e-10
#: possible values of :attr:`Solution.status`
STATUSES = ("success", "collision", "interrupted", "max_steps", "nonfinite", "step_too_small")


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


def _rotation_error(R: np.ndarray) -> tuple[float, float]:
    dev = float(np.max(np.abs(R.T @ R - np.eye(3))))
    return dev, float(np.linalg.det(R))


def _check_rotation(name: str, R: np.ndarray) -> None:
    dev, det = _rotation_error(R)
    if not dev <= ORTHOGONALITY_TOL:
        raise F2BPInputError(
            f"{name} is not orthogonal: max |R^T R - I| = {dev:.3e} > {ORTHOGONALITY_TOL:g}"
        )
    if not det > 0.0:
        raise F2BPInputError(f"{name} is not a rotation: det = {det:.17g}")


def _check_z0(z0: Any) -> np.ndarray:
    try:
        z = np.array(z0, dtype=np.float64)
    except (TypeError, ValueError):
        raise F2BPInputError(f"z0 must be an array of 21 numbers, got {z0!r}") from None
    if z.shape != (B.NSTATE,):
        raise F2BPInputError(f"z0 must have shape (21,), got shape {z.shape}")
    bad = np.flatnonzero(~np.isfinite(z))
    if bad.size:
        raise F2BPInputError(f"z0 has non-finite entries at indices {bad.tolist()}: {z[bad]}")
    _check_rotation("z0[0:9] (R)", z[:9].reshape(3, 3))
    if not np.linalg.norm(z[15:18]) > 0.0:
        raise F2BPInputError("z0[15:18] (Gamma) is zero: the bodies coincide")
    return z


def _check_times(t_eval: Any, t0: float | None) -> tuple[np.ndarray, float]:
    try:
        t = np.array(t_eval, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise F2BPInputError(f"t_eval must be a sequence of times, got {t_eval!r}") from None
    if t.size == 0:
        raise F2BPInputError("t_eval is empty")
    if not np.all(np.isfinite(t)):
        raise F2BPInputError("t_eval has non-finite entries")
    if np.any(np.diff(t) < 0):
        i = int(np.flatnonzero(np.diff(t) < 0)[0])
        raise F2BPInputError(
            f"t_eval must be sorted ascending: t_eval[{i + 1}] = {float(t[i + 1])!r} < "
            f"t_eval[{i}] = {float(t[i])!r}"
        )
    if t0 is None:
        t0 = float(t[0])
    else:
        t0 = float(t0)
        if not math.isfinite(t0):
            raise F2BPInputError(f"t0 must be finite, got {t0!r}")
        if t[0] < t0:
            raise F2BPInputError(
                f"t_eval starts before t0: t_eval[0] = {float(t[0])!r} < t0 = {t0!r}"
            )
    return np.ascontiguousarray(t), t0


def _positive(name: str, value: Any, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise F2BPInputError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(x) and x > 0.0):
        raise F2BPInputError(f"{name} must be a positive finite number, got {value!r}")
    return x


def _check_atol(atol: Any, reconstruct: bool) -> float | np.ndarray:
    """A positive scalar, or 21 (30 with reconstruct) per-component absolute tolerances; with
    reconstruct a 21-vector is extended by its R entries (0:9) for the 9 entries of R1."""
    if np.ndim(atol) == 0:
        return _positive("atol", atol)
    try:
        arr = np.array(atol, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise F2BPInputError(f"atol must be a number or an array of 21 numbers, got {atol!r}") \
            from None
    sizes = (21, 30) if reconstruct else (21,)
    if arr.size not in sizes:
        raise F2BPInputError(
            f"atol must be a scalar or have {' or '.join(map(str, sizes))} entries, "
            f"got {arr.size}"
        )
    bad = np.flatnonzero(~(np.isfinite(arr) & (arr > 0)))
    if bad.size:
        raise F2BPInputError(
            f"atol must be positive and finite: atol[{int(bad[0])}] = {float(arr[bad[0]])!r}"
        )
    if reconstruct and arr.size == 21:
        arr = np.concatenate([arr, arr[:9]])
    return arr


# --------------------------------------------------------------------------------------------
# simulate
# --------------------------------------------------------------------------------------------


def _progress_printer(method: str) -> Callable[[float, float], None]:
    last = [0.0]

    def show(t: float, frac: float) -> None:
        now = time.monotonic()
        if now - last[0] >= 0.2 or frac >= 1.0:
            last[0] = now
            sys.stderr.write(f"\rf2bp_sym {method}: {100.0 * frac:5.1f}%  t = {t:.6g}")
            sys.stderr.flush()

    return show


def simulate(
    z0: Any,
    p: Any,
    t_eval: Any,
    method: str = "dop853",
    rtol: float = 1e-12,
    atol: float = 1e-12,
    backend: str = "c",
    h: float | None = None,
    reconstruct: bool = False,
    min_separation: float | None = None,
    progress: bool | Callable[[float, float], Any] = False,
    *,
    t0: float | None = None,
    R1_0: Any = None,
    splitting_order: int = 2,
    max_steps: int = 10_000_000,
) -> Solution:
    """Integrate the F2BP from ``z0`` at ``t0`` (default ``t_eval[0]``) and return the outputs.

    ``p``: a :class:`~f2bp_sym.runtime.core.params.Params` (or its parameter vector).  ``rtol``,
    ``atol``: tolerances of dop853 and gbs; ``atol`` may be one value per component of z (21),
    which matters in physical units: a scalar atol far below the round-off level of some
    components (e.g. 1e-12 on angular momenta of 1e13 kg m^2/s, whose analytically-zero torques
    carry round-off noise) forces tiny steps.  ``h``: the step of rk4 and splitting (required),
    the initial step of dop853 and gbs (optional).  ``reconstruct``: also integrate the attitude
    R1 of body 1 (dR1/dt = R1 hat(Omega1), augmented 30-dim system for dop853/gbs/rk4; internal
    for splitting).
    ``min_separation``: stop (``status="collision"``) where ``|Gamma|`` falls to it (a terminal
    separation event, located on the method's interpolant; the outputs up to it are kept).
    ``progress``: True prints a progress line on stderr; a callable is
    called as ``progress(t, fraction)`` between chunks (raising KeyboardInterrupt there stops the
    run like Ctrl-C).  ``max_steps``: limit on the number of (attempted) steps.
    """
    # ---- validation (before any code is loaded or compiled)
    if method not in METHODS:
        raise F2BPInputError(f"method must be one of {METHODS}, got {method!r}")
    if backend not in B.BACKENDS:
        raise F2BPInputError(f"backend must be one of {B.BACKENDS}, got {backend!r}")
    order, pvec = B.resolve_params(p)
    z0 = _check_z0(z0)
    t_eval, t0 = _check_times(t_eval, t0)
    if method != "dop853" and backend != "c":
        raise F2BPInputError(
            f"method {method!r} needs backend='c', got backend={backend!r} (the NumPy backend "
            f"runs 'dop853' only: SciPy's DOP853 on the generated NumPy code)"
        )
    if method in ("dop853", "gbs"):
        rtol = _positive("rtol", rtol)
        atol = _check_atol(atol, reconstruct)
        h = _positive("h", h, allow_none=True)
    else:
        if h is None:
            raise F2BPInputError(f"method {method!r} needs a step size h > 0, got h=None")
        h = _positive("h", h)
    if min_separation is None:
        min_sep = 0.0
    else:
        try:
            min_sep = float(min_separation)
        except (TypeError, ValueError):
            raise F2BPInputError(
                f"min_separation must be a number >= 0, got {min_separation!r}"
            ) from None
        if not (math.isfinite(min_sep) and min_sep >= 0.0):
            raise F2BPInputError(f"min_separation must be finite and >= 0, got {min_separation!r}")
        sep0 = float(np.linalg.norm(z0[15:18]))
        if sep0 < min_sep:
            raise F2BPInputError(
                f"z0: the separation |Gamma| = {sep0:.6g} is already below "
                f"min_separation = {min_sep:.6g}"
            )
    if R1_0 is not None:
        try:
            r1 = np.array(R1_0, dtype=np.float64)
        except (TypeError, ValueError):
            raise F2BPInputError(f"R1_0 must be a 3x3 rotation matrix, got {R1_0!r}") from None
        if r1.shape not in ((3, 3), (9,)):
            raise F2BPInputError(f"R1_0 must have shape (3, 3), got shape {r1.shape}")
        r1 = r1.reshape(3, 3)
        if not np.all(np.isfinite(r1)):
            raise F2BPInputError("R1_0 has non-finite entries")
        _check_rotation("R1_0", r1)
    else:
        r1 = np.eye(3)
    if splitting_order not in (2, 4):
        raise F2BPInputError(f"splitting_order must be 2 or 4, got {splitting_order!r}")
    if isinstance(max_steps, bool) or not isinstance(max_steps, int | np.integer) or max_steps < 1:
        raise F2BPInputError(f"max_steps must be a positive integer, got {max_steps!r}")
    max_steps = int(max_steps)
    if not (progress is True or progress is False or progress is None or callable(progress)):
        raise F2BPInputError(f"progress must be a bool or a callable, got {progress!r}")

    # ---- backend and stepper
    be = B.get_backend(order, backend)
    t_end = float(t_eval[-1])
    augmented = reconstruct and method != "splitting"
    y0 = np.concatenate([z0, r1.ravel()]) if augmented else z0
    is_c = isinstance(be, B.CBackend)
    if not is_c and method != "dop853":
        raise F2BPInputError(
            f"method {method!r} needs a C compiler (none found); without one only 'dop853' "
            f"runs (SciPy's DOP853 on the generated NumPy code)"
        )
    # min_separation: a terminal event where |Gamma| falls to it
    floor = (EventSpec("separation", min_sep, direction=-1, terminal=True),) if min_sep > 0 else ()
    if method == "dop853":
        kw = dict(rtol=rtol, atol=atol, t_end=t_end, h0=h or 0.0,
                  hmax=(t_end - t0) if t_end > t0 else 0.0)
        if is_c:
            fn = be.rhs_attitude_ptr if augmented else be.rhs_ptr
            stepper = Dop853(be.lib, fn, pvec, y0, t0, events=floor, **kw)
        else:
            from .fallback import ScipyDop853  # noqa: PLC0415 - SciPy only without a compiler

            f = be.rhs_attitude_fn(pvec) if augmented else be.rhs_fn(pvec)
            stepper = ScipyDop853(f, y0, t0, rtol=rtol, atol=atol, t_end=t_end, h0=h or 0.0,
                                  hmax=kw["hmax"], events=floor)
    elif method == "gbs":
        fn = be.rhs_attitude_ptr if augmented else be.rhs_ptr
        stepper = Gbs(be.lib, fn, pvec, y0, t0, rtol=rtol, atol=atol, t_end=t_end,
                      h0=h or 0.0, hmax=(t_end - t0) if t_end > t0 else 0.0, events=floor)
    elif method == "rk4":
        fn = be.rhs_attitude_ptr if augmented else be.rhs_ptr
        stepper = Rk4(be.lib, fn, pvec, y0, t0, h=h, events=floor)
    else:
        stepper = Splitting(be.lib, be.potential_ptr, pvec, z0, t0, h=h, order=splitting_order,
                            R1_0=r1, events=floor)

    # ---- run in chunks (step budgets) of about 0.1 s
    n_out = t_eval.size
    yout = np.empty((n_out, stepper.dim))
    show = _progress_printer(method) if progress is True else (progress or None)
    span = t_end - t0
    budget = 64 if is_c else 4
    status = B.SUCCESS
    interrupted = False
    try:
        while True:
            done = stepper.stats.nout
            if done >= n_out:
                status = B.SUCCESS
                break
            limit = min(max_steps, stepper.stats.nsteps + budget)
            tic = time.perf_counter()
            status = stepper.advance(t_eval[done:], yout[done:], limit)
            elapsed = time.perf_counter() - tic
            if elapsed < 0.05:
                budget = min(2 * budget, 1 << 24)
            elif elapsed > 0.2:
                budget = max(budget // 2, 1)
            if show is not None:
                st = stepper.stats
                frac = 1.0 if span <= 0 else min(1.0, max(0.0, (float(st.t) - t0) / span))
                if status == B.SUCCESS:
                    frac = 1.0
                show(float(st.t), frac)
            if status == B.MAX_STEPS and stepper.stats.nsteps < max_steps:
                continue
            break
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if progress is True:
            sys.stderr.write("\n")
            sys.stderr.flush()

    st = stepper.stats
    if status == B.BAD_INPUT and not interrupted:
        raise RuntimeError(
            f"internal error: the {method} stepper rejected its arguments (status BAD_INPUT)"
        )
    n = min(int(st.nout), n_out)
    t_reached = float(st.t)
    if interrupted:
        status_name = "interrupted"
        message = (
            f"interrupted (KeyboardInterrupt) at t = {t_reached:.17g}; {n} of {n_out} "
            f"outputs kept"
        )
    else:
        if status == STATUS_CODES["event"]:  # the terminal min_separation event
            status = B.COLLISION
        status_name = B.STATUS[status]
        if status == B.SUCCESS:
            message = f"{method}: {n_out} outputs, {st.nsteps} steps"
        elif status == B.COLLISION:
            sep = float(np.linalg.norm(stepper.current()[1][15:18]))
            message = (
                f"collision: |Gamma| = {sep:.6g} reached min_separation = {min_sep:.6g} at "
                f"t = {t_reached:.17g}; {n} of {n_out} outputs kept"
            )
        elif status == B.MAX_STEPS:
            message = (
                f"max_steps = {max_steps} reached at t = {t_reached:.17g}; {n} of {n_out} "
                f"outputs kept"
            )
        elif status == B.NONFINITE:
            message = (
                f"non-finite values (NaN/Inf) in the state or right-hand side after "
                f"t = {t_reached:.17g}; {n} of {n_out} outputs kept"
            )
        else:
            message = (
                f"step size too small (singularity?) at t = {t_reached:.17g}; {n} of {n_out} "
                f"outputs kept"
            )

    rows = yout[:n]
    z = np.ascontiguousarray(rows[:, :21])
    R1 = None
    if reconstruct:
        R1 = np.ascontiguousarray(rows[:, 21:30]).reshape(n, 3, 3)
    return Solution(
        t=t_eval[:n].copy(),
        z=z,
        status=status_name,
        message=message,
        method=method,
        backend=be.name,
        nfev=int(st.nfev),
        nsteps=int(st.nsteps),
        naccept=int(st.naccept),
        nreject=int(st.nreject),
        t_reached=t_reached,
        params=p,
        z0=z0,
        R1=R1,
    )
