"""The result of an integration, :class:`Solution`, and the series derived from it.

A :class:`Solution` holds the outputs (``t``, ``z``, optionally body 1's inertial attitude
``R1``), the solver's statistics and status, the parameters and the initial state.  It owns the
derived series: each is computed on first access, once, by the generated functions
(:func:`f2bp_sym.runtime.core.backends.evaluate`, on the backend the run used) or by a few lines
of linear algebra, and cached; :attr:`Solution.diagnostics` is computed from the cached series.
Nothing else in the runtime recomputes them (the run files, the plots and the CLI read them
from here).

Inertial quantities (docs/architecture.md): with ``R1`` the attitude of body 1 and
``r = R1 Gamma`` the relative position (from body 1 to body 2) in the inertial frame, the
centre of mass fixed at the origin::

    R2 = R1 R,   r1 = -m2 / (m1 + m2) r,   r2 = m1 / (m1 + m2) r.

The module-level :func:`relative_position`, :func:`inertial_positions` and
:func:`inertial_attitudes` compute the same for arrays given directly (used by the tests and
the benchmarks).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cached_property
from typing import Any

import numpy as np

from ... import contract
from . import backends
from .errors import F2BPInputError

__all__ = [
    "Solution",
    "fast_lyapunov_indicator",
    "finite_time_lyapunov",
    "state_scales",
    "inertial_attitudes",
    "inertial_positions",
    "orthogonality_series",
    "relative_drift_series",
    "relative_position",
]

_R_SHAPE = contract.block("R").shape
_VEL = {b.name: b.slice for b in contract.VELOCITY_BLOCKS}
_M1 = contract.param_block("m1").start
_M2 = contract.param_block("m2").start


# --------------------------------------------------------------------------------------------
# array functions
# --------------------------------------------------------------------------------------------


def orthogonality_series(Q: np.ndarray) -> np.ndarray:
    """``max |Q^T Q - I|`` per matrix for ``Q`` of shape (n, 3, 3): shape (n,)."""
    Q = np.asarray(Q, dtype=np.float64)
    if Q.shape[0] == 0:
        return np.empty(0)
    err = np.einsum("nki,nkj->nij", Q, Q) - np.eye(3)
    return np.max(np.abs(err), axis=(1, 2))


def relative_drift_series(x: np.ndarray, x0: float) -> np.ndarray:
    """``(x - x0) / |x0|`` (``x - x0`` when ``x0 = 0``): the relative error of a conserved
    quantity with respect to its initial value."""
    x = np.asarray(x, dtype=np.float64)
    return (x - x0) / abs(x0) if x0 != 0.0 else x - x0


def state_scales(z0: Any) -> np.ndarray:
    """The scale of each component of z (21,): ``max |block|`` of ``z0`` for the Pi1, Pi2,
    Gamma and P blocks (1 where a block is zero), 1 for R (a rotation)."""
    z0 = np.asarray(z0, dtype=np.float64).reshape(-1)
    s = np.ones(contract.NSTATE)
    for b in contract.STATE_BLOCKS:
        if b.name != "R":
            m = float(np.max(np.abs(z0[b.slice])))
            s[b.slice] = m if m > 0.0 and math.isfinite(m) else 1.0
    return s


def _scaled_log_norm(stm: Any, scale: Any) -> np.ndarray:
    """``ln sigma_max(D^-1 Phi D)`` per matrix, D = diag(scale): shape (n,)."""
    stm = np.asarray(stm, dtype=np.float64)
    n = contract.NSTATE
    if stm.ndim != 3 or stm.shape[1:] != (n, n):
        raise F2BPInputError(f"stm must have shape (n, {n}, {n}), got {stm.shape}")
    d = np.asarray(scale, dtype=np.float64).reshape(-1)
    if d.shape != (n,) or not np.all(np.isfinite(d) & (d > 0)):
        raise F2BPInputError(f"scale must be {n} positive finite numbers, got {d}")
    if stm.shape[0] == 0:
        return np.empty(0)
    S = stm * (d[None, None, :] / d[None, :, None])
    return np.log(np.linalg.norm(S, ord=2, axis=(1, 2)))


def fast_lyapunov_indicator(stm: Any, scale: Any) -> np.ndarray:
    """The fast Lyapunov indicator at each output (n,): ``FLI(t_k) = max_{j <= k} ln
    sigma_max(D^-1 Phi(t_j) D)`` with ``D = diag(scale)`` (Froeschle, Lega & Gonczi 1997,
    Celest. Mech. Dyn. Astron. 67, 41: the sup over time of ``ln |v(t)|``, here also over the
    unit initial tangent vectors v(t0) in the scaled norm).  It grows like ``ln t`` on a
    regular (quasi-periodic) motion and like ``lambda t`` on a chaotic one."""
    return np.maximum.accumulate(_scaled_log_norm(stm, scale)) if np.size(stm) else np.empty(0)


def finite_time_lyapunov(t: Any, stm: Any, scale: Any, t0: float | None = None) -> np.ndarray:
    """The finite-time largest Lyapunov exponent ``ln sigma_max(D^-1 Phi(t) D) / (t - t0)``
    at each output (n,), in inverse time units (``t0``: where Phi = I, default ``t[0]``); NaN
    at ``t = t0``, where it is undefined.  Tends to the largest Lyapunov exponent as t grows
    (0 on regular motion, where it decays like ``ln t / t``)."""
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    lg = _scaled_log_norm(stm, scale)
    if lg.shape != t.shape:
        raise F2BPInputError(f"t has {t.size} entries, stm {lg.size} matrices")
    dt = t - (float(t0) if t0 is not None else t[0] if t.size else 0.0)
    out = np.full(t.shape, np.nan)
    ok = dt > 0
    out[ok] = lg[ok] / dt[ok]
    return out


def _max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else math.nan


def _arrays(R1: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
    R1 = np.asarray(R1, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if z.shape[-1:] != (contract.NSTATE,):
        raise F2BPInputError(
            f"z must have shape ({contract.NSTATE},) or (n, {contract.NSTATE}), got shape "
            f"{z.shape}"
        )
    if R1.shape != z.shape[:-1] + _R_SHAPE:
        raise F2BPInputError(
            f"R1 must have shape {z.shape[:-1] + _R_SHAPE} to match z, got shape {R1.shape}"
        )
    return R1, z


def relative_position(R1: Any, z: Any) -> np.ndarray:
    """Inertial relative position ``r = R1 Gamma`` (shape (3,) or (n, 3))."""
    R1, z = _arrays(R1, z)
    return np.einsum("...ij,...j->...i", R1, z[..., contract.GAMMA])


def inertial_positions(R1: Any, z: Any, p: Any) -> tuple[np.ndarray, np.ndarray]:
    """Inertial positions ``(r1, r2)`` of the two centres of mass, the barycentre at the
    origin: ``r1 = -m2/M r``, ``r2 = m1/M r`` with ``r = R1 Gamma``, ``M = m1 + m2``; ``p`` a
    :class:`~f2bp_sym.runtime.core.params.Params` or a parameter vector."""
    _, vec = backends.resolve_params(p)
    m1, m2 = float(vec[_M1]), float(vec[_M2])
    r = relative_position(R1, z)
    M = m1 + m2
    return -(m2 / M) * r, (m1 / M) * r


def inertial_attitudes(R1: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(R1, R2)`` with ``R2 = R1 R`` the inertial attitude of body 2 (R = R1^T R2)."""
    R1, z = _arrays(R1, z)
    R = z[..., contract.R].reshape(z.shape[:-1] + _R_SHAPE)
    return R1, R1 @ R


# --------------------------------------------------------------------------------------------
# Solution
# --------------------------------------------------------------------------------------------


class Solution:
    """Result of :func:`f2bp_sym.simulate` (and ``Integrator.propagate_grid``).

    ``t`` (n,) and ``z`` (n, 21) hold the outputs reached (all of ``t_eval`` when ``status`` is
    ``"success"``); ``R1`` (n, 3, 3) is the inertial attitude of body 1 when the attitude was
    integrated (``reconstruct=True``; R1(t0) = identity unless ``R1_0`` is given), else None.
    ``t_reached`` is the time the integrator reached (the end of its last accepted step).
    ``status``: ``"success"``; ``"collision"`` (|Gamma| fell to ``min_separation``, a terminal
    separation event: the run stops at the crossing time, the outputs up to it are kept);
    ``"interrupted"`` (Ctrl-C / KeyboardInterrupt between chunks);
    ``"max_steps"``; ``"nonfinite"`` (NaN/Inf in the state or right-hand side; when not even
    the first output was reached, ``t``/``z`` hold one row: the last finite state, i.e. the
    initial one, at ``t_reached``);
    ``"step_too_small"`` (dop853 step-size underflow, e.g. at a singularity); ``"event"`` (a
    terminal event).  ``params``: the :class:`~f2bp_sym.runtime.core.params.Params` or
    parameter vector used; ``z0``: the initial state; ``events``: the events recorded (objects
    with ``t``, ``z``, ``kind``).  ``stm`` (n, 21, 21): the state-transition matrix
    ``Phi[i, j] = dz_i(t) / dz_j(t0)`` at each output when the variational equations were
    integrated (``variational=True``), else None; then :attr:`fli` and :attr:`ftle` (chaos
    indicators, :func:`fast_lyapunov_indicator`, :func:`finite_time_lyapunov`) in the norm
    scaled by :func:`state_scales` of ``z0``.

    Derived series (computed once, on first access, and cached): :attr:`energy`,
    :attr:`casimir` (and their :attr:`energy_rel_error`, :attr:`casimir_rel_error` relative to
    the values at ``z0``), :attr:`velocities` (:attr:`omega1`, :attr:`omega2`,
    :attr:`gammadot`), :attr:`separation`, :attr:`orthogonality`; with ``R1``: :attr:`R2`,
    :attr:`relative_position`, :attr:`inertial_positions`, :attr:`R1_orthogonality`.

    :attr:`diagnostics` (dict): ``energy_rel_drift`` and ``casimir_rel_drift`` = max over the
    outputs of ``|X(t) - X(t0)| / |X(t0)|`` (absolute when ``X(t0) = 0``; X(t0) at ``z0``),
    ``orthogonality_error`` = max over the outputs of ``max |R^T R - I|``, and with R1:
    ``R1_orthogonality_error``; NaN when there are no outputs.

    Solar gravity (``Integrator(..., sun=Sun(...))``, docs/solar.md): ``solar`` (n, 7) holds
    ``[rb, vb, GMsun]`` (the barycentre's heliocentric position and velocity, the Sun's GM) at
    each output and ``solar0`` at the start; the Sun's tide exchanges energy and angular
    momentum with the pair, so H and C are *not* conserved and ``energy_rel_drift`` /
    ``casimir_rel_drift`` then measure the Sun's effect plus the integration error.
    :attr:`energy_solar` is ``H + V_ext`` (the generated ``energy_solar``), not conserved either:
    it changes by ``dV_ext/drb . vb`` (the Sun's motion), which the diagnostics report as
    ``energy_solar_rel_change`` (relative to its value at the start).
    """

    def __init__(
        self,
        *,
        t: np.ndarray,
        z: np.ndarray,
        status: str,
        message: str,
        method: str,
        backend: str,
        nfev: int,
        nsteps: int,
        naccept: int,
        nreject: int,
        t_reached: float,
        params: Any,
        z0: np.ndarray,
        R1: np.ndarray | None = None,
        events: Sequence[Any] = (),
        stm: np.ndarray | None = None,
        stm_t0: float | None = None,
        solar: np.ndarray | None = None,
        solar0: np.ndarray | None = None,
        R1_0: np.ndarray | None = None,
        sensitivities: np.ndarray | None = None,
        sensitivity_names: Sequence[str] | None = None,
    ) -> None:
        self.t = t
        self.z = z
        self.status = status
        self.message = message
        self.method = method
        self.backend = backend
        self.nfev = nfev
        self.nsteps = nsteps
        self.naccept = naccept
        self.nreject = nreject
        self.t_reached = t_reached
        self.params = params
        self.z0 = z0
        self.R1 = R1
        self.events = tuple(events)
        if stm is not None and np.shape(stm) != (np.shape(z)[0], contract.NSTATE,
                                                 contract.NSTATE):
            raise F2BPInputError(f"stm must have shape ({np.shape(z)[0]}, {contract.NSTATE}, "
                                 f"{contract.NSTATE}) to match z, got {np.shape(stm)}")
        self.stm = stm
        #: [rb, vb, GMsun] at each output (n, 7) and at the start (7,), with the Sun; else None
        self.solar = solar
        self.solar0 = solar0
        #: R1 at the start (with the Sun; the row of energy_solar at z0)
        self.R1_0 = R1_0
        if (sensitivities is None) != (sensitivity_names is None):
            raise F2BPInputError("sensitivities and sensitivity_names go together")
        if sensitivities is not None and np.shape(sensitivities) != (
                np.shape(z)[0], contract.NSTATE, len(sensitivity_names)):
            raise F2BPInputError(f"sensitivities must have shape ({np.shape(z)[0]}, "
                                 f"{contract.NSTATE}, {len(sensitivity_names)}), got "
                                 f"{np.shape(sensitivities)}")
        #: ``S[n, i, c] = dz_i(t_n) / dq_c`` (n, 21, k) for the parameters
        #: :attr:`sensitivity_names` (``sensitivities=`` of the run; what is held fixed:
        #: :data:`f2bp_sym.contract.SENSITIVITY_LAYOUT`), from the same start as :attr:`stm`
        self.sensitivities = sensitivities
        #: one name per column of :attr:`sensitivities` (``"m2"``, ``"I2[0,1]"``, ``"T2_300"``)
        self.sensitivity_names = None if sensitivity_names is None else tuple(sensitivity_names)
        #: the time where the STM is the identity (the integrator's start, or the last
        #: assignment of its state); t[0] when not given
        self.stm_t0 = (float(stm_t0) if stm_t0 is not None
                       else float(t[0]) if np.size(t) else math.nan)

    @property
    def success(self) -> bool:
        return self.status == "success"

    def __repr__(self) -> str:
        d = ", ".join(f"{k}={v:.3g}" for k, v in self.diagnostics.items())
        return (
            f"Solution(method={self.method!r}, backend={self.backend!r}, status={self.status!r}, "
            f"n={self.t.size}, t=[{self.t[0] if self.t.size else math.nan:.6g}, "
            f"{self.t[-1] if self.t.size else math.nan:.6g}], nfev={self.nfev}, "
            f"nsteps={self.nsteps}, {d})"
        )

    # ---- generated functions ----------------------------------------------------------------
    def _series(self, name: str) -> np.ndarray:
        """The generated function ``name`` at every output (shape (n,) + its output shape)."""
        if self.z.shape[0] == 0:
            return np.empty((0, *contract.FUNCTIONS[name].shape))
        with np.errstate(all="ignore"):
            return np.asarray(backends.evaluate(name, self.z, self.params, self.backend))

    def _with_z0(self, name: str) -> np.ndarray:
        """The generated function ``name`` at ``z0`` and at every output, in one call: shape
        (1 + n,) (row 0: at z0)."""
        y = np.concatenate([np.asarray(self.z0, dtype=np.float64).reshape(1, -1),
                            np.asarray(self.z, dtype=np.float64).reshape(-1, contract.NSTATE)])
        with np.errstate(all="ignore"):
            return np.asarray(backends.evaluate(name, y, self.params, self.backend))

    @cached_property
    def _energy_z0_outputs(self) -> np.ndarray:
        return self._with_z0("energy")

    @cached_property
    def _casimir_z0_outputs(self) -> np.ndarray:
        return self._with_z0("casimir")

    @property
    def energy(self) -> np.ndarray:
        """The Hamiltonian H at each output (n,)."""
        return self._energy_z0_outputs[1:]

    @property
    def casimir(self) -> np.ndarray:
        """The Casimir C = |Pi1 + R Pi2|^2 at each output (n,)."""
        return self._casimir_z0_outputs[1:]

    @property
    def energy0(self) -> float:
        """H at the initial state ``z0``."""
        return float(self._energy_z0_outputs[0])

    @property
    def casimir0(self) -> float:
        """C at the initial state ``z0``."""
        return float(self._casimir_z0_outputs[0])

    @cached_property
    def energy_rel_error(self) -> np.ndarray:
        """``(H - H(z0)) / |H(z0)|`` at each output (n,)."""
        return relative_drift_series(self.energy, self.energy0)

    @cached_property
    def casimir_rel_error(self) -> np.ndarray:
        """``(C - C(z0)) / |C(z0)|`` at each output (n,)."""
        return relative_drift_series(self.casimir, self.casimir0)

    @cached_property
    def velocities(self) -> np.ndarray:
        """``[Omega1 (3), Omega2 (3), Gammadot (3)]`` at each output (n, 9)."""
        return self._series("velocities")

    @property
    def omega1(self) -> np.ndarray:
        """Body 1's angular velocity in body-1 axes, ``I1^-1 (Pi1 - Gamma x P)`` (n, 3)."""
        return self.velocities[:, _VEL["Omega1"]]

    @property
    def omega2(self) -> np.ndarray:
        """Body 2's angular velocity in body-2 axes, ``I2^-1 Pi2`` (n, 3)."""
        return self.velocities[:, _VEL["Omega2"]]

    @property
    def gammadot(self) -> np.ndarray:
        """The rate of Gamma seen in body-1 axes, ``P/m - Omega1 x Gamma`` (n, 3)."""
        return self.velocities[:, _VEL["Gammadot"]]

    # ---- geometry ---------------------------------------------------------------------------
    @cached_property
    def separation(self) -> np.ndarray:
        """``|Gamma|``, the distance of the centres of mass (n,)."""
        return np.linalg.norm(self.z[:, contract.GAMMA], axis=1)

    @cached_property
    def orthogonality(self) -> np.ndarray:
        """``max |R^T R - I|`` at each output (n,)."""
        return orthogonality_series(self.z[:, contract.R].reshape((-1, *_R_SHAPE)))

    @cached_property
    def R2(self) -> np.ndarray | None:
        """Body 2's inertial attitude ``R1 R`` (n, 3, 3); None without R1."""
        if self.R1 is None:
            return None
        return inertial_attitudes(self.R1, self.z)[1]

    @cached_property
    def relative_position(self) -> np.ndarray | None:
        """Inertial relative position ``r = R1 Gamma`` (n, 3); None without R1."""
        if self.R1 is None:
            return None
        return relative_position(self.R1, self.z)

    @cached_property
    def inertial_positions(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(r1, r2)``, the barycentric inertial positions of the centres of mass (each
        (n, 3)): ``r1 = -m2/M r``, ``r2 = m1/M r``; None without R1."""
        r = self.relative_position
        if r is None:
            return None
        _, vec = backends.resolve_params(self.params)
        m1, m2 = float(vec[_M1]), float(vec[_M2])
        M = m1 + m2
        return -(m2 / M) * r, (m1 / M) * r

    @cached_property
    def R1_orthogonality(self) -> np.ndarray | None:
        """``max |R1^T R1 - I|`` at each output (n,); None without R1."""
        if self.R1 is None:
            return None
        return orthogonality_series(self.R1)

    # ---- solar gravity ----------------------------------------------------------------------
    @cached_property
    def _energy_solar_outputs(self) -> np.ndarray | None:
        if self.solar is None or self.R1 is None:
            return None
        n = self.z.shape[0]
        rows = np.concatenate([self.z, self.R1.reshape(n, 9), self.solar], axis=1)
        first = np.concatenate([np.asarray(self.z0, dtype=np.float64),
                                np.asarray(self.R1_0, dtype=np.float64).ravel(),
                                np.asarray(self.solar0, dtype=np.float64)])
        y = np.concatenate([first.reshape(1, -1), rows])
        with np.errstate(all="ignore"):
            return np.asarray(backends.evaluate("energy_solar", y, self.params, self.backend))

    @property
    def energy_solar(self) -> np.ndarray | None:
        """``H + V_ext`` at each output (n,) with the Sun (not conserved: it changes by
        ``dV_ext/drb . vb``), else None."""
        e = self._energy_solar_outputs
        return None if e is None else e[1:]

    @property
    def heliocentric(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(rb, vb)``: the barycentre's heliocentric position and velocity (each (n, 3),
        inertial frame) with the Sun, else None."""
        if self.solar is None:
            return None
        return (self.solar[:, contract.RB.start - contract.NSTATE_ATTITUDE:
                           contract.RB.stop - contract.NSTATE_ATTITUDE],
                self.solar[:, contract.VB.start - contract.NSTATE_ATTITUDE:
                           contract.VB.stop - contract.NSTATE_ATTITUDE])

    # ---- variational ------------------------------------------------------------------------
    def _need_stm(self, what: str) -> np.ndarray:
        if self.stm is None:
            raise F2BPInputError(f"Solution.{what} needs the state-transition matrix: run with "
                                 f"variational=True")
        return self.stm

    @cached_property
    def fli(self) -> np.ndarray:
        """Fast Lyapunov indicator at each output (n,), :func:`fast_lyapunov_indicator` with
        the scales :func:`state_scales` of ``z0``; needs ``variational=True``."""
        return fast_lyapunov_indicator(self._need_stm("fli"), state_scales(self.z0))

    @cached_property
    def ftle(self) -> np.ndarray:
        """Finite-time largest Lyapunov exponent at each output (n,; 1 / time unit; NaN at
        t0), :func:`finite_time_lyapunov` with :func:`state_scales` of ``z0``; needs
        ``variational=True``."""
        return finite_time_lyapunov(self.t, self._need_stm("ftle"), state_scales(self.z0),
                                    self.stm_t0)

    # ---- summary ----------------------------------------------------------------------------
    @cached_property
    def diagnostics(self) -> dict[str, float]:
        """Maxima over the outputs (see the class docstring), from the cached series."""
        out = {
            "energy_rel_drift": _max_abs(self.energy_rel_error),
            "casimir_rel_drift": _max_abs(self.casimir_rel_error),
            "orthogonality_error": _max_abs(self.orthogonality),
        }
        if self.R1 is not None:
            out["R1_orthogonality_error"] = _max_abs(self.R1_orthogonality)
        e = self._energy_solar_outputs
        if e is not None:
            out["energy_solar_rel_change"] = _max_abs(relative_drift_series(e[1:], float(e[0])))
        return out

    # ---- export -----------------------------------------------------------------------------
    def to_xarray(self) -> Any:
        """The run as an ``xarray.Dataset`` in the conventions of the ensemble stores
        (docs/ensemble.md): dimension ``time`` (coordinate ``t``), ``z`` (time, state) with the
        ``state`` coordinate naming each component (``R00`` .., ``Pi1_x`` .., by the blocks of
        ``contract.STATE_BLOCKS``), one variable per state block in its shape (``R`` (time, 3,
        3), ``Pi1``, ``Pi2``, ``Gamma``, ``P`` (time, 3)), ``R1`` (time, 3, 3) when integrated,
        ``energy`` and ``casimir``, ``status`` and the run's counters as attributes. Needs
        xarray (the ``ensemble`` extra), imported here only."""
        try:
            import xarray as xr  # noqa: PLC0415
        except ImportError:
            raise ImportError("Solution.to_xarray needs xarray: pip install "
                              "'f2bp-sym[ensemble]'") from None
        names = []
        for b in contract.STATE_BLOCKS:
            if b.shape == (3, 3):
                names += [f"{b.name}{i}{j}" for i in range(3) for j in range(3)]
            else:
                names += [f"{b.name}_{c}" for c in "xyz"]
        z = np.asarray(self.z, dtype=float)
        data: dict[str, Any] = {"z": (("time", "state"), z)}
        for b in contract.STATE_BLOCKS:
            dims = ("time", "row", "col") if b.shape == (3, 3) else ("time", "xyz")
            data[b.name] = (dims, z[:, b.slice].reshape((z.shape[0], *b.shape)))
        if self.R1 is not None:
            data["R1"] = (("time", "row", "col"), np.asarray(self.R1, dtype=float))
        if z.shape[0]:
            data["energy"] = (("time",), np.asarray(self.energy))
            data["casimir"] = (("time",), np.asarray(self.casimir))
        attrs = {"status": self.status, "message": self.message, "method": self.method,
                 "backend": self.backend, "nfev": int(self.nfev), "nsteps": int(self.nsteps),
                 "naccept": int(self.naccept), "nreject": int(self.nreject),
                 "t_reached": float(self.t_reached)}
        return xr.Dataset(data, coords={"t": (("time",), np.asarray(self.t, dtype=float)),
                                        "state": (("state",), names)}, attrs=attrs)
