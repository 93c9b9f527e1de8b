"""The ``[tides]`` table of a scenario: constant-lag tidal torques on both bodies.

::

    [tides]                                   # optional; absent: the conservative flow
    body1 = { k2 = 1e-5, lag = 0.005, radius = 390.0 }   # Love number, lag (rad), radius
    body2 = { k2 = 1e-5, lag = 0.005, radius = 82.0 }    #   (length units)
    sync_width = 1e-7                         # ? rad per time unit (default: 1e-3 n at t0)

The model (Jacobson & Scheeres 2011) and its generated right-hand side ``rhs_tidal``:
:mod:`f2bp_sym.runtime.core.tides`, docs/tides.md.  The splitting method and
``[output] reconstruct = true`` cannot integrate it (refused when the scenario is read).
"""

from __future__ import annotations

import math

from ...core.errors import F2BPInputError
from ...core.tides import Tides
from .fields import Reader

__all__ = ["BODY_TIDE_KEYS", "TIDE_KEYS", "read_tides"]

TIDE_KEYS = {"body1", "body2", "sync_width"}
BODY_TIDE_KEYS = {"k2", "lag", "radius"}


def read_tides(f: Reader, data: dict) -> Tides | None:
    """The validated ``[tides]`` table of the parsed scenario ``data`` (None if absent)."""
    t = f.table("tides", False, TIDE_KEYS)
    if "tides" not in data:
        return None
    values: dict[str, list[float]] = {"k2": [], "lag": [], "radius": []}
    for key in ("body1", "body2"):
        where = f"tides.{key}"
        if key not in t:
            raise f.err(f"missing field {where} (a table {{ k2 = ..., lag = ..., radius = ... "
                        f"}})")
        bt = t[key]
        if not isinstance(bt, dict):
            raise f.err(f"{where} must be a table {{ k2 = ..., lag = ..., radius = ... }}, "
                        f"got {bt!r}")
        f.check_keys(bt, where, BODY_TIDE_KEYS)
        values["k2"].append(f.number(bt, where, "k2", required=True, nonneg=True))
        lag = f.number(bt, where, "lag", required=True, nonneg=True)
        if lag > math.pi / 4:
            raise f.err(f"{where}.lag must be <= pi/4 rad (sin(2 lag) = 1/Q), got {lag!r}")
        values["lag"].append(lag)
        values["radius"].append(f.number(bt, where, "radius", required=True, positive=True))
    width = f.number(t, "tides", "sync_width", None, positive=True)
    try:
        return Tides(k2=tuple(values["k2"]), lag=tuple(values["lag"]),
                     radius=tuple(values["radius"]), sync_width=width)
    except F2BPInputError as exc:  # not reached for valid numbers; name the table anyway
        raise f.err(f"[tides]: {exc}") from None
