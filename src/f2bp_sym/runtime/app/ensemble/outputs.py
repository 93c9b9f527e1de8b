"""One sample's run and its summary quantities (NumPy only: what a task computes).

Per sample: the scenario of the sample (:meth:`Ensemble.scenario`), integrated like
``f2bp simulate`` (its ``[[impact]]`` tables applied, :func:`~..impacts.run_scenario`), then

* ``status``: :data:`STATUS_CODES` (the integrator's status, or ``invalid_input`` when the
  sample's values are not a valid scenario, ``error`` for any other exception);
* ``period_before``, ``period_after``, ``period_change``: the sidereal periods around the first
  impact and their difference (:func:`~..impacts.period_change`; time units of the scenario;
  NaN without an impact or without complete orbits on both sides);
* ``final_a``, ``final_e``, ``final_i``: osculating elements at the last output
  (:func:`~...core.orbit.orbit_elements`, inertial frame when R1 is integrated);
* ``libration_amplitude``: half the peak-to-peak range of body 2's libration angle after the last
  impact (over the whole run without one), radians (:func:`~...core.orbit.libration_summary`);
* ``energy_drift``: ``max |H(t) - H(t0)| / |H(t0)|`` over the outputs (``Solution.diagnostics``;
  impacts change H, so with impacts it holds the change they make too);
* ``t_reached``, ``nsteps``.

Any failure of one sample is recorded in its status and NaN values, never raised.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .... import contract
from ...core.errors import F2BPInputError
from ...core.orbit import libration_angle, libration_summary, orbit_elements
from ...core.solution import Solution
from ..impacts import AppliedImpact, period_change, run_scenario
from .batchrun import run_samples as batched_runs
from .spec import Ensemble

__all__ = ["FLOAT_OUTPUTS", "STATUS_CODES", "STATUS_NAMES", "PENDING", "SampleResult",
           "run_chunk_arrays", "run_sample", "run_samples", "summarise"]

#: per-sample status codes: the integrator's (``contract.STATUS_CODES``) and the ensemble's own
STATUS_CODES: dict[str, int] = {**contract.STATUS_CODES, "interrupted": 90, "invalid_input": 100,
                                "error": 101}
STATUS_NAMES: dict[int, str] = {v: k for k, v in STATUS_CODES.items()}
#: the fill value of ``status``: a sample not yet computed
PENDING = -1

#: the float summary outputs, name -> (long name, unit kind)
FLOAT_OUTPUTS: dict[str, tuple[str, str]] = {
    "period_before": ("sidereal period before the first impact", "time"),
    "period_after": ("sidereal period after the first impact", "time"),
    "period_change": ("period_after - period_before", "time"),
    "final_a": ("osculating semi-major axis at the last output", "length"),
    "final_e": ("osculating eccentricity at the last output", "1"),
    "final_i": ("osculating inclination at the last output", "rad"),
    "libration_amplitude": ("body 2 libration amplitude after the last impact", "rad"),
    "energy_drift": ("max relative energy change over the outputs", "1"),
    "t_reached": ("time reached by the integrator", "time"),
}


class SampleResult(dict):
    """``{output name: value}`` of one sample, plus ``status`` (int), ``nsteps`` (int) and,
    when trajectories are kept, ``t`` (n,) and ``z`` (n, 21)."""


def _nan_result(code: int) -> SampleResult:
    out = SampleResult({k: np.nan for k in FLOAT_OUTPUTS})
    out["status"], out["nsteps"] = code, 0
    return out


def run_sample(ens: Ensemble, i: int) -> SampleResult:
    """Integrate sample ``i`` and summarise it (module docstring); never raises for a failure
    of the sample itself (its status says what happened)."""
    try:
        scen = ens.scenario(i)
        z0, params, t_eval, kwargs = scen.build()
    except F2BPInputError:
        return _nan_result(STATUS_CODES["invalid_input"])
    try:
        sol, applied = run_scenario(scen, z0, params, t_eval, kwargs)
    except F2BPInputError:
        return _nan_result(STATUS_CODES["invalid_input"])
    except (ArithmeticError, ValueError, RuntimeError):
        return _nan_result(STATUS_CODES["error"])
    return summarise(ens, sol, applied, params)


def summarise(ens: Ensemble, sol: Solution, applied: Sequence[AppliedImpact],
              params: Any) -> SampleResult:
    """The summary quantities of one sample's joined run (module docstring)."""
    out = _nan_result(STATUS_CODES.get(sol.status, STATUS_CODES["error"]))
    out["nsteps"] = int(sol.nsteps)
    out["t_reached"] = float(sol.t_reached)
    with np.errstate(all="ignore"):
        if applied:
            t_next = applied[1].t if len(applied) > 1 else None
            pc = period_change(sol, applied[0], params, t_next)
            out["period_before"], out["period_after"] = pc.before, pc.after
            out["period_change"] = pc.change
        if sol.t.size:
            y = sol.z[-1] if sol.R1 is None else np.concatenate([sol.z[-1], sol.R1[-1].ravel()])
            el = orbit_elements(y, params)
            out["final_a"], out["final_e"], out["final_i"] = (float(el.a), float(el.e),
                                                              float(el.i))
            drift = sol.energy_rel_error  # Solution.diagnostics' energy_rel_drift alone
            out["energy_drift"] = float(np.max(np.abs(drift))) if drift.size else np.nan
            keep = sol.t >= (applied[-1].t if applied else sol.t[0])
            if keep.sum() >= 3:
                lib = libration_summary(sol.t[keep], libration_angle(sol.z[keep]))
                out["libration_amplitude"] = float(lib.amplitude)
        if ens.trajectory_every:
            out["t"] = sol.t[:: ens.trajectory_every]
            out["z"] = sol.z[:: ens.trajectory_every]
    return out


def run_samples(ens: Ensemble, indices: Sequence[int], batch: bool = True
                ) -> list[SampleResult]:
    """:func:`run_sample` of each of ``indices``; with ``batch`` the samples the batched C
    stepping takes (:func:`~.batchrun.run_samples`) are integrated together, the same
    bytes, and the others one by one."""
    runs = batched_runs(ens, indices) if batch else [None] * len(indices)
    out = []
    for i, run in zip(indices, runs, strict=True):
        if run is None:
            out.append(run_sample(ens, i))
        elif run.failure is not None:
            out.append(_nan_result(STATUS_CODES[run.failure]))
        else:
            out.append(summarise(ens, run.sol, run.applied, run.params))
    return out


def run_chunk_arrays(ens: Ensemble, k: int, n_times: int = 0, batch: bool = True
                     ) -> dict[str, np.ndarray]:
    """Chunk ``k``'s samples (:func:`run_samples`; ``batch=False``: one after the other, the
    reference): ``{variable name: array}`` with the sample axis first (``sample``, ``status``,
    the varied inputs, :data:`FLOAT_OUTPUTS`, ``nsteps``; ``t`` and ``z`` padded with NaN to
    ``n_times`` when trajectories are kept)."""
    idx = ens.chunk_range(k)
    n = len(idx)
    arrays: dict[str, np.ndarray] = {
        "sample": np.asarray(idx, dtype=np.int64),
        "status": np.empty(n, dtype=np.int16),
        "nsteps": np.empty(n, dtype=np.int64),
    }
    for name in FLOAT_OUTPUTS:
        arrays[name] = np.empty(n)
    inputs = [ens.sample(i) for i in idx]
    for v in ens.variables:
        arrays[v.path] = np.asarray([s[v.path] for s in inputs], dtype=v.dtype)
    if ens.trajectory_every:
        arrays["t"] = np.full((n, n_times), np.nan)
        arrays["z"] = np.full((n, n_times, contract.NSTATE), np.nan)
    for j, res in enumerate(run_samples(ens, list(idx), batch=batch)):
        arrays["status"][j] = res["status"]
        arrays["nsteps"][j] = res["nsteps"]
        for name in FLOAT_OUTPUTS:
            arrays[name][j] = res[name]
        if ens.trajectory_every and "t" in res:
            m = min(n_times, len(res["t"]))
            arrays["t"][j, :m] = res["t"][:m]
            arrays["z"][j, :m] = res["z"][:m]
    return arrays
