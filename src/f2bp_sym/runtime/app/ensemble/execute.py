"""Running an ensemble on Dask's distributed scheduler, results in a Zarr store.

One task per chunk of samples (:meth:`Ensemble.chunk_range`): the task rebuilds the ensemble
from the scenario text, integrates its samples together (one batched C call per integration
phase of all of them, :mod:`~.batchrun`; the same bytes as one Integrator per sample), writes
its own chunk of every array and then sets its completion flag (:func:`~.store.write_chunk`).
A worker that dies mid-task loses only that task, which the scheduler runs again elsewhere
(the same samples, the same bytes: the values are functions of ``(seed, i)`` and the
integration is deterministic). A sample that fails has its status recorded by the task
(:func:`~.outputs.run_samples`), never an exception, so no task is retried for it.

Without a scheduler address a ``LocalCluster`` of worker processes (one thread each, as many as
the machine's cores unless ``workers`` is given) starts and stops with the run.
"""

from __future__ import annotations

import functools
import os
import tempfile
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...core.errors import F2BPInputError
from .deps import import_distributed
from .outputs import STATUS_NAMES, run_chunk_arrays
from .spec import Ensemble
from .store import create_store, n_times, open_for_resume, pending_chunks, write_chunk

__all__ = ["ChunkDone", "Payload", "available_cores", "cluster_client", "run_chunk",
           "run_ensemble", "run_serial"]


@dataclass(frozen=True)
class Payload:
    """What a task needs to rebuild the ensemble (small: the scenario text, not the objects)."""

    text: str
    source: str
    folder: str
    samples: int
    default_name: str
    store: str
    n_times: int

    @classmethod
    def of(cls, ens: Ensemble, store: str | Path) -> Payload:
        return cls(text=ens.text, source=ens.source, folder=str(ens.folder),
                   samples=ens.samples, default_name=ens.default_name,
                   store=_absolute(store), n_times=n_times(ens))

    def ensemble(self) -> Ensemble:
        return Ensemble(self.text, source=self.source, folder=self.folder,
                        samples=self.samples, default_name=self.default_name)


@dataclass(frozen=True)
class ChunkDone:
    """A finished task: its chunk, sample count, statuses and the time it took (s)."""

    chunk: int
    n: int
    statuses: dict[str, int]
    seconds: float


def _absolute(store: str | Path) -> str:
    text = str(store)
    return text if "://" in text else str(Path(text).resolve())


@functools.lru_cache(maxsize=4)
def _ensemble_of(payload: Payload) -> Ensemble:
    """The ensemble of a payload, built once per worker process (not once per task)."""
    return payload.ensemble()


def run_chunk(payload: Payload, k: int) -> ChunkDone:
    """The task: integrate chunk ``k``'s samples and write them (then the completion flag)."""
    start = time.perf_counter()
    ens = _ensemble_of(payload)
    arrays = run_chunk_arrays(ens, k, payload.n_times)
    write_chunk(payload.store, k, arrays, ens.chunk_range(k).start)
    codes, counts = np.unique(arrays["status"], return_counts=True)
    return ChunkDone(chunk=k, n=len(arrays["sample"]),
                     statuses={STATUS_NAMES.get(int(c), str(c)): int(n)
                               for c, n in zip(codes, counts, strict=True)},
                     seconds=time.perf_counter() - start)


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@contextmanager
def cluster_client(scheduler: str | None = None, workers: int | None = None,
                   local_directory: str | Path | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: to the scheduler at ``scheduler``, or to a LocalCluster of
    ``workers`` single-threaded worker processes (default: one per core) started here and
    closed on exit. ``local_directory``: the workers' scratch folder (default: a private
    temporary folder, removed on exit)."""
    distributed = import_distributed()
    if scheduler is not None:
        if workers is not None:
            raise F2BPInputError("--workers applies to the local cluster only (not with "
                                 "--scheduler)")
        with distributed.Client(scheduler) as client:
            yield client
        return
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise F2BPInputError(f"workers must be an integer >= 1, got {workers!r}")
    n = workers or available_cores()
    with tempfile.TemporaryDirectory(prefix="f2bp-dask-") as tmp:
        scratch = str(local_directory) if local_directory is not None else tmp
        with distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                      dashboard_address=None, local_directory=scratch,
                                      scheduler_port=0) as cluster, \
                distributed.Client(cluster) as client:
            yield client


def prepare(ens: Ensemble, store: str | Path, resume: bool) -> list[int]:
    """Create the store (or, with ``resume``, check it belongs to ``ens``); the chunks to run."""
    if resume:
        open_for_resume(store, ens)
        return pending_chunks(store)
    create_store(store, ens)
    return list(range(ens.n_chunks))


def run_serial(ens: Ensemble, store: str | Path, resume: bool = False) -> list[ChunkDone]:
    """The same tasks in this process, one after the other (the reference of the tests)."""
    payload = Payload.of(ens, store)
    return [run_chunk(payload, k) for k in prepare(ens, store, resume)]


def run_ensemble(ens: Ensemble, store: str | Path, client: Any, *, resume: bool = False,
                 progress: Callable[[ChunkDone, int, int], Any] | None = None,
                 check: Callable[[], Any] | None = None, poll: float = 0.2
                 ) -> list[ChunkDone]:
    """Run the pending chunks of ``ens`` on ``client`` (a ``distributed.Client``), writing into
    ``store``; returns the finished tasks. ``progress(done, samples_done, samples_todo)`` after
    each task; ``check()`` every ``poll`` seconds (raise KeyboardInterrupt there to stop: the
    queued tasks are cancelled, the finished chunks stay complete)."""
    distributed = import_distributed()
    todo = prepare(ens, store, resume)
    payload = Payload.of(ens, store)
    total = sum(len(ens.chunk_range(k)) for k in todo)
    run_id = uuid.uuid4().hex[:12]  # fresh keys: never the cached result of an earlier run
    futures = [client.submit(run_chunk, payload, k, key=f"f2bp-chunk-{k}-{run_id}",
                             pure=False, retries=2) for k in todo]
    done: list[ChunkDone] = []
    pending = set(futures)
    n_done = 0
    try:
        while pending:
            if check is not None:
                check()
            finished, still = _wait(distributed, pending, poll)
            pending = set(still)
            for fut in finished:
                res = fut.result()
                done.append(res)
                n_done += res.n
                if progress is not None:
                    progress(res, n_done, total)
    except BaseException:
        client.cancel(list(pending))
        raise
    return done


def _wait(distributed: Any, pending: set, poll: float) -> tuple[list, list]:
    """Futures finished within ``poll`` seconds (``distributed.wait`` raises on its timeout)."""
    try:
        res = distributed.wait(list(pending), timeout=poll, return_when="FIRST_COMPLETED")
        return list(res.done), list(res.not_done)
    except TimeoutError:
        return [], list(pending)
