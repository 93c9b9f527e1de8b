"""The ``f2bp equilibria SCENARIO`` command: the family of relative equilibria of a scenario's
bodies against separation, with stability and fundamental frequencies (docs/analysis.md).

Registered in :mod:`.cli` by :func:`add_equilibria_parser`; the work is done by
:mod:`f2bp_sym.runtime.analysis` (Newton on the generated equations, leaf-restricted
linearisation, energy-Casimir test, named modes).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..analysis.kinds import KINDS
from ..core.errors import F2BPInputError
from .argtypes import integer_at_least, positive_float

if TYPE_CHECKING:  # pragma: no cover - imported when the command runs
    from ..analysis.family import Family

__all__ = ["add_equilibria_parser", "cmd_equilibria", "family_table", "write_family_plots"]

_EPILOG = """\
What is computed: for each separation d, the relative equilibrium of the kind asked for (both
bodies rotating rigidly together at the rate n; a fixed point of the reduced equations) by
Newton's method on the generated equations of the scenario's order; its linearisation on the
symplectic leaf (14 eigenvalues: 7 modes), classified elliptic / hyperbolic / complex quartet;
the energy-Casimir test (definite second variation of H + mu C on the leaf: nonlinearly
stable; otherwise inconclusive); the modes' periods in hours, named after the motion they
move most (libration of the secondary, orbit tilt, radial, angular-momentum tilt, ...).
Turning points of the angular momentum along the family and changes of stability are listed.

Default separations: 15 values from 0.8 to 6 times the scenario's initial separation, plus
that separation itself (whose modes are listed in detail).
Units: the scenario's (SI for the shipped ones); periods are printed in hours.

example: f2bp equilibria didymos --plot out/eq"""


def add_equilibria_parser(sub: Any, fmt: type = argparse.RawDescriptionHelpFormatter) -> None:
    """Add the ``equilibria`` sub-command to the sub-parsers ``sub`` of the ``f2bp`` parser."""
    p = sub.add_parser(
        "equilibria", formatter_class=fmt,
        help="relative equilibria of a scenario's bodies: family, stability, frequencies",
        description="Continue the relative equilibria (doubly synchronous by default) of a "
                    "scenario's two bodies in separation and print, for each, the mean motion, "
                    "stability and the periods of the 7 fundamental modes.",
        epilog=_EPILOG)
    p.add_argument("scenario", metavar="SCENARIO",
                   help="a scenario file (.toml) or the name of a shipped scenario")
    p.add_argument("--kind", choices=KINDS, default="doubly_synchronous",
                   help="which equilibrium: both long axes on the line of centres "
                        "(doubly_synchronous = aligned) or the secondary's across it "
                        "(perpendicular)")
    p.add_argument("--order", type=integer_at_least(2), metavar="N",
                   help="order N >= 2 of the mutual potential (default: the scenario's)")
    p.add_argument("--from", dest="d_from", type=positive_float, metavar="D",
                   help="first separation (scenario length unit)")
    p.add_argument("--to", dest="d_to", type=positive_float, metavar="D",
                   help="last separation (scenario length unit)")
    p.add_argument("--count", type=integer_at_least(2), default=15, metavar="N",
                   help="number of separations (default 15)")
    p.add_argument("--plot", metavar="DIR",
                   help="write frequencies.png and eigenvalues.png against separation into DIR "
                        "(needs matplotlib)")
    p.add_argument("--backend", choices=("c", "numpy"), default="c",
                   help="right-hand side backend (default c)")
    p.set_defaults(func=cmd_equilibria)


def family_table(fam: Family, time_s: float = 1.0, length: str = "m") -> str:
    """The family as text: one row per member, the modes of each, the turning points and the
    stability changes."""
    rows = [f"{'d [' + length + ']':>12} {'n [rad/s]':>12} {'P_orb [h]':>10} "
            f"{'L':>12}  stability / mode periods [h]"]
    for m in fam.members:
        eq, lin = m.equilibrium, m.linearisation
        per = ", ".join(
            f"{md.period * time_s / 3600.0:.4g}" if md.kind == "elliptic"
            else "zero" if md.kind == "zero"
            else f"{md.kind}({md.period * time_s / 3600.0:.3g} h e-fold)" for md in m.modes)
        rows.append(f"{eq.separation:12.6g} {eq.n / time_s:12.6g} "
                    f"{eq.period * time_s / 3600.0:10.5g} {eq.angular_momentum:12.6g}  "
                    f"{lin.verdict}\n{'':50}{per}")
    out = ["\n".join(rows)]
    if fam.turning_points:
        out.append("turning points of L(d): " + "; ".join(
            f"between {a:.6g} and {b:.6g}" for a, b in fam.turning_points))
    if fam.stability_changes:
        out.append("stability changes: " + "; ".join(
            f"{s} -> {t} between {a:.6g} and {b:.6g}" for a, b, s, t in fam.stability_changes))
    return "\n".join(out)


def _modes_table(member: Any, time_s: float) -> str:
    eq = member.equilibrium
    lines = [f"modes at d = {eq.separation:.6g} (n = {eq.n / time_s:.6g} rad/s, orbit period "
             f"{eq.period * time_s / 3600.0:.5g} h):"]
    for md in member.modes:
        lines.append(f"  {md.kind:10s} omega/n = {md.omega / eq.n:9.6f}  period "
                     f"{md.period * time_s / 3600.0:10.5g} h  {md.name}")
    return "\n".join(lines)


def _save_atomic(fig: Any, path: Path) -> None:
    fd, tmp = tempfile.mkstemp(suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes it 0600; a plot is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_family_plots(fam: Family, outdir: str | Path, time_s: float = 1.0,
                       length: str = "m") -> list[Path]:
    """``frequencies.png`` (mode frequencies / n and growth rates against separation) and
    ``eigenvalues.png`` (the leaf spectra in the complex plane, coloured by separation)."""
    import matplotlib  # noqa: PLC0415
    import numpy as np  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    d = np.array([m.equilibrium.separation for m in fam.members])
    fig, ax = plt.subplots(figsize=(8, 5))
    for m, dk in zip(fam.members, d, strict=True):
        for md in m.modes:
            style = "o" if md.kind == "elliptic" else "x"
            color = "C0" if md.kind == "elliptic" else "C3"
            ax.plot(dk, md.omega / m.equilibrium.n, style, color=color, ms=4)
    for a, b, _, _ in fam.stability_changes:
        ax.axvspan(a, b, color="0.85")
    ax.set_xlabel(f"separation [{length}]")
    ax.set_ylabel("mode frequency / n (o elliptic, x growth rate)")
    ax.set_title(f"{fam.kind} family: fundamental frequencies")
    paths = [outdir / "frequencies.png", outdir / "eigenvalues.png"]
    _save_atomic(fig, paths[0])
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 6))
    for m, dk in zip(fam.members, d, strict=True):
        lam = m.linearisation.eigenvalues / m.equilibrium.n
        sc = ax.scatter(lam.real, lam.imag, c=np.full(lam.shape, dk), vmin=d.min(),
                        vmax=d.max(), s=10, cmap="viridis")
    fig.colorbar(sc, ax=ax, label=f"separation [{length}]")
    ax.set_xlabel("Re(lambda) / n")
    ax.set_ylabel("Im(lambda) / n")
    ax.set_title("leaf spectra")
    _save_atomic(fig, paths[1])
    plt.close(fig)
    return paths


def cmd_equilibria(args: argparse.Namespace) -> int:
    """Run ``f2bp equilibria`` (see the parser's help); exit code 0, 2 on bad input."""
    import numpy as np  # noqa: PLC0415

    from ..analysis.family import equilibrium_family  # noqa: PLC0415
    from .scenario import load_scenario  # noqa: PLC0415

    overrides = {} if args.order is None else {"order": args.order}
    scen = load_scenario(args.scenario, overrides=overrides)
    d0 = float(np.linalg.norm(scen.Gamma))
    lo = args.d_from if args.d_from is not None else 0.8 * d0
    hi = args.d_to if args.d_to is not None else 6.0 * d0
    if not hi > lo:
        raise F2BPInputError(f"--to ({hi!r}) must exceed --from ({lo!r})")
    time_s = float(scen.units["time_s"])
    length = scen.units["length"]
    grid = np.linspace(lo, hi, args.count)
    if lo <= d0 <= hi:  # the scenario's own separation is one of the members
        grid = np.unique(np.append(grid, d0))
    fam = equilibrium_family(scen.params(), grid, args.kind, backend=args.backend)
    print(f"{scen.name}: {fam.kind} relative equilibria, order {scen.order}")
    print(family_table(fam, time_s, length))
    near = min(fam.members, key=lambda m: abs(m.equilibrium.separation - d0))
    print(_modes_table(near, time_s))
    if args.plot:
        paths = write_family_plots(fam, args.plot, time_s, length)
        print(f"wrote {len(paths)} plots to {args.plot}")
    sys.stdout.flush()
    return 0
