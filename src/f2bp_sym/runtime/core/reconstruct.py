"""Inertial quantities from a reduced trajectory and the attitude R1 of body 1.

With R1 the attitude of body 1 (``Solution.R1`` from ``simulate(..., reconstruct=True)``) and
``r = R1 Gamma`` the relative position (from body 1 to body 2) in the inertial frame, the centre
of mass fixed at the origin:  ``r1 = -m2 / (m1 + m2) r``,  ``r2 = m1 / (m1 + m2) r``,
``R2 = R1 R``, ``p_rel = R1 P``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import F2BPInputError
from .params import Params

__all__ = ["inertial_attitudes", "inertial_positions", "relative_position"]


def _arrays(R1: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
    R1 = np.asarray(R1, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if z.shape[-1] != 21:
        raise F2BPInputError(f"z must have shape (21,) or (n, 21), got shape {z.shape}")
    if R1.shape != z.shape[:-1] + (3, 3):
        raise F2BPInputError(
            f"R1 must have shape {z.shape[:-1] + (3, 3)} to match z, got shape {R1.shape}"
        )
    return R1, z


def relative_position(R1: Any, z: Any) -> np.ndarray:
    """Inertial relative position r = R1 Gamma (shape (3,) or (n, 3))."""
    R1, z = _arrays(R1, z)
    return np.einsum("...ij,...j->...i", R1, z[..., 15:18])


def inertial_positions(R1: Any, z: Any, p: Params) -> tuple[np.ndarray, np.ndarray]:
    """Inertial positions (r1, r2) of the two centres of mass (barycentre at the origin)."""
    r = relative_position(R1, z)
    M = p.m1 + p.m2
    return -(p.m2 / M) * r, (p.m1 / M) * r


def inertial_attitudes(R1: Any, z: Any) -> tuple[np.ndarray, np.ndarray]:
    """(R1, R2) with R2 = R1 R, the attitude of body 2."""
    R1, z = _arrays(R1, z)
    R = z[..., :9].reshape(z.shape[:-1] + (3, 3))
    return R1, R1 @ R
