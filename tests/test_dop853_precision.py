"""Round-off of the C DOP853 over long runs (issue 4): the compensated path (increment form of
the stage sums with the tableau as hi + lo doubles, y and t carried as double-double) against
plain double arithmetic, on circular Kepler orbits whose exact solution is a rotation.

Over many orbits at rtol = 1e-15 the plain integrator drifts along the orbit (a systematic
effect of the tableau's rounding to double, the same in every run), the compensated one does
not: what is left is a random walk of round-off in the right-hand side and in the stage values.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from oracles.kepler_c import kepler_source

from f2bp_sym.runtime.core import cabi
from f2bp_sym.runtime.core import steppers as S

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)

ROOT = Path(__file__).resolve().parents[1]

KEPLER_C = kepler_source("f2bp_prec_kepler")


@pytest.fixture(scope="module")
def lib():
    return S.build_integrator_library("f2bp_test_dop853_precision",
                                      [("f2bp_prec_kepler.c", KEPLER_C)])


def circular(a: float, phase: float, mu: float = 1.0) -> np.ndarray:
    """State on the circular orbit of radius a at angle `phase` (exact solution: phase + n t)."""
    v = math.sqrt(mu / a)
    return np.array([a * math.cos(phase), a * math.sin(phase), 0.0,
                     -v * math.sin(phase), v * math.cos(phase), 0.0])


def run_kepler(lib, y0, t_end, tol, mode, t=None):
    st = S.Dop853(lib, cabi.function_pointer(lib, "f2bp_prec_kepler"), [1.0], y0, 0.0,
                  rtol=tol, atol=tol, t_end=t_end, precision=mode)
    t = np.array([0.0, t_end]) if t is None else t
    y = np.empty((t.size, 6))
    assert st.advance(t, y) == cabi.SUCCESS
    return y, st.stats


@pytest.mark.parametrize("a,phase", [(1.0, 0.0), (1.37, 0.7), (0.81, 2.1)])
def test_compensated_dop853_long_kepler_run(lib, a, phase):
    """300 circular orbits at rtol = atol = 1e-15 (~30000 steps): the position error relative
    to a, against the exact solution.  Plain double arithmetic: 2.2e-10 .. 3.5e-10 on these
    orbits (and 2.6e-9 after 1000 orbits); compensated: 1e-11 .. 4.5e-11."""
    n = math.sqrt(1.0 / a**3)
    t_end = 300 * 2 * math.pi / n
    exact = circular(a, phase + n * t_end)
    y0 = circular(a, phase)
    errs = {}
    for mode in ("plain", "compensated"):
        y, stats = run_kepler(lib, y0, t_end, 1e-15, mode)
        errs[mode] = float(np.linalg.norm(y[-1, :3] - exact[:3])) / a
        assert stats.nreject == 0
    assert errs["compensated"] < 1e-10, errs
    # the threshold separates the two: the old integrator does not reach it
    assert errs["plain"] > 1e-10, errs


def test_compensated_dop853_same_steps_and_dense_output(lib):
    """The compensated path is the same method: same step sequence (at a tolerance where the
    round-off does not touch the step-size control) and dense output as accurate as plain."""
    a, phase = 1.0, 0.3
    t_end = 10 * 2 * math.pi
    t = np.linspace(0.0, t_end, 1001)
    exact = np.array([circular(a, phase + ti) for ti in t])
    y0 = circular(a, phase)
    yp, sp = run_kepler(lib, y0, t_end, 1e-12, "plain", t)
    yc, sc = run_kepler(lib, y0, t_end, 1e-12, "compensated", t)
    assert (sp.nsteps, sp.naccept, sp.nreject, sp.nfev) == (sc.nsteps, sc.naccept, sc.nreject,
                                                            sc.nfev)
    ep, ec = np.abs(yp - exact).max(), np.abs(yc - exact).max()
    assert ec < 1.5 * ep + 1e-14, (ep, ec)
    assert sc.t == t_end
    np.testing.assert_array_equal(yc[0], y0)


def test_auto_mode_by_tolerance(lib):
    """Auto (the default, what simulate uses): compensated for rtol < 1e-13, plain above; plain
    is the integrator as it was before the compensated path, bit for bit."""
    y0 = circular(1.0, 0.0)
    t_end = 3 * 2 * math.pi
    for tol, same_as in ((1e-12, "plain"), (1e-13, "plain"), (1e-14, "compensated"),
                         (1e-15, "compensated")):
        ya, _ = run_kepler(lib, y0, t_end, tol, "auto")
        ym, _ = run_kepler(lib, y0, t_end, tol, same_as)
        other = "compensated" if same_as == "plain" else "plain"
        yo, _ = run_kepler(lib, y0, t_end, tol, other)
        np.testing.assert_array_equal(ya, ym)
        assert not np.array_equal(ya, yo), tol


def test_set_precision_rejects_bad_modes(lib):
    """f2bp_dop853_set_precision (C): unknown modes, and a change once the run has started,
    are rejected; the wrapper rejects unknown names."""
    y0 = circular(1.0, 0.0)
    work = np.zeros(lib.f2bp_dop853_work_size(6))
    assert lib.f2bp_dop853_init(work.ctypes.data, 6, 0.0, y0.ctypes.data) == cabi.SUCCESS
    fn = lib.f2bp_dop853_set_precision
    assert fn(work.ctypes.data, cabi.DOP853_PRECISION["compensated"]) == cabi.SUCCESS
    assert fn(work.ctypes.data, 7) == cabi.BAD_INPUT
    opt, stats = cabi.Options(), cabi.Stats()
    opt.rtol, opt.atol, opt.t_end = 1e-10, 1e-10, 1.0
    t, y = np.array([0.5]), np.empty((1, 6))
    ptr = cabi.function_pointer(lib, "f2bp_prec_kepler")
    p = np.array([1.0])
    assert lib.f2bp_dop853_run(work.ctypes.data, ptr, p.ctypes.data, 6, t.ctypes.data, 1,
                               y.ctypes.data, opt, stats) == cabi.SUCCESS
    assert fn(work.ctypes.data, cabi.DOP853_PRECISION["plain"]) == cabi.BAD_INPUT  # started
    assert fn(work.ctypes.data, cabi.DOP853_PRECISION["compensated"]) == cabi.SUCCESS  # same
    with pytest.raises(ValueError):
        S.Dop853(lib, ptr, [1.0], y0, 0.0, rtol=1e-10, atol=1e-10, precision="quad")


def test_hilo_tables_match_the_decimals(tmp_path):
    """The generated header csrc/f2bp_dop853_lo.h is what tools/dop853_coefficients.py computes
    from the tableau's decimals (exact rationals) and the nodes' closed forms: rerun it into a
    temporary folder and compare byte for byte."""
    script = ROOT / "tools" / "dop853_coefficients.py"
    assert script.is_file(), f"{script} is part of the repository"
    pytest.importorskip("mpmath")
    res = subprocess.run([sys.executable, str(script), "--out", str(tmp_path)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    fresh = (tmp_path / "f2bp_dop853_lo.h").read_text()
    assert fresh.startswith("/*\n * f2bp_dop853_lo.h -- generated by tools/dop853_coefficients.py")
    assert fresh == (S.CSRC / "f2bp_dop853_lo.h").read_text()
    # the tables differ from a perturbed tableau (the comparison can fail)
    assert "DOP_A_LO[12][12]" in fresh and "DOP_C_LO[12]" in fresh
