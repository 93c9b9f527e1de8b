"""f2bp-sym: the full two-body problem, derived symbolically and integrated numerically.

The public runtime API (importing this package never imports SymPy; the C code is compiled on
first use and cached)::

    from f2bp_sym import Params, rhs, energy, casimir, potential, velocities, simulate, METHODS
    p = Params(G=6.674e-11, m1=..., m2=..., I1=(A1, B1, C1), I2=(A2, B2, C2), order=2)
    sol = simulate(z0, p, t_eval, method="dop853", rtol=1e-12, atol=1e-12)

    integ = Integrator(z0, p, "dop853", rtol=1e-12, atol=1e-12, events=[Event.periapsis()])
    integ.propagate_until(t1); integ.z = z_after_impulse; sol = integ.propagate_grid(t_eval)

See docs/architecture.md for the state vector z (21), the parameter vector p and
:mod:`f2bp_sym.contract` for their layout in code.

``Params`` is an immutable value (``p.replace(m1=...)`` for a changed copy); with
``radii=(r1, r2)`` (bounding radii) the integrators warn (:class:`F2BPExpansionWarning`) where the
bodies come closer than ``r1 + r2``, or stop there with ``min_separation="radii"``.

Start-up is kept cheap: ``Params`` and the errors are imported with the package, the
integrators (``Integrator``, ``simulate``, ``Event``, ``Solution``), the backends and the shape
tools (``InertiaIntegrals``, ``inertia_integrals``) on first use (PEP 562 module
``__getattr__``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .runtime.core.errors import F2BPExpansionWarning, F2BPInputError
from .runtime.core.params import Params

if TYPE_CHECKING:  # pragma: no cover - imported lazily at run time (see __getattr__)
    import numpy as np

    from .contract import METHODS
    from .runtime.analysis.equilibria import relative_equilibrium
    from .runtime.analysis.family import equilibrium_family
    from .runtime.analysis.linearisation import linearise
    from .runtime.bodies.shapes import InertiaIntegrals, inertia_integrals
    from .runtime.core.batch import BatchSolution, simulate_batch
    from .runtime.core.events import Event, EventRecord
    from .runtime.core.impact import kinetic_impact
    from .runtime.core.integrator import Integrator, simulate
    from .runtime.core.orbit import orbit_elements
    from .runtime.core.solution import Solution
    from .runtime.core.sun import Sun
    from .runtime.core.tides import Tides, tidal_rhs

__all__ = [
    "METHODS",
    "Event",
    "EventRecord",
    "F2BPExpansionWarning",
    "F2BPInputError",
    "Integrator",
    "InertiaIntegrals",
    "inertia_integrals",
    "Params",
    "Solution",
    "Sun",
    "casimir",
    "energy",
    "equilibrium_family",
    "jacobian",
    "kinetic_impact",
    "linearise",
    "orbit_elements",
    "potential",
    "relative_equilibrium",
    "rhs",
    "simulate",
    "simulate_batch",
    "BatchSolution",
    "Tides",
    "tidal_rhs",
    "velocities",
]

__version__ = "0.1.0"

#: public names imported from their module on first access
_LAZY = {
    "METHODS": "f2bp_sym.contract",
    "Event": "f2bp_sym.runtime.core.events",
    "EventRecord": "f2bp_sym.runtime.core.events",
    "Integrator": "f2bp_sym.runtime.core.integrator",
    "simulate": "f2bp_sym.runtime.core.integrator",
    "simulate_batch": "f2bp_sym.runtime.core.batch",
    "BatchSolution": "f2bp_sym.runtime.core.batch",
    "Solution": "f2bp_sym.runtime.core.solution",
    "InertiaIntegrals": "f2bp_sym.runtime.bodies.shapes",
    "inertia_integrals": "f2bp_sym.runtime.bodies.shapes",
    "relative_equilibrium": "f2bp_sym.runtime.analysis.equilibria",
    "equilibrium_family": "f2bp_sym.runtime.analysis.family",
    "linearise": "f2bp_sym.runtime.analysis.linearisation",
    "kinetic_impact": "f2bp_sym.runtime.core.impact",
    "orbit_elements": "f2bp_sym.runtime.core.orbit",
    "Tides": "f2bp_sym.runtime.core.tides",
    "tidal_rhs": "f2bp_sym.runtime.core.tides",
    "Sun": "f2bp_sym.runtime.core.sun",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib  # noqa: PLC0415

    mod = importlib.import_module(module)
    value = getattr(mod, name)
    globals()[name] = value  # later look-ups do not come here again
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


def _evaluate(name: str, z: Any, p: Any, backend: str) -> np.ndarray:
    # first call: import the backends, then call their evaluate directly from now on
    global _evaluate
    from .runtime.core.backends import evaluate  # noqa: PLC0415

    _evaluate = evaluate
    return evaluate(name, z, p, backend)


def rhs(z: Any, p: Any, backend: str = "c") -> np.ndarray:
    """zdot = {z, H}: shape (21,) for z (21,), (n, 21) for z (n, 21)."""
    return _evaluate("rhs", z, p, backend)


def jacobian(z: Any, p: Any, backend: str = "c") -> np.ndarray:
    """d zdot / d z: shape (21, 21) or (n, 21, 21)."""
    return _evaluate("jacobian", z, p, backend)


def energy(z: Any, p: Any, backend: str = "c") -> np.ndarray:
    """The Hamiltonian H: shape () or (n,)."""
    return _evaluate("energy", z, p, backend)


def casimir(z: Any, p: Any, backend: str = "c") -> np.ndarray:
    """The Casimir |Pi1 + R Pi2|^2: shape () or (n,)."""
    return _evaluate("casimir", z, p, backend)


def potential(z: Any, p: Any, backend: str = "c") -> np.ndarray:
    """[V, dV/dGamma (3), dV/dR (9), {Pi1, V} (3), {Pi2, V} (3)]: shape (19,) or (n, 19)."""
    return _evaluate("potential", z, p, backend)


def velocities(z: Any, p: Any, backend: str = "c") -> np.ndarray:
    """[Omega1 (3), Omega2 (3), Gammadot (3)]: shape (9,) or (n, 9)."""
    return _evaluate("velocities", z, p, backend)
