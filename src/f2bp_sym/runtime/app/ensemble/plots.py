"""Summary plots of an ensemble store: a histogram of each summary output over the samples that
succeeded, and a scatter of ``period_change`` (or another output) against each varied input."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .deps import import_xarray
from .outputs import FLOAT_OUTPUTS, STATUS_CODES
from .store import ATTRS_KEY

__all__ = ["open_results", "plot_ensemble"]

HISTOGRAMS = ("period_change", "libration_amplitude", "final_a", "final_e", "energy_drift")


def open_results(store: str | Path) -> Any:
    """The store as an ``xarray.Dataset`` (``xarray.open_zarr``, dimension ``sample``)."""
    xr = import_xarray()
    return xr.open_zarr(str(store), consolidated=True)


def _label(ds: Any, name: str) -> str:
    units = ds[name].attrs.get("units", "")
    return f"{name} [{units}]" if units and units != "1" else name


def plot_ensemble(store: str | Path, outdir: str | Path, output: str = "period_change",
                  dpi: int = 110) -> list[Path]:
    """Write ``hist_<output>.png`` for the summary outputs and ``scatter_<output>_vs_<input>.png``
    for each varied input into ``outdir``; returns the paths. Samples whose status is not
    success are left out (their count is in the titles)."""
    try:
        import matplotlib  # noqa: PLC0415

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415
    except ImportError:
        raise ImportError("plotting needs matplotlib: pip install 'f2bp-sym[plot]'") from None
    if output not in FLOAT_OUTPUTS:
        raise ValueError(f"output must be one of {', '.join(FLOAT_OUTPUTS)}, got {output!r}")
    ds = open_results(store)
    meta = ds.attrs[ATTRS_KEY]
    ok = np.asarray(ds["status"].values == STATUS_CODES["success"])
    n_bad = int((~ok).sum())
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    note = f"{int(ok.sum())} successful samples" + (f", {n_bad} left out" if n_bad else "")
    for name in HISTOGRAMS:
        vals = np.asarray(ds[name].values)[ok]
        vals = vals[np.isfinite(vals)]
        if not vals.size:
            continue
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.hist(vals, bins=max(5, min(50, int(np.sqrt(vals.size)) * 2)))
        ax.set_xlabel(_label(ds, name))
        ax.set_ylabel("samples")
        ax.set_title(f"{name}: {note}", fontsize=9)
        fig.tight_layout()
        p = outdir / f"hist_{name}.png"
        fig.savefig(p, dpi=dpi)
        plt.close(fig)
        paths.append(p)
    y = np.asarray(ds[output].values)
    for inp in meta["inputs"]:
        x = np.asarray(ds[inp].values)
        keep = ok & np.isfinite(y)
        fig, ax = plt.subplots(figsize=(6, 4))
        if x.dtype.kind in "fiub":
            ax.scatter(x[keep], y[keep], s=8)
        else:  # a string-valued choice: one column per value
            levels = sorted(set(x[keep].tolist()))
            pos = {v: k for k, v in enumerate(levels)}
            ax.scatter([pos[v] for v in x[keep]], y[keep], s=8)
            ax.set_xticks(range(len(levels)), levels)
        ax.set_xlabel(inp)
        ax.set_ylabel(_label(ds, output))
        ax.set_title(f"{output} against {inp}: {note}", fontsize=9)
        fig.tight_layout()
        p = outdir / f"scatter_{output}_vs_{inp}.png"
        fig.savefig(p, dpi=dpi)
        plt.close(fig)
        paths.append(p)
    return paths
