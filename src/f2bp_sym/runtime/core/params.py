"""Physical parameters of the full two-body problem and the parameter vector ``p``.

Layout of ``p`` (docs/architecture.md): ``[G, m1, m2, I1 (9), I2 (9), I1^-1 (9), I2^-1 (9),
T1_ijk (degrees 3..N), T2_ijk (degrees 3..N)]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ... import contract
from ...contract import integral_indices, n_integrals, nparams
from .errors import F2BPInputError

__all__ = ["Params", "integral_indices", "n_integrals", "nparams"]

_I1_INV = contract.param_block("I1_inv").slice
_I2_INV = contract.param_block("I2_inv").slice

#: relative tolerance on the symmetry of a full inertia tensor: max|I - I^T| <= tol * max|I|
SYMMETRY_RTOL = 1e-10
#: relative tolerance of the triangle inequality A + B >= C on the principal moments
TRIANGLE_RTOL = 1e-9


def _positive(name: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise F2BPInputError(f"{name} must be a positive number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise F2BPInputError(f"{name} must be a positive finite number, got {value!r}")
    return x


def _inertia(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise F2BPInputError(
            f"{name} must be 3 principal moments or a symmetric 3x3 matrix, got {value!r}"
        ) from None
    if arr.shape == (3,):
        mat = np.diag(arr)
    elif arr.shape == (3, 3):
        mat = arr
    else:
        raise F2BPInputError(
            f"{name} must be 3 principal moments or a 3x3 matrix, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(mat)):
        raise F2BPInputError(f"{name} has non-finite entries: {arr.tolist()}")
    scale = float(np.max(np.abs(mat)))
    asym = float(np.max(np.abs(mat - mat.T)))
    if asym > SYMMETRY_RTOL * scale:
        raise F2BPInputError(
            f"{name} is not symmetric: max |I - I^T| = {asym:.3g} "
            f"(tolerance {SYMMETRY_RTOL:g} * max |I| = {SYMMETRY_RTOL * scale:.3g})"
        )
    mat = 0.5 * (mat + mat.T)  # identical to the input when it is exactly symmetric
    moments = np.linalg.eigvalsh(mat)
    if arr.shape == (3,):
        moments = np.sort(arr)
    if not np.all(moments > 0.0):
        raise F2BPInputError(
            f"{name} is not positive definite: principal moments {moments.tolist()} "
            f"(given {arr.tolist()})"
        )
    a, b, c = (float(x) for x in moments)
    if a + b < c * (1.0 - TRIANGLE_RTOL):
        raise F2BPInputError(
            f"{name}: principal moments ({a:.17g}, {b:.17g}, {c:.17g}) violate the triangle "
            f"inequality A + B >= C of a rigid body ({a:.6g} + {b:.6g} < {c:.6g})"
        )
    mat.setflags(write=False)
    return mat


def _inverse(mat: np.ndarray) -> np.ndarray:
    if np.count_nonzero(mat - np.diag(np.diag(mat))) == 0:
        inv = np.diag(1.0 / np.diag(mat))
    else:
        inv = np.linalg.inv(mat)
        inv = 0.5 * (inv + inv.T)
    inv.setflags(write=False)
    return inv


def _integrals(name: str, value: Any, order: int) -> np.ndarray:
    count = n_integrals(order)
    if isinstance(value, Mapping):
        index = {
            ijk: pos
            for pos, ijk in enumerate(t for n in range(3, order + 1) for t in integral_indices(n))
        }
        out = np.zeros(count)
        for key, val in value.items():
            try:
                ijk = tuple(int(v) for v in key)
            except (TypeError, ValueError):
                raise F2BPInputError(
                    f"{name}: key {key!r} is not an index triple (i, j, k)"
                ) from None
            if ijk not in index:
                raise F2BPInputError(
                    f"{name}: key {key!r} is not a degree-3..{order} index triple (i, j, k)"
                )
            out[index[ijk]] = float(val)
    else:
        try:
            out = np.array(value, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise F2BPInputError(f"{name} must be an array or a dict, got {value!r}") from None
        if out.size != count:
            raise F2BPInputError(
                f"{name} must hold {count} inertia integrals (degrees 3..{order}), "
                f"got {out.size}"
            )
    if not np.all(np.isfinite(out)):
        raise F2BPInputError(f"{name} has non-finite entries")
    out.setflags(write=False)
    return out


class Params:
    """Parameters of the F2BP.

    ``I1``/``I2``: three principal moments (a diagonal tensor in the body frame) or a full
    symmetric 3x3 tensor, used as given (never rotated).  For ``order >= 3`` the inertia
    integrals ``T1``/``T2`` of degrees 3..order are required: a flat sequence in the contract
    order (:func:`integral_indices`, degree by degree) or a dict ``{(i, j, k): value}`` (missing
    triples are zero).
    """

    __slots__ = ("G", "m1", "m2", "I1", "I2", "order", "T1", "T2", "_vector")

    def __init__(
        self,
        G: float,
        m1: float,
        m2: float,
        I1: Any,
        I2: Any,
        order: int = 2,
        T1: Any = None,
        T2: Any = None,
    ) -> None:
        self.G = _positive("G", G)
        self.m1 = _positive("m1", m1)
        self.m2 = _positive("m2", m2)
        self.I1 = _inertia("I1", I1)
        self.I2 = _inertia("I2", I2)
        if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 2:
            raise F2BPInputError(f"order must be an integer >= 2, got {order!r}")
        self.order = int(order)
        if self.order == 2:
            for tname, tval in (("T1", T1), ("T2", T2)):
                if tval is not None:
                    raise F2BPInputError(
                        f"{tname} (inertia integrals of degree >= 3) is only used for "
                        f"order >= 3, got order={self.order}"
                    )
            self.T1 = self.T2 = None
        else:
            for tname, tval in (("T1", T1), ("T2", T2)):
                if tval is None:
                    raise F2BPInputError(
                        f"{tname} (inertia integrals of degrees 3..{self.order}) is required "
                        f"for order={self.order}"
                    )
            self.T1 = _integrals("T1", T1, self.order)
            self.T2 = _integrals("T2", T2, self.order)
        vec = np.zeros(nparams(self.order))
        for name, value in (("G", self.G), ("m1", self.m1), ("m2", self.m2), ("I1", self.I1),
                            ("I2", self.I2), ("I1_inv", _inverse(self.I1)),
                            ("I2_inv", _inverse(self.I2))):
            vec[contract.param_block(name).slice] = np.ravel(value)
        if self.T1 is not None:
            o1, o2 = contract.integral_offsets(self.order)
            vec[o1:o1 + self.T1.size] = self.T1
            vec[o2:o2 + self.T2.size] = self.T2
        vec.setflags(write=False)
        self._vector = vec

    @classmethod
    def from_integrals(cls, G: float, T1: Any, T2: Any, order: int = 2) -> Params:
        """Parameters from the bodies' inertia integrals (issue 5 interface).

        ``T1``/``T2``: :class:`f2bp_sym.runtime.bodies.shapes.InertiaIntegrals` (or anything with
        ``mass``, ``I``, ``vector(degrees)`` and item access ``T[(i, j, k)]``) about the centre
        of mass. Masses are the degree-0 integrals, the inertia tensors come from the degree-2
        ones (``I = tr(J) Id - J``), degrees 3..order are passed on. Non-zero first moments
        (centre of mass not at the origin) are an error naming the body and the offset.
        """
        tens = {}
        for name, T in (("T1", T1), ("T2", T2)):
            for attr in ("mass", "I"):
                if not hasattr(T, attr):
                    raise F2BPInputError(f"{name} must be InertiaIntegrals (no .{attr})")
            m = float(T.mass)
            first = np.array([T[(1, 0, 0)], T[(0, 1, 0)], T[(0, 0, 1)]], dtype=float)
            size = np.sqrt(max(np.trace(np.asarray(T.I, dtype=float)), 0.0) / max(m, 1e-300))
            if np.any(np.abs(first) > 1e-9 * m * max(size, 1e-300)):
                raise F2BPInputError(
                    f"{name}: centre of mass not at the origin (first moments / mass = "
                    f"{(first / m).tolist()}); shift the body to its centre of mass first"
                )
            tens[name] = (m, np.asarray(T.I, dtype=float),
                          None if order < 3 else np.asarray(T.vector(range(3, order + 1))))
        (m1, I1, t1), (m2, I2, t2) = tens["T1"], tens["T2"]
        return cls(G=G, m1=m1, m2=m2, I1=I1, I2=I2, order=order, T1=t1, T2=t2)

    @property
    def vector(self) -> np.ndarray:
        """The parameter vector ``p`` (read-only, length ``nparams(order)``)."""
        return self._vector

    @property
    def nparams(self) -> int:
        return self._vector.size

    @property
    def m(self) -> float:
        """Reduced mass m1 m2 / (m1 + m2)."""
        return self.m1 * self.m2 / (self.m1 + self.m2)

    @property
    def M(self) -> float:
        """Total mass m1 + m2."""
        return self.m1 + self.m2

    @property
    def I1_inv(self) -> np.ndarray:
        """Inverse inertia tensor of body 1 (read-only view into :attr:`vector`)."""
        return self._vector[_I1_INV].reshape(3, 3)

    @property
    def I2_inv(self) -> np.ndarray:
        """Inverse inertia tensor of body 2 (read-only view into :attr:`vector`)."""
        return self._vector[_I2_INV].reshape(3, 3)

    def __repr__(self) -> str:
        def fmt(mat: np.ndarray) -> str:
            if np.count_nonzero(mat - np.diag(np.diag(mat))) == 0:
                return repr(tuple(float(x) for x in np.diag(mat)))
            return repr(mat.tolist())

        return (
            f"Params(G={self.G!r}, m1={self.m1!r}, m2={self.m2!r}, I1={fmt(self.I1)}, "
            f"I2={fmt(self.I2)}, order={self.order})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Params):
            return NotImplemented
        return self.order == other.order and np.array_equal(self._vector, other._vector)

    def __hash__(self) -> int:
        return hash((self.order, self._vector.tobytes()))
