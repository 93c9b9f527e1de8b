"""Relative equilibria of the reduced F2BP by Newton's method on the generated equations.

A relative equilibrium is a motion in which the two bodies rotate rigidly, as one, at a constant
rate n about the total angular momentum.  In the reduced variables z (everything in body-1 axes,
docs/architecture.md) such a motion is a fixed point, ``zdot(z) = {z, H} = 0``: R, Gamma, P,
Pi1 and Pi2 are all constant in the frame of body 1, which itself spins at ``Omega1 = n e_L``.

Well-posed system.  z lives on ``M = SO(3) x R^12`` (dimension 15); the unknowns are the chart
coordinates of :mod:`.chart` (``R = R0 exp(hat(theta))``, so R stays on SO(3) exactly).  The
fixed points of a Poisson system with one Casimir ``C = |Pi1 + R Pi2|^2`` come in one-parameter
families (one per value of C, i.e. of the angular momentum); the family is cut by fixing the
separation, ``|Gamma| = d``.  The residual ``F(x) = [zdot(z(x)) / (s n), (|Gamma| - d) / d]``
(22 rows, s the :func:`.chart.state_scales`) is solved by Gauss-Newton with the generated
Jacobian ``dzdot/dz`` times ``dz/dx`` (:func:`.chart.chart_basis`); steps are minimum-norm
least-squares solutions, so a body with a continuous symmetry (an axisymmetric or spherical
body, which makes the equilibria a continuum for a given d) still converges, to the member
nearest the guess.  The body-1 frame is attached to body 1, so the rotation about the angular
momentum is already quotiented: no further gauge condition is needed.

Guesses (``kind``), after Scheeres (2009, Celest. Mech. Dyn. Astron. 104, 103) and Davis &
Scheeres (2020, Icarus 341): ``"doubly_synchronous"`` (alias ``"aligned"``): both bodies' long
axes (smallest principal moment) on the line of centres, both spinning about their largest-moment
axis at the orbit rate; ``"perpendicular"``: the secondary's intermediate axis on the line of
centres (its long axis across it, in the orbit plane), the primary as before.  The initial rate
is Kepler's ``sqrt(G (m1 + m2) / d^3)``; Newton then solves the model of the given order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import contract
from ..core import backends
from ..core.errors import F2BPInputError
from ..core.params import Params
from .chart import NCHART, chart_basis, chart_blocks, chart_scales, retract, state_scales
from .kinds import KINDS

__all__ = [
    "KINDS",
    "EquilibriumNotFound",
    "RelativeEquilibrium",
    "mean_motion",
    "relative_equilibrium",
    "rigid_rotation_state",
    "scaled_residual",
]

#: relative residual at which Newton stops (the scaled residual is then at round-off)
RESIDUAL_TOL = 1e-13
#: a solve whose scaled residual stays above this fails
ACCEPT_TOL = 1e-9

_OMEGA1 = contract.VELOCITY_BLOCKS[0].slice


class EquilibriumNotFound(RuntimeError):
    """Newton's method did not converge to a relative equilibrium."""


@dataclass(frozen=True)
class RelativeEquilibrium:
    """A relative equilibrium: ``z`` (the state, contract layout and the params' units), ``n``
    (mean motion = spin rate of both bodies, rad per time unit), ``residual`` (the scaled
    residual ``max |zdot_i| / (s_i n)``, s the state's block scales; round-off is ~1e-15),
    ``residual_abs`` (``max |zdot_i|``), ``kind``, ``separation``, ``energy`` H,
    ``casimir`` C, ``iterations`` (Newton steps), ``params`` and ``backend``."""

    z: np.ndarray
    n: float
    residual: float
    residual_abs: float
    kind: str
    separation: float
    energy: float
    casimir: float
    iterations: int
    params: Params
    backend: str

    @property
    def period(self) -> float:
        """Orbit (= spin) period ``2 pi / n``."""
        return 2.0 * math.pi / self.n

    @property
    def angular_momentum(self) -> float:
        """``|Pi1 + R Pi2| = sqrt(C)``."""
        return math.sqrt(self.casimir)

    def __repr__(self) -> str:
        return (f"RelativeEquilibrium(kind={self.kind!r}, separation={self.separation:.9g}, "
                f"n={self.n:.12g}, period={self.period:.9g}, residual={self.residual:.2e}, "
                f"order={self.params.order})")


def _eigframe(I: np.ndarray) -> np.ndarray:
    """Principal axes as columns, ascending moments, right-handed."""
    _, U = np.linalg.eigh(np.asarray(I, float))
    U[:, 2] = np.cross(U[:, 0], U[:, 1])
    return U


def rigid_rotation_state(p: Params, R: np.ndarray, Gamma: np.ndarray,
                         omega: np.ndarray) -> np.ndarray:
    """The state z of the two bodies rotating rigidly together at the angular velocity
    ``omega`` (body-1 axes) with relative attitude R and separation vector Gamma constant in
    body-1 axes: ``Omega1 = omega``, ``Omega2 = R^T omega``, ``Gammadot = 0``, so
    ``P = m omega x Gamma``, ``Pi1 = I1 Omega1 + Gamma x P``, ``Pi2 = I2 Omega2`` (the state's
    definitions, docs/architecture.md)."""
    R = np.asarray(R, float).reshape(3, 3)
    Gamma = np.asarray(Gamma, float)
    omega = np.asarray(omega, float)
    P = p.m * np.cross(omega, Gamma)
    z = np.empty(contract.NSTATE)
    z[contract.R] = R.reshape(-1)
    z[contract.PI1] = p.I1 @ omega + np.cross(Gamma, P)
    z[contract.PI2] = p.I2 @ (R.T @ omega)
    z[contract.GAMMA] = Gamma
    z[contract.P] = P
    return z


def _guess(p: Params, d: float, kind: str) -> np.ndarray:
    U1, U2 = _eigframe(p.I1), _eigframe(p.I2)
    e_r, e_n = U1[:, 0], U1[:, 2]
    e_t = np.cross(e_n, e_r)
    if kind in ("doubly_synchronous", "aligned"):
        target = np.column_stack([e_r, e_t, e_n])  # body-2 axes a, b, c -> e_r, e_t, e_n
    else:
        target = np.column_stack([e_t, -e_r, e_n])  # b on the line of centres
    R = target @ U2.T
    n = math.sqrt(p.G * p.M / d**3)  # Kepler's rate: Newton adds the bodies' extent
    return rigid_rotation_state(p, R, d * e_r, n * e_n)


def mean_motion(z: np.ndarray, p: Params, backend: str = "c") -> float:
    """``|Omega1|`` at z: at a relative equilibrium the common rotation rate n."""
    w = backends.evaluate("velocities", z, p, backend)[_OMEGA1]
    return float(np.linalg.norm(w))


def scaled_residual(z: np.ndarray, p: Params, backend: str = "c") -> tuple[float, float]:
    """``(max |zdot_i| / (s_i n), max |zdot_i|)`` at z (see :class:`RelativeEquilibrium`)."""
    f = backends.evaluate("rhs", z, p, backend, kernel="general")
    n = mean_motion(z, p, backend)
    return float(np.max(np.abs(f) / (state_scales(z) * n))), float(np.max(np.abs(f)))


def _check_params(p: Any) -> Params:
    if not isinstance(p, Params):
        raise F2BPInputError(f"p must be a f2bp_sym.Params, got {type(p).__name__}")
    return p


def relative_equilibrium(p: Params, separation: float, kind: str = "doubly_synchronous",
                         guess: Any = None, *, backend: str = "c", max_iter: int = 40
                         ) -> RelativeEquilibrium:
    """A relative equilibrium at ``|Gamma| = separation`` (method in the module docstring).

    ``kind`` selects the guess (:data:`KINDS`); ``guess``: a state z to start from instead
    (``kind`` is then only a label).  Raises :class:`EquilibriumNotFound` if the scaled
    residual does not fall below :data:`ACCEPT_TOL`."""
    p = _check_params(p)
    try:
        d = float(separation)
    except (TypeError, ValueError):
        raise F2BPInputError(f"separation must be a positive number, got {separation!r}") from None
    if not (math.isfinite(d) and d > 0):
        raise F2BPInputError(f"separation must be a positive number, got {separation!r}")
    if kind not in KINDS:
        raise F2BPInputError(f"kind must be one of {KINDS}, got {kind!r}")
    if backend not in contract.BACKENDS:
        raise F2BPInputError(f"backend must be one of {contract.BACKENDS}, got {backend!r}")
    if guess is None:
        z = _guess(p, d, kind)
    else:
        z = np.array(guess, dtype=float).reshape(-1)
        if z.shape != (contract.NSTATE,) or not np.all(np.isfinite(z)):
            raise F2BPInputError(f"guess must be a finite state of {contract.NSTATE} numbers, "
                                 f"got shape {np.shape(guess)}")
    gam = chart_blocks()[contract.block("Gamma").name]
    best = (math.inf, z)
    it = polish = 0
    while it < max_iter:
        it += 1
        # zdot from the program of the generated jacobian (not rhs_sym): the equilibrium and
        # its linearisation must come from one program, or a zero mode of a symmetry (an
        # axisymmetric body) is off by the kernels' round-off and reads as hyperbolic
        f = backends.evaluate("rhs", z, p, backend, kernel="general")
        J = backends.evaluate("jacobian", z, p, backend)
        n = mean_motion(z, p, backend)
        sz = state_scales(z) * n
        sx = chart_scales(z)
        res = float(np.max(np.abs(f) / sz))
        if res < best[0]:
            best = (res, z)
        if res < RESIDUAL_TOL:
            polish += 1
            if polish > 1:  # one more step after convergence (the best state is kept)
                break
        Gz = z[contract.GAMMA]
        rg = float(np.linalg.norm(Gz))
        A = np.zeros((contract.NSTATE + 1, NCHART))
        A[:-1] = (J @ chart_basis(z)) / sz[:, None] * sx[None, :]
        A[-1, gam] = Gz / rg / d * sx[gam]
        b = -np.concatenate([f / sz, [(rg - d) / d]])
        step = np.linalg.lstsq(A, b, rcond=1e-11)[0]
        z = retract(z, step * sx)
        if not np.all(np.isfinite(z)):
            break
    res, z = best
    if not res < ACCEPT_TOL:
        raise EquilibriumNotFound(
            f"no relative equilibrium of kind {kind!r} found at separation {d!r} (order "
            f"{p.order}): scaled residual {res:.3g} after {it} Newton steps")
    res, res_abs = scaled_residual(z, p, backend)
    return RelativeEquilibrium(
        z=z, n=mean_motion(z, p, backend), residual=res, residual_abs=res_abs, kind=kind,
        separation=float(np.linalg.norm(z[contract.GAMMA])),
        energy=float(backends.evaluate("energy", z, p, backend)),
        casimir=float(backends.evaluate("casimir", z, p, backend)),
        iterations=it, params=p, backend=backend)
