"""Unreduced inertial-frame Newton-Euler oracle for two rigid bodies (second-order potential).

Independent of ``f2bp_sym``: no generated code, no symbolic derivation, no reduced equations.

State ``y`` (30 doubles, all in the inertial frame)::

    y = [r (3), p (3), R1 (9, row-major), R2 (9), L1 (3), L2 (3)]

- ``r = r2 - r1`` (centre of mass of body 1 to that of body 2), ``p = m rdot``,
  ``m = m1 m2 / (m1 + m2)``
- ``Ri`` the attitude of body i (body -> inertial), ``Li`` its spin angular momentum about its
  centre of mass, in the inertial frame.

Dynamics::

    rdot    = p / m
    pdot    = -dV/dr
    Ri_dot  = hat(omega_i) Ri,     omega_i = Ri Ii^-1 Ri^T Li
    Li_dot  = tau_i

with the second-order (MacCullagh) mutual potential, inertia tensors ``Ai = Ri Ii Ri^T`` in the
inertial frame and ``s = |r|``::

    V = -G m1 m2 / s - G / (2 s^3) [m2 tr(I1) + m1 tr(I2)] + 3 G / (2 s^5) [m2 r.A1 r + m1 r.A2 r]

Force (``-dV/dr``), with ``c = m2 tr I1 + m1 tr I2`` and ``M = m2 A1 + m1 A2``::

    -dV/dr = -G m1 m2 r / s^3 - 3 G c r / (2 s^5) + 15 G (r.M r) r / (2 s^7) - 3 G M r / s^5

Torque on body i: under a small rotation ``Ri -> exp(eps hat(e)) Ri`` one has
``dAi/deps = hat(e) Ai - Ai hat(e)``, so ``d(r.Ai r)/deps = -2 e.(r x Ai r)`` and, from
``tau.e = -dV/deps``::

    tau_1 = 3 G m2 / s^5 (r x A1 r),      tau_2 = 3 G m1 / s^5 (r x A2 r)

Rotational invariance of V gives ``tau_1 + tau_2 = r x dV/dr``, so the total angular momentum
``r x p + L1 + L2`` is conserved; the energy ``|p|^2 / (2m) + sum_i Li.omega_i / 2 + V`` is
conserved too. :func:`self_test` checks the force and the torques against finite differences of
V and checks both conservation laws on an integrated trajectory.

Map to the reduced variables of ``f2bp_sym`` (architecture contract)::

    R = R1^T R2,  Pi1 = R1^T L1 + Gamma x P,  Pi2 = R2^T L2,  Gamma = R1^T r,  P = R1^T p
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from f2bp_sym import contract

__all__ = [
    "Bodies",
    "angular_momentum",
    "energy",
    "force",
    "from_reduced",
    "hat",
    "integrate",
    "integrate_reduced",
    "potential",
    "reduced_rhs",
    "rhs",
    "rotation",
    "self_test",
    "to_reduced",
    "torques",
]

NY = 30


def hat(v: np.ndarray) -> np.ndarray:
    """The skew matrix with ``hat(v) w = v x w``."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]], dtype=np.result_type(v, float))


def rotation(axis_angle: np.ndarray) -> np.ndarray:
    """``exp(hat(w))`` by the Rodrigues formula (works for complex ``w`` too)."""
    w = np.asarray(axis_angle)
    th2 = w @ w
    W = hat(w)
    if abs(th2) < 1e-30:
        return np.eye(3) + W + 0.5 * W @ W
    th = np.sqrt(th2)
    return np.eye(3) + np.sin(th) / th * W + (1.0 - np.cos(th)) / th2 * (W @ W)


def _as_tensor(I) -> np.ndarray:
    I = np.asarray(I, dtype=float)
    if I.shape == (3,):
        return np.diag(I)
    if I.shape != (3, 3):
        raise ValueError(f"inertia must be 3 principal moments or a 3x3 tensor, got {I.shape}")
    return 0.5 * (I + I.T)


@dataclass(frozen=True)
class Bodies:
    """Physical parameters: ``G``, masses, body-frame inertia tensors (about the centroids)."""

    G: float
    m1: float
    m2: float
    I1: np.ndarray
    I2: np.ndarray

    @classmethod
    def make(cls, G, m1, m2, I1, I2) -> Bodies:
        return cls(float(G), float(m1), float(m2), _as_tensor(I1), _as_tensor(I2))

    @property
    def m(self) -> float:
        return self.m1 * self.m2 / (self.m1 + self.m2)

    @property
    def I1inv(self) -> np.ndarray:
        return np.linalg.inv(self.I1)

    @property
    def I2inv(self) -> np.ndarray:
        return np.linalg.inv(self.I2)


def unpack(y: np.ndarray):
    """``y -> (r, p, R1, R2, L1, L2)``."""
    y = np.asarray(y)
    return y[0:3], y[3:6], y[6:15].reshape(3, 3), y[15:24].reshape(3, 3), y[24:27], y[27:30]


def pack(r, p, R1, R2, L1, L2) -> np.ndarray:
    return np.concatenate([r, p, np.ravel(R1), np.ravel(R2), L1, L2])


# ------------------------------------------------------------------------------------------------
# potential, force, torques
# ------------------------------------------------------------------------------------------------


def potential(r, R1, R2, b: Bodies):
    """Second-order mutual potential V(r, R1, R2) in the inertial frame."""
    G, m1, m2 = b.G, b.m1, b.m2
    s2 = r @ r
    s = np.sqrt(s2)
    A1 = R1 @ b.I1 @ R1.T
    A2 = R2 @ b.I2 @ R2.T
    c = m2 * np.trace(b.I1) + m1 * np.trace(b.I2)
    q = m2 * (r @ A1 @ r) + m1 * (r @ A2 @ r)
    return -G * m1 * m2 / s - G * c / (2.0 * s * s2) + 3.0 * G * q / (2.0 * s2 * s2 * s)


def force(r, R1, R2, b: Bodies) -> np.ndarray:
    """``-dV/dr`` (force on the relative coordinate)."""
    G, m1, m2 = b.G, b.m1, b.m2
    s2 = r @ r
    s = np.sqrt(s2)
    A1 = R1 @ b.I1 @ R1.T
    A2 = R2 @ b.I2 @ R2.T
    M = m2 * A1 + m1 * A2
    c = m2 * np.trace(b.I1) + m1 * np.trace(b.I2)
    Mr = M @ r
    q = r @ Mr
    s3 = s2 * s
    s5 = s3 * s2
    s7 = s5 * s2
    return (
        -G * m1 * m2 * r / s3
        - 1.5 * G * c * r / s5
        + 7.5 * G * q * r / s7
        - 3.0 * G * Mr / s5
    )


def torques(r, R1, R2, b: Bodies):
    """Spatial torques ``(tau_1, tau_2)`` on bodies 1 and 2 about their centres of mass."""
    s2 = r @ r
    s5 = s2 * s2 * np.sqrt(s2)
    A1 = R1 @ b.I1 @ R1.T
    A2 = R2 @ b.I2 @ R2.T
    tau1 = 3.0 * b.G * b.m2 / s5 * np.cross(r, A1 @ r)
    tau2 = 3.0 * b.G * b.m1 / s5 * np.cross(r, A2 @ r)
    return tau1, tau2


# ------------------------------------------------------------------------------------------------
# equations of motion and first integrals
# ------------------------------------------------------------------------------------------------


def spatial_omegas(R1, R2, L1, L2, b: Bodies):
    w1 = R1 @ (b.I1inv @ (R1.T @ L1))
    w2 = R2 @ (b.I2inv @ (R2.T @ L2))
    return w1, w2


def rhs(t, y, b: Bodies) -> np.ndarray:
    r, p, R1, R2, L1, L2 = unpack(y)
    w1, w2 = spatial_omegas(R1, R2, L1, L2, b)
    tau1, tau2 = torques(r, R1, R2, b)
    return pack(p / b.m, force(r, R1, R2, b), hat(w1) @ R1, hat(w2) @ R2, tau1, tau2)


def energy(y, b: Bodies) -> float:
    r, p, R1, R2, L1, L2 = unpack(y)
    w1, w2 = spatial_omegas(R1, R2, L1, L2, b)
    return float(p @ p / (2.0 * b.m) + 0.5 * (L1 @ w1 + L2 @ w2) + potential(r, R1, R2, b))


def angular_momentum(y) -> np.ndarray:
    """Total angular momentum about the system's centre of mass, inertial frame."""
    r, p, _, _, L1, L2 = unpack(y)
    return np.cross(r, p) + L1 + L2


# ------------------------------------------------------------------------------------------------
# conversion to and from the package's reduced state z (21 doubles)
# ------------------------------------------------------------------------------------------------


def from_reduced(z, b: Bodies, R1=None) -> np.ndarray:
    """Unreduced state for a reduced ``z``; body 1's inertial attitude is ``R1`` (default Id)."""
    z = np.asarray(z, dtype=float)
    R = z[contract.R].reshape(3, 3)
    Pi1, Pi2, Gam, P = z[contract.PI1], z[contract.PI2], z[contract.GAMMA], z[contract.P]
    R1 = np.eye(3) if R1 is None else np.asarray(R1, dtype=float)
    L1b = Pi1 - np.cross(Gam, P)  # = I1 Omega1, body-1 frame
    return pack(R1 @ Gam, R1 @ P, R1, R1 @ R, R1 @ L1b, R1 @ R @ Pi2)


def to_reduced(y) -> np.ndarray:
    """Reduced ``z`` from an unreduced state ``y`` (or ``(n, 30)`` -> ``(n, 21)``)."""
    y = np.asarray(y, dtype=float)
    if y.ndim == 2:
        return np.array([to_reduced(row) for row in y])
    r, p, R1, R2, L1, L2 = unpack(y)
    Gam = R1.T @ r
    P = R1.T @ p
    return np.concatenate(
        [(R1.T @ R2).ravel(), R1.T @ L1 + np.cross(Gam, P), R2.T @ L2, Gam, P]
    )


def reduced_rhs(y, b: Bodies) -> np.ndarray:
    """``d/dt to_reduced(y)`` by the chain rule on the unreduced equations (21 doubles)::

        Rdot     = R1^T (hat(w2) - hat(w1)) R2
        Pi1dot   = R1^T (tau1 + r x pdot - w1 x (L1 + r x p))     (rdot x p = 0)
        Pi2dot   = R2^T (tau2 - w2 x L2)
        Gammadot = R1^T (rdot - w1 x r)
        Pdot     = R1^T (pdot - w1 x p)
    """
    r, p, R1, R2, L1, L2 = unpack(y)
    w1, w2 = spatial_omegas(R1, R2, L1, L2, b)
    tau1, tau2 = torques(r, R1, R2, b)
    f = force(r, R1, R2, b)
    rdot = p / b.m
    Rdot = R1.T @ (hat(w2) - hat(w1)) @ R2
    Pi1dot = R1.T @ (tau1 + np.cross(r, f) - np.cross(w1, L1 + np.cross(r, p)))
    Pi2dot = R2.T @ (tau2 - np.cross(w2, L2))
    Gamdot = R1.T @ (rdot - np.cross(w1, r))
    Pdot = R1.T @ (f - np.cross(w1, p))
    return np.concatenate([Rdot.ravel(), Pi1dot, Pi2dot, Gamdot, Pdot])


def integrate(y0, b: Bodies, t_eval, rtol=1e-13, atol=1e-13) -> np.ndarray:
    """Integrate the unreduced equations with DOP853; returns ``(len(t_eval), 30)``."""
    t_eval = np.asarray(t_eval, dtype=float)
    sol = solve_ivp(
        rhs,
        (t_eval[0], t_eval[-1]),
        np.asarray(y0, dtype=float),
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
        args=(b,),
    )
    if sol.status != 0:
        raise RuntimeError(f"oracle integration failed: {sol.message}")
    return sol.y.T


def integrate_reduced(z0, b: Bodies, t_eval, rtol=1e-13, atol=1e-13):
    """Integrate from a reduced ``z0`` (R1(t0) = Id); returns ``(y, z)`` histories."""
    y = integrate(from_reduced(z0, b), b, t_eval, rtol=rtol, atol=atol)
    return y, to_reduced(y)


# ------------------------------------------------------------------------------------------------
# self-test
# ------------------------------------------------------------------------------------------------


def example_bodies() -> Bodies:
    """Nondimensional triaxial example (G = 1): used by the self-test and the comparison tests."""
    return Bodies.make(
        G=1.0,
        m1=1.0,
        m2=0.6,
        I1=0.12 * np.array([1.0, 1.3, 1.7]),
        I2=0.6 * 0.09 * np.array([1.1, 1.5, 2.0]),
    )


def example_state(b: Bodies, a=3.5, e=0.3) -> np.ndarray:
    """A reduced z0: eccentric (e), inclined orbit starting at periapsis, non-aligned spins."""
    mu = b.G * (b.m1 + b.m2)
    rp = a * (1.0 - e)
    vp = np.sqrt(mu * (1.0 + e) / rp)
    # orbit plane tilted with respect to body 1's principal axes
    Q = rotation(np.array([0.35, -0.2, 0.15]))
    Gam = Q @ np.array([rp, 0.0, 0.0])
    P = b.m * (Q @ np.array([0.0, vp, 0.0]))
    R = rotation(np.array([0.4, 0.9, -0.3]))
    Om1 = np.array([0.12, -0.25, 0.8])
    Om2 = np.array([-0.3, 0.45, 0.7])
    Pi1 = b.I1 @ Om1 + np.cross(Gam, P)
    Pi2 = b.I2 @ Om2
    return np.concatenate([R.ravel(), Pi1, Pi2, Gam, P])


def random_configuration(rng: np.random.Generator):
    r = rng.normal(size=3)
    r *= 2.5 / np.linalg.norm(r)
    R1 = rotation(rng.normal(size=3))
    R2 = rotation(rng.normal(size=3))
    return r, R1, R2


def check_force(b: Bodies, r, R1, R2, h=1e-4) -> float:
    """Relative error of :func:`force` against a 4th-order central difference of -dV/dr."""
    fd = np.empty(3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        Vp1, Vm1 = potential(r + e, R1, R2, b), potential(r - e, R1, R2, b)
        Vp2, Vm2 = potential(r + 2 * e, R1, R2, b), potential(r - 2 * e, R1, R2, b)
        fd[k] = -(8.0 * (Vp1 - Vm1) - (Vp2 - Vm2)) / (12.0 * h)
    f = force(r, R1, R2, b)
    return float(np.max(np.abs(f - fd)) / np.max(np.abs(f)))


def check_torques(b: Bodies, r, R1, R2, h=1e-3) -> float:
    """Relative error of :func:`torques` against ``tau_k = -dV/deps_k`` for
    ``Ri -> exp(eps hat(e_k)) Ri`` (4th-order central difference in eps).

    The second-order terms alone are checked (the monopole does not depend on Ri), relative to the
    torque magnitude."""
    tau = torques(r, R1, R2, b)
    err = 0.0
    for i in range(2):
        fd = np.empty(3)
        for k in range(3):

            def V(eps, k=k, i=i):
                e = np.zeros(3)
                e[k] = eps
                Q = rotation(e)
                if i == 0:
                    return potential(r, Q @ R1, R2, b)
                return potential(r, R1, Q @ R2, b)

            fd[k] = -(8.0 * (V(h) - V(-h)) - (V(2 * h) - V(-2 * h))) / (12.0 * h)
        err = max(err, float(np.max(np.abs(tau[i] - fd)) / np.max(np.abs(tau[i]))))
    return err


def check_torque_balance(b: Bodies, r, R1, R2) -> float:
    """Relative size of ``tau_1 + tau_2 + r x (-dV/dr)`` (zero: total angular momentum is
    conserved)."""
    tau1, tau2 = torques(r, R1, R2, b)
    f = force(r, R1, R2, b)
    scale = np.linalg.norm(r) * np.linalg.norm(f)
    return float(np.linalg.norm(tau1 + tau2 + np.cross(r, f)) / scale)


def conservation_run(b: Bodies | None = None, norbits=3.0, npts=200):
    """Integrate the example; returns ``(t, y, dE_rel, dL_rel, orth_err)``."""
    b = example_bodies() if b is None else b
    z0 = example_state(b)
    a = 3.5
    T = 2 * np.pi * np.sqrt(a**3 / (b.G * (b.m1 + b.m2)))
    t = np.linspace(0.0, norbits * T, npts)
    y = integrate(from_reduced(z0, b), b, t)
    E = np.array([energy(row, b) for row in y])
    L = np.array([angular_momentum(row) for row in y])
    dE = float(np.max(np.abs(E - E[0])) / abs(E[0]))
    dL = float(np.max(np.linalg.norm(L - L[0], axis=1)) / np.linalg.norm(L[0]))
    orth = 0.0
    for row in y:
        _, _, R1, R2, _, _ = unpack(row)
        orth = max(orth, np.abs(R1.T @ R1 - np.eye(3)).max(), np.abs(R2.T @ R2 - np.eye(3)).max())
    return t, y, dE, dL, float(orth)


def check_reduced_rhs(b: Bodies, y, h=1e-3) -> float:
    """Relative error of :func:`reduced_rhs` against a 4th-order central difference in time of
    :func:`to_reduced` along the integrated unreduced flow."""
    z = {k: to_reduced(integrate(y, b, [0.0, k * h])[-1]) for k in (-2, -1, 1, 2)}
    zd = (8.0 * (z[1] - z[-1]) - (z[2] - z[-2])) / (12.0 * h)
    zr = reduced_rhs(y, b)
    return float(np.max(np.abs(zd - zr)) / np.max(np.abs(zr)))


def self_test(verbose: bool = False) -> dict:
    """Check the oracle against itself: finite-difference force and torques, torque balance,
    the reduced-coordinate derivative, the round trip to the reduced variables, and conservation
    of energy and total angular momentum. Raises ``AssertionError`` on failure; returns the
    measured errors."""
    b = example_bodies()
    rng = np.random.default_rng(12345)
    res = dict.fromkeys(["force", "torque", "balance", "roundtrip", "reduced_rhs"], 0.0)
    for _ in range(10):
        r, R1, R2 = random_configuration(rng)
        res["force"] = max(res["force"], check_force(b, r, R1, R2))
        res["torque"] = max(res["torque"], check_torques(b, r, R1, R2))
        res["balance"] = max(res["balance"], check_torque_balance(b, r, R1, R2))
        y = pack(r, 0.3 * rng.normal(size=3), R1, R2, 0.1 * rng.normal(size=3),
                 0.05 * rng.normal(size=3))
        y2 = from_reduced(to_reduced(y), b, R1=R1)
        res["roundtrip"] = max(res["roundtrip"], float(np.max(np.abs(y2 - y))))
        res["reduced_rhs"] = max(res["reduced_rhs"], check_reduced_rhs(b, y))
    _, _, dE, dL, orth = conservation_run(b)
    res.update(energy_drift=dE, angmom_drift=dL, orthogonality=orth)
    if verbose:
        for k, v in res.items():
            print(f"{k:>14s}: {v:.3e}")
    assert res["force"] < 1e-9, res
    assert res["torque"] < 1e-9, res
    assert res["balance"] < 1e-13, res
    assert res["roundtrip"] < 1e-13, res
    assert res["reduced_rhs"] < 1e-9, res
    assert dE < 1e-12, res
    assert dL < 1e-12, res
    assert orth < 1e-11, res
    return res


if __name__ == "__main__":
    self_test(verbose=True)
