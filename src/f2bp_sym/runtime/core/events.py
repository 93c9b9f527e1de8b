"""Events of an integration: what the steppers look for, and what they found.

An :class:`Event` is a zero crossing of a function ``g`` of the state (or of time), located by
the stepper on its own interpolant (DOP853 and GBS: their dense output; RK4 and splitting:
bisection by re-stepping), see ``csrc/f2bp_integrators.h``:

``"separation"``       g = |Gamma| - value (collision: falling through a floor; escape: rising)
``"radial_velocity"``  g = Gamma . P = m |Gamma| d|Gamma|/dt, since P = m (Gammadot + Omega1 x
                       Gamma) and Gamma . (Omega1 x Gamma) = 0: rising through zero at periapsis,
                       falling at apoapsis
``"half_plane"``       g = normal . r with r = R1 Gamma the inertial separation vector, counted
                       only where inplane . r > 0 (needs the attitude R1: ``attitude=True``);
                       one crossing per sidereal orbit
``"time"``             g = t - value

``direction`` selects rising (+1), falling (-1) or both (0) crossings; a ``terminal`` event
stops the integration at the event time.  The found events are :class:`EventRecord`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ... import contract
from .errors import F2BPInputError

__all__ = ["Event", "EventRecord"]


def _unit_vector(name: str, value: Any) -> tuple[float, float, float]:
    try:
        v = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise F2BPInputError(f"{name} must be a 3-vector, got {value!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise F2BPInputError(f"{name} must be a finite 3-vector, got {value!r}")
    norm = float(np.linalg.norm(v))
    if not norm > 0.0:
        raise F2BPInputError(f"{name} must be non-zero, got {value!r}")
    return tuple(float(x) for x in v / norm)


@dataclass(frozen=True)
class Event:
    """A zero crossing to look for during an integration (see the module docstring).

    Prefer the constructors :meth:`separation`, :meth:`periapsis`, :meth:`apoapsis`,
    :meth:`radial_velocity`, :meth:`half_plane` and :meth:`time`.  ``name`` labels the event in
    the records (default: ``kind``).
    """

    kind: str
    value: float = 0.0
    direction: int = 0
    terminal: bool = False
    normal: tuple[float, float, float] | None = None
    inplane: tuple[float, float, float] | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in contract.EVENT_KINDS:
            raise F2BPInputError(
                f"event kind must be one of {tuple(contract.EVENT_KINDS)}, got {self.kind!r}"
            )
        if self.direction not in (-1, 0, 1) or isinstance(self.direction, bool):
            raise F2BPInputError(
                f"event {self.kind!r}: direction must be -1, 0 or +1, got {self.direction!r}"
            )
        if not isinstance(self.terminal, bool | np.bool_):
            raise F2BPInputError(
                f"event {self.kind!r}: terminal must be True or False, got {self.terminal!r}"
            )
        try:
            value = float(self.value)
        except (TypeError, ValueError):
            raise F2BPInputError(
                f"event {self.kind!r}: value must be a number, got {self.value!r}"
            ) from None
        if not math.isfinite(value):
            raise F2BPInputError(f"event {self.kind!r}: value must be finite, got {self.value!r}")
        if self.kind == "separation" and not value > 0.0:
            raise F2BPInputError(
                f"event 'separation': value (a distance) must be > 0, got {self.value!r}"
            )
        object.__setattr__(self, "value", value)
        object.__setattr__(self, "terminal", bool(self.terminal))
        if self.kind == "half_plane":
            if self.normal is None or self.inplane is None:
                raise F2BPInputError("event 'half_plane' needs both normal and inplane vectors")
            n = np.array(_unit_vector("event 'half_plane': normal", self.normal))
            u = np.array(_unit_vector("event 'half_plane': inplane", self.inplane))
            u = u - float(n @ u) * n  # the in-plane direction, made orthogonal to the normal
            if not float(np.linalg.norm(u)) > 1e-8:
                raise F2BPInputError(
                    "event 'half_plane': inplane must not be parallel to normal, got "
                    f"normal={self.normal!r}, inplane={self.inplane!r}"
                )
            object.__setattr__(self, "normal", tuple(float(x) for x in n))
            object.__setattr__(self, "inplane", _unit_vector("inplane", u))
        elif self.normal is not None or self.inplane is not None:
            raise F2BPInputError(f"event {self.kind!r} takes no normal/inplane vectors")
        if not self.name:
            object.__setattr__(self, "name", self.kind)

    @property
    def needs_attitude(self) -> bool:
        """True when g reads body 1's inertial attitude R1."""
        return self.kind == "half_plane"

    @classmethod
    def separation(cls, value: float, *, direction: int = 0, terminal: bool = False,
                   name: str = "") -> Event:
        """|Gamma| crossing ``value`` (direction -1: falling below it, +1: rising above)."""
        return cls("separation", value, direction, terminal, name=name)

    @classmethod
    def radial_velocity(cls, *, direction: int = 0, terminal: bool = False,
                        name: str = "") -> Event:
        """d|Gamma|/dt = 0: periapsis (direction +1) and apoapsis (-1)."""
        return cls("radial_velocity", 0.0, direction, terminal, name=name)

    @classmethod
    def periapsis(cls, *, terminal: bool = False, name: str = "periapsis") -> Event:
        """Closest approach: d|Gamma|/dt rising through zero."""
        return cls("radial_velocity", 0.0, +1, terminal, name=name)

    @classmethod
    def apoapsis(cls, *, terminal: bool = False, name: str = "apoapsis") -> Event:
        """Farthest point: d|Gamma|/dt falling through zero."""
        return cls("radial_velocity", 0.0, -1, terminal, name=name)

    @classmethod
    def half_plane(cls, normal: Any, inplane: Any, *, direction: int = 1,
                   terminal: bool = False, name: str = "") -> Event:
        """The inertial separation vector r = R1 Gamma crossing the half-plane
        {normal . r = 0, inplane . r > 0} (direction +1: towards +normal)."""
        return cls("half_plane", 0.0, direction, terminal, tuple(normal), tuple(inplane), name)

    @classmethod
    def time(cls, t: float, *, terminal: bool = False, name: str = "") -> Event:
        """The time ``t``."""
        return cls("time", t, 1, terminal, name=name)


@dataclass(frozen=True)
class EventRecord:
    """An event found: time ``t``, state ``z`` (21) there, ``kind`` and ``name`` of the
    :class:`Event`, its ``index`` in the integrator's event list, the crossing ``direction``
    (+1 rising, -1 falling), and ``R1`` (3x3) when the attitude is integrated."""

    t: float
    z: np.ndarray = field(repr=False)
    kind: str
    name: str
    index: int
    direction: int
    terminal: bool
    R1: np.ndarray | None = field(default=None, repr=False)
