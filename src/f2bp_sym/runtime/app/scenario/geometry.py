"""Rotations and the initial relative attitude ``R = R1^T R2`` of a scenario.

Elementary rotations are active and right-handed; quaternions are scalar first (Hamilton);
Euler angles are intrinsic and in degrees.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .fields import Reader

__all__ = [
    "ATTITUDE_KEYS",
    "attitude_from_table",
    "axis_angle_rotation",
    "locked_attitude",
    "rot_x",
    "rot_y",
    "rot_z",
    "rotation_from_euler",
    "rotation_from_quaternion",
]

#: keys of the [attitude] table
ATTITUDE_KEYS = {"matrix", "quaternion", "euler313_deg", "euler123_deg", "locked", "offset_deg"}


def rot_x(a: float) -> np.ndarray:
    """Rotation by ``a`` radians about x."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation by ``a`` radians about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation by ``a`` radians about z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def axis_angle_rotation(axis: Any, angle: float) -> np.ndarray:
    """Rotation by ``angle`` radians about ``axis`` (Rodrigues:
    ``I + sin(a) K + (1 - cos(a)) K^2``, K = hat(unit axis))."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def rotation_from_quaternion(q: Any) -> np.ndarray:
    """Rotation matrix of the quaternion ``q = [w, x, y, z]`` (scalar first, Hamilton
    convention, active: ``v' = R v``). ``q`` is normalised first."""
    q = np.asarray(q, float)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rotation_from_euler(angles_deg: Any, sequence: str) -> np.ndarray:
    """Intrinsic Euler angles in degrees: ``"313"``: ``Rz(phi) Rx(theta) Rz(psi)``;
    ``"123"``: ``Rx(phi) Ry(theta) Rz(psi)`` (elementary rotations are active, right-handed)."""
    a, b, c = (math.radians(float(v)) for v in angles_deg)
    if sequence == "313":
        return rot_z(a) @ rot_x(b) @ rot_z(c)
    if sequence == "123":
        return rot_x(a) @ rot_y(b) @ rot_z(c)
    raise ValueError(f"unknown Euler sequence {sequence!r}")


def locked_attitude(Gamma: np.ndarray, normal: np.ndarray, offset_deg: float = 0.0) -> np.ndarray:
    """The tidally locked attitude: body 2's x axis towards body 1 (along -Gamma, projected on
    the orbit plane), its z axis along the unit orbit ``normal``; then turned by ``offset_deg``
    about the normal."""
    a3 = normal / np.linalg.norm(normal)
    a1 = -Gamma / np.linalg.norm(Gamma)
    a1 = a1 - (a1 @ a3) * a3
    a1 /= np.linalg.norm(a1)
    R = np.column_stack([a1, np.cross(a3, a1), a3]) + 0.0  # no negative zeros
    return axis_angle_rotation(a3, math.radians(offset_deg)) @ R if offset_deg else R


def attitude_from_table(f: Reader, at: dict, Gamma: np.ndarray, normal: np.ndarray
                        ) -> np.ndarray:
    """``R = R1^T R2`` at t0 from the [attitude] table ``at`` (identity when empty);
    ``Gamma`` and the orbit ``normal`` serve ``locked = true``."""
    given = [k for k in ("matrix", "quaternion", "euler313_deg", "euler123_deg", "locked")
             if k in at]
    if len(given) > 1:
        raise f.err(f"give only one of attitude.{', attitude.'.join(given)}")
    if "offset_deg" in at and given != ["locked"]:
        raise f.err("attitude.offset_deg needs attitude.locked = true")
    if not given:
        return np.eye(3)
    k = given[0]
    if k == "matrix":
        R = f.matrix(at, "attitude", "matrix")
        if np.max(np.abs(R.T @ R - np.eye(3))) > 1e-6 or np.linalg.det(R) < 0:
            raise f.err(f"attitude.matrix must be a rotation (orthonormal to 1e-6, det "
                        f"+1), got {at['matrix']!r}")
        U, _, Vt = np.linalg.svd(R)
        return U @ Vt
    if k == "quaternion":
        q = f.vector(at, "attitude", "quaternion", 4)
        if not np.linalg.norm(q) > 0:
            raise f.err(f"attitude.quaternion must be non-zero, got {at['quaternion']!r}")
        return rotation_from_quaternion(q)
    if k in ("euler313_deg", "euler123_deg"):
        return rotation_from_euler(f.vector(at, "attitude", k), k[5:8])
    if at["locked"] is not True:
        raise f.err(f"attitude.locked must be true (or absent), got {at['locked']!r}")
    if not np.linalg.norm(normal) > 0:
        raise f.err("attitude.locked: the initial orbit has no plane (radial motion)")
    off = f.number(at, "attitude", "offset_deg", 0.0)
    return locked_attitude(Gamma, normal, off)
