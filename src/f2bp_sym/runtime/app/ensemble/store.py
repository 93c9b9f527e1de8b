"""The Zarr store of an ensemble's results (one group, readable with ``xarray.open_zarr``).

Layout: every variable has the dimension ``sample`` first, chunked by the ensemble's ``chunk``
(one task writes whole chunks of its own, never two writers on one chunk): ``sample`` (the
index, -1 until written), ``status`` (:data:`~.outputs.STATUS_CODES`, -1 = pending; its
attributes ``flag_values`` / ``flag_meanings`` name the codes), one variable per varied input
named by its dotted path, the summary outputs (:data:`~.outputs.FLOAT_OUTPUTS`, NaN until
written), ``nsteps``, and with ``trajectory_every``: ``t`` (sample, time) and ``z`` (sample,
time, state). ``chunk_complete`` (dimension ``chunk``, one element per Zarr chunk) is set to 1
by a task only after its data are written: a chunk is complete iff its flag is 1, so an
interrupted or killed task leaves its chunk incomplete and a resume recomputes it.

The group's attributes hold ``f2bp_ensemble``: the scenario text and its SHA-256 (a resume
refuses a store of another scenario), source, seed, samples, chunk, the varied paths, the
package version, the hashes of the generated code (``generated/manifest.json`` when it is
there, else SHA-256 of the installed generated files of the scenario's order) and the units.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .... import contract
from ...core.errors import F2BPInputError
from .deps import import_zarr
from .outputs import FLOAT_OUTPUTS, PENDING, STATUS_CODES
from .spec import Ensemble

__all__ = ["COMPLETE", "ATTRS_KEY", "StoreMismatch", "create_store", "generated_hashes",
           "open_for_resume", "pending_chunks", "write_chunk"]

COMPLETE = "chunk_complete"
ATTRS_KEY = "f2bp_ensemble"


class StoreMismatch(F2BPInputError):
    """A resume on a store written by another scenario (or other sample count / chunking)."""


def _version() -> str:
    try:
        from importlib.metadata import version  # noqa: PLC0415

        return version("f2bp-sym")
    except Exception:  # noqa: BLE001 - not installed: no version to record
        return "unknown"


def generated_hashes(order: int) -> dict[str, str]:
    """``{file: sha256}`` of the generated code: ``generated/manifest.json``'s entries when the
    checkout's manifest is there, else the installed generated files of ``order``."""
    gen = resources.files("f2bp_sym._generated")
    manifest = gen.joinpath("manifest.json")
    if manifest.is_file():
        files = json.loads(manifest.read_text()).get("files", {})
        return {k: v["sha256"] for k, v in sorted(files.items()) if "sha256" in v}
    out = {}
    for name in (f"f2bp_o{order}.c", f"f2bp_o{order}.h", f"f2bp_o{order}_numpy.py",
                 "f2bp_contract.h"):
        entry = gen.joinpath(name)
        if entry.is_file():
            out[name] = hashlib.sha256(entry.read_bytes()).hexdigest()
    return out


def metadata(ens: Ensemble) -> dict[str, Any]:
    """The store's ``f2bp_ensemble`` attributes for ``ens`` (module docstring)."""
    ref = ens.reference
    return {"scenario_text": ens.text, "scenario_sha256": ens.fingerprint,
            "source": ens.source, "seed": ens.seed, "samples": ens.samples, "chunk": ens.chunk,
            "trajectory_every": ens.trajectory_every, "inputs": list(ens.names),
            "distributions": {v.path: {v.kind: list(v.args)} for v in ens.variables},
            "package_version": _version(), "order": ref.order, "units": dict(ref.units),
            "generated_sha256": generated_hashes(ref.order),
            "status_codes": dict(STATUS_CODES)}


def n_times(ens: Ensemble) -> int:
    """Length of the kept trajectories (the reference scenario's grid, decimated)."""
    if not ens.trajectory_every:
        return 0
    return -(-len(ens.reference.t_eval) // ens.trajectory_every)


def _units(ens: Ensemble, kind: str) -> str:
    u = ens.reference.units
    return {"time": u["time"], "length": u["length"]}.get(kind, kind)


def create_store(path: str | Path, ens: Ensemble) -> Any:
    """Create (overwrite) the store at ``path`` for ``ens``: every array allocated with its
    fill value, the attributes written, the metadata consolidated. Returns the zarr group."""
    zarr = import_zarr()
    root = zarr.open_group(str(path), mode="w", zarr_format=3)
    n, c = ens.samples, ens.chunk

    def arr(name: str, dtype: Any, fill: Any, attrs: dict[str, Any], shape: tuple = (),
            dims: tuple = ()) -> None:
        a = root.create_array(name, shape=(n, *shape), chunks=(c, *shape), dtype=dtype,
                              fill_value=fill, dimension_names=("sample", *dims))
        a.attrs.update(attrs)

    arr("sample", np.int64, -1, {"long_name": "sample index (-1: not written)"})
    arr("status", np.int16, PENDING,
        {"long_name": "sample status", "flag_values": [PENDING, *STATUS_CODES.values()],
         "flag_meanings": " ".join(["pending", *STATUS_CODES])})
    for v in ens.variables:
        fill = "" if v.dtype.kind == "U" else (False if v.dtype.kind == "b"
                                               else -1 if v.dtype.kind == "i" else np.nan)
        arr(v.path, v.dtype, fill, {"long_name": f"varied input {v.path}",
                                    "distribution": json.dumps({v.kind: list(v.args)})})
    for name, (long, kind) in FLOAT_OUTPUTS.items():
        arr(name, np.float64, np.nan, {"long_name": long, "units": _units(ens, kind)})
    arr("nsteps", np.int64, -1, {"long_name": "integrator steps"})
    m = n_times(ens)
    if m:
        arr("t", np.float64, np.nan, {"long_name": "output time (decimated)",
                                      "units": _units(ens, "time")}, (m,), ("time",))
        arr("z", np.float64, np.nan, {"long_name": "state z (decimated; docs/architecture.md)"},
            (m, contract.NSTATE), ("time", "state"))
    done = root.create_array(COMPLETE, shape=(ens.n_chunks,), chunks=(1,), dtype=np.uint8,
                             fill_value=0, dimension_names=("chunk",))
    done.attrs["long_name"] = "1: every sample of this chunk is written"
    root.attrs[ATTRS_KEY] = metadata(ens)
    with warnings.catch_warnings():  # consolidated metadata: what xarray.open_zarr reads first
        warnings.filterwarnings("ignore", message="Consolidated metadata", category=UserWarning)
        zarr.consolidate_metadata(str(path))
    return root


def write_chunk(path: str | Path, k: int, arrays: dict[str, np.ndarray], i0: int) -> None:
    """Write chunk ``k``'s arrays (samples ``i0`` on), then mark the chunk complete."""
    zarr = import_zarr()
    root = zarr.open_group(str(path), mode="r+")
    n = len(arrays["sample"])
    for name, values in arrays.items():
        root[name][i0:i0 + n] = values
    root[COMPLETE][k] = 1


def pending_chunks(path: str | Path) -> list[int]:
    """The chunks whose completion flag is not set."""
    zarr = import_zarr()
    done = zarr.open_group(str(path), mode="r")[COMPLETE][:]
    return [int(k) for k in np.flatnonzero(done != 1)]


def open_for_resume(path: str | Path, ens: Ensemble) -> None:
    """Check that the store at ``path`` was written for ``ens`` (same scenario text, sample
    count and chunk size), else :class:`StoreMismatch` naming what differs."""
    zarr = import_zarr()
    try:
        root = zarr.open_group(str(path), mode="r")
        meta = dict(root.attrs[ATTRS_KEY])
    except Exception as exc:  # noqa: BLE001 - any unreadable store is refused the same way
        raise F2BPInputError(f"--resume: {path} is not an ensemble store ({exc})") from None
    if meta.get("scenario_sha256") != ens.fingerprint:
        theirs = str(meta.get("scenario_sha256"))[:12]
        raise StoreMismatch(f"--resume: {path} was written by another scenario "
                            f"({meta.get('source')!r}, sha256 {theirs}...), not by "
                            f"{ens.source} (sha256 {ens.fingerprint[:12]}...); write to a new "
                            "store or drop --resume to overwrite it")
    for key in ("samples", "chunk"):
        if meta.get(key) != getattr(ens, key):
            raise StoreMismatch(f"--resume: {path} has {key} = {meta.get(key)}, this run asks "
                                f"for {getattr(ens, key)} (give the same --samples / chunk)")
