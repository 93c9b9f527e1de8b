"""dop853's kernels over the components (csrc/f2bp_dop853.c: stage arguments, 8th-order
solution and error estimates, dense-output coefficients) are instantiated for the compiler
flags' baseline and for AVX2, chosen at run time.  Both perform each component's operations in
the same order (no fused multiply-add), so the AVX2 library must give the bytes of a library
built with -DF2BP_DOP853_BASELINE (the baseline instance only): outputs (dense output), time
events and step counts, plain and compensated, with a vector atol and an error mask, on the
Kepler problem (a right-hand side written apart from the generated code,
tests/oracles/kepler_c.py).
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from oracles.kepler_c import kepler_source

from f2bp_sym.runtime.core import cabi, cbuild
from f2bp_sym.runtime.core import steppers as S

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)

KEPLER = ("f2bp_isa_kepler.c", kepler_source("f2bp_isa_kepler"))


def build(name: str, extra_flags: tuple[str, ...] = ()):
    src, hdr = S.integrator_sources()
    hdr.append(S.contract_header())
    lib = cbuild.load_built_library(name, [*src, KEPLER], headers=hdr, extra_flags=extra_flags)
    return cabi.declare(lib)


@pytest.fixture(scope="module")
def libs():
    default = build("f2bp_test_dop853_isa")
    baseline = build("f2bp_test_dop853_isa_base", ("-DF2BP_DOP853_BASELINE",))
    assert baseline.f2bp_dop853_kernel_isa() == 0
    return default, baseline


def run(lib, y0, t, **kw):
    st = S.Dop853(lib, cabi.function_pointer(lib, "f2bp_isa_kepler"), [1.0], y0, 0.0,
                  t_end=t[-1], **kw)
    y = np.empty((t.size, y0.size))
    status = st.advance(t, y)
    hits = [(h.t, h.index, h.direction, *h.y) for h in st.take_events()]
    s = st.stats
    return status, y, np.array(hits), (s.nfev, s.nsteps, s.naccept, s.nreject, s.nout)


def orbit(e: float) -> np.ndarray:
    """Kepler orbit (mu = 1, a = 1) of eccentricity e at periapsis, inclined."""
    r, v = 1.0 - e, math.sqrt((1.0 + e) / (1.0 - e))
    c, s = math.cos(0.3), math.sin(0.3)
    return np.array([r, 0.0, 0.0, 0.0, v * c, v * s])


CASES = {
    "plain, dense outputs": dict(rtol=1e-10, atol=1e-10, precision="plain"),
    "compensated, dense outputs": dict(rtol=1e-15, atol=1e-15, precision="compensated"),
    "vector atol, error mask": dict(rtol=1e-9, atol=np.array([1e-9, 2e-9, 1e-8, 0, 1e-9, 0]),
                                    error_mask=np.array([1, 1, 1, 0, 1, 1], np.uint8)),
    "events": dict(rtol=1e-11, atol=1e-11,
                   events=[S.EventSpec("time", value=7.3), S.EventSpec("time", value=19.1)]),
}


@pytest.mark.parametrize("case", CASES)
def test_avx2_kernels_give_the_bytes_of_the_baseline_kernels(libs, case):
    default, baseline = libs
    if default.f2bp_dop853_kernel_isa() != 2:
        pytest.skip("the CPU has no AVX2: both libraries run the baseline kernels")
    y0 = orbit(0.6)
    t = np.linspace(0.0, 40.0, 997)
    a = run(default, y0, t, **CASES[case])
    b = run(baseline, y0, t, **CASES[case])
    assert a[0] == b[0] == cabi.SUCCESS
    # compared as booleans: on a mismatch pytest's diff of two 48 kB byte strings would run
    # for tens of minutes (it did under the FMA mutation of tools/mutations.toml)
    same_outputs = a[1].tobytes() == b[1].tobytes()
    same_hits = a[2].tobytes() == b[2].tobytes()
    assert same_outputs, f"outputs differ: max |a - b| = {np.max(np.abs(a[1] - b[1])):.3g}"
    assert same_hits, "event hits differ"
    assert a[3] == b[3]
    # and the run is a real one: the orbit closes after 6 periods to the tolerance's order
    if "events" in case:
        assert [h[0] for h in a[2]] == [7.3, 19.1]
    np.testing.assert_allclose(run(default, y0, np.array([0.0, 12 * math.pi]),
                                   **CASES[case])[1][-1], y0, atol=1e-5)
