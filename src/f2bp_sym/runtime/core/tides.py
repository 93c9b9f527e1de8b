"""Tide parameters of the constant-lag tidal torque model and the tidal right-hand side.

:class:`Tides` holds, per body, the Love number ``k2``, the lag angle ``lag`` (rad) and the
radius ``radius`` of the constant-lag model (Jacobson & Scheeres 2011, Icarus 214, 161; GUBAS's
example values k2 = 1e-5, lag = 0.005 rad), and the width ``sync_width`` (rad/s) of the smooth
sign ``tanh((omega_i - n) / sync_width)`` that replaces the sign of the spin-minus-orbit rate
at synchronous rotation.  The model and its equations are derived in
:mod:`f2bp_sym.derivation.tides` and generated as ``rhs_tidal``: the conservative
``zdot = {z, H}`` plus the torques ``T_i = -(3/2) k2_i G m_j^2 R_i^5 / r^6 sin(2 lag_i)
tanh(x_i / w) h_hat`` on each body (``Q_i = 1 / sin(2 lag_i)``) and the back-reaction force
``F = -(T x Gamma) / |Gamma|^2`` on the mutual orbit, so the total angular momentum is
conserved and the energy never increases.

``rhs_tidal`` reads the parameter vector ``[p, tide]`` (:data:`f2bp_sym.contract.TIDE_BLOCKS`,
appended at :func:`f2bp_sym.contract.tide_offset`); :meth:`Tides.vector` builds the block and
:func:`tidal_parameters` the whole vector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import contract
from .backends import get_backend, resolve_params
from .errors import F2BPInputError

__all__ = ["DEFAULT_SYNC_FRACTION", "Tides", "orbital_rate", "tidal_parameters", "tidal_rhs"]

#: ``sync_width=None`` takes this fraction of the initial orbital rate n
DEFAULT_SYNC_FRACTION = 1e-3


def _pair(name: str, value: Any, *, lo: float, hi: float = math.inf,
          lo_open: bool = False) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise F2BPInputError(f"tides.{name} must be two numbers (body 1, body 2), "
                             f"got {value!r}") from None
    if arr.shape == ():
        arr = np.array([arr, arr])
    if arr.shape != (2,):
        raise F2BPInputError(f"tides.{name} must be two numbers (body 1, body 2), got {value!r}")
    for k, v in enumerate(arr):
        bad = not math.isfinite(v) or v > hi or (v <= lo if lo_open else v < lo)
        if bad:
            rng = f"{'>' if lo_open else '>='} {lo:g}"
            if hi != math.inf:
                rng += f" and <= {hi:g}"
            raise F2BPInputError(f"tides.{name}[{k}] (body {k + 1}) must be finite and {rng}, "
                                 f"got {v!r}")
    return float(arr[0]), float(arr[1])


def orbital_rate(z: Any, p: Any) -> float:
    """The instantaneous orbital rate ``n = |Gamma x P| / (m |Gamma|^2)`` at state ``z``
    (m the reduced mass): the rate the tidal torque compares the spins with."""
    _, vec = resolve_params(p)
    z = np.asarray(z, dtype=float)
    m1 = float(vec[contract.param_block("m1").start])
    m2 = float(vec[contract.param_block("m2").start])
    gam = z[contract.GAMMA]
    h = np.cross(gam, z[contract.P])
    return float(np.linalg.norm(h) / (m1 * m2 / (m1 + m2) * float(gam @ gam)))


@dataclass(frozen=True)
class Tides:
    """Constant-lag tide parameters of both bodies (module docstring).

    ``k2``, ``lag`` (rad, 0 <= lag <= pi/4), ``radius`` (> 0, length units): pairs (body 1,
    body 2), or one number for both.  ``sync_width`` (rad/s, > 0): the width of the smooth sign
    at synchronous rotation; ``None``: :data:`DEFAULT_SYNC_FRACTION` times the orbital rate of
    the state the integration starts from.  ``k2 = (0, 0)`` gives the conservative flow.
    """

    k2: Any
    lag: Any
    radius: Any
    sync_width: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "k2", _pair("k2", self.k2, lo=0.0))
        object.__setattr__(self, "lag", _pair("lag", self.lag, lo=0.0, hi=math.pi / 4))
        object.__setattr__(self, "radius", _pair("radius", self.radius, lo=0.0, lo_open=True))
        if self.sync_width is not None:
            w = self.sync_width
            if isinstance(w, bool) or not isinstance(w, (int, float)) \
                    or not math.isfinite(w) or w <= 0:
                raise F2BPInputError(f"tides.sync_width must be a number > 0 (rad/s) or None, "
                                     f"got {w!r}")
            object.__setattr__(self, "sync_width", float(w))

    def quality_factors(self) -> tuple[float, float]:
        """``Q_i = 1 / sin(2 lag_i)`` (inf for a zero lag)."""
        return tuple(math.inf if lg == 0 else 1.0 / math.sin(2 * lg) for lg in self.lag)

    def width(self, z: Any, p: Any) -> float:
        """The width of the smooth sign used from state ``z``: ``sync_width``, or the default
        fraction of the orbital rate there."""
        if self.sync_width is not None:
            return self.sync_width
        n = orbital_rate(z, p)
        if not (n > 0 and math.isfinite(n)):
            raise F2BPInputError(f"tides: sync_width=None needs a nonzero orbital rate at the "
                                 f"initial state, got n = {n!r}; pass sync_width")
        return DEFAULT_SYNC_FRACTION * n

    def vector(self, z: Any, p: Any) -> np.ndarray:
        """The tide block (:data:`f2bp_sym.contract.NTIDE` doubles, contract order)."""
        out = np.empty(contract.NTIDE)
        for name, vals in (("k2", self.k2), ("lag", self.lag), ("radius", self.radius)):
            out[contract.tide_block(name).slice] = vals
        out[contract.tide_block("sync_width").slice] = self.width(z, p)
        return out


def tidal_parameters(p: Any, tides: Tides, z: Any) -> np.ndarray:
    """The parameter vector ``[p, tide]`` read by the generated ``rhs_tidal`` (``z``: the state
    the default ``sync_width`` is taken from)."""
    if not isinstance(tides, Tides):
        raise F2BPInputError(f"tides must be an f2bp_sym.Tides, got {tides!r}")
    order, vec = resolve_params(p)
    out = np.concatenate([vec, tides.vector(z, p)])
    if out.size != contract.tide_offset(order) + contract.NTIDE:
        raise F2BPInputError("internal error: tide vector length disagrees with the contract")
    return out


def tidal_rhs(z: Any, p: Any, tides: Tides, backend: str = "c") -> np.ndarray:
    """The generated ``rhs_tidal`` at ``z`` (21, or a batch (n, 21)): zdot with the tides."""
    order, _ = resolve_params(p)
    z0 = np.asarray(z, dtype=float)
    vec = tidal_parameters(p, tides, z0 if z0.ndim == 1 else z0[0])
    return get_backend(order, backend).evaluate("rhs_tidal", z0, vec)
