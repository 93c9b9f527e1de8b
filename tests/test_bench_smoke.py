"""Smoke run of the benchmark code (benchmarks/run_all.py --quick, without heyoka)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from f2bp_sym import contract

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"

pytest.importorskip("scipy")


@pytest.fixture(scope="module")
def run_all():
    sys.path.insert(0, str(BENCH))
    try:
        import run_all as mod

        yield mod
    finally:
        sys.path.remove(str(BENCH))


# the quick run integrates and times every section (~1-2 min): it runs in CI (--slow), the
# local suite keeps the helper tests below
@pytest.mark.slow
def test_quick_run_writes_results(run_all, tmp_path):
    out = tmp_path / "results.md"
    raw = tmp_path / "results.json"
    rc = run_all.main(["--quick", "--no-heyoka", "--derive", "skip", "--no-native",
                       "--out", str(out), "--json", str(raw)])
    assert rc == 0
    text = out.read_text()
    for heading in ("## Targets", "## Machine", "## 1. Right-hand side cost per state",
                    "## 2. Didymos scenario", "## 3. Derivation", "## 4. Ensemble throughput",
                    "## 9. Ensemble on Dask"):
        assert heading in text
    assert "CPU" in text and "C compiler" in text
    assert "heyoka is not available" in text
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically


def test_helpers(run_all):
    import bench_common as bc

    rng = np.random.default_rng(0)
    z0 = bc.didymos(1, 10).z0
    Z = bc.random_states(z0, 50, rng)
    R = Z[:, contract.R].reshape(-1, 3, 3)
    assert np.allclose(np.einsum("nki,nkj->nij", R, R), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    sep = np.linalg.norm(Z[:, contract.GAMMA], axis=1) / np.linalg.norm(z0[contract.GAMMA])
    assert sep.min() >= 0.8 - 1e-12 and sep.max() <= 1.5 + 1e-12
    zp = bc.perturbed_states(z0, 3, rng)
    assert 0 < bc.block_rel_err(zp[0], z0) < 1e-2
    assert bc.block_rel_err(z0, z0) == 0.0


def test_timings_parser(run_all):
    import bench_derive

    text = ("# t\n\n| step | s |\n|---|---|\n| derivation, order 2 | 10.00 |\n"
            "| code generation, order 2 (a) | 20.50 |\n| verify o2 energy | 3.00 |\n"
            "| erratum x | 1.00 |\n| **total (wall)** | 30.5 |\n")
    t = bench_derive.parse_timings(text)
    assert t["total"] == 30.5
    assert t["groups"] == {"derivation": 10.0, "code generation": 20.5, "verification": 3.0,
                           "errata": 1.0}
    ops = bench_derive.operation_counts()
    assert {o["function"] for o in ops} >= {"f2bp_o2_rhs", "f2bp_o2_jacobian"}
