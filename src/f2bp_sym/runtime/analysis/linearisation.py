"""Linearisation at a relative equilibrium, restricted to the symplectic leaf, and the
energy-Casimir test.

Restriction to the leaf.  The reduced phase space ``M = SO(3) x R^12`` (dimension 15) is
foliated by the level sets of the Casimir ``C = |Pi1 + R Pi2|^2`` (the contract has one
Casimir; ``n_integrals`` counts inertia integrals, not Casimirs): the symplectic leaves, of
dimension 14.  With the chart ``x`` of :mod:`.chart` (``R = R0 exp(hat(theta))``, scaled
coordinates ``xs = x / s``), the generated Jacobian gives the linear flow on M,
``A = S^-1 E^+ J E S`` (E = dz/dx, S = diag(s); J E maps into the tangent space of M because
the flow preserves SO(3)).  The leaf's tangent space is the kernel of ``dC`` (a row, by central
differences of the generated Casimir along the chart); an orthonormal basis W (15 x 14) of it
gives the restricted map ``A_leaf = W^T A W``, exact because the flow preserves C.  The
discarded direction is the one across the leaves, i.e. along the family of equilibria (its
eigenvalue is 0).  The symmetry (rotations about the angular momentum) was already removed by
writing z in body-1 axes; a body with a continuous symmetry of its own adds zero eigenvalues,
reported as ``"zero"``.

Eigenvalues of a Hamiltonian linear map come as ``lambda, -lambda, conj``: a pair ``+-i w``
is elliptic (a mode of angular frequency w), ``+-s`` hyperbolic, ``+-a +-i b`` a complex
quartet.  Spectral stability: every eigenvalue on the imaginary axis.

Energy-Casimir (Arnold's method; Scheeres 2009, Celest. Mech. Dyn. Astron. 104, 103 for the
F2BP): at the equilibrium ``dH + mu dC = 0`` on M; if the second variation of ``H + mu C``
restricted to the leaf (``W^T Hess W``) is definite, the equilibrium is nonlinearly (Lyapunov)
stable; otherwise the test is inconclusive (indefinite: a saddle of the energy, which
gyroscopic effects may still stabilise spectrally).  The Hessian is exact: with
``F = H + mu C`` and the generated ambient gradient and Hessian (``energy_gradient``,
``energy_hessian``, ``casimir_gradient``, ``casimir_hessian``), the chain rule through the
chart ``z(x)`` gives

    d2F/dx_a dx_b = E_a^T (d2F/dz2) E_b + sum_ij (dF/dR)_ij (d2R/dx_a dx_b)_ij,

where only the rotation coordinates curve: ``d2R/dtheta_a dtheta_b = R0 (hat(e_a) hat(e_b) +
hat(e_b) hat(e_a)) / 2`` at theta = 0 (second order of ``R0 exp(hat(theta))``).  The second
term matters because dF vanishes on M only, not across SO(3) in R^9.  ``mu`` is the
least-squares multiplier of ``dH + mu dC = 0`` with the generated gradients in the chart.
The error estimate is the rounding level of the restricted Hessian (``1e-13`` times its
norm, plus its asymmetry); a definite verdict must clear it 10 times over.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import contract
from ..core import backends
from .chart import NCHART, chart_basis, chart_scales, hat, retract_many
from .equilibria import RelativeEquilibrium

__all__ = [
    "Eigenpair",
    "Linearisation",
    "chart_gradient",
    "chart_hessian",
    "generated_chart_gradient",
    "classify",
    "energy_casimir_hessian",
    "leaf_basis",
    "linearise",
]

#: real (imaginary) parts of eigenvalues below this fraction of n vanish
ZERO_TOL = 1e-7
#: eigenvalues below this fraction of n count as zero.  Larger than ZERO_TOL: the zero pair of
#: a continuous symmetry is defective (a 2 x 2 Jordan block: the symmetry's momentum and its
#: drifting angle), and a perturbation delta of the matrix splits it by ~sqrt(delta), not
#: ~delta (Wilkinson, The Algebraic Eigenvalue Problem, 1965, ch. 2); with an axisymmetric
#: primary the computed pair lands at 1.4e-7 n on one machine's LAPACK and below 1e-7 n on
#: another's (1.29e-5 rad/s), while that case's smallest true frequency is 0.24 n
ZERO_MODE_TOL = 1e-6
#: relative rounding level assumed for the generated Hessian restricted to the leaf
HESSIAN_ROUNDING = 1e-13
#: finite-difference step (scaled chart units) of the Casimir gradient of the leaf basis
GRADIENT_STEP = 1e-5


@dataclass(frozen=True)
class Eigenpair:
    """One eigenvalue of the leaf-restricted linear map (the one with Im >= 0, Re >= 0 of its
    group), its ``kind`` (``"elliptic"``, ``"hyperbolic"``, ``"quartet"``, ``"zero"``) and its
    eigenvector in the unscaled chart coordinates of M (15, complex)."""

    value: complex
    kind: str
    vector: np.ndarray


@dataclass(frozen=True)
class Linearisation:
    """``A`` (the 14 x 14 leaf map in scaled coordinates), ``eigenvalues`` (all 14),
    ``pairs`` (:class:`Eigenpair`, one per +- pair), ``spectrally_stable``,
    ``hessian_eigenvalues`` of ``H + mu C`` on the leaf (scaled by |H|), ``hessian_error`` (their
    rounding-level error estimate), ``mu``, ``energy_casimir`` (``"positive definite"``,
    ``"negative definite"``, ``"indefinite"`` or ``"degenerate"``) and ``nonlinearly_stable``
    (True only when definite)."""

    equilibrium: RelativeEquilibrium
    A: np.ndarray
    basis: np.ndarray
    eigenvalues: np.ndarray
    pairs: tuple[Eigenpair, ...]
    spectrally_stable: bool
    hessian_eigenvalues: np.ndarray
    hessian_error: float
    mu: float
    energy_casimir: str

    @property
    def nonlinearly_stable(self) -> bool:
        return self.energy_casimir.endswith("definite") and self.energy_casimir != "indefinite"

    @property
    def verdict(self) -> str:
        """One line: spectral and energy-Casimir stability."""
        spec = "spectrally stable" if self.spectrally_stable else "unstable"
        if self.nonlinearly_stable:
            return f"{spec}; nonlinearly stable (energy-Casimir: {self.energy_casimir})"
        return f"{spec}; energy-Casimir test inconclusive ({self.energy_casimir})"


_WHICH = ("casimir", "energy")


def _which(which: str) -> str:
    if which not in _WHICH:
        raise ValueError(f"which must be one of {_WHICH}, got {which!r}")
    return which


def _points(z: np.ndarray, dxs: np.ndarray, s: np.ndarray) -> np.ndarray:
    return retract_many(z, dxs * s[None, :])


def chart_gradient(eq: RelativeEquilibrium, which: str = "casimir") -> np.ndarray:
    """Gradient of the generated scalar function ``which`` (``"casimir"`` or ``"energy"``) in
    the scaled chart at the equilibrium, by central differences (step :data:`GRADIENT_STEP`;
    the leaf basis uses it)."""
    z, p = eq.z, eq.params
    s = chart_scales(z)
    h = GRADIENT_STEP
    eye = np.eye(NCHART)
    vals = backends.evaluate(_which(which), _points(z, np.vstack([h * eye, -h * eye]), s), p,
                             eq.backend)
    return (vals[:NCHART] - vals[NCHART:]) / (2.0 * h)


def generated_chart_gradient(eq: RelativeEquilibrium, which: str = "casimir") -> np.ndarray:
    """Gradient of ``which`` (``"casimir"`` or ``"energy"``) in the scaled chart at the
    equilibrium, exact: ``s * (E^T grad)`` with the generated ambient gradient
    (``casimir_gradient`` / ``energy_gradient``) and E = :func:`.chart.chart_basis`."""
    z, p = eq.z, eq.params
    g = backends.evaluate(f"{_which(which)}_gradient", z, p, eq.backend)
    return (chart_basis(z).T @ g) * chart_scales(z)


def chart_hessian(eq: RelativeEquilibrium, which: str = "energy") -> np.ndarray:
    """Hessian of ``which`` in the scaled chart at the equilibrium (15 x 15), exact: the
    generated ambient Hessian through the chart, plus the curvature of the rotation
    coordinates (module docstring)."""
    z, p = eq.z, eq.params
    which = _which(which)
    g = backends.evaluate(f"{which}_gradient", z, p, eq.backend)
    hz = backends.evaluate(f"{which}_hessian", z, p, eq.backend)
    E = chart_basis(z)
    Hx = E.T @ hz @ E
    R0 = z[contract.R].reshape(3, 3)
    gR = g[contract.R].reshape(3, 3)
    eye = np.eye(3)
    for a in range(3):
        for b in range(3):
            ha, hb = hat(eye[a]), hat(eye[b])
            Hx[a, b] += float(np.sum(gR * (R0 @ (ha @ hb + hb @ ha)) / 2.0))
    s = chart_scales(z)
    return Hx * s[:, None] * s[None, :]


def leaf_basis(eq: RelativeEquilibrium) -> np.ndarray:
    """Orthonormal basis (15 x 14, scaled chart) of the kernel of dC: the leaf's tangent."""
    g = chart_gradient(eq)
    _, _, Vt = np.linalg.svd(g[None, :])
    return Vt[1:].T


def classify(values: np.ndarray, scale: float) -> list[tuple[complex, str]]:
    """Group the eigenvalues of a Hamiltonian map into +- pairs and name each group (module
    docstring); ``scale`` (the mean motion) sets the zero tolerances :data:`ZERO_MODE_TOL`
    (zero eigenvalues) and :data:`ZERO_TOL` (vanishing real or imaginary parts)."""
    tol = ZERO_TOL * scale
    out = []
    for lam in values:
        if abs(lam) < ZERO_MODE_TOL * scale:
            if lam.imag >= 0 and lam.real >= 0:
                out.append((lam, "zero"))
            continue
        if lam.imag < -tol or (abs(lam.imag) <= tol and lam.real < 0):
            continue
        if abs(lam.real) <= tol:
            out.append((complex(0.0, abs(lam.imag)), "elliptic"))
        elif abs(lam.imag) <= tol:
            out.append((complex(abs(lam.real), 0.0), "hyperbolic"))
        elif lam.real > 0:
            out.append((lam, "quartet"))
    return out


def energy_casimir_hessian(eq: RelativeEquilibrium, W: np.ndarray
                           ) -> tuple[np.ndarray, float, float]:
    """``(eigenvalues of W^T Hess(H + mu C) W / |H|, error estimate, mu)`` (module
    docstring; the generated Hessians, no differences)."""
    gH = generated_chart_gradient(eq, "energy")
    gC = generated_chart_gradient(eq, "casimir")
    mu = -float(gH @ gC) / float(gC @ gC)
    Hm = chart_hessian(eq, "energy") + mu * chart_hessian(eq, "casimir")
    H = W.T @ Hm @ W / abs(eq.energy)
    err = HESSIAN_ROUNDING * float(np.linalg.norm(H, 2)) + float(np.linalg.norm(H - H.T, 2))
    return np.linalg.eigvalsh(0.5 * (H + H.T)), err, mu


def linearise(eq: RelativeEquilibrium) -> Linearisation:
    """The leaf-restricted linearisation and the energy-Casimir test at ``eq`` (module
    docstring)."""
    z, p = eq.z, eq.params
    s = chart_scales(z)
    E = chart_basis(z)
    J = backends.evaluate("jacobian", z, p, eq.backend)
    A15 = np.linalg.lstsq(E, J @ E, rcond=None)[0]
    A15 = A15 * s[None, :] / s[:, None]
    W = leaf_basis(eq)
    A = W.T @ A15 @ W
    values, vectors = np.linalg.eig(A)
    pairs = []
    for lam, kind in classify(values, eq.n):
        k = int(np.argmin(np.abs(values - lam)))
        vec = (W @ vectors[:, k]) * s
        pairs.append(Eigenpair(value=complex(lam), kind=kind, vector=vec))
    pairs.sort(key=lambda e: (e.kind != "elliptic", -abs(e.value)))
    stable = all(e.kind in ("elliptic", "zero") for e in pairs)
    heig, herr, mu = energy_casimir_hessian(eq, W)
    tol = max(10.0 * herr, 1e-10 * float(np.max(np.abs(heig))))
    if np.all(heig > tol):
        ec = "positive definite"
    elif np.all(heig < -tol):
        ec = "negative definite"
    elif np.any(np.abs(heig) <= tol):
        ec = "degenerate"
    else:
        ec = "indefinite"
    return Linearisation(equilibrium=eq, A=A, basis=W, eigenvalues=values, pairs=tuple(pairs),
                         spectrally_stable=stable, hessian_eigenvalues=heig,
                         hessian_error=herr, mu=mu, energy_casimir=ec)
