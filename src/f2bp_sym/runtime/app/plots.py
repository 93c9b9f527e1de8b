"""PNG plots of a run (matplotlib, Agg canvas; matplotlib is the optional ``plot`` extra).

:func:`plot_run` takes a :class:`~f2bp_sym.runtime.core.solution.Solution` in memory (with its
scenario for names and units), a run file (read once) or the dict of
:func:`f2bp_sym.runtime.app.output.load_run`, and writes into a folder (the series plotted are
those the Solution owns, or those stored in the file; nothing physical is recomputed here):

* ``orbit.png``: the relative orbit Gamma(t) in body-1 axes, x-y and x-z projections, with body
  1's ellipsoid outline when its semi-axes are known (plus the barycentric inertial orbits when
  R1 was reconstructed);
* ``separation.png``: |Gamma| vs time;
* ``spin.png``: |Omega1| and |Omega2| vs time (Omega1 = I1^-1 (Pi1 - Gamma x P),
  Omega2 = I2^-1 Pi2);
* ``libration.png``: body 2's libration angle: the angle, about the orbit normal
  (Gamma x P), from the direction to body 1 (-Gamma) to body 2's long axis (first column of R)
  projected on the orbit plane; the long axis is taken as undirected (angles modulo 180 deg),
  then unwrapped;
* ``conservation.png``: |relative energy error|, |relative Casimir error| and max|R^T R - I|
  vs time (log scale).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ... import contract

if TYPE_CHECKING:  # pragma: no cover
    from ..core.solution import Solution
    from .scenario import Scenario

__all__ = ["plot_run", "plot_impacts", "libration_angle", "PLOT_FILES"]

PLOT_FILES = ("orbit.png", "separation.png", "spin.png", "libration.png", "conservation.png")


def libration_angle(z: np.ndarray) -> np.ndarray:
    """Libration angle of body 2 in degrees (n,), see the module docstring."""
    z = np.atleast_2d(np.asarray(z, float))
    R = z[:, contract.R].reshape(-1, *contract.block("R").shape)
    Gam, P = z[:, contract.GAMMA], z[:, contract.P]
    nrm = np.cross(Gam, P)
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    a1 = R[:, :, 0]
    a1p = a1 - np.einsum("ni,ni->n", a1, nrm)[:, None] * nrm
    d = -Gam / np.linalg.norm(Gam, axis=1)[:, None]
    sin = np.einsum("ni,ni->n", np.cross(d, a1p), nrm)
    cos = np.einsum("ni,ni->n", d, a1p)
    theta = np.arctan2(sin, cos)
    half = np.unwrap(2.0 * theta) / 2.0  # undirected axis: period pi
    if len(half):
        half -= np.pi * np.round(half[0] / np.pi)  # start in [-90, 90] deg
    return np.degrees(half)


def _time_axis(t: np.ndarray, time_s: float) -> tuple[np.ndarray, str]:
    span = (t[-1] - t[0]) * time_s if len(t) else 0.0
    if span > 20 * 86400:
        return t * time_s / 86400.0, "time [days]"
    if span > 3 * 3600:
        return t * time_s / 3600.0, "time [h]"
    return t * time_s, "time [s]"


def _figure(nrows=1, ncols=1, size=(8.0, 5.0)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _positive(x: np.ndarray) -> np.ndarray:
    x = np.abs(np.asarray(x, float))
    return np.where(x > 0, x, np.nan)


def _run_data(run: Any, scenario: Scenario | None) -> dict[str, Any]:
    """The run as the dict of :func:`~f2bp_sym.runtime.app.output.load_run`."""
    from .output import load_run, run_record  # noqa: PLC0415

    if isinstance(run, dict):
        return run
    if isinstance(run, str | os.PathLike):
        return load_run(run)
    return run_record(run, scenario=scenario)


def plot_run(run: Solution | str | Path | dict[str, Any], outdir: str | Path, dpi: int = 120,
             *, scenario: Scenario | None = None) -> list[Path]:
    """Write the PNGs of a run into ``outdir`` (created); returns their paths.  ``run``: a
    Solution (``scenario`` gives its names, units and body sizes), a run file or its
    :func:`~f2bp_sym.runtime.app.output.load_run` dict."""
    try:
        import matplotlib  # noqa: F401, PLC0415
    except ImportError:
        raise ImportError("plotting needs matplotlib: pip install 'f2bp-sym[plot]'") from None

    data = _run_data(run, scenario)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    t = np.asarray(data["t"], float)
    z = np.asarray(data["z"], float).reshape(-1, contract.NSTATE)
    units = data.get("units") or {}
    L, tname = units.get("length", "m"), units.get("time", "s")
    time_s = float(units.get("time_s", 1.0))
    name = data.get("scenario_name", "run")
    status = data.get("status", "")
    suffix = "" if status in ("", "success") else f" [{status}]"
    n1, n2 = data.get("name1", "body 1"), data.get("name2", "body 2")
    tt, tlabel = _time_axis(t, time_s)
    vec3 = np.empty((0, 3))
    der = {"omega1": np.asarray(data.get("omega1", vec3)),
           "omega2": np.asarray(data.get("omega2", vec3)),
           "separation": np.asarray(data.get("separation", np.empty(0)))}
    paths: list[Path] = []

    def save(fig, fname: str) -> None:
        p = outdir / fname
        fig.savefig(p, dpi=dpi)
        paths.append(p)

    # orbit ---------------------------------------------------------------------------------
    G = z[:, contract.GAMMA]
    inertial = "r1_inertial" in data and "r2_inertial" in data
    fig, axes = _figure(1, 3 if inertial else 2, size=(15.0 if inertial else 11.0, 5.0))
    semi = data.get("semi_axes1")
    for ax, (i, j, lab) in zip(axes[0], ((0, 1, "x-y"), (0, 2, "x-z")), strict=False):
        ax.plot(G[:, i], G[:, j], lw=0.8, label=f"{n2} relative to {n1}")
        if len(G):
            ax.plot(G[0, i], G[0, j], "o", ms=5, label="start")
        if semi is not None:
            phi = np.linspace(0.0, 2.0 * np.pi, 200)
            ax.fill(semi[i] * np.cos(phi), semi[j] * np.sin(phi), color="0.6", alpha=0.6,
                    label=f"{n1} (ellipsoid section)")
        else:
            ax.plot(0.0, 0.0, "k+", ms=10, label=f"{n1} centre")
        ax.set_xlabel(f"{'xyz'[i]} (body-1 frame) [{L}]")
        ax.set_ylabel(f"{'xyz'[j]} (body-1 frame) [{L}]")
        ax.set_title(f"relative orbit, {lab} projection")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    if inertial:
        ax = axes[0][2]
        r1, r2 = np.asarray(data["r1_inertial"]), np.asarray(data["r2_inertial"])
        ax.plot(r1[:, 0], r1[:, 1], lw=0.8, label=n1)
        ax.plot(r2[:, 0], r2[:, 1], lw=0.8, label=n2)
        ax.plot(0.0, 0.0, "k+", ms=10, label="barycentre")
        ax.set_xlabel(f"X (inertial = body-1 frame at t0) [{L}]")
        ax.set_ylabel(f"Y (inertial) [{L}]")
        ax.set_title("barycentric inertial orbits, X-Y")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{name}: orbit{suffix}")
    save(fig, "orbit.png")

    # separation ----------------------------------------------------------------------------
    fig, axes = _figure()
    ax = axes[0][0]
    ax.plot(tt, der["separation"], lw=0.9)
    ax.set_xlabel(tlabel)
    ax.set_ylabel(f"separation |Gamma| [{L}]")
    ax.set_title(f"{name}: separation of the centres of mass{suffix}")
    ax.grid(True, alpha=0.3)
    save(fig, "separation.png")

    # spins ---------------------------------------------------------------------------------
    fig, axes = _figure(2, 1, size=(8.0, 6.5))
    for ax, key, nm in ((axes[0][0], "omega1", n1), (axes[1][0], "omega2", n2)):
        ax.plot(tt, np.linalg.norm(der[key], axis=1), lw=0.9)
        ax.set_ylabel(f"|Omega| of {nm} [rad/{tname}]")
        ax.set_title(f"spin rate of {nm}")
        ax.grid(True, alpha=0.3)
    axes[1][0].set_xlabel(tlabel)
    fig.suptitle(f"{name}: spin rates{suffix}")
    save(fig, "spin.png")

    # libration -----------------------------------------------------------------------------
    fig, axes = _figure()
    ax = axes[0][0]
    ax.plot(tt, libration_angle(z), lw=0.9)
    ax.set_xlabel(tlabel)
    ax.set_ylabel("libration angle [deg]")
    ax.set_title(f"{name}: libration of {n2} (long axis vs direction to {n1}){suffix}")
    ax.grid(True, alpha=0.3)
    save(fig, "libration.png")

    # conservation --------------------------------------------------------------------------
    fig, axes = _figure()
    ax = axes[0][0]
    plotted = False
    for key, lab in (("energy_rel_error", "|H - H0| / |H0|"),
                     ("casimir_rel_error", "|C - C0| / |C0|"),
                     ("orthogonality", "max |R^T R - I|")):
        if key in data and np.any(np.isfinite(_positive(data[key]))):
            ax.semilogy(tt, _positive(data[key]), lw=0.8, label=lab)
            plotted = True
    if plotted:
        ax.legend(loc="lower right", fontsize=8)
    else:
        ax.text(0.5, 0.5, "no errors recorded (all zero or unavailable)", ha="center",
                transform=ax.transAxes)
    ax.set_xlabel(tlabel)
    ax.set_ylabel("relative error (dimensionless)")
    ax.set_title(f"{name}: conservation of energy, Casimir and orthogonality{suffix}")
    ax.grid(True, which="both", alpha=0.3)
    save(fig, "conservation.png")

    # variational equations (f2bp simulate --stm / --sensitivities) -------------------------
    if "fli" in data and "ftle" in data:
        fig, axes = _figure(2, 1, size=(8.0, 6.5))
        axes[0][0].plot(tt, np.asarray(data["fli"], float), lw=0.9)
        axes[0][0].set_ylabel("fast Lyapunov indicator")
        axes[0][0].set_title("max over t' <= t of ln sigma_max(D^-1 Phi(t') D)")
        axes[1][0].plot(tt, np.asarray(data["ftle"], float), lw=0.9)
        axes[1][0].set_ylabel(f"finite-time Lyapunov exponent [1/{tname}]")
        axes[1][0].set_xlabel(tlabel)
        for ax in (axes[0][0], axes[1][0]):
            ax.grid(True, alpha=0.3)
        fig.suptitle(f"{name}: chaos indicators from the state-transition matrix{suffix}")
        save(fig, "chaos.png")
    if "sensitivities" in data and "sensitivity_names" in data:
        S = np.asarray(data["sensitivities"], float)
        names = [str(x) for x in np.asarray(data["sensitivity_names"]).reshape(-1)]
        vec = np.asarray(data["params_vector"], float)
        index = contract.sensitivity_parameters(int(data["order"]))
        g = z[:, contract.GAMMA]
        r = np.linalg.norm(g, axis=1)
        dr = np.einsum("ni,nik->nk", g / r[:, None], S[:, contract.GAMMA, :])
        fig, axes = _figure()
        ax = axes[0][0]
        for k, nm in enumerate(names):
            ax.plot(tt, vec[index[nm]] * dr[:, k] / r, lw=0.9, label=nm)
        ax.set_xlabel(tlabel)
        ax.set_ylabel("(q / |Gamma|) d|Gamma|/dq")
        ax.set_title(f"{name}: relative sensitivity of the separation{suffix}")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
        save(fig, "sensitivity.png")
    return paths


def plot_impacts(sol: Solution, outdir: str | Path, applied: Any, dpi: int = 120, *,
                 scenario: Scenario | None = None) -> list[Path]:
    """``period.png``: the sidereal period of each complete orbit (from the run's half-plane
    crossings, :func:`f2bp_sym.runtime.core.orbit.sidereal_periods`) with the impact times;
    ``libration_after_impact.png``: body 2's libration angle from the first impact on.
    ``applied``: the impacts of :func:`f2bp_sym.runtime.app.impacts.run_with_impacts`."""
    from ..core.orbit import sidereal_periods  # noqa: PLC0415

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    units = scenario.units if scenario is not None else {}
    time_s = float(units.get("time_s", 1.0))
    name = scenario.name if scenario is not None else "run"
    paths: list[Path] = []
    mid, periods = sidereal_periods(sol.events, t0=float(sol.t[0]) if sol.t.size else None)
    fig, axes = _figure()
    ax = axes[0][0]
    span = np.array([0.0, float(sol.t[-1] - sol.t[0]) if sol.t.size > 1 else 1.0])
    scaled, tlabel = _time_axis(span, time_s)  # the run's time unit, applied to all times
    scale = scaled[1] / span[1]
    ax.plot(mid * scale, periods * time_s / 3600.0, "o-", ms=4, lw=0.8, label="sidereal period")
    for imp in applied:
        ax.axvline(imp.t * scale, color="C3", lw=0.8, ls="--", label=f"impact {imp.spec.name}")
    ax.set_xlabel(tlabel)
    ax.set_ylabel("period of each orbit [h]")
    ax.set_title(f"{name}: sidereal period per orbit (half-plane crossings)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    p = outdir / "period.png"
    fig.savefig(p, dpi=dpi)
    paths.append(p)

    if applied:
        keep = sol.t >= applied[0].t
        fig, axes = _figure()
        ax = axes[0][0]
        tt, tlabel = _time_axis(sol.t[keep], time_s)
        ax.plot(tt, libration_angle(sol.z[keep]), lw=0.9)
        ax.set_xlabel(tlabel)
        ax.set_ylabel("libration angle [deg]")
        ax.set_title(f"{name}: libration after the impact")
        ax.grid(True, alpha=0.3)
        p = outdir / "libration_after_impact.png"
        fig.savefig(p, dpi=dpi)
        paths.append(p)
    return paths
