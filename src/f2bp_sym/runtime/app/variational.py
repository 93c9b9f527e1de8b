"""The ``--stm`` and ``--sensitivities`` options of ``f2bp simulate``: the state-transition
matrix ``Phi(t) = dz(t)/dz0`` and the parameter sensitivities ``S(t) = dz(t)/dq`` integrated
with the state in the C loop (:class:`~f2bp_sym.Integrator` with ``variational=True``), and
what the command prints of them (docs/analysis.md, "Variational equations").

What a scenario with these options may not have, refused with the table's name: ``[[impact]]``
tables (the impact map's own Jacobian is not part of the variational flow, so Phi would restart
at each impact), ``[tides]`` and ``[sun]`` (the variational equations are those of the
conservative isolated pair).  The attitude reconstruction is switched off (the variational state
is ``[z, Phi, S]``, without R1), with a notice.
"""

from __future__ import annotations

import argparse
import math
import re
from typing import TYPE_CHECKING, Any

import numpy as np

from ... import contract
from ..core.errors import F2BPInputError

if TYPE_CHECKING:  # pragma: no cover
    from ..core.solution import Solution
    from .scenario import Scenario

__all__ = ["sensitivity_names", "separation_sensitivities", "variational_kwargs",
           "variational_report"]


def sensitivity_names(text: str) -> tuple[str, ...]:
    """The argument type of ``--sensitivities``: comma-separated parameter names (``m2,I2``;
    checked against the scenario's order when the run starts)."""
    names = tuple(s.strip() for s in re.split(r",(?![^\[]*\])", text))  # I2[0,1] is one
    if not names or any(not s for s in names):
        raise argparse.ArgumentTypeError(
            f"expected comma-separated parameter names such as 'm2,I2', got {text!r}")
    return names


def variational_kwargs(scen: Scenario, kwargs: dict[str, Any], stm: bool,
                       sensitivities: tuple[str, ...] | None) -> tuple[dict[str, Any], list[str]]:
    """``(kwargs, notices)``: the simulate keyword arguments of ``scen`` with the variational
    equations switched on when ``stm`` or ``sensitivities`` asks for them (unchanged
    otherwise), and the notices to print."""
    if not stm and not sensitivities:
        return kwargs, []
    from ..core.integrator import VARIATIONAL_METHODS  # noqa: PLC0415 - the core, when run
    opt = "--sensitivities" if sensitivities else "--stm"
    for present, table in ((bool(scen.impacts), "[[impact]]"), (scen.tides is not None,
                           "[tides]"), (scen.sun is not None, "[sun]")):
        if present:
            raise F2BPInputError(
                f"{opt}: scenario {scen.name!r} has a {table} table; the state-transition "
                "matrix is integrated for the conservative isolated pair only (remove the "
                "table, or integrate the phases as separate runs)")
    method = kwargs.get("method")
    if method not in VARIATIONAL_METHODS:
        raise F2BPInputError(f"{opt}: integrator.method = {method!r} cannot integrate the "
                             f"variational equations; use one of {VARIATIONAL_METHODS} "
                             "(--method)")
    if kwargs.get("backend", "c") != "c":
        raise F2BPInputError(f"{opt}: integrator.backend = {kwargs.get('backend')!r}; the "
                             "variational equations run in the C loop (--backend c)")
    out = dict(kwargs, variational=True)
    notices = []
    if out.get("reconstruct"):
        out["reconstruct"] = False
        notices.append(f"{opt}: body 1's attitude R1 is not integrated in this run (the "
                       "variational state is [z, Phi]): no inertial positions")
    if sensitivities:
        out["sensitivities"] = tuple(sensitivities)
    return out, notices


def separation_sensitivities(sol: Solution) -> dict[str, tuple[float, float]]:
    """For each sensitivity column q of ``sol``: ``(d|Gamma|/dq, (q/|Gamma|) d|Gamma|/dq)`` at
    the last output, the final separation's derivative in q and its logarithmic (relative)
    form, from ``d|Gamma|/dq = (Gamma/|Gamma|) . dGamma/dq`` (a row block of S)."""
    if sol.sensitivities is None or not len(sol.t):
        return {}
    from ..core.backends import resolve_params  # noqa: PLC0415 - the core, when run
    order, vec = resolve_params(sol.params)
    table = contract.sensitivity_parameters(order)
    g = np.asarray(sol.z[-1, contract.GAMMA], dtype=np.float64)
    r = float(np.linalg.norm(g))
    dg = np.asarray(sol.sensitivities[-1, contract.GAMMA, :], dtype=np.float64)
    d = (g / r) @ dg
    out = {}
    for k, name in enumerate(sol.sensitivity_names):
        q = float(np.asarray(vec)[table[name]])
        out[name] = (float(d[k]), float(q * d[k] / r))
    return out


def variational_report(sol: Solution, time_unit: str, length_unit: str) -> list[str]:
    """The lines ``f2bp simulate --stm`` prints: the chaos indicators at the last output and,
    with sensitivities, the final separation's derivative in each parameter."""
    if sol.stm is None or len(sol.t) < 2:
        return []
    fli = sol.fli
    ftle = sol.ftle
    lines = [f"state-transition matrix: fast Lyapunov indicator {fli[-1]:.4g} at the end "
             f"(ln of the largest singular value of the block-scaled Phi); finite-time Lyapunov "
             f"exponent {ftle[-1]:.4g} per {time_unit}"
             + (f" (e-folding time {1.0 / ftle[-1]:.4g} {time_unit})"
                if math.isfinite(ftle[-1]) and ftle[-1] > 0 else "")]
    for name, (d, rel) in separation_sensitivities(sol).items():
        lines.append(f"  d|Gamma|/d{name} = {d:.6g} {length_unit} per unit of {name}; "
                     f"(q/|Gamma|) d|Gamma|/dq = {rel:.6g}")
    return lines
