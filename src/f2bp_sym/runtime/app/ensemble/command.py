"""The ``f2bp ensemble SCENARIO -o results.zarr`` command (registered in :mod:`..cli` by
:func:`add_ensemble_parser`): the samples of the scenario's ``[ensemble]`` table on a Dask
cluster (a local one by default), results in a Zarr store (docs/ensemble.md)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ...core.errors import F2BPInputError
from ..argtypes import integer_at_least
from ..signals import StopSignals

if TYPE_CHECKING:  # pragma: no cover - imported when the command runs
    from .execute import ChunkDone

__all__ = ["EnsembleProgress", "add_ensemble_parser", "cmd_ensemble"]

_EPILOG = """\
The scenario needs an [ensemble] table (samples, seed, chunk, [ensemble.vary]; docs/ensemble.md).
One task per chunk of samples; each task writes its own chunk of the store and then marks it
complete. Ctrl-C (SIGINT), SIGTERM or SIGHUP stop the run: queued tasks are cancelled, every
finished chunk stays readable, and `--resume` runs the others. A store written by another
scenario is refused on resume. Needs the ensemble extra: pip install 'f2bp-sym[ensemble]'.

exit codes: 0 done (also when samples failed: see their status), 1 failure, 2 bad input,
128 + signal number when stopped by a signal (130 SIGINT).

example: f2bp ensemble dart-ensemble -o out/dart.zarr --samples 64 --workers 2"""


def add_ensemble_parser(sub: Any, fmt: type) -> None:
    """Register ``f2bp ensemble`` on the subparsers ``sub``."""
    p = sub.add_parser(
        "ensemble", formatter_class=fmt,
        help="run a scenario's [ensemble] of samples on Dask, results in a Zarr store",
        description="Run the samples of a scenario's [ensemble] table (Monte Carlo over the "
                    "varied fields) on a Dask cluster and write the per-sample results to a "
                    "Zarr store (xarray.open_zarr reads it).", epilog=_EPILOG)
    p.add_argument("scenario", help="scenario file (.toml) or shipped name (dart-ensemble)")
    p.add_argument("-o", "--output", required=True, metavar="RESULTS.zarr",
                   help="the Zarr store to write (replaced unless --resume)")
    p.add_argument("--samples", type=integer_at_least(1), metavar="N",
                   help="run the first N samples instead of the table's count")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of a running Dask scheduler (tcp://host:8786); default: a "
                        "local cluster started and stopped by the command")
    p.add_argument("--workers", type=integer_at_least(1), metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--resume", action="store_true",
                   help="complete an interrupted store (the same scenario and --samples)")
    p.add_argument("--plot", metavar="DIR", help="also write the summary plots into DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary")
    p.set_defaults(func=cmd_ensemble)


class EnsembleProgress:
    """Samples done, rate and ETA on a stream (stderr), redrawn at most every ``interval`` s;
    on a terminal one line redrawn in place, elsewhere (logs) one line per ``log_every`` s."""

    def __init__(self, total: int, stream: Any = None, interval: float = 0.2,
                 log_every: float = 10.0) -> None:
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = interval if self.tty else log_every
        self.start = time.monotonic()
        self.last = -math.inf
        self.done = 0
        self.failed = 0

    def line(self, now: float) -> str:
        elapsed = now - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        eta_s = f"{eta:.0f} s" if math.isfinite(eta) else "?"
        return (f"{self.done}/{self.total} samples ({100 * self.done / max(1, self.total):.1f} "
                f"%), {rate:.2f} samples/s, ETA {eta_s}, not success: {self.failed}")

    def __call__(self, res: ChunkDone, done: int, total: int) -> None:
        self.done, self.total = done, total
        self.failed += sum(n for s, n in res.statuses.items() if s != "success")
        now = time.monotonic()
        if now - self.last < self.interval and done < total:
            return
        self.last = now
        try:
            self.stream.write(("\r" if self.tty else "") + self.line(now)
                              + ("" if self.tty else "\n"))
            self.stream.flush()
        except OSError:
            pass

    def close(self) -> None:
        if self.tty:
            try:
                self.stream.write("\n")
                self.stream.flush()
            except OSError:
                pass


def _err(msg: str) -> None:
    try:
        sys.stderr.write(f"f2bp: {msg}\n")
        sys.stderr.flush()
    except OSError:
        pass


def cmd_ensemble(args: argparse.Namespace) -> int:
    """``f2bp ensemble``: returns the exit code (epilog)."""
    from .execute import cluster_client, run_ensemble  # noqa: PLC0415
    from .spec import Ensemble  # noqa: PLC0415

    stop = getattr(args, "signals", None) or StopSignals("f2bp")
    ens = Ensemble.from_scenario(args.scenario, samples=args.samples)
    out = Path(args.output)
    if out.exists() and not args.resume and not (out / "zarr.json").is_file():
        raise F2BPInputError(f"{out} exists and is not a Zarr store: refusing to replace it")
    if args.resume and not out.exists():
        raise F2BPInputError(f"--resume: {out} does not exist")
    try:
        with cluster_client(args.scheduler, args.workers) as client:
            bar = None if args.quiet else EnsembleProgress(ens.samples)
            if bar is not None:
                where = args.scheduler or f"a local cluster of " \
                    f"{len(client.scheduler_info().get('workers', {}))} workers"
                _err(f"ensemble {ens.reference.name}: {ens.samples} samples in {ens.n_chunks} "
                     f"chunks of {ens.chunk} on {where} -> {out}")
            with stop.running():
                stop.check()
                done = run_ensemble(ens, out, client, resume=args.resume, progress=bar,
                                    check=stop.check)
            if bar is not None:
                bar.close()
    except KeyboardInterrupt:
        _err(f"interrupted ({stop.name}): the finished chunks of {out} are complete; "
             f"`f2bp ensemble {args.scenario} -o {out} --resume"
             + (f" --samples {args.samples}" if args.samples else "") + "` runs the rest")
        return stop.exit_code()
    if not args.quiet:
        statuses: dict[str, int] = {}
        for d in done:
            for s, n in d.statuses.items():
                statuses[s] = statuses.get(s, 0) + n
        _err(f"wrote {out}: {sum(d.n for d in done)} samples this run ("
             + ", ".join(f"{s} {n}" for s, n in sorted(statuses.items())) + ")")
    if args.plot:
        from .plots import plot_ensemble  # noqa: PLC0415

        paths = plot_ensemble(out, args.plot)
        if not args.quiet:
            _err(f"wrote {len(paths)} plots to {args.plot}")
    return 0
