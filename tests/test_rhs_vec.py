"""The batched rhs vectorised across states (generated ``f2bp_oN_rhs_vec``, blocks of states in
structure-of-arrays form, issue 15) against the scalar generated ``f2bp_oN_rhs`` called state
by state: the same operations in the same order per lane, so the outputs must be identical bit
for bit, at every order, for every block remainder, through the run-time choice (AVX2 where
the CPU has it) and the baseline instance, with lanes that do not contaminate each other (a
non-finite state among finite ones) and states of very different scales in one block."""

from __future__ import annotations

import ctypes
import platform
import tomllib
from functools import cache
from pathlib import Path

import numpy as np
import pytest

import f2bp_sym as fb
from f2bp_sym import contract
from f2bp_sym.runtime.core import backends

ROOT = Path(__file__).resolve().parents[1]
ORDERS = tuple(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["f2bp-sym"]["orders"])


@cache
def _params(order: int) -> np.ndarray:
    """Order-N parameters of two irregular point clouds (every inertia entry non-zero)."""
    rng = np.random.default_rng(20261217)
    ints = []
    for scale in ((1.0, 0.7, 0.5), (0.6, 0.45, 0.3)):
        x = rng.uniform(-1, 1, size=(20, 3)) * np.array(scale)
        m = rng.uniform(0.2, 1.8, size=20)
        ints.append(fb.inertia_integrals(points=x - (m @ x) / m.sum(), masses=m, order=order))
    p = fb.Params.from_integrals(G=1.0, T1=ints[0], T2=ints[1], order=order)
    return np.ascontiguousarray(p.vector, dtype=np.float64)


def _states(n: int, seed: int) -> np.ndarray:
    """n states: random rotations, momenta and |Gamma| spread over six decades."""
    rng = np.random.default_rng(seed)
    z = np.empty((n, contract.NSTATE))
    for k in range(n):
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        z[k, contract.R] = (q * np.sign(np.diag(r))).ravel()
    z[:, contract.PI1.start:contract.PI2.stop] = rng.normal(size=(n, 6)) * 10.0 ** rng.uniform(
        -3, 3, size=(n, 1))
    g = rng.normal(size=(n, 3))
    z[:, contract.GAMMA] = g / np.linalg.norm(g, axis=1)[:, None] * 10.0 ** rng.uniform(
        0.5, 3.5, size=(n, 1))
    z[:, contract.P] = rng.normal(size=(n, 3))
    return z


def _backend(order: int) -> backends.CBackend:
    be = backends.get_backend(order, "c")
    if not isinstance(be, backends.CBackend):
        pytest.skip("no C compiler: the C backend fell back to NumPy")
    return be


def _call(fn, z: np.ndarray, p: np.ndarray) -> np.ndarray:
    z = np.ascontiguousarray(z)
    out = np.full((z.shape[0], contract.NSTATE), -1.0)
    fn(ctypes.c_long(z.shape[0]), ctypes.c_void_p(z.ctypes.data), ctypes.c_void_p(p.ctypes.data),
       ctypes.c_void_p(out.ctypes.data))
    return out


def _scalar(be: backends.CBackend, z: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The scalar generated rhs, one call per state."""
    fn = getattr(be.lib, f"f2bp_o{be.order}_rhs")
    out = np.empty((z.shape[0], contract.NSTATE))
    for k in range(z.shape[0]):
        zk = np.ascontiguousarray(z[k])
        ok = np.empty(contract.NSTATE)
        fn(ctypes.c_void_p(zk.ctypes.data), ctypes.c_void_p(p.ctypes.data),
           ctypes.c_void_p(ok.ctypes.data))
        out[k] = ok
    return out


@pytest.mark.parametrize("order", ORDERS)
def test_vectorised_rhs_is_the_scalar_rhs_bit_for_bit(order):
    be = _backend(order)
    p = _params(order)
    lib = be.lib
    prefix = f"f2bp_o{order}_rhs"
    entries = {"vec": getattr(lib, f"{prefix}_vec"),
               "baseline": getattr(lib, f"{prefix}_vec_baseline"),
               "batch (scalar loop)": getattr(lib, f"{prefix}_batch")}
    for n in (*range(1, 10), 37):  # every remainder of a block of 4 (and of 8)
        z = _states(n, seed=100 * order + n)
        ref = _scalar(be, z, p)
        assert np.all(np.isfinite(ref)), (order, n)
        for name, fn in entries.items():
            got = _call(fn, z, p)
            assert np.array_equal(got, ref), (order, n, name, np.max(np.abs(got - ref)))
        # the runtime's batched rhs uses the vectorised kernel
        assert np.array_equal(fb.rhs(z, p, backend="c"), ref), (order, n)
    # a non-finite lane stays in its lane
    z = _states(7, seed=7 + order)
    z[2, contract.PI1.start] = np.nan
    z[5, contract.GAMMA] = 0.0  # r = 0: inf/nan in that state only
    ref = _scalar(be, z, p)
    for name, fn in entries.items():
        got = _call(fn, z, p)
        assert np.array_equal(got, ref, equal_nan=True), (order, name)
        assert np.all(np.isfinite(np.delete(got, [2, 5], axis=0))), (order, name)
        assert not np.all(np.isfinite(got[2])) and not np.all(np.isfinite(got[5])), (order, name)
    # n = 0 writes nothing
    out = np.full((1, contract.NSTATE), 7.0)
    entries["vec"](ctypes.c_long(0), ctypes.c_void_p(z.ctypes.data),
                   ctypes.c_void_p(p.ctypes.data), ctypes.c_void_p(out.ctypes.data))
    assert np.all(out == 7.0)


def _cpu_has_avx2() -> bool | None:
    """Whether the CPU has AVX2, from /proc/cpuinfo (None where it cannot be read)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return None
    flags = next((line for line in text.splitlines() if line.startswith("flags")), None)
    return None if flags is None else "avx2" in flags.split()


def test_vectorised_rhs_reports_its_instruction_set():
    be = _backend(ORDERS[0])
    has = _cpu_has_avx2()
    if platform.machine() not in ("x86_64", "AMD64", "i686") or has is None:
        assert be.vec_isa in (0, 2)
    else:
        assert be.vec_isa == (2 if has else 0)
