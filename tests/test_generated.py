"""The generated order-2 code: C against NumPy over batch sizes 0..9 and a large batch (fixed
seeds), the Jacobian against central finite differences of the right-hand side, and the
contract's numbers in ``f2bp_contract.h``, the per-order headers and the NumPy modules."""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import generated_numpy_module

import f2bp_sym as fb
from f2bp_sym import contract

CC = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def _params() -> fb.Params:
    I1 = np.array([[0.40, 0.02, -0.01], [0.02, 0.47, 0.03], [-0.01, 0.03, 0.55]])  # full tensor
    return fb.Params(G=1.0, m1=1.0, m2=0.3, I1=I1, I2=(0.06, 0.075, 0.09))


def _states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = np.empty((n, 21))
    for k in range(n):
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        q *= np.sign(np.diag(r))
        if np.linalg.det(q) < 0:
            q[:, 0] *= -1
        z[k, contract.R] = q.ravel()
    z[:, contract.PI1.start:contract.PI2.stop] = rng.normal(scale=0.3, size=(n, 6))
    g = rng.normal(size=(n, 3))
    dist = rng.uniform(2.0, 5.0, size=(n, 1))
    z[:, contract.GAMMA] = g / np.linalg.norm(g, axis=1)[:, None] * dist
    z[:, contract.P] = rng.normal(scale=0.3, size=(n, 3))
    return z


FUNCS = ("rhs", "energy", "casimir", "potential", "velocities", "jacobian")


@pytest.mark.parametrize("n", range(10))
def test_c_matches_numpy_small_batches(n):
    p = _params()
    z = _states(n, seed=100 + n)
    for name in FUNCS:
        f = getattr(fb, name)
        c, npy = f(z, p, backend="c"), f(z, p, backend="numpy")
        assert c.shape == npy.shape, name
        if n == 0:
            continue
        scale = np.abs(npy).reshape(n, -1).max(axis=0)  # per-output magnitude over the batch
        err = np.abs(c - npy).reshape(n, -1) / np.maximum(scale, 1e-300)
        assert err.max() < 1e-13, (name, err.max())


def test_c_matches_numpy_large_batch_and_scalar_calls():
    p = _params()
    z = _states(20000, seed=7)
    c, npy = fb.rhs(z, p, backend="c"), fb.rhs(z, p, backend="numpy")
    scale = np.abs(npy).max(axis=0)
    assert (np.abs(c - npy) / scale).max() < 1e-13
    for k in (0, 123, 19999):
        np.testing.assert_array_equal(fb.rhs(z[k], p, backend="c"), c[k])


def test_jacobian_matches_central_differences():
    p = _params()
    z = _states(3, seed=11)
    J = fb.jacobian(z, p, backend="c")
    for k in range(3):
        h = 1e-6
        fd = np.empty((contract.NSTATE, contract.NSTATE))
        for j in range(contract.NSTATE):
            e = np.zeros(contract.NSTATE)
            e[j] = h
            fd[:, j] = (fb.rhs(z[k] + e, p) - fb.rhs(z[k] - e, p)) / (2 * h)
        np.testing.assert_allclose(J[k], fd, atol=1e-7 * max(1.0, np.abs(fd).max()))


# -- the contract printed into the generated headers and modules --------------------------------

GENERATED = Path(__file__).resolve().parents[1] / "generated"
ORDERS = sorted(int(h.stem[len("f2bp_o"):]) for h in GENERATED.glob("f2bp_o*.h"))
_DEFINE = re.compile(r"^#define\s+(\w+)\s+(-?\d+)\s*$")


def _macros(path: Path) -> dict[str, int]:
    """Every ``#define NAME integer`` of a header (a name defined twice is an error)."""
    out: dict[str, int] = {}
    for line in path.read_text().splitlines():
        m = _DEFINE.match(line)
        if m:
            assert m.group(1) not in out, f"{path.name}: {m.group(1)} defined twice"
            out[m.group(1)] = int(m.group(2))
    return out


def _expected_contract_macros() -> dict[str, int]:
    """The macros f2bp_contract.h must define, built from f2bp_sym.contract."""
    want = {"F2BP_NSTATE": contract.NSTATE, "F2BP_NSTATE_ATTITUDE": contract.NSTATE_ATTITUDE,
            "F2BP_PARAM_FIXED": contract.PARAM_FIXED,
            "F2BP_NSTATE_VARIATIONAL": contract.NSTATE_VARIATIONAL,
            "F2BP_PHI_OFFSET": contract.PHI.start,
            "F2BP_NSTATE_SOLAR": contract.NSTATE_SOLAR}
    for b in contract.STATE_BLOCKS + contract.ATTITUDE_BLOCKS + contract.SOLAR_BLOCKS:
        want[f"F2BP_{b.name.upper()}_OFFSET"] = b.start
        want[f"F2BP_{b.name.upper()}_SIZE"] = b.size
    for b in contract.PARAM_BLOCKS:
        want[f"F2BP_PARAM_{b.name.upper()}_OFFSET"] = b.start
    for name, code in contract.STATUS_CODES.items():
        want[f"F2BP_STATUS_{name.upper()}"] = code
    for name, code in contract.EVENT_KINDS.items():
        want[f"F2BP_EVENT_{name.upper()}"] = code
    return want


def test_contract_header_matches_contract():
    got = _macros(GENERATED / "f2bp_contract.h")
    want = _expected_contract_macros()
    assert sorted(set(want) - set(got)) == [], "missing in f2bp_contract.h"
    assert sorted(set(got) - set(want)) == [], "not in contract.py"
    assert {k: got[k] for k in want} == want
    # spot checks against the documented layout (docs/architecture.md), not the contract module
    assert (got["F2BP_GAMMA_OFFSET"], got["F2BP_R1_OFFSET"], got["F2BP_PARAM_I2_INV_OFFSET"]) \
        == (15, 21, 30)
    assert (got["F2BP_NSTATE_VARIATIONAL"], got["F2BP_PHI_OFFSET"]) == (21 + 21 * 21, 21)


def test_contract_macro_parser_sees_a_wrong_or_missing_macro(tmp_path):
    text = (GENERATED / "f2bp_contract.h").read_text()
    want = _expected_contract_macros()
    bad = tmp_path / "bad.h"
    bad.write_text(text.replace("#define F2BP_P_OFFSET 18", "#define F2BP_P_OFFSET 17"))
    assert _macros(bad) != want
    bad.write_text(text.replace("#define F2BP_EVENT_TIME 3\n", ""))
    assert "F2BP_EVENT_TIME" not in _macros(bad)


@pytest.mark.parametrize("order", ORDERS)
def test_order_header_and_module_take_their_numbers_from_the_contract(order):
    hdr = (GENERATED / f"f2bp_o{order}.h").read_text()
    assert '#include "f2bp_contract.h"' in hdr
    got = _macros(GENERATED / f"f2bp_o{order}.h")
    macro = f"F2BP_O{order}"
    assert got[f"{macro}_NSTATE"] == contract.NSTATE
    assert got[f"{macro}_NPARAMS"] == contract.nparams(order)
    for name, f in contract.FUNCTIONS.items():
        assert got[f"{macro}_{name.upper()}_NOUT"] == f.nout, name
        assert got[f"{macro}_{name.upper()}_NIN"] == f.nin, name
    mod = generated_numpy_module(order)
    assert (mod.NSTATE, mod.NPARAMS, mod.ORDER) == (contract.NSTATE, contract.nparams(order),
                                                    order)
    assert mod.FUNCTIONS == tuple(contract.FUNCTIONS)
    assert mod.OUTPUT_SHAPES == {k: f.shape for k, f in contract.FUNCTIONS.items()}
    assert mod.INPUT_LENGTHS == {k: f.nin for k, f in contract.FUNCTIONS.items()}
    assert mod.NSTATE_ATTITUDE == contract.NSTATE_ATTITUDE


@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_contract_header_compiles_strictly(tmp_path):
    probe = tmp_path / "probe.c"
    checks = "".join(f"typedef char check_{k.lower()}[{k} == {v} ? 1 : -1];\n"
                     for k, v in _expected_contract_macros().items())
    probe.write_text('#include "f2bp_o2.h"\n' + checks)
    cmd = [CC, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2",
           f"-I{GENERATED}", "-c", str(probe), "-o", str(tmp_path / "probe.o")]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr


# -- rhs_attitude: the attitude-augmented right-hand side ---------------------------------------




def _attitude_states(n: int, seed: int) -> np.ndarray:
    """n states y = [z, R1] with R1 a random rotation (row-major)."""
    rng = np.random.default_rng(seed)
    y = np.empty((n, contract.NSTATE_ATTITUDE))
    y[:, : contract.NSTATE] = _states(n, seed)
    for k in range(n):
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        y[k, contract.R1] = (q * np.sign(np.diag(r))).ravel()
    return y


def _hat(w: np.ndarray) -> np.ndarray:
    """hat(w) for w of shape (n, 3): hat(a) b = a x b."""
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def _c_rhs_attitude(y: np.ndarray, vec: np.ndarray, order: int = 2) -> np.ndarray:
    from f2bp_sym.runtime.core.backends import get_backend

    lib = get_backend(order, "c").lib
    fn = getattr(lib, f"f2bp_o{order}_rhs_attitude_batch")
    y = np.ascontiguousarray(y)
    out = np.full((len(y), contract.NSTATE_ATTITUDE), np.nan)
    vp = ctypes.c_void_p
    fn.restype = None
    fn.argtypes = [ctypes.c_long, vp, vp, vp]
    vec = np.ascontiguousarray(vec)
    fn(len(y), y.ctypes.data, vec.ctypes.data, out.ctypes.data)
    return out


@pytest.mark.parametrize("n", range(10))
def test_rhs_attitude_matches_an_independent_computation(n):
    p = _params()
    vec = p.vector
    mod = generated_numpy_module(2)
    y = _attitude_states(n, seed=300 + n)
    z, R1 = y[:, : contract.NSTATE], y[:, contract.R1].reshape(n, 3, 3)
    got = mod.rhs_attitude(y, vec)
    assert got.shape == (n, contract.NSTATE_ATTITUDE)
    w = fb.velocities(z, p, backend="numpy")[:, :3]
    want_R1 = (R1 @ _hat(w)).reshape(n, 9)  # R1 hat(Omega1), Omega1 from `velocities`
    np.testing.assert_array_equal(got[:, : contract.NSTATE], fb.rhs(z, p, backend="numpy"))
    np.testing.assert_allclose(got[:, contract.R1], want_R1, rtol=1e-14, atol=1e-15)
    # the same arithmetic as the former glue (row x Omega1), bit for bit
    np.testing.assert_array_equal(got[:, contract.R1], np.cross(R1, w[:, None, :]).reshape(n, 9))
    c = _c_rhs_attitude(y, vec)
    np.testing.assert_array_equal(c[:, : contract.NSTATE], fb.rhs(z, p, backend="c"))
    wc = fb.velocities(z, p, backend="c")[:, :3]
    np.testing.assert_array_equal(c[:, contract.R1], np.cross(R1, wc[:, None, :]).reshape(n, 9))
    if n:
        scale = np.abs(got).max(axis=0)
        assert (np.abs(c - got) / np.maximum(scale, 1e-300)).max() < 1e-13
    for k in range(n):  # one state at a time
        np.testing.assert_array_equal(mod.rhs_attitude(y[k], vec), got[k])


def test_rhs_attitude_keeps_R1_orthogonal_to_first_order():
    """d/dt (R1^T R1) = 0 at R1 in SO(3): finite-difference check of the generated flow."""
    p = _params()
    mod = generated_numpy_module(2)
    y = _attitude_states(3, seed=5)
    ydot = mod.rhs_attitude(y, p.vector)
    R1 = y[:, contract.R1].reshape(3, 3, 3)
    R1dot = ydot[:, contract.R1].reshape(3, 3, 3)
    M = np.swapaxes(R1dot, 1, 2) @ R1 + np.swapaxes(R1, 1, 2) @ R1dot
    assert np.abs(M).max() < 1e-14 * np.abs(R1dot).max()
    assert np.abs(R1dot).max() > 1e-3  # not trivially zero
    with pytest.raises(ValueError, match="z must have shape"):
        mod.rhs_attitude(y[:, : contract.NSTATE], p.vector)
