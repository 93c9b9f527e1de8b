"""Ensembles: Monte Carlo over a scenario's uncertain fields on Dask, results in Zarr.

Modules: :mod:`.spec` (the ``[ensemble]`` table, :class:`Ensemble`, counter-based per-sample
values), :mod:`.outputs` (one sample's run and summary, NumPy only), :mod:`.store` (the Zarr
layout, completion flags, metadata, resume checks), :mod:`.execute` (the tasks, the local or
remote Dask cluster), :mod:`.command` (``f2bp ensemble``), :mod:`.plots` (summary plots),
:mod:`.deps` (the lazy imports of dask/distributed, zarr and xarray: the ``ensemble`` extra).

Only :mod:`.store`, :mod:`.execute` and :mod:`.plots` need the extra, and only when called.
See docs/ensemble.md.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Ensemble", "Variable"]


def __getattr__(name: str) -> Any:
    """``Ensemble`` and ``Variable`` on first use (``f2bp --help`` does not load the scenario
    machinery)."""
    if name in __all__:
        from . import spec  # noqa: PLC0415

        return getattr(spec, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
