"""Code generator: printers, CSE, templates, compiled C and generated NumPy vs SymPy."""

from __future__ import annotations

import ast
import ctypes
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import jinja2
import mpmath
import numpy as np
import pytest
import sympy
from sympy import Rational as Q

from f2bp_sym import contract
from f2bp_sym.codegen import environment
from f2bp_sym.codegen.generate import (
    NSTATE,
    call_symbol,
    jacobian_expressions,
    load_spec,
    make_spec,
    render_contract,
    render_order,
    render_package_files,
    tool_versions,
)
from f2bp_sym.codegen.naming import code_names
from f2bp_sym.codegen.printers import ccode, npcode

ROOT = Path(__file__).resolve().parents[1]
REAL_SPEC = ROOT / "generated" / "expressions_o2.json"
CC = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
FUNCTIONS = ("rhs", "jacobian", "energy", "casimir", "potential", "velocities")
SHAPES = {
    "rhs": (21,),
    "jacobian": (contract.NSTATE, contract.NSTATE),
    "energy": (),
    "casimir": (),
    "potential": (19,),
    "velocities": (9,),
}

STATE_NAMES = [f"R{i}{j}" for i in range(3) for j in range(3)] + [
    f"{v}_{c}" for v in ("Pi1", "Pi2", "Gamma", "P") for c in "xyz"
]
PARAM_NAMES = ["G", "m1", "m2", "a", "b"]


# -- a synthetic, Hamiltonian-like spec ---------------------------------------------------------


def synthetic_functions(
    state: list[sympy.Symbol], params: list[sympy.Symbol]
) -> dict[str, list[sympy.Expr]]:
    """rhs = S grad H for a constant antisymmetric S, with sqrt, r**-3/2, r**-5/2, squares."""
    G, m1, m2, a, b = params
    R = sympy.Matrix(3, 3, state[contract.R])
    Pi1, Pi2 = sympy.Matrix(state[contract.PI1]), sympy.Matrix(state[contract.PI2])
    Gam, P = sympy.Matrix(state[contract.GAMMA]), sympy.Matrix(state[contract.P])
    r2 = Gam.dot(Gam)
    J = sympy.diag(Q(1, 3), 2, Q(7, 2))
    V = (
        -G * m1 * m2 / sympy.sqrt(r2)
        - G * a * (Gam.T * R * J * R.T * Gam)[0] * r2 ** Q(-5, 2)
        + b * r2 ** Q(-3, 2)
    )
    H = (
        P.dot(P) / (2 * m1)
        + Q(1, 2) * Pi1.dot(Pi1) / m2
        + Pi2.dot(Pi2) / 3
        + (Pi1.cross(Gam)).dot(P) ** 2 / 7
        + V
    )
    grad = [sympy.diff(H, s) for s in state]
    rhs = [grad[(i + 7) % 21] - grad[(i + 14) % 21] for i in range(contract.NSTATE)]
    casimir = (Pi1 + R * Pi2).dot(Pi1 + R * Pi2)
    potential = (
        [V]
        + [sympy.diff(V, s) for s in state[contract.GAMMA]]
        + [sympy.diff(V, s) for s in state[contract.R]]
        + [sympy.Integer(0), Q(3, 2), sympy.pi * b]
        + [sympy.sqrt(m1 + Pi2[0] ** 2) * Pi2[1], (Gam[0] + 3) ** Q(3, 2) / 5, r2**-2]
    )
    velocities = list(Pi1 / m2) + list(Pi2) + [sympy.Integer(0), sympy.Integer(1), P[0] / m1]
    return {
        "rhs": rhs,
        "energy": [H],
        "casimir": [casimir],
        "potential": potential,
        "velocities": velocities,
    }


def synthetic_spec(param_names: list[str] = PARAM_NAMES, state_names: list[str] = STATE_NAMES):
    state = list(sympy.symbols(state_names, real=True))
    params = list(sympy.symbols(param_names, real=True))
    return make_spec(2, state, params, synthetic_functions(state, params))


def random_states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = rng.uniform(-1.0, 1.0, size=(n, NSTATE))
    gamma = rng.normal(size=(n, 3))
    gamma *= rng.uniform(1.5, 3.0, size=(n, 1)) / np.linalg.norm(gamma, axis=1, keepdims=True)
    z[:, contract.GAMMA] = gamma
    return z


PARAMS = np.array([1.3, 1.7, 0.6, 0.45, -0.8])


# -- compiling and loading ------------------------------------------------------------------


def compile_c(source: Path, output: Path, *extra: str) -> Path:
    if CC is None:
        pytest.skip("no C compiler (cc) found")
    cmd = [CC, *STRICT, *extra, str(source), "-o", str(output)]
    if "-shared" in extra:
        cmd.append("-lm")
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=source.parent)
    if proc.returncode != 0:
        pytest.fail(f"{' '.join(cmd)} failed:\n{proc.stderr}{proc.stdout}", pytrace=False)
    assert proc.stderr == "", proc.stderr  # no warnings either
    return output


class CLibrary:
    """ctypes wrapper around a compiled f2bp_oN.c."""

    def __init__(self, path: Path, order: int) -> None:
        self.lib = ctypes.CDLL(str(path))
        self.prefix = f"f2bp_o{order}"
        dptr = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        for name in FUNCTIONS:
            scalar = getattr(self.lib, f"{self.prefix}_{name}")
            scalar.argtypes = [dptr, dptr, dptr]
            scalar.restype = None
            batch = getattr(self.lib, f"{self.prefix}_{name}_batch")
            batch.argtypes = [ctypes.c_long, dptr, dptr, dptr]
            batch.restype = None

    def __call__(self, name: str, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Batch call: z (n, 21) -> (n, len)."""
        z = np.ascontiguousarray(z, dtype=np.float64)
        n = z.shape[0]
        nout = int(np.prod(SHAPES[name], dtype=int))
        out = np.full((n, nout), np.nan)
        getattr(self.lib, f"{self.prefix}_{name}_batch")(n, z, np.ascontiguousarray(p), out)
        return out

    def scalar(self, name: str, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        nout = int(np.prod(SHAPES[name], dtype=int))
        out = np.full(nout, np.nan)
        getattr(self.lib, f"{self.prefix}_{name}")(
            np.ascontiguousarray(z, dtype=np.float64), np.ascontiguousarray(p), out
        )
        return out


def load_module(path: Path, name: str):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# -- fixtures ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def spec():
    return synthetic_spec()


@pytest.fixture(scope="module")
def rendered(spec, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("generated")
    render_contract(out)
    render_order(spec, out)
    render_package_files(out, [2], {"python": "X", "sympy": "Y", "jinja2": "Z"})
    return out


@pytest.fixture(scope="module")
def clib(rendered) -> CLibrary:
    compile_c(rendered / "f2bp_o2.c", rendered / "f2bp_o2.o", "-c")
    so = compile_c(rendered / "f2bp_o2.c", rendered / "libf2bp_o2.so", "-fPIC", "-shared")
    return CLibrary(so, 2)


@pytest.fixture(scope="module")
def npmod(rendered):
    return load_module(rendered / "f2bp_o2_numpy.py", "f2bp_o2_numpy_test")


@pytest.fixture(scope="module")
def reference(spec):
    """Exact expressions (jacobian by sympy's Matrix.jacobian), evaluated with 30 digits."""
    exprs = dict(spec.functions)
    exprs["jacobian"] = list(sympy.Matrix(spec.functions["rhs"]).jacobian(spec.state))
    args = list(spec.state) + list(spec.params)
    funcs = {k: sympy.lambdify(args, v, modules="mpmath") for k, v in exprs.items()}

    def evaluate(name: str, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        with mpmath.workdps(30):
            rows = []
            for zi in np.atleast_2d(z):
                values = [mpmath.mpf(float(v)) for v in list(zi) + list(p)]
                rows.append([float(v) for v in funcs[name](*values)])
        return np.array(rows)

    return evaluate


def assert_close(got: np.ndarray, ref: np.ndarray, rtol: float = 1e-13, what: str = "") -> None:
    """Per state: max abs error <= rtol * max abs reference value (and finite)."""
    got = np.asarray(got).reshape(ref.shape)
    assert np.all(np.isfinite(got)), what
    scale = np.max(np.abs(ref), axis=-1, keepdims=True)
    scale = np.where(scale == 0, 1.0, scale)
    err = np.max(np.abs(got - ref) / scale)
    assert err <= rtol, f"{what}: relative error {err:.3e} > {rtol:.1e}"


# -- printers -------------------------------------------------------------------------------

x, y, u = sympy.symbols("x y u", real=True)

PRINT_CASES = [
    (x**2, "x*x", "x*x"),
    (x**3, "x*x*x", "x*x*x"),
    (x**-1, "1.0/x", "1.0/x"),
    (x**-2, "1.0/(x*x)", "1.0/(x*x)"),
    (sympy.sqrt(x), "sqrt(x)", "np.sqrt(x)"),
    (x ** Q(-1, 2), "1.0/sqrt(x)", "1.0/np.sqrt(x)"),
    (x ** Q(3, 2), "x*sqrt(x)", "x*np.sqrt(x)"),
    (x ** Q(-3, 2), "1.0/(x*sqrt(x))", "1.0/(x*np.sqrt(x))"),
    (x ** Q(5, 2), "x*x*sqrt(x)", "x*x*np.sqrt(x)"),
    (y / x**2, "y/(x*x)", "y/(x*x)"),
    (-y / x**2, "-y/(x*x)", "-y/(x*x)"),
    (y * x ** Q(-3, 2), "y/(x*sqrt(x))", "y/(x*np.sqrt(x))"),
    (-(x**2), "-(x*x)", "-(x*x)"),
    ((x + y) ** 2, "(x + y)*(x + y)", "(x + y)*(x + y)"),
    (Q(1, 3) * x, "(1.0/3.0)*x", "(1.0/3.0)*x"),
    (2 * x + 1, "2.0*x + 1.0", "2.0*x + 1.0"),
    (sympy.pi * x, "3.1415926535897932*x", "np.pi*x"),
    (x**20, "pow(x, 20.0)", "x**20.0"),
]


@pytest.mark.parametrize(("expr", "c", "py"), PRINT_CASES, ids=[str(c[0]) for c in PRINT_CASES])
def test_printers_expected_text(expr, c, py):
    assert ccode(expr) == c
    assert npcode(expr) == py


@pytest.mark.parametrize("twice", range(-16, 17))
def test_small_and_half_integer_powers_never_use_pow(twice):
    if twice == 0:
        return
    expr = x ** Q(twice, 2)
    assert "pow" not in ccode(expr)
    assert "**" not in npcode(expr)


TRICKY = [
    y / x**2,
    -y * u / x**2,
    y / (x ** Q(3, 2) * u**2),
    -(x**2) * y + u / (x + y) ** 3,
    (x * y) ** Q(-5, 2) - Q(7, 3) * u * x**-1,
    1 / (2 * x * y) - 3 / (x**2 * sympy.sqrt(u)),
    (x / y) ** 3 - (u + x) ** Q(-1, 2) / 7,
    -Q(3, 2) * x * y / u**3 + sympy.pi,
    (1 + x ** Q(1, 2)) ** 2 * (u - y) ** -2,
]


@pytest.mark.parametrize("expr", TRICKY, ids=[str(e) for e in TRICKY])
def test_printed_numpy_code_evaluates_to_the_expression(expr):
    # catches precedence mistakes such as y/x*x for y/(x*x)
    values = {x: 1.37, y: 0.61, u: 2.9}
    got = eval(npcode(expr), {"np": np}, {s.name: v for s, v in values.items()})
    ref = float(expr.subs(values).evalf(30))
    assert got == pytest.approx(ref, rel=1e-14)


def test_c_printer_renames_symbols_at_print_time():
    assert ccode(x * y**2, {x: "z0", y: "w[3]"}) == "z0*(w[3]*w[3])"


# -- rendering: files, preamble, determinism ----------------------------------------------------

EXPECTED_FILES = {
    "f2bp_o2.c": "f2bp.c.jinja",
    "f2bp_o2.h": "f2bp.h.jinja",
    "f2bp_o2_numpy.py": "f2bp_numpy.py.jinja",
    "__init__.py": "generated_init.py.jinja",
    "f2bp_contract.h": "f2bp_contract.h.jinja",
}


def test_every_file_opens_with_the_preamble(rendered):
    for fname, template in EXPECTED_FILES.items():
        first = (rendered / fname).read_text().splitlines()[0]
        text = f"generated by f2bp-sym from template templates/{template}; do not edit"
        comment = f"/* {text} */" if fname.endswith((".c", ".h")) else f"# {text}"
        assert first == comment, fname
    manifest = json.loads((rendered / "manifest.json").read_text())
    assert manifest["_comment"] == (
        "generated by f2bp-sym from template templates/manifest.json.jinja; do not edit"
    )


def test_versions_only_in_the_manifest(rendered, tmp_path, spec):
    manifest = json.loads((rendered / "manifest.json").read_text())
    assert manifest["tool_versions"] == {"jinja2": "Z", "python": "X", "sympy": "Y"}
    assert manifest["orders"] == [2]
    for fname in ("f2bp_o2.c", "f2bp_o2.h", "f2bp_o2_numpy.py", "f2bp_contract.h"):
        digest = hashlib.sha256((rendered / fname).read_bytes()).hexdigest()
        assert manifest["files"][fname]["sha256"] == digest
    for fname in EXPECTED_FILES:
        body = (rendered / fname).read_text()
        assert sympy.__version__ not in body and jinja2.__version__ not in body, fname
    assert set(tool_versions()) == {"jinja2", "python", "sympy"}
    init = load_module(rendered / "__init__.py", "generated_init_test")
    assert init.ORDERS == (2,)
    assert init.__doc__ and "do not edit" in init.__doc__


def test_rendering_is_byte_identical(spec, rendered, tmp_path):
    render_contract(tmp_path)
    render_order(synthetic_spec(), tmp_path)
    render_package_files(tmp_path, [2], {"python": "X", "sympy": "Y", "jinja2": "Z"})
    for fname in [*EXPECTED_FILES, "manifest.json"]:
        assert (tmp_path / fname).read_bytes() == (rendered / fname).read_bytes(), fname


RENDER_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from test_codegen import synthetic_spec
from f2bp_sym.codegen.generate import render_order
render_order(synthetic_spec(), {out!r})
"""


def test_rendering_does_not_depend_on_hash_seed(rendered, tmp_path):
    for seed in ("1", "12345"):
        out = tmp_path / seed
        script = RENDER_SCRIPT.format(tests=str(Path(__file__).parent), out=str(out))
        env = dict(os.environ, PYTHONHASHSEED=seed)
        proc = subprocess.run(
            [sys.executable, "-c", script], capture_output=True, text=True, env=env
        )
        assert proc.returncode == 0, proc.stderr
        for fname in ("f2bp_o2.c", "f2bp_o2.h", "f2bp_o2_numpy.py"):
            assert (out / fname).read_bytes() == (rendered / fname).read_bytes(), (seed, fname)


def test_c_functions_state_operation_counts(rendered):
    text = (rendered / "f2bp_o2.c").read_text()
    for name in FUNCTIONS:
        head = text.split(f"void f2bp_o2_{name}(")[0].rsplit("/*", 1)[1]
        assert "operations: " in head, name
    # no libm pow() call (the Taylor helper f2bp_o2_tm_pow is not one)
    assert re.search(r"(?<!\w)pow\(", text) is None and "M_PI" not in text


def test_environment_is_strict_and_cached(tmp_path):
    env = environment.get_environment()
    assert env is environment.get_environment(environment.TEMPLATES_DIR)
    assert env.undefined is jinja2.StrictUndefined
    assert env.trim_blocks and env.lstrip_blocks and env.keep_trailing_newline
    (tmp_path / "bad.c.jinja").write_text("{{ preamble }}\n{{ not_given }}\n")
    with pytest.raises(jinja2.UndefinedError):
        environment.render_template("bad.c.jinja", tmp_path)
    assert environment.render_template("bad.c.jinja", tmp_path, not_given=3).endswith("3\n")


# -- C and NumPy vs SymPy -----------------------------------------------------------------------


@pytest.mark.parametrize("name", FUNCTIONS)
def test_c_and_numpy_match_sympy(name, clib, npmod, reference):
    for n in range(1, 10):
        z = random_states(n, seed=100 + n)
        ref = reference(name, z, PARAMS)
        assert_close(clib(name, z, PARAMS), ref, what=f"C {name} n={n}")
        got = getattr(npmod, name)(z, PARAMS)
        assert got.shape == (n, *SHAPES[name])
        assert_close(got, ref, what=f"NumPy {name} n={n}")
        # one state at a time: the scalar C function and NumPy on shape (21,)
        for k in range(n):
            assert_close(clib.scalar(name, z[k], PARAMS), ref[k : k + 1], what=f"C {name}")
            single = getattr(npmod, name)(z[k], PARAMS)
            assert single.shape == SHAPES[name]
            assert_close(single, ref[k : k + 1], what=f"NumPy {name} single")


@pytest.mark.parametrize("name", FUNCTIONS)
def test_large_batch(name, clib, npmod, reference):
    z = random_states(2003, seed=7)
    c_out = clib(name, z, PARAMS)
    np_out = getattr(npmod, name)(z, PARAMS).reshape(len(z), -1)
    assert_close(np_out, c_out, rtol=1e-13, what=f"NumPy vs C {name}")
    for k in (0, 1, 1000, 2002):  # the batch loop addresses every state correctly
        np.testing.assert_array_equal(c_out[k], clib.scalar(name, z[k], PARAMS))
    picks = [0, 999, 2002]
    assert_close(c_out[picks], reference(name, z[picks], PARAMS), what=f"C {name} large")


def test_jacobian_matches_central_differences(clib, npmod):
    z = random_states(4, seed=11)
    for zk in z:
        jac = clib.scalar("jacobian", zk, PARAMS).reshape(contract.NSTATE, contract.NSTATE)
        fd = np.empty((contract.NSTATE, contract.NSTATE))
        for j in range(contract.NSTATE):
            h = 1e-5 * max(1.0, abs(zk[j]))
            zp, zm = zk.copy(), zk.copy()
            zp[j] += h
            zm[j] -= h
            fd[:, j] = (clib.scalar("rhs", zp, PARAMS) - clib.scalar("rhs", zm, PARAMS)) / (2 * h)
        np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-7 * np.max(np.abs(jac)))
        np.testing.assert_allclose(npmod.jacobian(zk, PARAMS), jac, rtol=1e-12, atol=1e-13)


def test_jacobian_expressions_are_row_major(spec):
    jac = jacobian_expressions(spec)
    assert len(jac) == 441
    expected = sympy.diff(spec.functions["rhs"][3], spec.state[16])
    assert sympy.simplify(jac[3 * 21 + 16] - expected) == 0


def test_numpy_constant_outputs_broadcast(npmod):
    z = random_states(5, seed=3)
    vel = npmod.velocities(z, PARAMS)
    np.testing.assert_array_equal(vel[:, 6], np.zeros(5))
    np.testing.assert_array_equal(vel[:, 7], np.ones(5))
    pot = npmod.potential(z, PARAMS)
    np.testing.assert_array_equal(pot[:, 14], np.full(5, 1.5))
    assert npmod.energy(z[0], PARAMS).shape == ()
    assert npmod.casimir(z, PARAMS).shape == (5,)
    assert npmod.jacobian(z, PARAMS).shape == (5, 21, 21)
    assert (npmod.ORDER, npmod.NPARAMS, npmod.NSTATE) == (2, 5, 21)
    with pytest.raises(ValueError, match="z must have shape"):
        npmod.rhs(np.zeros(20), PARAMS)
    with pytest.raises(ValueError, match="p must have shape"):
        npmod.rhs(z, PARAMS[:4])


def test_numpy_module_imports_only_numpy(rendered):
    tree = ast.parse((rendered / "f2bp_o2_numpy.py").read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add(node.module)
    assert imported == {"numpy"}
    assert ast.get_docstring(tree)


def test_header_macros_and_prototypes(rendered, tmp_path):
    probe = tmp_path / "probe.c"
    probe.write_text(
        f'#include "{rendered / "f2bp_o2.h"}"\n'
        "typedef char check_nparams[F2BP_O2_NPARAMS == 5 ? 1 : -1];\n"
        "typedef char check_nstate[F2BP_O2_NSTATE == 21 ? 1 : -1];\n"
        "typedef char check_jac[F2BP_O2_JACOBIAN_NOUT == 441 ? 1 : -1];\n"
        "void (*probe_rhs)(const double *, const double *, double *) = f2bp_o2_rhs;\n"
        "void (*probe_batch)(long, const double *, const double *, double *)"
        " = f2bp_o2_jacobian_batch;\n"
    )
    compile_c(probe, tmp_path / "probe.o", "-c")


def test_split_functions_give_the_same_results(spec, clib, tmp_path):
    render_contract(tmp_path)
    render_order(spec, tmp_path, max_statements=7)
    text = (tmp_path / "f2bp_o2.c").read_text()
    assert "static F2BP_O2_NOINLINE void f2bp_o2_jacobian_part1(" in text
    so = compile_c(tmp_path / "f2bp_o2.c", tmp_path / "libsplit.so", "-fPIC", "-shared")
    split = CLibrary(so, 2)
    z = random_states(9, seed=5)
    for name in FUNCTIONS:
        assert_close(split(name, z, PARAMS), clib(name, z, PARAMS), rtol=1e-15, what=name)


CLASHING = ["x0", "out", "int", "p", "sqrt"]


def test_clashing_parameter_names_are_renamed(tmp_path, reference):
    spec = synthetic_spec(CLASHING)
    names = code_names(spec.state, spec.params)
    assert [names[s] for s in spec.params] == ["p0", "p1", "p2", "p3", "p4"]
    assert [names[s] for s in spec.state] == STATE_NAMES
    render_contract(tmp_path)
    render_order(spec, tmp_path)
    so = compile_c(tmp_path / "f2bp_o2.c", tmp_path / "libclash.so", "-fPIC", "-shared")
    lib = CLibrary(so, 2)
    mod = load_module(tmp_path / "f2bp_o2_numpy.py", "f2bp_clash_test")
    z = random_states(3, seed=9)
    for name in FUNCTIONS:
        ref = reference(name, z, PARAMS)  # same expressions up to the names of p
        assert_close(lib(name, z, PARAMS), ref, what=name)
        assert_close(getattr(mod, name)(z, PARAMS).reshape(3, -1), ref, what=name)


# -- load_spec --------------------------------------------------------------------------------


def write_json(path: Path, spec, state_names=STATE_NAMES, param_names=PARAM_NAMES) -> Path:
    data = {
        "order": spec.order,
        "state": state_names,
        "params": param_names,
        "functions": {k: [sympy.srepr(e) for e in v] for k, v in spec.functions.items()},
    }
    path.write_text(json.dumps(data))
    return path


def test_load_spec_round_trip(spec, tmp_path):
    loaded = load_spec(write_json(tmp_path / "expressions_o2.json", spec))
    assert loaded.order == 2 and loaded["order"] == 2
    assert loaded.state == spec.state and loaded.params == spec.params
    assert all(s.is_real for s in loaded.state + loaded.params)
    assert list(loaded.functions) == ["rhs", "energy", "casimir", "potential", "velocities"]
    for name, exprs in spec.functions.items():
        assert loaded["functions"][name] == exprs, name


def test_load_spec_keeps_assumptions_unifies_variants_rejects_unknown(tmp_path):
    spec = synthetic_spec()
    plain = {s: sympy.Symbol(s.name) for s in spec.state}
    positive_g = {spec.params[0]: sympy.Symbol("G", positive=True)}
    data = {
        "order": 2,
        "state": STATE_NAMES,
        "params": PARAM_NAMES,
        "functions": {
            k: [sympy.srepr(e.xreplace(positive_g)) for e in v] for k, v in spec.functions.items()
        },
    }
    path = tmp_path / "variants.json"
    path.write_text(json.dumps(data))
    loaded = load_spec(path)
    assert loaded.params[0] == sympy.Symbol("G", positive=True)  # as written by srepr
    assert loaded.functions["rhs"] == tuple(e.xreplace(positive_g) for e in spec.functions["rhs"])

    # the same name with two sets of assumptions: both become the real symbol
    data["functions"]["casimir"] = [sympy.srepr(spec.functions["casimir"][0].xreplace(plain))]
    data["functions"]["energy"] = [sympy.srepr(spec.functions["energy"][0])]
    path.write_text(json.dumps(data))
    loaded = load_spec(path)
    assert loaded.state == spec.state
    assert loaded.functions["casimir"] == spec.functions["casimir"]

    data["functions"]["energy"] = [sympy.srepr(sympy.Symbol("mystery", real=True))]
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="mystery"):
        load_spec(path)
    data["functions"]["energy"] = [sympy.srepr(sympy.Integer(1))] * 2
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="energy"):
        load_spec(path)


def test_parameters_read_from_given_indices(tmp_path, reference):
    # [name, index] pairs (as for symmetric matrices stored twice in p): only those are read
    spec = synthetic_spec()
    index = [0, 2, 3, 5, 6]
    data = {
        "order": 2,
        "state": STATE_NAMES,
        "params": [[name, k] for name, k in zip(PARAM_NAMES, index, strict=True)],
        "nparams": 8,
        "functions": {k: [sympy.srepr(e) for e in v] for k, v in spec.functions.items()},
    }
    (tmp_path / "pairs.json").write_text(json.dumps(data))
    loaded = load_spec(tmp_path / "pairs.json")
    assert loaded.param_index == tuple(index) and loaded.nparams == 8
    render_contract(tmp_path)
    render_order(loaded, tmp_path)
    assert "#define F2BP_O2_NPARAMS 8" in (tmp_path / "f2bp_o2.h").read_text()
    so = compile_c(tmp_path / "f2bp_o2.c", tmp_path / "libpairs.so", "-fPIC", "-shared")
    lib = CLibrary(so, 2)
    mod = load_module(tmp_path / "f2bp_o2_numpy.py", "f2bp_pairs_test")
    p = np.full(8, np.nan)  # entries nobody may read
    p[index] = PARAMS
    z = random_states(3, seed=13)
    for name in FUNCTIONS:
        ref = reference(name, z, PARAMS)
        assert_close(lib(name, z, p), ref, what=name)
        assert_close(getattr(mod, name)(z, p).reshape(3, -1), ref, what=name)


# -- the real derivation output, when present ---------------------------------------------------


@pytest.mark.slow
def test_real_order2_spec_renders_and_compiles(tmp_path):
    # the derivation output is committed: its absence is a failure, not a skip
    assert REAL_SPEC.is_file(), f"{REAL_SPEC} missing (make derive)"
    spec = load_spec(REAL_SPEC)
    render_contract(tmp_path)
    render_order(spec, tmp_path)
    so = compile_c(tmp_path / "f2bp_o2.c", tmp_path / "libreal.so", "-fPIC", "-shared")
    lib = CLibrary(so, 2)
    mod = load_module(tmp_path / "f2bp_o2_numpy.py", "f2bp_real_test")
    assert mod.NPARAMS == spec.nparams
    rng = np.random.default_rng(1)
    p = rng.uniform(0.5, 2.0, size=mod.NPARAMS)
    z = random_states(16, seed=2)
    for name in FUNCTIONS:
        assert_close(getattr(mod, name)(z, p).reshape(16, -1), lib(name, z, p), what=f"real {name}")
    # jacobian against central differences of the C rhs
    zk = z[0]
    jac = lib.scalar("jacobian", zk, p).reshape(contract.NSTATE, contract.NSTATE)
    fd = np.empty((contract.NSTATE, contract.NSTATE))
    for j in range(contract.NSTATE):
        h = 1e-5 * max(1.0, abs(zk[j]))
        zp, zm = zk.copy(), zk.copy()
        zp[j] += h
        zm[j] -= h
        fd[:, j] = (lib.scalar("rhs", zp, p) - lib.scalar("rhs", zm, p)) / (2 * h)
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-7 * np.max(np.abs(jac)))


# -- functions that call other functions (rhs_attitude) ---------------------------------------

ATT_NAMES = [f"A{i}{j}" for i in range(3) for j in range(3)]


def attitude_spec(calls=None, extra=None):
    """The synthetic spec on a 30-entry state with rhs_attitude = [rhs, A hat(Omega1)] read
    through calls of rhs and velocities."""
    base = synthetic_spec()
    att = list(sympy.symbols(ATT_NAMES, real=True))
    A = sympy.Matrix(3, 3, att)
    a, b, c = (call_symbol("velocities", k) for k in range(3))
    hat_w = sympy.Matrix([[0, -c, b], [c, 0, -a], [-b, a, 0]])
    funcs = dict(base.functions)
    zdot = [call_symbol("rhs", k) for k in range(contract.NSTATE)]
    funcs["rhs_attitude"] = zdot + list(A * hat_w)
    funcs.update(extra or {})
    return make_spec(2, list(base.state) + att, list(base.params), funcs,
                     calls=calls if calls is not None else {"rhs_attitude": ["rhs",
                                                                             "velocities"]})


def test_a_function_with_calls_reads_its_callees_outputs(tmp_path, reference):
    spec = attitude_spec()
    assert spec.nin("rhs_attitude") == 30 and spec.nin("rhs") == 21
    render_contract(tmp_path)
    render_order(spec, tmp_path)
    so = compile_c(tmp_path / "f2bp_o2.c", tmp_path / "libatt.so", "-fPIC", "-shared")
    lib = ctypes.CDLL(str(so))
    mod = load_module(tmp_path / "f2bp_o2_numpy.py", "f2bp_att_test")
    assert mod.INPUT_LENGTHS["rhs_attitude"] == 30 and mod.INPUT_LENGTHS["rhs"] == 21
    rng = np.random.default_rng(21)
    for n in (1, 4):
        z = random_states(n, seed=40 + n)
        A = rng.normal(size=(n, 3, 3))
        y = np.ascontiguousarray(np.concatenate([z, A.reshape(n, 9)], axis=1))
        out = np.full((n, 30), np.nan)
        fn = lib.f2bp_o2_rhs_attitude_batch
        fn.argtypes = [ctypes.c_long, *[np.ctypeslib.ndpointer(np.float64)] * 3]
        fn(n, y, PARAMS, out)
        clib_ref = CLibrary(so, 2)
        # zdot and Omega1 are the callees' values, bit for bit; A hat(w) is row x w
        np.testing.assert_array_equal(out[:, :21], clib_ref("rhs", z, PARAMS))
        w = clib_ref("velocities", z, PARAMS)[:, :3]
        np.testing.assert_array_equal(out[:, 21:], np.cross(A, w[:, None, :]).reshape(n, 9))
        got = mod.rhs_attitude(y, PARAMS)
        np.testing.assert_array_equal(got[:, :21], mod.rhs(z, PARAMS))
        wn = mod.velocities(z, PARAMS)[:, :3]
        np.testing.assert_array_equal(got[:, 21:], np.cross(A, wn[:, None, :]).reshape(n, 9))
        ref = reference("velocities", z, PARAMS)[:, :3]  # exact (mpmath) Omega1
        assert_close(got[:, 21:], np.cross(A, ref[:, None, :]).reshape(n, 9), what="A hat(w)")
    with pytest.raises(ValueError, match="z must have shape"):
        mod.rhs_attitude(z, PARAMS)


def test_calls_and_input_lengths_are_checked():
    with pytest.raises(ValueError, match="calls"):
        attitude_spec(calls={"rhs_attitude": ["rhs", "no_such_function"]})
    with pytest.raises(ValueError, match="neither state nor parameters"):
        attitude_spec(calls={})  # reads rhs__k without calling rhs
    att = sympy.symbols(ATT_NAMES, real=True)
    with pytest.raises(ValueError, match="neither state nor parameters"):
        attitude_spec(extra={"casimir": [att[0] ** 2]})  # casimir reads only z (21 entries)
    base = synthetic_spec()
    with pytest.raises(ValueError, match="reads 30 state entries"):
        make_spec(2, list(base.state), list(base.params),
                  {**base.functions, "rhs_attitude": [sympy.Integer(0)] * 30})
