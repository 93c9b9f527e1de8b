"""The ``[sun]`` table of a scenario: solar gravity (docs/solar.md).

::

    [sun]                       # optional; without it the pair is isolated
    a = 1.6427                  # heliocentric semi-major axis of the barycentre, au
    e = 0.3840                  # eccentricity (0 <= e < 1)
    i = 3.41                    # ? inclination, degrees (default 0)
    Omega = 73.2                # ? longitude of the ascending node, degrees (default 0)
    omega = 319.3               # ? argument of periapsis, degrees (default 0)
    M0 = 0.0                    # ? mean anomaly at the epoch, degrees (default 0)
    epoch = 0.0                 # ? the time of M0, scenario time units (default 0)
    GM = 1.3271244e20           # ? the Sun's G M in m^3 s^-2 (default IAU nominal)

The elements are given in the scenario's inertial frame (the frame of body 1's attitude R1;
``[attitude]`` fixes R1 at t0).  The Sun is converted to the scenario's units (lengths, times)
and passed to the integrator (``sun=``); dop853, gbs and rk4 run it, splitting refuses it.
"""

from __future__ import annotations

import math

from ...core.sun import AU, GM_SUN, Sun
from .fields import Reader

__all__ = ["SUN_KEYS", "read_sun"]

SUN_KEYS = {"a", "e", "i", "Omega", "omega", "M0", "epoch", "GM"}


def read_sun(f: Reader, data: dict, units: dict) -> Sun | None:
    """The :class:`~f2bp_sym.runtime.core.sun.Sun` of the ``[sun]`` table in the scenario's
    units (``units``: ``length_m``, ``time_s``), or None without the table."""
    t = f.table("sun", False, SUN_KEYS)
    if "sun" not in data:
        return None
    L, T = float(units["length_m"]), float(units["time_s"])
    a_au = f.number(t, "sun", "a", required=True, positive=True)
    e = f.number(t, "sun", "e", 0.0, nonneg=True)
    if not e < 1.0:
        raise f.err(f"sun.e must be < 1 (an elliptic heliocentric orbit), got {e!r}")
    deg = {k: f.number(t, "sun", k, 0.0) for k in ("i", "Omega", "omega", "M0")}
    if not 0.0 <= deg["i"] <= 180.0:
        raise f.err(f"sun.i must be in [0, 180] degrees, got {deg['i']!r}")
    epoch = f.number(t, "sun", "epoch", 0.0)
    gm = f.number(t, "sun", "GM", GM_SUN, nonneg=True)
    rad = {k: math.radians(v) for k, v in deg.items()}
    return Sun(a=a_au * AU / L, e=e, i=rad["i"], Omega=rad["Omega"], omega=rad["omega"],
               M0=rad["M0"], epoch=epoch, GM=gm * T * T / L**3)
