"""Truncated power series ("jets") in plain Python: an oracle for Taylor coefficients.

A :class:`Jet` holds the coefficients ``a_0 .. a_{n-1}`` of ``a(h) = sum_k a_k h^k`` modulo
``h^n`` (floats, or ``mpmath.mpf`` for a higher-precision reference). Arithmetic follows the
definitions of power-series algebra (Cauchy product; quotient and power from
``b * c = a`` and ``a * c' = alpha * a' * c``, see D. E. Knuth, *The Art of Computer
Programming* vol. 2, sec. 4.7), written independently of the generated recurrences.

:func:`taylor_coefficients` feeds jets through the *text* of a generated NumPy right-hand side
(its statements executed with a small NumPy stand-in whose ``zeros`` gives object arrays and
whose ``sqrt`` takes jets) and builds the Taylor coefficients of the solution of
``zdot = f(z)`` by Picard iteration: ``z^{[k+1]} = f(z)^{[k]} / (k + 1)``, one new
coefficient per pass (f evaluated on the jet of z truncated to k + 1 terms).
"""

from __future__ import annotations

import inspect
import math
import textwrap
from collections.abc import Callable, Sequence
from fractions import Fraction
from typing import Any

import numpy as np

__all__ = ["Jet", "jet_function", "taylor_coefficients"]


class Jet:
    """A truncated power series with ``n`` coefficients."""

    __array_priority__ = 1000

    def __init__(self, coeffs: Sequence[Any]):
        self.c = list(coeffs)

    @property
    def n(self) -> int:
        return len(self.c)

    def _lift(self, other: Any) -> Jet:
        if isinstance(other, Jet):
            if other.n != self.n:
                raise ValueError(f"jets of lengths {self.n} and {other.n}")
            return other
        zero = self.c[0] * 0
        return Jet([other + zero] + [zero] * (self.n - 1))

    def __add__(self, other: Any) -> Jet:
        o = self._lift(other)
        return Jet([a + b for a, b in zip(self.c, o.c, strict=True)])

    __radd__ = __add__

    def __neg__(self) -> Jet:
        return Jet([-a for a in self.c])

    def __pos__(self) -> Jet:
        return self

    def __sub__(self, other: Any) -> Jet:
        return self + (-self._lift(other))

    def __rsub__(self, other: Any) -> Jet:
        return self._lift(other) - self

    def __mul__(self, other: Any) -> Jet:
        if not isinstance(other, Jet):
            return Jet([a * other for a in self.c])
        o = self._lift(other)
        return Jet([sum(self.c[j] * o.c[k - j] for j in range(k + 1)) for k in range(self.n)])

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> Jet:
        if not isinstance(other, Jet):
            return Jet([a / other for a in self.c])
        b = self._lift(other)
        q: list[Any] = []
        for k in range(self.n):  # a = b q, solved for q_k
            q.append((self.c[k] - sum(b.c[k - j] * q[j] for j in range(k))) / b.c[0])
        return Jet(q)

    def __rtruediv__(self, other: Any) -> Jet:
        return self._lift(other) / self

    def __pow__(self, alpha: Any) -> Jet:
        if isinstance(alpha, int) and alpha >= 0:
            out = self._lift(1)
            for _ in range(alpha):
                out = out * self
            return out
        a = Fraction(alpha).limit_denominator(1000)
        if a == int(a) and a < 0:
            return 1 / self ** (-int(a))
        if a.denominator != 2:
            raise ValueError(f"Jet power: only integer and half-integer exponents, got {alpha}")
        return (1 / self.sqrt() if a < 0 else self.sqrt()) ** abs(a.numerator)

    def sqrt(self) -> Jet:
        """The series s with s * s = self (s_0 = sqrt(a_0) > 0)."""
        a0 = self.c[0]
        s0 = a0.sqrt() if hasattr(a0, "sqrt") else (
            math.sqrt(a0) if isinstance(a0, float) else type(a0)(a0) ** 0.5)
        s = [s0]
        for k in range(1, self.n):  # a_k = sum_j s_j s_{k-j}
            s.append((self.c[k] - sum(s[j] * s[k - j] for j in range(1, k))) / (2 * s0))
        return Jet(s)


class _JetNumpy:
    """The part of NumPy the generated right-hand sides call, for object arrays of jets."""

    ndarray = np.ndarray

    @staticmethod
    def zeros(shape: tuple[int, ...]) -> np.ndarray:
        return np.zeros(shape, dtype=object)

    @staticmethod
    def sqrt(x: Any) -> Any:
        return x.sqrt() if isinstance(x, Jet) else math.sqrt(x)


class _Vector:
    """One state of jets, indexed as the generated code indexes: ``z[..., i]``."""

    def __init__(self, items: Sequence[Any]):
        self.items = list(items)
        self.shape = (len(self.items),)

    def __getitem__(self, key: Any) -> Any:
        if isinstance(key, tuple) and len(key) == 2 and key[0] is Ellipsis:
            key = key[1]
        return self.items[key]


def _passthrough(z: Any, p: Any, nin: int) -> tuple[Any, Any]:
    return _Vector(z), _Vector(p)


def jet_function(func: Callable[..., Any]) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The generated NumPy function ``func`` re-executed from its source text with jets:
    ``np`` is :class:`_JetNumpy` and the inputs are taken as given (object arrays)."""
    src = textwrap.dedent(inspect.getsource(func))
    namespace: dict[str, Any] = {"np": _JetNumpy, "_inputs": _passthrough}
    exec(compile(src, f"<jets:{func.__name__}>", "exec"), namespace)
    return namespace[func.__name__]


def taylor_coefficients(func: Callable[..., Any], z: Sequence[Any], p: Sequence[float],
                        order: int, zero: Any = 0.0) -> np.ndarray:
    """Normalised Taylor coefficients ``out[k, i] = z_i^{[k]}``, k = 0..order, of the solution
    of ``zdot = func(z, p)`` through ``z`` (generated NumPy ``func``; Picard iteration on jets;
    coefficients of the type of ``zero + z_i``: float, or mpmath.mpf for high precision)."""
    f = jet_function(func)
    n = len(z)
    coef = [[zero + zi for zi in z]]
    for k in range(order):
        jets = np.empty(n, dtype=object)
        for i in range(n):
            jets[i] = Jet([coef[j][i] for j in range(k + 1)])
        zdot = f(jets, p)
        coef.append([(zdot[i].c[k] if isinstance(zdot[i], Jet) else (zdot[i] if k == 0 else 0))
                     / (k + 1) for i in range(n)])
    return np.array(coef, dtype=object)
