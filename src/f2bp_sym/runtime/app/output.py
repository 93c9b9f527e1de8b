"""Run files: an atomic ``.npz`` holding a trajectory, its parameters and diagnostics.

:func:`save_run` writes, :func:`load_run` reads. The file is written to a temporary file in the
destination folder and moved into place with :func:`os.replace`, so a failed or interrupted write
never leaves a partial file (an existing file of that name is kept intact).

Contents (arrays; text as 0-d unicode arrays, dicts as JSON text)
----------------------------------------------------------------
* ``t`` (n,), ``z`` (n, 21); ``status``, ``message``, ``method``, ``backend``; ``nfev``,
  ``nsteps``, ``naccept``, ``nreject``, ``t_reached``;
* ``params_vector``, ``G``, ``m1``, ``m2``, ``I1``, ``I2`` (3, 3), ``order``; ``settings``
  (JSON: the simulate keyword arguments);
* ``scenario_text``, ``scenario_name``, ``scenario_source``, ``units`` (JSON), ``name1``,
  ``name2``, ``orbital_period``, ``semi_axes1``/``semi_axes2`` (when known);
* ``energy``, ``casimir`` (n,), ``energy_rel_error``, ``casimir_rel_error``
  (``(X - X0) / |X0|``), ``orthogonality`` (n,: max abs(R^T R - I)), ``energy_source``;
* ``diagnostics`` (JSON: ``energy_rel_drift``, ``casimir_rel_drift``, ``orthogonality_error``,
  maxima over the outputs; the solver's values when it gives them);
* ``separation`` (n,), ``omega1``, ``omega2`` (n, 3: Omega1 = I1^-1 (Pi1 - Gamma x P) in
  body-1 axes, Omega2 = I2^-1 Pi2 in body-2 axes);
* if R1 was reconstructed: ``R1`` (n, 3, 3) and the barycentric inertial positions
  ``r1_inertial``, ``r2_inertial`` (n, 3): ``r1 = -m2/(m1+m2) R1 Gamma``,
  ``r2 = m1/(m1+m2) R1 Gamma``.
"""

from __future__ import annotations

import json
import math
import os
import secrets
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_npz_atomic", "save_run", "load_run", "derived_series", "energy_order2"]


def write_npz_atomic(path: str | Path, arrays: dict[str, Any], compress: bool = True) -> Path:
    """Write ``arrays`` to ``path`` (.npz) atomically; creates the parent folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            (np.savez_compressed if compress else np.savez)(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def _rel(x: np.ndarray) -> np.ndarray:
    x0 = x[0] if len(x) else 0.0
    scale = abs(x0) if x0 != 0 else 1.0
    return (x - x0) / scale


def energy_order2(z: np.ndarray, G: float, m1: float, m2: float, I1, I2) -> np.ndarray:
    """Reduced Hamiltonian with the second-order mutual potential, for ``z`` (n, 21) (a NumPy
    fallback for the generated ``energy`` at order 2)."""
    z = np.atleast_2d(z)
    I1 = np.asarray(I1, float)
    I2 = np.asarray(I2, float)
    R = z[:, 0:9].reshape(-1, 3, 3)
    Pi1, Pi2, Gam, P = z[:, 9:12], z[:, 12:15], z[:, 15:18], z[:, 18:21]
    m = m1 * m2 / (m1 + m2)
    L1 = Pi1 - np.cross(Gam, P)
    T = (0.5 * np.einsum("ni,ni->n", P, P) / m
         + 0.5 * np.einsum("ni,ij,nj->n", L1, np.linalg.inv(I1), L1)
         + 0.5 * np.einsum("ni,ij,nj->n", Pi2, np.linalg.inv(I2), Pi2))
    r = np.linalg.norm(Gam, axis=1)
    u = Gam / r[:, None]
    I2b = np.einsum("nij,jk,nlk->nil", R, I2, R)
    X1 = np.trace(I1) - 3.0 * np.einsum("ni,ij,nj->n", u, I1, u)
    X2 = np.trace(I2) - 3.0 * np.einsum("ni,nij,nj->n", u, I2b, u)
    V = -G * m1 * m2 / r - G / (2.0 * r**3) * (m2 * X1 + m1 * X2)
    return T + V


def derived_series(z: np.ndarray, I1, I2) -> dict[str, np.ndarray]:
    """Separation, Omega1 (body-1 axes), Omega2 (body-2 axes), Casimir, orthogonality error."""
    z = np.atleast_2d(np.asarray(z, float))
    R = z[:, 0:9].reshape(-1, 3, 3)
    Pi1, Pi2, Gam, P = z[:, 9:12], z[:, 12:15], z[:, 15:18], z[:, 18:21]
    omega1 = np.linalg.solve(np.asarray(I1, float), (Pi1 - np.cross(Gam, P)).T).T
    omega2 = np.linalg.solve(np.asarray(I2, float), Pi2.T).T
    total = Pi1 + np.einsum("nij,nj->ni", R, Pi2)
    ortho = np.max(np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)), axis=(1, 2))
    return {"separation": np.linalg.norm(Gam, axis=1), "omega1": omega1, "omega2": omega2,
            "casimir": np.einsum("ni,ni->n", total, total), "orthogonality": ortho}


def _energy(z: np.ndarray, params, fields: dict, backend: str) -> tuple[np.ndarray, str]:
    try:
        from ..core.backends import evaluate  # noqa: PLC0415 (lazy by design)

        for be in dict.fromkeys((backend, "numpy")):
            try:
                return np.asarray(evaluate("energy", z, params, be), float).reshape(-1), be
            except Exception:  # noqa: BLE001 - fall back below
                continue
    except ImportError:
        pass
    if int(fields.get("order", 2)) == 2:
        return (energy_order2(z, fields["G"], fields["m1"], fields["m2"], fields["I1"],
                              fields["I2"]), "order2-numpy-fallback")
    return np.full(len(z), np.nan), "unavailable"


def _params_fields(params, scenario) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if scenario is not None:
        kw = scenario.params_kwargs()
        out.update(G=kw["G"], m1=kw["m1"], m2=kw["m2"], I1=np.asarray(kw["I1"], float),
                   I2=np.asarray(kw["I2"], float), order=kw["order"])
    if params is not None:
        for key in ("G", "m1", "m2", "order"):
            if hasattr(params, key):
                out[key] = getattr(params, key)
        for key in ("I1", "I2"):
            if hasattr(params, key):
                val = np.asarray(getattr(params, key), float)
                out[key] = np.diag(val) if val.shape == (3,) else val.reshape(3, 3)
        vec = getattr(params, "vector", None)
        if vec is not None:
            vec = np.asarray(vec, float)
            out["params_vector"] = vec
            out.setdefault("G", vec[0])
            out.setdefault("m1", vec[1])
            out.setdefault("m2", vec[2])
            out.setdefault("I1", vec[3:12].reshape(3, 3))
            out.setdefault("I2", vec[12:21].reshape(3, 3))
    return out


def save_run(path: str | Path, sol, scenario=None, params=None,
             settings: dict[str, Any] | None = None) -> Path:
    """Save a :class:`~f2bp_sym.runtime.core.integrate.Solution` (plus its scenario and Params) to
    ``path`` atomically; returns the path. ``settings``: the simulate keyword arguments."""
    t = np.asarray(sol.t, float).reshape(-1)
    z = np.asarray(sol.z, float).reshape(-1, 21)
    fields = _params_fields(params, scenario)
    for key in ("G", "m1", "m2", "I1", "I2"):
        if key not in fields:
            raise ValueError(f"save_run: cannot determine {key} (give params or scenario)")
    fields.setdefault("order", 2)
    arrays: dict[str, Any] = {
        "t": t, "z": z,
        "status": np.str_(getattr(sol, "status", "success")),
        "message": np.str_(getattr(sol, "message", "") or ""),
        "method": np.str_(getattr(sol, "method", (settings or {}).get("method", ""))),
        "G": np.float64(fields["G"]), "m1": np.float64(fields["m1"]),
        "m2": np.float64(fields["m2"]), "I1": fields["I1"], "I2": fields["I2"],
        "order": np.int64(fields["order"]),
    }
    if "params_vector" in fields:
        arrays["params_vector"] = fields["params_vector"]
    for key in ("nfev", "nsteps", "naccept", "nreject"):
        val = getattr(sol, key, None)
        if val is not None:
            arrays[key] = np.int64(val)
    if getattr(sol, "t_reached", None) is not None:
        arrays["t_reached"] = np.float64(sol.t_reached)
    if getattr(sol, "backend", None) is not None:
        arrays["backend"] = np.str_(sol.backend)
    arrays["settings"] = np.str_(json.dumps(_jsonable(settings or {}), sort_keys=True))
    if scenario is not None:
        arrays["scenario_text"] = np.str_(scenario.text)
        arrays["scenario_name"] = np.str_(scenario.name)
        arrays["scenario_source"] = np.str_(scenario.source)
        arrays["units"] = np.str_(json.dumps(_jsonable(scenario.units), sort_keys=True))
        for i, body in ((1, scenario.body1), (2, scenario.body2)):
            if body.semi_axes is not None:
                arrays[f"semi_axes{i}"] = np.asarray(body.semi_axes, float)
            arrays[f"name{i}"] = np.str_(body.name)
        if scenario.period is not None:
            arrays["orbital_period"] = np.float64(scenario.period)
    else:
        arrays["units"] = np.str_(json.dumps({"length": "m", "mass": "kg", "time": "s",
                                              "length_m": 1.0, "mass_kg": 1.0, "time_s": 1.0}))

    if len(t):
        backend = str((settings or {}).get("backend", "c"))
        H, how = _energy(z, params, fields, backend)
        der = derived_series(z, fields["I1"], fields["I2"])
        arrays.update(energy=H, casimir=der["casimir"], energy_rel_error=_rel(H),
                      casimir_rel_error=_rel(der["casimir"]), orthogonality=der["orthogonality"],
                      separation=der["separation"], omega1=der["omega1"], omega2=der["omega2"])
        arrays["energy_source"] = np.str_(how)
        diag = {
            "energy_rel_drift": float(np.max(np.abs(arrays["energy_rel_error"]))),
            "casimir_rel_drift": float(np.max(np.abs(arrays["casimir_rel_error"]))),
            "orthogonality_error": float(np.max(der["orthogonality"])),
        }
    else:
        diag = {"energy_rel_drift": math.nan, "casimir_rel_drift": math.nan,
                "orthogonality_error": math.nan}
    given = getattr(sol, "diagnostics", None) or {}
    diag.update({k: float(v) for k, v in given.items() if isinstance(v, int | float)})
    arrays["diagnostics"] = np.str_(json.dumps(diag, sort_keys=True))

    R1 = getattr(sol, "R1", None)
    if R1 is not None and len(t):
        R1 = np.asarray(R1, float).reshape(-1, 3, 3)
        arrays["R1"] = R1
        m1, m2 = float(fields["m1"]), float(fields["m2"])
        r = np.einsum("nij,nj->ni", R1, z[:, 15:18])
        arrays["r1_inertial"] = -m2 / (m1 + m2) * r
        arrays["r2_inertial"] = m1 / (m1 + m2) * r
    return write_npz_atomic(path, arrays)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if obj is None or isinstance(obj, bool | int | float | str):
        return obj
    return repr(obj)


def load_run(path: str | Path) -> dict[str, Any]:
    """Read a run file written by :func:`save_run`: arrays stay arrays, 0-d values become Python
    scalars or strings, JSON fields (``settings``, ``units``, ``diagnostics``) dicts."""
    out: dict[str, Any] = {}
    with np.load(Path(path), allow_pickle=False) as data:
        for key in data.files:
            val = data[key]
            if val.ndim == 0:
                val = val.item()
            out[key] = val
    for key in ("settings", "units", "diagnostics"):
        if isinstance(out.get(key), str):
            out[key] = json.loads(out[key])
    return out
