"""Install-time build of the C libraries (the rest of the packaging is in pyproject.toml).

``pip install .`` (a regular, non-editable install or ``pip wheel``) compiles, for each order of
``[tool.f2bp-sym] orders``, the same shared library that ``CBackend`` would compile at first use
(inputs from :func:`f2bp_sym.runtime.core.cbuild.library_inputs`, read from the files being
installed) into ``f2bp_sym/runtime/core/_lib/`` with a ``manifest.json`` recording each
library's input digest; at run time ``CBackend`` loads it when the digest of what it would
compile is the recorded one, so the first ``f2bp simulate`` needs no compiler.  Without a C
compiler (or when a compilation fails) the install still succeeds with a warning, and the run
time compiles at first use as before.  Editable installs do not prebuild.

The wheel then holds shared objects, so it is tagged for the platform (``py3-none-<platform>``:
the libraries do not use the Python C API).
"""

from __future__ import annotations

import importlib.util
import shutil
import tomllib
import warnings
from pathlib import Path
from types import ModuleType

from setuptools import Distribution, setup
from setuptools.command.bdist_wheel import bdist_wheel
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
#: package folders inside the build tree (see package-dir in pyproject.toml)
CORE = Path("f2bp_sym", "runtime", "core")
GENERATED = Path("f2bp_sym", "_generated")


def _load_cbuild(path: Path) -> ModuleType:
    """``cbuild.py`` loaded by file path (it imports the standard library alone; the package
    itself needs NumPy, which the build environment does not have)."""
    spec = importlib.util.spec_from_file_location("f2bp_sym_cbuild_at_install", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def configured_orders() -> list[int]:
    """``[tool.f2bp-sym] orders`` of pyproject.toml."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return [int(n) for n in config["tool"]["f2bp-sym"]["orders"]]


def _warn(text: str) -> None:
    """A warning that pip shows (its log of the build) and that a warnings filter can catch."""
    print(f"WARNING: f2bp-sym: {text}", flush=True)
    warnings.warn(f"f2bp-sym: {text}", stacklevel=2)


class BuildPyWithLibraries(build_py):
    """``build_py`` that also compiles the C library of every configured order."""

    def run(self) -> None:
        editable = getattr(self, "editable_mode", False)
        stale = Path(self.build_lib) / "f2bp_sym"
        if not editable and stale.is_dir():
            # an earlier in-tree build leaves files that are gone from the sources (e.g. a
            # split C file), which would go into the wheel and into the library's inputs
            shutil.rmtree(stale)
        super().run()
        if not editable:
            self.build_libraries()

    def build_libraries(self) -> None:
        build = Path(self.build_lib)
        cbuild = _load_cbuild(build / CORE / "cbuild.py")
        libraries = {}
        for order in configured_orders():
            try:
                src, hdr = cbuild.library_inputs(order, build / GENERATED, build / CORE / "csrc")
            except FileNotFoundError as exc:
                _warn(f"order {order} is configured but has no generated C code ({exc}): "
                      f"run `make derive`")
                continue
            libraries[f"f2bp_o{order}"] = (src, hdr)
        out = build / CORE / "_lib"
        print(f"f2bp-sym: compiling the C libraries of {', '.join(libraries)} into {out}",
              flush=True)
        try:
            manifest = cbuild.prebuild(libraries, out)
        except cbuild.CompilerNotFoundError as exc:
            _warn(f"C libraries not built at install time ({exc}); they are compiled at "
                  f"first use instead (or the NumPy fallback runs without a compiler)")
            return
        for name, entry in manifest["libraries"].items():
            print(f"f2bp-sym: built {name} ({entry['file']}, inputs {entry['inputs'][:12]})")
        for name, message in manifest["failed"].items():
            _warn(f"{name} failed to compile at install time; it is compiled at first use "
                  f"instead, where the error is raised:\n{message}")


class BinaryDistribution(Distribution):
    """The distribution carries shared libraries: installed to platlib, in a platform wheel."""

    def has_ext_modules(self) -> bool:
        return True


class PlatformWheel(bdist_wheel):
    """The platform wheel's tag, for any Python 3 (the libraries do not use the Python C API):
    ``py3-none-<platform>``."""

    def get_tag(self) -> tuple[str, str, str]:
        _, _, plat = super().get_tag()
        return "py3", "none", plat


setup(distclass=BinaryDistribution,
      cmdclass={"build_py": BuildPyWithLibraries, "bdist_wheel": PlatformWheel})
