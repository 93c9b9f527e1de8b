"""First integrals along long runs of the shipped Didymos scenario.

Energy and the Casimir |Pi1 + R Pi2|^2 (= |total angular momentum|^2) are evaluated twice: with
the package's generated ``energy``/``casimir`` and with the independent Newton-Euler oracle's
inertial energy and angular momentum (``tests/oracles/newton_euler.py``), so a drift cannot hide
behind a matching error in the generated first integrals.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from oracles import newton_euler as ne

from f2bp_sym import contract


def package():
    """The package's runtime; an import failure is a test failure, not a skip."""
    try:
        import f2bp_sym
        from f2bp_sym import Params, casimir, energy, simulate  # noqa: F401
        from f2bp_sym.runtime.app.scenario import load_scenario
    except Exception as exc:  # pragma: no cover - reported as a failure
        pytest.fail(f"f2bp_sym runtime not importable ({type(exc).__name__}: {exc})")
    return f2bp_sym, load_scenario


@pytest.fixture(scope="module")
def didymos():
    f2, load_scenario = package()
    sc = load_scenario("didymos")
    assert sc.period is not None and sc.period > 0
    return f2, sc, sc.params()


def oracle_bodies(sc) -> ne.Bodies:
    return ne.Bodies.make(sc.G, sc.body1.mass, sc.body2.mass, sc.body1.inertia, sc.body2.inertia)


def first_integrals(f2, p, b: ne.Bodies, z, stride=1):
    """``(E_package, C_package, E_oracle, C_oracle)`` along ``z`` (n, 21); the (pure Python)
    oracle values at every ``stride``-th output."""
    E = np.asarray(f2.energy(z, p), dtype=float)
    C = np.asarray(f2.casimir(z, p), dtype=float)
    zs = z[::stride]
    Eo = np.empty(len(zs))
    Co = np.empty(len(zs))
    for i, zi in enumerate(zs):
        y = ne.from_reduced(zi, b)  # first integrals do not depend on R1: take R1 = Id
        Eo[i] = ne.energy(y, b)
        L = ne.angular_momentum(y)
        Co[i] = L @ L
    return E, C, Eo, Co


def rel_drift(x):
    return np.abs(x - x[0]) / abs(x[0])


def test_didymos_first_integrals_agree_with_oracle(didymos):
    """At t0, the generated energy/Casimir equal the oracle's inertial energy / |L|^2."""
    f2, sc, p = didymos
    E, C, Eo, Co = first_integrals(f2, p, oracle_bodies(sc), sc.z0[None, :])
    assert E[0] == pytest.approx(Eo[0], rel=1e-13)
    assert C[0] == pytest.approx(Co[0], rel=1e-13)


def test_dop853_conserves_energy_and_casimir_100_orbits(didymos):
    """Measured: relative energy drift 1.2e-12, Casimir 1.0e-14, in ~0.3 s (not slow)."""
    f2, sc, p = didymos
    T = sc.period
    t = np.linspace(0.0, 100.0 * T, 100 * 20 + 1)
    t0 = time.perf_counter()
    sol = f2.simulate(sc.z0, p, t, method="dop853", rtol=1e-12, atol=1e-12,
                      min_separation=sc.min_separation)
    elapsed = time.perf_counter() - t0
    assert sol.status == "success", sol.message
    z = np.asarray(sol.z)
    E, C, Eo, Co = first_integrals(f2, p, oracle_bodies(sc), z)
    drifts = {"E": rel_drift(E).max(), "C": rel_drift(C).max(),
              "E_oracle": rel_drift(Eo).max(), "C_oracle": rel_drift(Co).max(),
              "seconds": elapsed}
    assert max(drifts["E"], drifts["E_oracle"]) < 1e-11, drifts
    assert max(drifts["C"], drifts["C_oracle"]) < 1e-11, drifts
    d = sol.diagnostics
    assert d["energy_rel_drift"] == pytest.approx(drifts["E"], rel=1e-6, abs=1e-15)
    assert d["casimir_rel_drift"] == pytest.approx(drifts["C"], rel=1e-6, abs=1e-15)


STEPS_PER_ORBIT = 400
OUT_EVERY = 40  # output every 40 steps: 10 outputs per orbit


def splitting_run(f2, sc, p, norbits):
    h = sc.period / STEPS_PER_ORBIT
    nout = norbits * STEPS_PER_ORBIT // OUT_EVERY
    t = np.arange(nout + 1) * (OUT_EVERY * h)
    sol = f2.simulate(sc.z0, p, t, method="splitting", h=h, min_separation=sc.min_separation)
    assert sol.status == "success", sol.message
    return t, np.asarray(sol.z)


def check_splitting(f2, sc, p, t, z):
    R = z[:, contract.R].reshape(-1, 3, 3)
    orth = float(np.max(np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3))))
    E, C, Eo, Co = first_integrals(f2, p, oracle_bodies(sc), z, stride=max(1, len(z) // 2000))
    dE = E - E[0]
    n10 = len(t) // 10
    first, last = np.mean(np.abs(dE[1:n10 + 1])), np.mean(np.abs(dE[-n10:]))
    # linear trend of the energy error against its scatter
    slope, icpt = np.polyfit(t, dE, 1)
    resid = dE - (slope * t + icpt)
    info = {"orth": orth, "mean|dE| first tenth": first, "mean|dE| last tenth": last,
            "max rel dE": float(np.max(np.abs(dE)) / abs(E[0])),
            "trend over run / rms scatter": float(abs(slope) * t[-1] / np.std(resid)),
            "max rel dC": float(rel_drift(C).max()),
            "max rel dE (oracle)": float(rel_drift(Eo).max())}
    return info


def test_splitting_short_run(didymos):
    """100 orbits: R on SO(3) to round-off, energy error bounded (fast version of the slow test)."""
    f2, sc, p = didymos
    t, z = splitting_run(f2, sc, p, 100)
    info = check_splitting(f2, sc, p, t, z)
    assert info["orth"] < 1e-13, info
    assert info["mean|dE| last tenth"] < 2.0 * info["mean|dE| first tenth"], info


def test_splitting_no_secular_drift_10000_orbits(didymos):
    """4e6 steps (~3 s on an idle machine, so not marked slow). Measured: max|R^T R - I| =
    6.7e-16; mean |dE| 155.81 (first tenth) vs 155.80 (last tenth); max relative dE 2.8e-8
    (package and oracle alike); linear trend over the run 1.6e-4 of the scatter; relative
    Casimir drift 3.3e-13."""
    f2, sc, p = didymos
    t, z = splitting_run(f2, sc, p, 10_000)
    info = check_splitting(f2, sc, p, t, z)
    assert info["orth"] < 3e-15, info
    # no secular growth: the energy error of the last tenth is that of the first
    assert info["mean|dE| last tenth"] < 1.1 * info["mean|dE| first tenth"], info
    assert info["trend over run / rms scatter"] < 0.1, info
    assert info["max rel dE"] < 1e-7 and info["max rel dE (oracle)"] < 1e-7, info
    assert info["max rel dC"] < 1.5e-12, info
