"""The Sun for solar-gravity runs: the barycentre's heliocentric Keplerian orbit, :class:`Sun`.

A :class:`Sun` holds the osculating heliocentric elements of the pair's barycentre at an epoch
(angles in radians, lengths in metres, SI like the rest of the runtime) and the Sun's
gravitational parameter.  :meth:`Sun.state` solves Kepler's equation ``E - e sin E = M`` by
Newton's method and returns the heliocentric position (Sun -> barycentre) and velocity in the
integrator's inertial frame (the frame of ``R1``), for the solar state
``y = [z, R1, rb, vb, GMsun]`` of the generated ``rhs_solar``
(:data:`f2bp_sym.contract.SOLAR_BLOCKS`, docs/solar.md).  This is orbit mechanics, not the
model: the equations the integrator solves (Kepler motion of the barycentre and the Sun's
Hill quadrupole on the pair) are derived and generated (``derivation/solar.py``).

Elements (Vallado, Fundamentals of Astrodynamics, 4th ed., Sec. 2.2 and Algorithm 10):
``a`` semi-major axis, ``e`` eccentricity (elliptic, 0 <= e < 1), ``i`` inclination, ``Omega``
longitude of the ascending node, ``omega`` argument of periapsis, ``M0`` mean anomaly at
``epoch`` (a time on the integrator's clock).  The position is
``r = Rz(Omega) Rx(i) Rz(omega) [a (cos E - e), a sqrt(1 - e^2) sin E, 0]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import F2BPInputError

__all__ = ["AU", "GM_SUN", "Sun", "kepler_anomaly"]

#: the astronomical unit in metres (IAU 2012 Resolution B2)
AU = 149_597_870_700.0
#: the Sun's gravitational parameter G M_sun in m^3 s^-2 (IAU 2015 Resolution B3, nominal)
GM_SUN = 1.3271244e20


def kepler_anomaly(M: float, e: float, *, tol: float = 1e-15, max_iter: int = 50) -> float:
    """The eccentric anomaly E with ``E - e sin E = M`` (Newton's method from ``E = M + e sin M``
    (``pi`` for e > 0.8); converges quadratically for 0 <= e < 1)."""
    M = math.remainder(M, 2.0 * math.pi)
    E = math.pi if e > 0.8 else M + e * math.sin(M)
    for _ in range(max_iter):
        f = E - e * math.sin(E) - M
        dE = f / (1.0 - e * math.cos(E))
        E -= dE
        if abs(dE) <= tol * max(1.0, abs(E)):
            return E
    raise RuntimeError(f"Kepler's equation did not converge for M = {M!r}, e = {e!r}")


def _number(name: str, value: object, lo: float | None = None, hi: float | None = None,
            *, lo_open: bool = False, hi_open: bool = False) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise F2BPInputError(f"Sun: {name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise F2BPInputError(f"Sun: {name} must be finite, got {value!r}")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise F2BPInputError(f"Sun: {name} must be {'>' if lo_open else '>='} {lo:g}, got "
                             f"{value!r}")
    if hi is not None and (x > hi or (hi_open and x == hi)):
        raise F2BPInputError(f"Sun: {name} must be {'<' if hi_open else '<='} {hi:g}, got "
                             f"{value!r}")
    return x


@dataclass(frozen=True)
class Sun:
    """The barycentre's heliocentric orbit (elements at ``epoch``) and the Sun's ``GM``.

    ``a`` in metres (``a=1.6427 * AU``), angles in radians, ``epoch`` in seconds on the
    integrator's clock, ``GM`` in m^3 s^-2 (default :data:`GM_SUN`; 0 switches the Sun off:
    the barycentre then moves on a straight line and the pair feels nothing).
    """

    a: float
    e: float = 0.0
    i: float = 0.0
    Omega: float = 0.0
    omega: float = 0.0
    M0: float = 0.0
    epoch: float = 0.0
    GM: float = GM_SUN

    def __post_init__(self) -> None:
        checked = {
            "a": _number("a", self.a, 0.0, lo_open=True),
            "e": _number("e", self.e, 0.0, 1.0, hi_open=True),
            "i": _number("i", self.i, 0.0, math.pi),
            "Omega": _number("Omega", self.Omega),
            "omega": _number("omega", self.omega),
            "M0": _number("M0", self.M0),
            "epoch": _number("epoch", self.epoch),
            "GM": _number("GM", self.GM, 0.0),
        }
        for k, v in checked.items():
            object.__setattr__(self, k, v)

    @property
    def mean_motion(self) -> float:
        """``n = sqrt(GM / a^3)`` (rad/s; 0 when GM = 0)."""
        return math.sqrt(self.GM / self.a**3)

    @property
    def period(self) -> float:
        """The heliocentric orbital period ``2 pi / n`` (s; inf when GM = 0)."""
        n = self.mean_motion
        return 2.0 * math.pi / n if n > 0.0 else math.inf

    def rotation(self) -> np.ndarray:
        """``Rz(Omega) Rx(i) Rz(omega)``: perifocal axes -> the inertial frame."""
        cO, sO = math.cos(self.Omega), math.sin(self.Omega)
        ci, si = math.cos(self.i), math.sin(self.i)
        cw, sw = math.cos(self.omega), math.sin(self.omega)
        rz_O = np.array([[cO, -sO, 0.0], [sO, cO, 0.0], [0.0, 0.0, 1.0]])
        rx_i = np.array([[1.0, 0.0, 0.0], [0.0, ci, -si], [0.0, si, ci]])
        rz_w = np.array([[cw, -sw, 0.0], [sw, cw, 0.0], [0.0, 0.0, 1.0]])
        return rz_O @ rx_i @ rz_w

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Heliocentric position (Sun -> barycentre, m) and velocity (m/s) at time ``t``.

        With ``GM = 0`` the orbit has no motion of its own: the position of the elements at
        ``M0`` and zero velocity (the Sun then exerts nothing, and the barycentre stays).
        """
        t = _number("t", t)
        n = self.mean_motion
        E = kepler_anomaly(self.M0 + n * (t - self.epoch), self.e)
        cE, sE = math.cos(E), math.sin(E)
        b = math.sqrt(1.0 - self.e * self.e)
        r_pf = np.array([self.a * (cE - self.e), self.a * b * sE, 0.0])
        edot = n / (1.0 - self.e * cE)
        v_pf = np.array([-self.a * sE * edot, self.a * b * cE * edot, 0.0])
        Q = self.rotation()
        return Q @ r_pf, Q @ v_pf
