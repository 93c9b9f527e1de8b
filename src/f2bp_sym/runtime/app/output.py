"""Run files: an atomic ``.npz`` holding a trajectory, its parameters and diagnostics.

:func:`save_run` writes, :func:`load_run` reads; :func:`run_record` gives the same content as a
dict without a file (what the plots take from a :class:`~f2bp_sym.runtime.core.solution.Solution`
in memory).  Nothing is computed here: the series are those the ``Solution`` owns (computed
once, by the generated functions) and the metadata those of the scenario.  The file is written
to a temporary file in the destination folder and moved into place with :func:`os.replace`, so
a failed or interrupted write never leaves a partial file (an existing file of that name is
kept intact).

Temporary files are named ``.<name>.<pid>@<host>.<8 hex>.tmp`` (:func:`temporary_path`), so
their owner is recoverable (:func:`temporary_owner`) when a killed writer (SIGKILL, power loss)
leaves one behind; :func:`remove_stale_temporaries` removes those of dead owners or unmodified
for :data:`STALE_AGE` seconds.  :func:`probe_folder` checks before a long run that a folder can
take a file, :func:`fallback_paths` says where to put a result its folder refused.

Contents (arrays; text as 0-d unicode arrays, dicts as JSON text)
----------------------------------------------------------------
* ``t`` (n,), ``z`` (n, 21); ``status``, ``message``, ``method``, ``backend``; ``nfev``,
  ``nsteps``, ``naccept``, ``nreject``, ``t_reached``;
* ``params_vector``, ``G``, ``m1``, ``m2``, ``I1``, ``I2`` (3, 3), ``order``; ``settings``
  (JSON: the simulate keyword arguments);
* ``scenario_text``, ``scenario_name``, ``scenario_source``, ``units`` (JSON), ``name1``,
  ``name2``, ``orbital_period``, ``semi_axes1``/``semi_axes2`` (when known);
* ``energy``, ``casimir`` (n,), ``energy_rel_error``, ``casimir_rel_error``
  (``(X - X(z0)) / |X(z0)|``), ``orthogonality`` (n,: max abs(R^T R - I)), ``energy_source``
  (the backend that evaluated them);
* ``diagnostics`` (JSON: ``Solution.diagnostics``: ``energy_rel_drift``,
  ``casimir_rel_drift``, ``orthogonality_error`` and, with R1, ``R1_orthogonality_error``);
* ``separation`` (n,), ``omega1``, ``omega2`` (n, 3: Omega1 = I1^-1 (Pi1 - Gamma x P) in
  body-1 axes, Omega2 = I2^-1 Pi2 in body-2 axes);
* if R1 was integrated: ``R1`` (n, 3, 3) and the barycentric inertial positions
  ``r1_inertial``, ``r2_inertial`` (n, 3): ``r1 = -m2/(m1+m2) R1 Gamma``,
  ``r2 = m1/(m1+m2) R1 Gamma``;
* if events were recorded (``Solution.events``, k of them): ``event_t`` (k,), ``event_z``
  (k, 21), ``event_kind`` and ``event_name`` (k,: text).
"""

from __future__ import annotations

import errno
import json
import os
import re
import secrets
import socket
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ... import contract

if TYPE_CHECKING:  # pragma: no cover
    from ..core.solution import Solution
    from .scenario import Scenario

__all__ = ["write_npz_atomic", "save_run", "load_run", "run_record", "temporary_path",
           "temporary_owner", "stale_temporaries", "remove_stale_temporaries", "probe_folder",
           "free_bytes", "estimated_run_bytes", "fallback_paths", "STALE_AGE"]

#: units of a run without a scenario (SI)
SI_UNITS = {"length": "m", "mass": "kg", "time": "s", "length_m": 1.0, "mass_kg": 1.0,
            "time_s": 1.0}
_JSON_KEYS = ("settings", "units", "diagnostics")


#: seconds without a modification after which a temporary file is stale even if its owner's pid
#: is alive (a writer appends continuously; the pid may since belong to another process)
STALE_AGE = 300.0

#: this machine in temporary names (a pid is only checked on the host that owns it)
_HOST = re.sub(r"[^A-Za-z0-9_-]", "-", socket.gethostname())[:40] or "localhost"

# ".<name>.<pid>@<host>.<hex8>.tmp"; before the host was recorded: ".<name>.<pid>.<hex8>.tmp"
_TEMP_RE = re.compile(
    r"^\.(?P<name>.+)\.(?P<pid>[0-9]{1,10})(?:@(?P<host>[A-Za-z0-9_-]+))?\.[0-9a-f]{8}\.tmp$")

#: errors that concern the whole file system: trying another name in the same folder is useless
_FILESYSTEM_ERRNOS = frozenset(
    getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EROFS", "EIO") if hasattr(errno, n))


def temporary_path(path: str | Path) -> Path:
    """A fresh temporary name next to ``path``: ``.<name>.<pid>@<host>.<8 hex>.tmp``."""
    path = Path(path)
    return path.parent / f".{path.name}.{os.getpid()}@{_HOST}.{secrets.token_hex(4)}.tmp"


def temporary_owner(path: str | Path) -> tuple[int, str | None] | None:
    """``(pid, host)`` of a temporary file named by :func:`temporary_path` (host None for the
    older ``.<name>.<pid>.<hex>.tmp`` form), or None if ``path`` is not such a name."""
    m = _TEMP_RE.match(Path(path).name)
    if m is None:
        return None
    return int(m.group("pid")), m.group("host")


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    except OSError:
        return True
    return True


def stale_temporaries(folder: str | Path, max_age: float = STALE_AGE) -> list[Path]:
    """The temporary files of :func:`temporary_path` in ``folder`` left by dead writers: the
    owner pid no longer runs (on this host; the older nameless form counts as this host), or
    the file was not modified for ``max_age`` seconds.  This process's own files are never
    listed."""
    folder = Path(folder)
    now = time.time()
    found: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return found
    for entry in entries:
        owner = temporary_owner(entry.name)
        if owner is None:
            continue
        pid, host = owner
        local = host is None or host == _HOST
        if local and pid == os.getpid():
            continue
        try:
            st = entry.stat(follow_symlinks=False)
        except OSError:
            continue
        if not entry.is_file(follow_symlinks=False):
            continue
        if (local and not _pid_alive(pid)) or now - st.st_mtime > max_age:
            found.append(Path(entry.path))
    return sorted(found)


def remove_stale_temporaries(folder: str | Path, max_age: float = STALE_AGE
                             ) -> list[tuple[Path, int]]:
    """Remove :func:`stale_temporaries` of ``folder``; returns ``(path, size in bytes)`` of
    each file removed (one that vanished or cannot be removed is skipped)."""
    removed: list[tuple[Path, int]] = []
    for path in stale_temporaries(folder, max_age):
        try:
            size = path.stat().st_size
            path.unlink()
        except OSError:
            continue
        removed.append((path, size))
    return removed


def probe_folder(folder: str | Path, nbytes: int = 4096) -> None:
    """Check that ``folder`` can take a new file: create it (and its parents) if needed, then
    write ``nbytes`` to a temporary file there, sync and remove it.  Raises the ``OSError``
    (read-only folder or file system, no space, a parent that is a file, ...)."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:  # the folder or one of its parents is a file: say which
        blocker = next((p for p in (folder, *folder.parents) if p.exists()), folder)
        raise NotADirectoryError(errno.ENOTDIR, "Not a directory", str(blocker)) from None
    probe = temporary_path(folder / "f2bp-probe")
    fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(b"\0" * nbytes)
            fh.flush()
            os.fsync(fh.fileno())
    finally:
        try:
            os.unlink(probe)
        except OSError:  # left behind: a stale temporary file for the next run to remove
            pass


def free_bytes(folder: str | Path) -> int | None:
    """Bytes available to this user in ``folder``'s file system (None if unknown)."""
    try:
        st = os.statvfs(folder)
    except (OSError, AttributeError):
        return None
    return int(st.f_bavail) * int(st.f_frsize)


def estimated_run_bytes(n_outputs: int, reconstruct: bool,
                        sensitivities: int | None = None) -> int:
    """An upper bound of a run file's size before compression: per output ``t``, ``z``, six
    scalar series (energy, Casimir, their relative errors, orthogonality, separation) and the
    two spin vectors; with R1 its 9 entries and the two inertial positions; with the
    variational equations (``sensitivities`` not None: the number of sensitivity columns) the
    21 x 21 STM, the 21 x k sensitivities and the two chaos indicators; plus 64 kB."""
    per_row = 1 + contract.NSTATE + 6 + 2 * 3 + ((9 + 2 * 3) if reconstruct else 0)
    if sensitivities is not None:
        per_row += contract.NSTATE * (contract.NSTATE + int(sensitivities)) + 2
    return 8 * per_row * int(n_outputs) + 65536


def fallback_paths(path: str | Path, error_number: int | None = None) -> list[Path]:
    """Where to write a run file that could not be written to ``path``: next to it as
    ``<stem>.recovered-<pid><suffix>`` (unless ``error_number`` concerns the whole file system:
    no space, quota, read-only, I/O error), then in the temporary folder (``TMPDIR``) as
    ``f2bp-<stem>.recovered-<pid><suffix>``."""
    path = Path(path)
    name = f"{path.stem}.recovered-{os.getpid()}{path.suffix or '.npz'}"
    out: list[Path] = []
    if error_number not in _FILESYSTEM_ERRNOS:
        out.append(path.with_name(name))
    tmp = Path(tempfile.gettempdir()) / f"f2bp-{name}"
    try:
        same = tmp.parent.resolve() == path.parent.resolve()
    except OSError:
        same = False
    if not same or not out:
        out.append(tmp)
    return out


def write_npz_atomic(path: str | Path, arrays: dict[str, Any], compress: bool = True) -> Path:
    """Write ``arrays`` to ``path`` (.npz) atomically; creates the parent folder.  The data go
    to :func:`temporary_path` first (synced), then :func:`os.replace` moves it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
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
        except OSError:  # gone already, or cannot be removed: the write's error is the news
            pass
        raise
    return path


def _param_fields(params: Any) -> dict[str, Any]:
    """``order``, ``params_vector`` and ``G``, ``m1``, ``m2``, ``I1``, ``I2`` read from the
    parameter vector (contract offsets)."""
    from ..core.backends import resolve_params  # noqa: PLC0415 (lazy: import time)

    order, vec = resolve_params(params)
    vec = np.asarray(vec, dtype=np.float64)
    out: dict[str, Any] = {"order": int(order), "params_vector": vec}
    for name in ("G", "m1", "m2"):
        out[name] = float(vec[contract.param_block(name).start])
    for name in ("I1", "I2"):
        b = contract.param_block(name)
        out[name] = vec[b.slice].reshape(b.shape)
    return out


def run_record(sol: Solution, scenario: Scenario | None = None, params: Any = None,
               settings: dict[str, Any] | None = None) -> dict[str, Any]:
    """The content of a run file as a dict (the form :func:`load_run` returns): the
    Solution's outputs, statistics and cached series, its parameters (``params`` overrides
    ``sol.params``), the scenario's metadata and the ``settings`` (simulate keyword
    arguments).  The arrays are the Solution's own (not copied)."""
    rec: dict[str, Any] = {
        "t": sol.t, "z": sol.z, "status": sol.status, "message": sol.message or "",
        "method": sol.method, "backend": sol.backend, "nfev": int(sol.nfev),
        "nsteps": int(sol.nsteps), "naccept": int(sol.naccept), "nreject": int(sol.nreject),
        "t_reached": float(sol.t_reached),
    }
    rec.update(_param_fields(sol.params if params is None else params))
    rec["settings"] = settings or {}
    if scenario is not None:
        rec.update(scenario_text=scenario.text, scenario_name=scenario.name,
                   scenario_source=scenario.source, units=scenario.units)
        for i, body in ((1, scenario.body1), (2, scenario.body2)):
            if body.semi_axes is not None:
                rec[f"semi_axes{i}"] = np.asarray(body.semi_axes, float)
            rec[f"name{i}"] = body.name
        if scenario.period is not None:
            rec["orbital_period"] = float(scenario.period)
    else:
        rec["units"] = dict(SI_UNITS)
    if len(sol.t):
        rec.update(energy=sol.energy, casimir=sol.casimir,
                   energy_rel_error=sol.energy_rel_error,
                   casimir_rel_error=sol.casimir_rel_error, orthogonality=sol.orthogonality,
                   separation=sol.separation, omega1=sol.omega1, omega2=sol.omega2,
                   energy_source=sol.backend)
        if sol.R1 is not None:
            r1, r2 = sol.inertial_positions
            rec.update(R1=sol.R1, r1_inertial=r1, r2_inertial=r2)
    if sol.stm is not None and len(sol.t):
        rec.update(stm=sol.stm, stm_t0=float(sol.stm_t0), fli=sol.fli, ftle=sol.ftle)
    if sol.sensitivities is not None and len(sol.t):
        rec.update(sensitivities=sol.sensitivities,
                   sensitivity_names=np.array([str(s) for s in sol.sensitivity_names]))
    if sol.events:
        ev = sol.events
        rec.update(event_t=np.array([float(e.t) for e in ev]),
                   event_z=np.array([np.asarray(e.z, float) for e in ev]).reshape(
                       len(ev), contract.NSTATE),
                   event_kind=np.array([str(e.kind) for e in ev]),
                   event_name=np.array([str(getattr(e, "name", "")) for e in ev]))
    rec["diagnostics"] = dict(sol.diagnostics)
    return rec


def _npz_value(key: str, value: Any) -> Any:
    if key in _JSON_KEYS:
        return np.str_(json.dumps(_jsonable(value), sort_keys=True))
    if isinstance(value, str):
        return np.str_(value)
    if isinstance(value, bool | int | np.integer):
        return np.int64(value)
    if isinstance(value, float | np.floating):
        return np.float64(value)
    return value


def save_run(path: str | Path, sol: Solution, scenario: Scenario | None = None,
             params: Any = None, settings: dict[str, Any] | None = None) -> Path:
    """Save a :class:`~f2bp_sym.runtime.core.solution.Solution` (plus its scenario) to
    ``path`` atomically; returns the path. ``params``: overrides ``sol.params``;
    ``settings``: the simulate keyword arguments.  Serialises :func:`run_record`."""
    rec = run_record(sol, scenario=scenario, params=params, settings=settings)
    return write_npz_atomic(path, {k: _npz_value(k, v) for k, v in rec.items()})


def _jsonable(obj: Any) -> Any:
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
    for key in _JSON_KEYS:
        if isinstance(out.get(key), str):
            out[key] = json.loads(out[key])
    return out
