"""``f2bp``: the command-line interface.

::

    f2bp simulate SCENARIO -o run.npz [--plot DIR] [--method M] [--rtol X] [--order N] ...
    f2bp scenarios
    f2bp show SCENARIO
    f2bp plot run.npz DIR
    f2bp ensemble SCENARIO -o results.zarr [--samples N] [--scheduler ADDRESS] [--workers N]

Exit codes (``EXIT_CODES_HELP``): 0 success (also when the run stopped at a collision: the
trajectory up to it is saved), 1 failure (integration failure: max_steps / non-finite state,
trajectory saved; a run file that could be written nowhere; or an unexpected error), 2 bad
input (scenario, options, files; an output or plot folder that cannot take a file is refused
before the run), 3 the run file could not be written where asked and was saved at a fallback
path (printed; takes precedence over the codes below), 128 + signal number when stopped by a
signal: 130 SIGINT (Ctrl-C), 143 SIGTERM, 129 SIGHUP (the trajectory so far is saved).

Signals (:mod:`.signals`): SIGINT, SIGTERM and SIGHUP stop a run after the current chunk of
steps and the partial run is saved; during the write of a result they are deferred until the
file is complete (SIGKILL or Ctrl-\\ abort without saving).  Temporary files that killed
writers left next to the output are removed at the next run, with a notice.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import re
import sys
import time
from pathlib import Path
from typing import Any

from ... import contract
from ..core.errors import F2BPInputError
from .argtypes import integer_at_least, positive_float
from .ensemble.command import add_ensemble_parser
from .equilibria_cmd import add_equilibria_parser
from .signals import StopSignals
from .variational import sensitivity_names, variational_kwargs, variational_report

EXIT_OK, EXIT_FAIL, EXIT_INPUT, EXIT_FALLBACK, EXIT_INTERRUPTED = 0, 1, 2, 3, 130

EXIT_CODES_HELP = """\
exit codes: 0 success, or stopped at a collision (trajectory up to it saved);
1 integration failure (max_steps / non-finite state; trajectory so far saved), or the run
file could be written nowhere; 2 bad input (also an output or --plot folder that cannot take
a file: refused before the run); 3 the run file could not be written at RUN.npz and was saved
at the fallback path printed (next to it, or in the temporary folder; 3 takes precedence);
128 + signal number when stopped by a signal: 130 SIGINT (Ctrl-C), 143 SIGTERM, 129 SIGHUP.

signals: SIGINT (Ctrl-C), SIGTERM (kill, timeout, batch schedulers) and SIGHUP (hang-up) stop
the run after the current chunk of steps and the trajectory so far is saved; during the write
of the run file they are deferred until it is complete (SIGKILL or Ctrl-\\ abort without
saving). Temporary files left next to RUN.npz by killed writers are removed at the next run.
"""

UNITS_HELP = """\
units: a scenario's numbers are in its [units] (SI by default: m, kg, s; G = 6.6743e-11
m^3 kg^-1 s^-2) and the simulation runs in them. Times (--h, output times) are in the
scenario's time unit, spins in rad per time unit; angles in scenario files are in degrees.
"""


def _prog() -> str:
    return "f2bp"


class ProgressBar:
    """A text progress bar on a stream (stderr), shown only after ``delay`` seconds and only on a
    terminal; throttled to one redraw per ``interval`` seconds."""

    def __init__(self, t0: float, t1: float, stream=None, width: int = 30, delay: float = 1.0,
                 interval: float = 0.2, force: bool = False):
        self.t0, self.t1 = float(t0), float(t1)
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.delay, self.interval = delay, interval
        self.start = time.monotonic()
        self.last = -math.inf
        self.shown = False
        self.enabled = force or bool(getattr(self.stream, "isatty", lambda: False)())

    def fraction(self, t: float) -> float:
        span = self.t1 - self.t0
        return 1.0 if span <= 0 else min(1.0, max(0.0, (float(t) - self.t0) / span))

    def __call__(self, t: float, fraction: float | None = None) -> None:
        """Update: ``simulate`` calls ``progress(t, fraction)`` between chunks of steps."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.start < self.delay or now - self.last < self.interval:
            return
        self.last = now
        frac = self.fraction(t) if fraction is None else min(1.0, max(0.0, float(fraction)))
        self.draw(frac, now - self.start)

    def draw(self, frac: float, elapsed: float) -> None:
        filled = int(round(frac * self.width))
        eta = elapsed * (1.0 - frac) / frac if frac > 0 else math.inf
        eta_s = f"{eta:6.0f} s" if math.isfinite(eta) else "     ? s"
        try:
            self.stream.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] "
                              f"{100 * frac:5.1f} %  elapsed {elapsed:6.1f} s  left {eta_s}")
            self.stream.flush()
        except OSError:  # the terminal is gone (hang-up): the run goes on without a bar
            self.enabled = self.shown = False
            return
        self.shown = True

    def close(self, frac: float | None = None) -> None:
        if self.shown:
            if frac is not None:
                self.draw(frac, time.monotonic() - self.start)
            try:
                self.stream.write("\n")
                self.stream.flush()
            except OSError:
                pass
            self.shown = False


# ----------------------------------------------------------------------------------------------
# argument parsing
# ----------------------------------------------------------------------------------------------

def _atol(text: str):
    return "scaled" if text == "scaled" else positive_float(text)


_DURATION_RE = re.compile(r"^\s*([-+0-9.eE]+)\s*([A-Za-z_]*)\s*$")


def _duration(text: str) -> tuple[float, str | None]:
    m = _DURATION_RE.match(text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected VALUE [UNIT], e.g. '10 orbits', got {text!r}")
    try:
        v = float(m.group(1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {m.group(1)!r}") from None
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return v, (m.group(2) or None)


def _min_sep(text: str):
    if text in ("bounding", "none"):
        return text
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a distance, 'bounding' or 'none', got {text!r}") from None
    if not (v >= 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def _scenario_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario", metavar="SCENARIO",
        help="a scenario file (.toml) or the name of a shipped scenario (see `f2bp scenarios`)")
    g = parser.add_argument_group(
        "scenario overrides", "replace the scenario's values (validated like the file's)")
    g.add_argument("--order", type=integer_at_least(2), metavar="N",
                   help="order N >= 2 of the mutual-potential expansion (default: the "
                        "scenario's `order`, usually 2)")
    g.add_argument("--method", choices=contract.METHODS,
                   help="integrator: dop853 (adaptive Dormand-Prince 8(5,3)), gbs (adaptive "
                        "Gragg-Bulirsch-Stoer extrapolation, for very tight tolerances), rk4 "
                        "(fixed step, needs --h), splitting (symplectic Lie-group splitting, "
                        "fixed step, needs --h), taylor (adaptive Taylor series of order "
                        "ceil(-ln(rtol)/2 + 1) from the generated recurrences; plain rhs, "
                        "no events)")
    g.add_argument("--rtol", type=positive_float, metavar="X",
                   help="relative tolerance of dop853 / gbs / taylor (dimensionless, > 0)")
    g.add_argument("--atol", type=_atol, metavar="X",
                   help="absolute tolerance of dop853 (in the state's units, > 0), or 'scaled': "
                        "rtol times each state block's size at t0 (R, Pi1, Pi2, Gamma, P)")
    g.add_argument("--h", type=positive_float, metavar="STEP",
                   help="fixed step of rk4 / splitting, in the scenario's time unit (s for SI)")
    g.add_argument("--backend", choices=contract.BACKENDS,
                   help="right-hand side backend: c (compiled on first use) or numpy")
    g.add_argument("--duration", type=_duration, metavar="'VALUE [UNIT]'",
                   help="integration time, e.g. '10 orbits', '3 days', '7200 s'; UNIT: s, min, "
                        "hours, days, orbits (the initial orbital period) or time_units; "
                        "without UNIT, the scenario's time.unit")
    g.add_argument("--outputs", type=integer_at_least(2), metavar="N",
                   help="number of output times, t0 and the end included (replaces the "
                        "scenario's output spacing)")
    g.add_argument("--min-separation", type=_min_sep, metavar="DIST",
                   help="stop as a collision below this centre distance (scenario length "
                        "unit), 'bounding' (sum of the largest semi-axes) or 'none'")


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    ov: dict[str, Any] = {}
    if getattr(args, "order", None) is not None:
        ov["order"] = args.order
    for key in ("method", "rtol", "atol", "backend"):
        if getattr(args, key, None) is not None:
            ov[f"integrator.{key}"] = getattr(args, key)
    if getattr(args, "h", None) is not None:
        ov["integrator.h"] = args.h
        ov["integrator.steps_per_orbit"] = None
    if getattr(args, "duration", None) is not None:
        value, unit = args.duration
        ov["time.duration"] = value
        if unit is not None:
            ov["time.unit"] = unit
    if getattr(args, "outputs", None) is not None:
        ov["time.n_outputs"] = args.outputs
        ov["time.outputs_per_orbit"] = None
        ov["time.output_step"] = None
    ms = getattr(args, "min_separation", None)
    if ms is not None:
        ov["integrator.min_separation"] = False if ms == "none" else ms
    if getattr(args, "no_reconstruct", False):
        ov["output.reconstruct"] = False
    return ov


def build_parser() -> argparse.ArgumentParser:
    fmt = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(
        prog=_prog(), formatter_class=fmt,
        description="Full two-body problem: simulate two rigid bodies in mutual gravitation "
                    "(orbit and spins coupled) from TOML scenarios.",
        epilog=UNITS_HELP + "\nRun `f2bp COMMAND --help` for a command's options.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser(
        "simulate", formatter_class=fmt, help="integrate a scenario and save the run (.npz)",
        description="Integrate a scenario and save the trajectory, parameters and conservation "
                    "diagnostics to an .npz run file (written atomically).",
        epilog=UNITS_HELP + "\n" + EXIT_CODES_HELP + """
example: f2bp simulate didymos -o out/didymos/run.npz --plot out/didymos""")
    _scenario_options(p)
    p.add_argument("-o", "--output", required=True, metavar="RUN.npz",
                   help="run file to write (.npz; folders are created; checked writable "
                        "before the run)")
    p.add_argument("--plot", metavar="DIR",
                   help="also write the PNG plots into DIR (needs matplotlib; checked "
                        "writable before the run)")
    p.add_argument("--no-reconstruct", action="store_true",
                   help="do not integrate body 1's inertial attitude R1 (no inertial positions)")
    g = p.add_argument_group(
        "variational equations",
        "integrate the state-transition matrix Phi(t) = dz(t)/dz0 (and parameter "
        "sensitivities S(t) = dz(t)/dq) with the state in the C loop; saved in the run file "
        "as stm (n, 21, 21), sensitivities (n, 21, k) with sensitivity_names, and the chaos "
        "indicators fli and ftle (docs/analysis.md). dop853, gbs or rk4; not with [[impact]], "
        "[tides] or [sun]; R1 is then not integrated")
    g.add_argument("--stm", action="store_true",
                   help="integrate Phi; print the fast Lyapunov indicator and the finite-time "
                        "Lyapunov exponent at the end; --plot adds chaos.png")
    g.add_argument("--sensitivities", type=sensitivity_names, metavar="NAMES",
                   help="comma-separated parameters q for S = dz/dq (implies --stm): G, m1, "
                        "m2, I1, I2 (their six entries), I2[0,1], T1, T2 (inertia integrals "
                        "of degree 3..N), T2_300; prints d|Gamma|/dq at the end; --plot adds "
                        "sensitivity.png")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar and no summary (errors are still printed)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("scenarios", formatter_class=fmt, help="list the shipped scenarios",
                       description="List the scenarios shipped with f2bp-sym (usable by name).")
    p.set_defaults(func=cmd_scenarios)

    p = sub.add_parser(
        "show", formatter_class=fmt, help="print a scenario's resolved parameters and state",
        description="Print a scenario's resolved parameters (masses, inertia tensors, spins), "
                    "initial state z0, time grid and integrator settings, in its units.",
        epilog=UNITS_HELP)
    _scenario_options(p)
    p.set_defaults(func=cmd_show)

    p = sub.add_parser(
        "plot", formatter_class=fmt, help="write the PNG plots of a run file",
        description="Write PNG plots of a run: relative orbit (body-1 frame), separation, spin "
                    "rates, libration angle of body 2 and the conservation errors.",
        epilog="axes are labelled in the run's units (times in s, h or days).")
    p.add_argument("run", metavar="RUN.npz", help="run file written by `f2bp simulate`")
    p.add_argument("outdir", metavar="DIR", help="folder for the PNGs (created)")
    p.set_defaults(func=cmd_plot)
    add_equilibria_parser(sub, fmt)
    add_ensemble_parser(sub, fmt)
    return parser


def _version() -> str:
    try:
        from importlib.metadata import version  # noqa: PLC0415

        return version("f2bp-sym")
    except Exception:  # noqa: BLE001
        return "unknown"


# ----------------------------------------------------------------------------------------------
# commands
# ----------------------------------------------------------------------------------------------

def _write(stream, text: str) -> None:
    """Write to stdout/stderr; a stream that is gone (an ssh hang-up, a closed pipe) is
    pointed at the null device so that nothing else (nor Python's exit) fails on it."""
    try:
        stream.write(text)
        stream.flush()
    except OSError:
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, AttributeError):
            pass


def _err(msg: str) -> None:
    _write(sys.stderr, f"{_prog()}: error: {msg}\n")


def _note(msg: str) -> None:
    _write(sys.stderr, f"{_prog()}: {msg}\n")


def _say(msg: str) -> None:
    _write(sys.stdout, msg + "\n")


def _reason(exc: OSError) -> str:
    """``"Read-only file system"`` or ``"Not a directory: '/a/b'"`` of an OSError."""
    text = exc.strerror or str(exc) or type(exc).__name__
    return f"{text}: {exc.filename!r}" if exc.filename else text


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n:.1f} TB"  # pragma: no cover


def cmd_scenarios(args: argparse.Namespace) -> int:
    from .scenario import shipped_scenarios  # noqa: PLC0415

    items = shipped_scenarios()
    if not items:
        print("no shipped scenarios found")
        return EXIT_OK
    width = max(len(n) for n in items)
    for name, desc in items.items():
        print(f"{name:<{width}}  {desc}")
    return EXIT_OK


def cmd_show(args: argparse.Namespace) -> int:
    from .scenario import load_scenario  # noqa: PLC0415

    scen = load_scenario(args.scenario, overrides=_overrides(args))
    print(scen.summary())
    return EXIT_OK


def cmd_plot(args: argparse.Namespace) -> int:
    from .output import load_run  # noqa: PLC0415
    from .plots import plot_run  # noqa: PLC0415

    path = Path(args.run)
    if not path.is_file():
        raise F2BPInputError(f"run file {str(path)!r} not found")
    try:
        data = load_run(path)
    except Exception as exc:  # noqa: BLE001
        raise F2BPInputError(f"{path}: not a readable run file ({exc})") from None
    for key in ("t", "z", "I1", "I2"):
        if key not in data:
            raise F2BPInputError(f"{path}: not a run file (no field {key!r})")
    paths = plot_run(data, args.outdir)
    _say(f"wrote {len(paths)} plots to {args.outdir}: " + ", ".join(p.name for p in paths))
    return EXIT_OK


def _check_output(out: Path) -> None:
    """Before the run: ``--output`` must name a file whose folder can take one (created if
    needed; a small file is written, synced and removed there).  Raises F2BPInputError."""
    from .output import probe_folder  # noqa: PLC0415

    if out.is_dir():
        raise F2BPInputError(f"--output {str(out)!r} is a folder; give a file name (run.npz)")
    try:
        probe_folder(out.parent)
    except OSError as exc:
        raise F2BPInputError(
            f"--output {str(out)!r}: cannot create a file in {str(out.parent)!r} "
            f"({_reason(exc)}); nothing was simulated") from None


def _check_plot_dir(folder: Path) -> None:
    """Before the run: ``--plot DIR`` needs matplotlib and a folder that can take files."""
    import importlib.util  # noqa: PLC0415

    from .output import probe_folder  # noqa: PLC0415

    if importlib.util.find_spec("matplotlib") is None:
        raise F2BPInputError("--plot needs matplotlib (pip install 'f2bp-sym[plot]'), or drop "
                             "--plot and run `f2bp plot RUN.npz DIR` later")
    if folder.exists() and not folder.is_dir():
        raise F2BPInputError(f"--plot {str(folder)!r} is a file; give a folder")
    try:
        probe_folder(folder)
    except OSError as exc:
        raise F2BPInputError(f"--plot {str(folder)!r}: cannot create a file there "
                             f"({_reason(exc)}); nothing was simulated") from None


def _clean_stale(folder: Path) -> None:
    """Remove the temporary files that killed writers left in ``folder``; one-line notice."""
    from .output import STALE_AGE, remove_stale_temporaries  # noqa: PLC0415

    removed = remove_stale_temporaries(folder)
    if removed:
        total = sum(size for _, size in removed)
        names = ", ".join(p.name for p, _ in removed[:3]) + (", ..." if len(removed) > 3 else "")
        _note(f"removed {len(removed)} stale temporary file{'s' if len(removed) > 1 else ''} "
              f"({_size(total)}) left in {folder} by killed writes (owner process gone or "
              f"unmodified for {STALE_AGE / 60:.0f} min): {names}")


def _check_space(out: Path, n_outputs: int, reconstruct: bool,
                 sensitivities: int | None = None) -> None:
    """A notice when the output's file system has less room than the run file may need
    (``sensitivities``: None without the variational equations, else the number of
    sensitivity columns)."""
    from .output import estimated_run_bytes, fallback_paths, free_bytes  # noqa: PLC0415

    free = free_bytes(out.parent)
    need = estimated_run_bytes(n_outputs, reconstruct, sensitivities)
    if free is not None and free < need:
        where = fallback_paths(out, errno.ENOSPC)[-1].parent  # the temporary folder
        _note(f"warning: {out.parent} has {_size(free)} free and the run file may need up to "
              f"{_size(need)} (before compression); if it does not fit it is saved in {where}")


def _save(out: Path, sol, scen, settings: dict[str, Any]) -> tuple[Path | None, list[str]]:
    """Save the run to ``out``, else to the first of its fallback paths that takes it.
    Returns the path written (None if none) and one ``"path (reason)"`` per failed attempt."""
    from .output import fallback_paths, save_run  # noqa: PLC0415

    failures: list[str] = []
    try:
        return save_run(out, sol, scenario=scen, settings=settings), failures
    except OSError as exc:
        failures.append(f"{out} ({_reason(exc)})")
        first = exc.errno
    for path in fallback_paths(out, first):
        try:
            return save_run(path, sol, scenario=scen, settings=settings), failures
        except OSError as exc:
            failures.append(f"{path} ({_reason(exc)})")
    return None, failures


def cmd_simulate(args: argparse.Namespace) -> int:
    """``f2bp simulate``: load the scenario; check the output (and plot) folders, remove stale
    temporary files there; integrate (a stop signal ends the run after the current chunk);
    write the run file with signals deferred (else a fallback path); report; plot.  Returns the
    exit code (module docstring)."""
    from .scenario import load_scenario  # noqa: PLC0415

    stop = getattr(args, "signals", None) or StopSignals(_prog())
    scen = load_scenario(args.scenario, overrides=_overrides(args))
    out = Path(args.output)
    _check_output(out)
    plot_dir = Path(args.plot) if args.plot else None
    if plot_dir is not None:
        _check_plot_dir(plot_dir)
    _clean_stale(out.parent)
    try:
        from ..core.integrator import simulate  # noqa: PLC0415
    except ImportError as exc:
        _err(f"the simulation core is not available ({exc})")
        return EXIT_FAIL
    z0, params, t_eval, kwargs = scen.build()
    kwargs, notices = variational_kwargs(scen, kwargs, bool(getattr(args, "stm", False)),
                                         getattr(args, "sensitivities", None))
    for text in notices:
        _note(text)
    _check_space(out, len(t_eval), bool(kwargs.get("reconstruct")),
                 len(kwargs.get("sensitivities", ())) if kwargs.get("variational") else None)
    bar = None if args.quiet else ProgressBar(t_eval[0], t_eval[-1])
    if not args.quiet:
        _note(f"simulating {scen.name}: {len(t_eval)} outputs to t = {t_eval[-1]:.6g} "
              f"{scen.units['time']}, {scen.method}")

    def progress(t: float, fraction: float) -> None:
        """Between chunks of steps: the bar, then a pending stop signal ends the run (status
        "interrupted", the outputs so far kept)."""
        if bar is not None:
            bar(t, fraction)
        stop.check(t, fraction)

    start = time.monotonic()
    applied: list[Any] = []
    try:
        with stop.running():
            if scen.impacts:  # [[impact]] tables: the run stops at each impact (app.impacts)
                from .impacts import run_scenario  # noqa: PLC0415

                sol, applied = run_scenario(scen, z0, params, t_eval, kwargs, progress)
            else:
                sol = simulate(z0, params, t_eval, progress=progress, **kwargs)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        _note(f"interrupted ({stop.name}) before any output was returned; nothing written")
        return stop.exit_code()
    wall = time.monotonic() - start
    status = sol.status
    if bar is not None:
        bar.close(1.0 if status == "success" else None)
    settings = dict(kwargs, order=scen.order, n_outputs=len(t_eval),
                    t_end_requested=float(t_eval[-1]))
    with stop.deferred(f"writing {out}"):
        written, failures = _save(out, sol, scen, settings)
    if written is None:
        _err(f"the run ({status}, {len(sol.t)} outputs) could be written nowhere: "
             + "; ".join(failures) + " -- nothing was saved")
        return EXIT_FAIL
    if written != out:
        _err(f"cannot write {failures[0]}; the run is saved in {written} instead")
    late_signal = stop.signum is not None and status != "interrupted"
    out = written

    n = len(sol.t)
    t_end = float(sol.t[-1]) if n else float("nan")
    tu = scen.units["time"]
    if status == "success":
        code = EXIT_OK
    elif status == "collision":
        code = EXIT_OK
        _note(f"stopped: collision (separation below {scen.min_separation:.6g} "
              f"{scen.units['length']}) at t = {t_end:.6g} {tu}; the trajectory up to it "
              f"({n} outputs) is saved in {out}" if scen.min_separation is not None else
              f"stopped: collision at t = {t_end:.6g} {tu}; trajectory saved in {out}")
    elif status == "interrupted":
        code = stop.exit_code()
        _note(f"interrupted ({stop.name}) at t = {t_end:.6g} {tu}: the partial trajectory "
              f"({n} outputs) is saved in {out}")
    else:
        code = EXIT_FAIL
        msg = sol.message or status
        _err(f"integration stopped ({status}: {msg}) at t = {t_end:.6g} {tu}; the trajectory "
             f"so far ({n} outputs) is saved in {out}")
    if late_signal:
        code = stop.exit_code()
        _note(f"{stop.name} received after the run finished: the complete run is saved in "
              f"{out}; stopping" + (" (no plots)" if plot_dir is not None else ""))
    if written != Path(args.output):
        code = EXIT_FALLBACK
    if not args.quiet:
        diag = sol.diagnostics  # what simulate returned (the run file holds the same)
        _say(f"{status}: {n} outputs, t = {t_end:.6g} {tu}, {wall:.2f} s wall, "
             f"nfev = {sol.nfev}, steps = {sol.nsteps}")
        _say("relative energy drift {:.3e}, Casimir drift {:.3e}, max |R^T R - I| {:.3e}".format(
            diag.get("energy_rel_drift", float("nan")),
            diag.get("casimir_rel_drift", float("nan")),
            diag.get("orthogonality_error", float("nan"))))
        if "energy_solar_rel_change" in diag:  # [sun]: H and C change by the Sun's tide
            _say("with the Sun, H and C are not conserved (the tide's work and torque); "
                 "H + V_ext changed by {:.3e} (relative; the Sun moves, docs/solar.md)".format(
                     diag["energy_solar_rel_change"]))
        for line in variational_report(sol, tu, scen.units["length"]):
            _say(line)
        _say(f"saved {out}")
        if applied:
            from .impacts import impact_report  # noqa: PLC0415

            _say("\n".join(impact_report(sol, applied, params, scen.units["time_s"], tu)))
    if plot_dir is not None and n and stop.signum is None:
        from .plots import plot_run  # noqa: PLC0415

        try:
            paths = plot_run(sol, plot_dir, scenario=scen)  # in memory, not the file
            if applied:
                from .plots import plot_impacts  # noqa: PLC0415

                paths += plot_impacts(sol, plot_dir, applied, scenario=scen)
        except ImportError as exc:
            _err(str(exc))
            return code or EXIT_FAIL
        except OSError as exc:
            _err(f"cannot write the plots to {plot_dir} ({_reason(exc)}); the run is saved in "
                 f"{out}: `f2bp plot {out} {plot_dir}` redoes them")
            return code or EXIT_FAIL
        if not args.quiet:
            _say(f"wrote {len(paths)} plots to {plot_dir}")
    return code


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        return int(exc.code) if isinstance(exc.code, int) else EXIT_INPUT
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return EXIT_INPUT
    stop = StopSignals(_prog())
    args.signals = stop
    try:
        with stop:  # SIGINT, SIGTERM, SIGHUP: see .signals
            return int(args.func(args))
    except F2BPInputError as exc:
        _err(str(exc))
        return EXIT_INPUT
    except KeyboardInterrupt:
        _note(f"interrupted ({stop.name})")
        return stop.exit_code()
    except Exception as exc:  # noqa: BLE001 - one line, no traceback (F2BP_DEBUG=1 for one)
        if os.environ.get("F2BP_DEBUG"):
            raise
        _err(f"{type(exc).__name__}: {exc}")
        return EXIT_FAIL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
