"""Machine-readable output of the derivation: ``generated/expressions_oN.json``.

For every order N the file holds a straight-line program (``program``: ordered
``[name, srepr]`` assignments over the state, the parameters and earlier names): the potential
program of :mod:`.potential_program`, then the gradient of the Hamiltonian ``Hz_l = dH/dz_l``.
The contract's functions from :mod:`.generic_potential` (``rhs``, ``jacobian``, ``energy``,
``casimir``, ``potential``, ``velocities``) read the state, the parameters and the program's
names (``Vz``, ``Vz_a``, ``Vzz_a_b``, ``Hz_l``). ``state`` lists the 36 input names
``x = [z, R1, dp, r_imp]`` (the attitude-augmented state ``y = [z, R1]``, then the impulse
read by ``impact``, :mod:`.impact`); each function reads the first ``nin`` of them
(:data:`f2bp_sym.contract.FUNCTIONS`). ``params`` also lists the tide parameters at indices
``nparams ..`` (the block appended to p that only ``rhs_tidal`` reads, :mod:`.tides`).
``calls`` names, per function, the functions whose outputs it reads as symbols
``<function>__<k>`` (``rhs_attitude``: :mod:`.attitude`).
``inputs`` names the inputs of the functions that do not read a prefix of ``state``
(``rhs_solar`` and ``energy_solar``: ``y = [z, R1, rb, vb, GMsun]``, :mod:`.solar`).
The gradients and Hessians of energy and Casimir and the dense parameter Jacobian
``dzdot_dp`` (21 x nparams) come from :mod:`.sensitivity`; the latter reads the program's
forward-mode derivative statements ``d_<s>__<q>`` / ``t_<s>__<q>``, appended to the program.
Expressions are written in ``sympy.srepr`` form over real symbols (docs/architecture.md). The
file is deterministic.
"""

from __future__ import annotations

import json
from pathlib import Path

import sympy as sp

from .. import contract
from ..definitions import state as s
from .attitude import ATTITUDE_CALLS, attitude_rhs, call_symbol
from .generic_potential import GenericSystem, derive_generic, hamiltonian_gradient_symbol
from .impact import impact_outputs
from .potential_program import potential_program
from .sensitivity import casimir_hessian, energy_hessian, param_jacobian
from .solar import ENERGY_SOLAR_CALLS, SOLAR_CALLS, SOLAR_INPUTS, energy_solar_outputs, solar_rhs
from .tides import TIDAL_CALLS, tidal_rhs, tide_param_index, verify_tides


def _energy_gradient(g: GenericSystem) -> list[sp.Expr]:
    """``dH/dz_l``: the program's ``Hz_l`` (0 where H does not depend on z_l)."""
    defined = {sym for sym, _ in g.gradient_statements}
    return [hamiltonian_gradient_symbol(l) if hamiltonian_gradient_symbol(l) in defined
            else sp.Integer(0) for l in range(len(s.Z))]


def function_table(g: GenericSystem) -> dict[str, list[sp.Expr]]:
    """The outputs the code generator emits, by function name (contract order)."""
    return {
        "rhs": list(g.rhs),
        "jacobian": list(g.jacobian),
        "energy": [g.H],
        "casimir": [g.C],
        "potential": g.potential_outputs(),
        "velocities": g.velocity_outputs(),
        "rhs_attitude": attitude_rhs(),
        "impact": impact_outputs(g),
        "rhs_tidal": _checked_tidal_rhs(g),
        "rhs_solar": solar_rhs(),
        "energy_solar": energy_solar_outputs(),
        "energy_gradient": _energy_gradient(g),
        "energy_hessian": energy_hessian(g),
        "casimir_gradient": [sp.diff(g.C, z) for z in s.Z],
        "casimir_hessian": casimir_hessian(g),
    }


def _checked_tidal_rhs(g: GenericSystem) -> list[sp.Expr]:
    """``rhs_tidal`` (:mod:`.tides`), after its identities are checked."""
    verify_tides(g)
    return tidal_rhs()


#: the dense parameter Jacobian (21 x nparams(order), :mod:`.sensitivity`), read by the
#: generated ``param_jacobian`` and ``rhs_sensitivity``
PARAM_JACOBIAN_DENSE = contract.DENSE_PARAM_JACOBIAN


#: functions that read the outputs of other functions (:func:`.attitude.call_symbol`)
CALLS: dict[str, tuple[str, ...]] = {"rhs_attitude": ATTITUDE_CALLS, "rhs_tidal": TIDAL_CALLS,
                                     "rhs_solar": SOLAR_CALLS,
                                     "energy_solar": ENERGY_SOLAR_CALLS}
#: functions whose inputs are not the first ``nin`` names of ``state``
INPUTS: dict[str, list[sp.Symbol]] = {"rhs_solar": SOLAR_INPUTS, "energy_solar": SOLAR_INPUTS}


def program_statements(order: int) -> list[tuple[sp.Symbol, sp.Expr]]:
    """The potential program of ``order`` followed by the Hamiltonian gradient ``Hz_l``."""
    return list(potential_program(order).statements) + list(
        derive_generic().gradient_statements)


def _check_closed(statements: list[tuple[sp.Symbol, sp.Expr]],
                  funcs: dict[str, list[sp.Expr]], order: int) -> None:
    layout = s.param_layout(order)
    known = set(layout.index) | set(s.Z)
    nin = {name: contract.FUNCTIONS[name].nin if name in contract.FUNCTIONS else contract.NSTATE
           for name in funcs}
    calls = {name: {call_symbol(c, k) for c in CALLS.get(name, ())
                    for k in range(contract.FUNCTIONS[c].nout)} for name in funcs}
    for sym, expr in statements:
        unknown = sorted(x.name for x in expr.free_symbols if x not in known)
        if unknown:
            raise RuntimeError(f"program statement {sym.name} reads undefined {unknown}")
        known.add(sym)
    for name, exprs in funcs.items():
        used = set().union(*(e.free_symbols for e in exprs))
        own = INPUTS[name] if name in INPUTS else s.X_IMPACT[: nin[name]]
        if len(own) != nin[name]:
            raise RuntimeError(f"{name} has {len(own)} inputs, the contract says {nin[name]}")
        ok = known | set(own) | calls[name]
        if name in contract.FUNCTIONS and contract.FUNCTIONS[name].p_extra:  # the tide block
            ok = ok | set(tide_param_index(order))
        unknown = sorted(x.name for x in used if x not in ok)
        if unknown:
            raise RuntimeError(f"{name} reads symbols defined nowhere: {unknown}")


def export_json(order: int, path: Path) -> Path:
    """Write the program and the functions of one order as JSON (sorted, srepr)."""
    g = derive_generic()
    prog = program_statements(order)
    funcs = function_table(g)
    extra, dense = param_jacobian(g, prog, order)
    prog = prog + extra
    funcs[PARAM_JACOBIAN_DENSE] = dense
    _check_closed(prog, funcs, order)
    layout = s.param_layout(order)
    if (layout.size != contract.nparams(order) or len(s.Z) != contract.NSTATE
            or len(s.Y) != contract.NSTATE_ATTITUDE or len(s.X_IMPACT) != contract.NIN_IMPACT):
        raise RuntimeError(f"order {order}: layout disagrees with f2bp_sym.contract")
    index = dict(layout.index) | tide_param_index(order)  # rhs_tidal reads [p, tide]
    params = [[sym.name, idx] for sym, idx in sorted(index.items(), key=lambda t: t[1])]
    doc = {
        "generator": "f2bp-sym derive/derive_all.py (f2bp_sym.derivation.export)",
        "order": order,
        "nparams": layout.size,
        "state": [x.name for x in s.X_IMPACT],
        "params": params,
        "program": [[sym.name, sp.srepr(e)] for sym, e in prog],
        "functions": {k: [sp.srepr(e) for e in v] for k, v in funcs.items()},
        "calls": {k: list(v) for k, v in CALLS.items()},
        "inputs": {k: [x.name for x in v] for k, v in INPUTS.items()},
    }
    path.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    return path
