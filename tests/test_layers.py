"""Layer rules of the package (run by ``make lint`` and by the test suite).

Two independent checkers enforce the same rules:

* import-linter (``lint-imports``), with the contracts in ``[tool.importlinter]`` of
  ``pyproject.toml``;
* an AST scan of every module (:func:`import_graph`), which also sees what import-linter cannot
  express: lazy imports inside functions and ``importlib.import_module("...")`` calls with a
  literal name, module-level import cycles, the generated code (mapped from ``generated/``, where
  import-linter does not look) and the ``#include`` lines of the C sources.

The rules (:data:`RULES`):

1. the runtime (``f2bp_sym.runtime``), ``f2bp_sym.contract``, the package face ``f2bp_sym`` and
   the generated code never import SymPy or Jinja2, directly or through another module;
2. the symbolic layers (definitions, derivation, verification, codegen) never import the runtime;
3. within the runtime ``app -> bodies -> core`` (and ``app -> analysis -> bodies``): core imports
   neither bodies, analysis nor app, bodies neither analysis nor app, analysis not app;
4. ``f2bp_sym.contract`` imports nothing from the package, nor NumPy, SymPy or Jinja2;
5. the runtime never imports the package face ``f2bp_sym`` (its ``__init__``);
6. no import cycles anywhere in ``f2bp_sym``;
7. the generated Python modules import NumPy (and the standard ``math``) alone, the generated
   and stepper C sources include C99 standard headers and each other alone;
8. only the ensemble package (``runtime.app.ensemble``) imports the ``ensemble`` extra (dask,
   distributed, zarr, xarray), and ``runtime.core.solution`` xarray (``Solution.to_xarray``):
   with rule 3 the core, bodies and analysis can never reach dask.

Each rule is shown to fail on a planted violation: a synthetic package tree that keeps every
rule, and one copy of it per rule with a single violating (lazy) import added.
"""

from __future__ import annotations

import ast
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = "f2bp_sym"

Graph = Mapping[str, set[str]]
"""module name -> names of the modules it imports (package modules and top-level externals)"""

# --------------------------------------------------------------------------------------------
# the AST import scan
# --------------------------------------------------------------------------------------------


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _module_files(folder: Path, package: str) -> dict[str, Path]:
    """Module name -> file for every ``*.py`` below ``folder`` (the package ``package``)."""
    out: dict[str, Path] = {}
    for path in sorted(folder.rglob("*.py")):
        parts = list(path.relative_to(folder).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join([package, *parts])] = path
    return out


def _imports_of(tree: ast.AST, name: str, is_package: bool, known: set[str]) -> set[str]:
    """Every module that the module ``name`` imports (at any depth in its code, i.e. lazy
    imports in functions too; ``if TYPE_CHECKING:`` blocks excluded, they never run)."""
    base = name if is_package else name.rpartition(".")[0]
    found: set[str] = set()

    def resolve(mod: str) -> str:
        if mod == PKG or mod.startswith(PKG + "."):
            while mod not in known and "." in mod:  # an attribute of a module, not a module
                mod = mod.rpartition(".")[0]
            return mod
        return mod.partition(".")[0]  # external: its top-level package

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(resolve(a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                anchor = base.rsplit(".", node.level - 1)[0] if node.level > 1 else base
                mod = f"{anchor}.{node.module}" if node.module else anchor
            else:
                mod = node.module or ""
            if mod != "__future__":
                for a in node.names:
                    sub = f"{mod}.{a.name}"
                    found.add(resolve(sub) if sub in known else resolve(mod))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr == "import_module" and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            found.add(resolve(node.args[0].value))
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    found.discard(name)
    return found


def import_graph(folders: Mapping[str, Path]) -> dict[str, set[str]]:
    """The import graph of the packages ``{package name: folder}`` (see :data:`Graph`)."""
    files: dict[str, Path] = {}
    for package, folder in folders.items():
        files.update(_module_files(folder, package))
    known = set(files)
    return {name: _imports_of(ast.parse(path.read_text(), str(path)), name,
                              path.name == "__init__.py", known)
            for name, path in files.items()}


def repo_graph() -> dict[str, set[str]]:
    """The import graph of the checkout: ``src/f2bp_sym``, ``generated/`` (as
    ``f2bp_sym._generated``) and ``templates/`` (as ``f2bp_sym.codegen.templates``)."""
    return import_graph({PKG: ROOT / "src" / PKG, f"{PKG}._generated": ROOT / "generated",
                         f"{PKG}.codegen.templates": ROOT / "templates"})


# --------------------------------------------------------------------------------------------
# the rules: each maps a graph to its violations (empty: kept)
# --------------------------------------------------------------------------------------------


def _under(name: str, *prefixes: str) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def _internal(name: str) -> bool:
    return _under(name, PKG)


def _paths_from(graph: Graph, start: str) -> dict[str, list[str]]:
    """Every module reachable from ``start`` with one import chain leading to it (BFS)."""
    chains = {start: [start]}
    todo = [start]
    while todo:
        mod = todo.pop(0)
        for dep in sorted(graph.get(mod, ())):
            if dep not in chains:
                chains[dep] = [*chains[mod], dep]
                if _internal(dep):
                    todo.append(dep)
    return chains


def _forbidden(graph: Graph, sources: Callable[[str], bool], forbidden: Callable[[str], bool],
               indirect: bool = True) -> list[str]:
    out = []
    for mod in sorted(m for m in graph if sources(m)):
        chains = _paths_from(graph, mod) if indirect else {d: [mod, d] for d in graph[mod]}
        out += [" -> ".join(chain) for dep, chain in sorted(chains.items())
                if dep != mod and forbidden(dep)]
    return out


RUNTIME = f"{PKG}.runtime"
SYMBOLIC = tuple(f"{PKG}.{n}" for n in ("definitions", "derivation", "verification", "codegen"))


def rule_runtime_numpy_only(graph: Graph) -> list[str]:
    """Rule 1: runtime, contract, face and generated code never reach SymPy or Jinja2."""
    return _forbidden(graph, lambda m: m == PKG or _under(m, RUNTIME, f"{PKG}.contract",
                                                         f"{PKG}._generated"),
                      lambda m: m in ("sympy", "jinja2"))


def rule_symbolic_without_runtime(graph: Graph) -> list[str]:
    """Rule 2: definitions/derivation/verification/codegen never reach the runtime."""
    return _forbidden(graph, lambda m: _under(m, *SYMBOLIC), lambda m: _under(m, RUNTIME))


def rule_runtime_layers(graph: Graph) -> list[str]:
    """Rule 3: app -> bodies -> core (core reaches neither bodies nor app, bodies not app), and
    the analysis package sits between app and bodies (neither core nor bodies reach it, it does
    not reach app)."""
    core, bodies, app, analysis = (f"{RUNTIME}.{n}" for n in ("core", "bodies", "app",
                                                              "analysis"))
    return (_forbidden(graph, lambda m: _under(m, core),
                       lambda m: _under(m, bodies, app, analysis))
            + _forbidden(graph, lambda m: _under(m, bodies), lambda m: _under(m, app, analysis))
            + _forbidden(graph, lambda m: _under(m, analysis), lambda m: _under(m, app)))


def rule_contract_pure(graph: Graph) -> list[str]:
    """Rule 4: the contract imports nothing from the package, nor NumPy/SymPy/Jinja2."""
    return _forbidden(graph, lambda m: m == f"{PKG}.contract",
                      lambda m: _internal(m) or m in ("numpy", "sympy", "jinja2"), indirect=False)


def rule_runtime_without_face(graph: Graph) -> list[str]:
    """Rule 5: no runtime module imports the package face ``f2bp_sym`` itself."""
    return _forbidden(graph, lambda m: _under(m, RUNTIME), lambda m: m == PKG, indirect=False)


def import_cycles(graph: Graph) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), i.e. the import
    cycles among the package's modules."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph) + 100))

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(d for d in graph.get(v, ()) if d in graph):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def rule_acyclic(graph: Graph) -> list[str]:
    """Rule 6: no import cycle among the modules of ``f2bp_sym``."""
    return [" <-> ".join(c) for c in import_cycles(graph)]


def rule_generated_numpy_only(graph: Graph) -> list[str]:
    """Rule 7 (Python part): generated modules import ``numpy`` and ``math`` alone."""
    return _forbidden(graph, lambda m: _under(m, f"{PKG}._generated"),
                      lambda m: m not in ("numpy", "math"), indirect=False)


ENSEMBLE_EXTRA = ("dask", "distributed", "zarr", "xarray")


def rule_ensemble_extra_only(graph: Graph) -> list[str]:
    """Rule 8: dask/distributed/zarr/xarray imported by the ensemble package alone (xarray also
    by ``core.solution``)."""
    ens = f"{RUNTIME}.app.ensemble"
    return (_forbidden(graph, lambda m: not _under(m, ens, f"{RUNTIME}.core.solution"),
                       lambda m: m in ENSEMBLE_EXTRA, indirect=False)
            + _forbidden(graph, lambda m: m == f"{RUNTIME}.core.solution",
                         lambda m: m in ENSEMBLE_EXTRA and m != "xarray", indirect=False))


RULES: dict[str, Callable[[Graph], list[str]]] = {
    "runtime_numpy_only": rule_runtime_numpy_only,
    "symbolic_without_runtime": rule_symbolic_without_runtime,
    "runtime_layers": rule_runtime_layers,
    "contract_pure": rule_contract_pure,
    "runtime_without_face": rule_runtime_without_face,
    "acyclic": rule_acyclic,
    "generated_numpy_only": rule_generated_numpy_only,
    "ensemble_extra_only": rule_ensemble_extra_only,
}

#: the C99 standard headers (ISO/IEC 9899:1999, 7.1.2)
C99_HEADERS = frozenset(
    "assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal "
    "stdarg stdbool stddef stdint stdio stdlib string tgmath time wchar wctype".split())


def c_include_violations(files: Iterable[Path], local: Iterable[str]) -> list[str]:
    """``#include`` lines naming neither a C99 standard header nor one of ``local``."""
    local = set(local)
    out = []
    for path in files:
        for line in path.read_text().splitlines():
            m = re.match(r'\s*#\s*include\s*([<"])([^>"]+)[>"]', line)
            if m is None:
                continue
            ok = (m[2].removesuffix(".h") in C99_HEADERS and m[2].endswith(".h")
                  if m[1] == "<" else m[2] in local)
            if not ok:
                out.append(f"{path.name}: {line.strip()}")
    return out


def c_sources() -> list[Path]:
    """The generated C sources/headers and those of the C steppers."""
    csrc = ROOT / "src" / PKG / "runtime" / "core" / "csrc"
    return sorted([*ROOT.joinpath("generated").glob("*.[ch]"), *csrc.glob("*.[ch]")])


# --------------------------------------------------------------------------------------------
# the checked-out package keeps every rule
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return repo_graph()


def test_scan_sees_the_package(graph):
    """The scan finds the layers and the known edges (else every rule would pass vacuously)."""
    for mod in (PKG, f"{PKG}.contract", f"{RUNTIME}.core.backends", f"{RUNTIME}.app.cli",
                f"{PKG}.codegen.environment", f"{PKG}._generated.f2bp_o2_numpy"):
        assert mod in graph, mod
    assert "jinja2" in graph[f"{PKG}.codegen.environment"]
    assert "numpy" in graph[f"{PKG}._generated.f2bp_o2_numpy"]
    assert f"{RUNTIME}.core.cbuild" in graph[f"{RUNTIME}.core.backends"]


@pytest.mark.parametrize("rule", sorted(RULES))
def test_package_keeps_rule(graph, rule):
    assert RULES[rule](graph) == []


def test_c_includes_libc_alone():
    files = c_sources()
    assert len(files) >= 3
    assert c_include_violations(files, {p.name for p in files}) == []


def _lint_imports(config: Path, pythonpath: Path | None = None) -> dict[str, bool]:
    """Run lint-imports with ``config``: contract name -> kept."""
    exe = Path(sys.executable).with_name("lint-imports")
    if not exe.is_file():
        pytest.skip("import-linter not installed (it is in the test extra)")
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = str(pythonpath)
    res = subprocess.run([str(exe), "--no-cache", "--config", str(config)], capture_output=True,
                         text=True, env=env, cwd=config.parent)
    status = dict(re.findall(r"^(.+?) (KEPT|BROKEN)$", res.stdout, re.MULTILINE))
    assert status, res.stdout + res.stderr
    assert (res.returncode == 0) == all(v == "KEPT" for v in status.values()), res.stdout
    return {name: v == "KEPT" for name, v in status.items()}


def test_import_linter_contracts_kept():
    status = _lint_imports(ROOT / "pyproject.toml")
    assert len(status) == 7
    assert all(status.values()), [n for n, kept in status.items() if not kept]


# --------------------------------------------------------------------------------------------
# planted violations: a synthetic package that keeps every rule, and one violation per rule
# --------------------------------------------------------------------------------------------

CLEAN = {
    "__init__.py": "from .runtime.core import params\n",
    "contract.py": "NSTATE = 21\n",
    "runtime/__init__.py": "",
    "runtime/core/__init__.py": "",
    "runtime/core/errors.py": "class Error(ValueError):\n    pass\n",
    "runtime/core/params.py": "import numpy\n\nfrom ... import contract\nfrom . import errors\n",
    "runtime/bodies/__init__.py": "",
    "runtime/bodies/mesh.py": "import math\n",
    "runtime/bodies/shapes.py": "from ..core import params\nfrom . import mesh\n",
    "runtime/analysis/__init__.py": "",
    "runtime/analysis/equilibria.py": "from ..bodies import shapes\nfrom ..core import params\n",
    "runtime/app/__init__.py": "",
    "runtime/app/cli.py": ("from ..analysis import equilibria\nfrom ..bodies import shapes\n"
                           "from ..core import params\n"),
    "runtime/app/output.py": "import json\n",
    "runtime/app/scenario/__init__.py": "",
    "runtime/app/ensemble/__init__.py": "",
    "runtime/app/ensemble/store.py": ("from ..scenario import loader\n\n\n"
                                      "def f():\n    import zarr\n"),
    "runtime/app/scenario/loader.py": "from ...core import params\n",
    "definitions/__init__.py": "",
    "definitions/state.py": "import sympy\n\nfrom .. import contract\n",
    "derivation/__init__.py": "",
    "derivation/hamilton.py": "from ..definitions import state\n",
    "verification/__init__.py": "",
    "verification/checks.py": "from ..derivation import hamilton\n",
    "codegen/__init__.py": "",
    "codegen/environment.py": "import jinja2\n\nfrom .. import contract\n",
    "_generated/__init__.py": "",
    "_generated/f2bp_o2_numpy.py": "import numpy as np\n",
}

#: plant -> (file, lazy import appended to it, the rule and the import-linter contracts it breaks;
#: a layer violation between sibling packages is also a cycle between them for import-linter's
#: acyclic_siblings contract, which works on packages, while rule 6 looks at modules)
PLANTS = {
    "runtime_sympy": ("runtime/core/params.py", "import sympy", "runtime_numpy_only",
                      ("never import SymPy or Jinja2",)),
    "codegen_runtime": ("codegen/environment.py", "from ..runtime.core import params",
                        "symbolic_without_runtime", ("symbolic layers never import the runtime",)),
    "core_bodies": ("runtime/core/params.py", "from ..bodies import mesh", "runtime_layers",
                    ("app -> bodies -> core", "No import cycles")),
    "bodies_app": ("runtime/bodies/mesh.py", "from ..app import output", "runtime_layers",
                   ("app -> bodies -> core", "No import cycles")),
    "analysis_app": ("runtime/analysis/equilibria.py", "from ..app import output",
                     "runtime_layers", ("app -> bodies -> core", "No import cycles")),
    "contract_package": ("contract.py", "from ._generated import f2bp_o2_numpy", "contract_pure",
                         ("The contract imports nothing",)),
    "contract_numpy": ("contract.py", "import numpy", "contract_pure",
                       ("The contract imports nothing",)),
    "runtime_face": ("runtime/app/cli.py", "import f2bp_sym", "runtime_without_face",
                     ("never imports the package face",)),
    "cycle": ("runtime/core/errors.py", "from . import params", "acyclic", ("No import cycles",)),
    "generated_scipy": ("_generated/f2bp_o2_numpy.py", "import scipy", "generated_numpy_only",
                        ()),
    "core_dask": ("runtime/core/params.py", "import dask", "ensemble_extra_only",
                  ("Only the ensemble package",)),
    "scenario_zarr": ("runtime/app/scenario/loader.py", "import zarr", "ensemble_extra_only",
                      ("Only the ensemble package",)),
}


def _write_tree(root: Path, plant: str | None = None) -> Path:
    files = dict(CLEAN)
    if plant is not None:
        fname, stmt, _, _ = PLANTS[plant]
        files[fname] += f"\n\ndef lazy():\n    {stmt}  # inside a function: counts too\n"
    for rel, text in files.items():
        path = root / PKG / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_clean_synthetic_tree_keeps_every_rule(tmp_path):
    graph = import_graph({PKG: _write_tree(tmp_path) / PKG})
    assert {rule: fn(graph) for rule, fn in RULES.items()} == {rule: [] for rule in RULES}


@pytest.mark.parametrize("plant", sorted(PLANTS))
def test_planted_violation_breaks_exactly_its_rule(tmp_path, plant):
    graph = import_graph({PKG: _write_tree(tmp_path, plant) / PKG})
    broken = {rule for rule, fn in RULES.items() if fn(graph)}
    assert broken == {PLANTS[plant][2]}


def test_type_checking_imports_do_not_count(tmp_path):
    _write_tree(tmp_path)
    path = tmp_path / PKG / "runtime/core/params.py"
    path.write_text(path.read_text() + "from typing import TYPE_CHECKING\n\n"
                    "if TYPE_CHECKING:\n    from ..app import cli\n")
    assert rule_runtime_layers(import_graph({PKG: tmp_path / PKG})) == []


def test_import_module_literal_counts(tmp_path):
    _write_tree(tmp_path)
    path = tmp_path / PKG / "runtime/core/params.py"
    path.write_text(path.read_text() + "import importlib\n\n"
                    "def f():\n    return importlib.import_module('jinja2')\n")
    assert rule_runtime_numpy_only(import_graph({PKG: tmp_path / PKG}))


def test_c_include_rule_fails_on_planted_include(tmp_path):
    good = tmp_path / "f2bp_o2.c"
    good.write_text('#include <math.h>\n#include "f2bp_o2.h"\n')
    bad = tmp_path / "f2bp_x.c"
    bad.write_text('#include <math.h>\n#include <gsl/gsl_odeiv2.h>\n# include "other.h"\n')
    assert c_include_violations([good], {"f2bp_o2.h"}) == []
    assert len(c_include_violations([good, bad], {"f2bp_o2.h"})) == 2


def _synthetic_config(tmp_path: Path) -> Path:
    """The real ``[tool.importlinter]`` contracts, in a config next to the synthetic tree."""
    keep, lines = False, []
    for line in (ROOT / "pyproject.toml").read_text().splitlines():
        if line.startswith("["):
            keep = line.lstrip("[").startswith("tool.importlinter")
        if keep:
            lines.append(line)
    config = tmp_path / "pyproject.toml"
    config.write_text("\n".join(lines) + "\n")
    return config


def test_import_linter_contracts_on_synthetic_tree(tmp_path):
    """Each import-linter contract is kept by the clean tree and broken by its plants."""
    for plant in [None, *sorted(PLANTS)]:
        work = tmp_path / (plant or "clean")
        _write_tree(work, plant)
        status = _lint_imports(_synthetic_config(work), pythonpath=work)
        assert len(status) == 7
        broken = {name for name, kept in status.items() if not kept}
        want = PLANTS[plant][3] if plant else ()
        assert len(broken) == len(want), (plant, broken)
        assert all(any(w in name for name in broken) for w in want), (plant, broken)
        shutil.rmtree(work)
