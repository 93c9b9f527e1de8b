"""The optional dependencies of the ensemble layer (the ``ensemble`` extra: ``dask[distributed]``,
``zarr``, ``xarray``), imported only inside these functions, with an error that names the extra
when one is missing. Nothing else in the runtime imports them (``make lint``: the import-linter
contract and rule 8 of ``tests/test_layers.py``), except ``Solution.to_xarray``'s lazy xarray."""

from __future__ import annotations

from types import ModuleType

__all__ = ["EXTRA_HINT", "missing", "import_distributed", "import_xarray", "import_zarr"]

#: how to install the extra (named in every missing-dependency error)
EXTRA_HINT = "pip install 'f2bp-sym[ensemble]'"


def missing(what: str, exc: BaseException) -> ImportError:
    """The error for a missing dependency ``what`` of the ensemble extra."""
    return ImportError(f"ensembles need {what} (import failed: {exc}); install the ensemble "
                       f"extra: {EXTRA_HINT}")


def import_distributed() -> ModuleType:
    """``dask.distributed`` (the scheduler, ``LocalCluster``, ``Client``)."""
    try:
        import dask  # noqa: F401, PLC0415
        import distributed  # noqa: PLC0415
    except ImportError as exc:
        raise missing("dask[distributed]", exc) from None
    return distributed


def import_zarr() -> ModuleType:
    """``zarr`` (the result store)."""
    try:
        import zarr  # noqa: PLC0415
    except ImportError as exc:
        raise missing("zarr", exc) from None
    return zarr


def import_xarray() -> ModuleType:
    """``xarray`` (reading the store, ``Solution.to_xarray``)."""
    try:
        import xarray  # noqa: PLC0415
    except ImportError as exc:
        raise missing("xarray", exc) from None
    return xarray
