"""Validation of integrator inputs: states, attitudes, times, tolerances, step limits.

Every function returns the validated value (float64 arrays, floats) or raises
:class:`~.errors.F2BPInputError` with a message naming the field and the bad value.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ... import contract
from .errors import F2BPInputError

__all__ = [
    "ORTHOGONALITY_TOL",
    "check_atol",
    "check_finite",
    "check_max_steps",
    "check_positive",
    "check_rotation",
    "check_rotation_matrix",
    "check_state",
    "check_times",
]

#: tolerance on max |R^T R - I| (and |det R - 1|) accepted for an initial attitude
ORTHOGONALITY_TOL = 1e-10
_ZR = contract.R
_ZGAMMA = contract.GAMMA
_NZ = contract.NSTATE
_NY = contract.NSTATE_ATTITUDE




def check_rotation(name: str, R: np.ndarray) -> None:
    dev = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if not dev <= ORTHOGONALITY_TOL:
        raise F2BPInputError(
            f"{name} is not orthogonal: max |R^T R - I| = {dev:.3e} > {ORTHOGONALITY_TOL:g}"
        )
    det = float(np.linalg.det(R))
    if not det > 0.0:
        raise F2BPInputError(f"{name} is not a rotation: det = {det:.17g}")


def check_state(z: Any, name: str = "z0") -> np.ndarray:
    """``z`` as a float64 array of shape (21,), finite, with R on SO(3) and Gamma != 0;
    errors name ``name`` and the bad entries."""
    try:
        arr = np.array(z, dtype=np.float64)
    except (TypeError, ValueError):
        raise F2BPInputError(f"{name} must be an array of {_NZ} numbers, got {z!r}") from None
    if arr.shape != (_NZ,):
        raise F2BPInputError(f"{name} must have shape ({_NZ},), got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise F2BPInputError(
            f"{name} has non-finite entries at indices {bad.tolist()}: {arr[bad]}"
        )
    check_rotation(f"{name}[{_ZR.start}:{_ZR.stop}] (R)", arr[_ZR].reshape(3, 3))
    if not np.linalg.norm(arr[_ZGAMMA]) > 0.0:
        raise F2BPInputError(
            f"{name}[{_ZGAMMA.start}:{_ZGAMMA.stop}] (Gamma) is zero: the bodies coincide"
        )
    return arr


def check_times(t_eval: Any, t0: float | None) -> tuple[np.ndarray, float]:
    """(sorted output times as float64, start time): ``t0`` defaults to ``t_eval[0]``."""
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
        t0 = check_finite("t0", t0)
        if t[0] < t0:
            raise F2BPInputError(
                f"t_eval starts before t0: t_eval[0] = {float(t[0])!r} < t0 = {t0!r}"
            )
    return np.ascontiguousarray(t), t0


def check_finite(name: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise F2BPInputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise F2BPInputError(f"{name} must be finite, got {value!r}")
    return x


def check_positive(name: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise F2BPInputError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(x) and x > 0.0):
        raise F2BPInputError(f"{name} must be a positive finite number, got {value!r}")
    return x


def check_atol(atol: Any, dim: int) -> float | np.ndarray:
    """A positive scalar, or one value per state component (21; with the attitude 30, or 21
    extended by the R entries for the 9 entries of R1)."""
    if np.ndim(atol) == 0:
        return check_positive("atol", atol)
    try:
        arr = np.array(atol, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise F2BPInputError(
            f"atol must be a number or an array of {_NZ} numbers, got {atol!r}"
        ) from None
    sizes = (_NZ, _NY) if dim == _NY else (_NZ,)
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
    if dim == _NY and arr.size == _NZ:
        arr = np.concatenate([arr, arr[_ZR]])
    return arr


def check_rotation_matrix(R1: Any, name: str = "R1_0") -> np.ndarray:
    try:
        r1 = np.array(R1, dtype=np.float64)
    except (TypeError, ValueError):
        raise F2BPInputError(f"{name} must be a 3x3 rotation matrix, got {R1!r}") from None
    if r1.shape not in ((3, 3), (9,)):
        raise F2BPInputError(f"{name} must have shape (3, 3), got shape {r1.shape}")
    r1 = r1.reshape(3, 3)
    if not np.all(np.isfinite(r1)):
        raise F2BPInputError(f"{name} has non-finite entries")
    check_rotation(name, r1)
    return r1


def check_max_steps(max_steps: Any) -> int:
    if isinstance(max_steps, bool) or not isinstance(max_steps, int | np.integer) \
            or max_steps < 1:
        raise F2BPInputError(f"max_steps must be a positive integer, got {max_steps!r}")
    return int(max_steps)
