"""``f2bp simulate --stm / --sensitivities``: the run file's state-transition matrix and
sensitivities against central differences of whole trajectories (plain runs through the public
``simulate``, no variational code), the chaos indicators against their definition computed
here from the stored matrices, the printed separation sensitivities against the stored arrays,
and the refusals (impacts, fixed-step splitting, unknown names), each naming what is wrong."""

from __future__ import annotations

import io
import re
from contextlib import redirect_stdout

import numpy as np
import pytest

from f2bp_sym import contract, simulate
from f2bp_sym.runtime.app import cli
from f2bp_sym.runtime.app.output import load_run
from f2bp_sym.runtime.app.scenario import load_scenario

OVERRIDES = {"time.duration": 1.0, "time.unit": "orbits", "time.n_outputs": 11,
             "time.outputs_per_orbit": None, "time.output_step": None}
ARGS = ("--duration", "1 orbits", "--outputs", "11")


def run_cli(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def stm_run(tmp_path_factory):
    """One CLI run of the shipped Didymos scenario for one orbit with Phi and S in m2 and
    I2[2,2]; (run file dict, stdout)."""
    out = tmp_path_factory.mktemp("stm") / "run.npz"
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = cli.main(["simulate", "didymos", "-o", str(out), *ARGS, "-q",
                         "--sensitivities", "m2,I2[2,2]"])
    assert code == 0
    return load_run(out), buf.getvalue()


def _final_state(p, z0, t_eval, kw):
    sol = simulate(z0, p, t_eval, **kw)
    assert sol.status == "success"
    return sol.z[-1]


def test_run_file_sensitivities_match_central_differences(stm_run):
    rec, _ = stm_run
    assert rec["stm"].shape == (11, contract.NSTATE, contract.NSTATE)
    assert rec["sensitivities"].shape == (11, contract.NSTATE, 2)
    assert list(rec["sensitivity_names"]) == ["m2", "I2[2,2]"]
    scen = load_scenario("didymos", overrides=OVERRIDES)
    z0, p, t_eval, kw = scen.build()
    kw = dict(kw, reconstruct=False)
    np.testing.assert_array_equal(rec["t"], t_eval)
    I2 = np.array(p.I2, dtype=float)
    for k, (plus, minus, h) in enumerate((
            (p.replace(m2=p.m2 * (1 + 1e-4)), p.replace(m2=p.m2 * (1 - 1e-4)), 2e-4 * p.m2),
            (p.replace(I2=I2 + np.diag([0, 0, 1e-4 * I2[2, 2]])),
             p.replace(I2=I2 - np.diag([0, 0, 1e-4 * I2[2, 2]])), 2e-4 * I2[2, 2]))):
        fd = (_final_state(plus, z0, t_eval, kw) - _final_state(minus, z0, t_eval, kw)) / h
        got = rec["sensitivities"][-1, :, k]
        for b in contract.STATE_BLOCKS:
            scale = np.max(np.abs(fd[b.slice])) + 1e-300
            err = np.max(np.abs(got[b.slice] - fd[b.slice])) / scale
            assert err < 2e-5, (rec["sensitivity_names"][k], b.name, err)  # FD: ~2e-6


def test_run_file_stm_column_matches_central_differences(stm_run):
    rec, _ = stm_run
    scen = load_scenario("didymos", overrides=OVERRIDES)
    z0, p, t_eval, kw = scen.build()
    # the plain runs at 1e-14, not the scenario's 1e-12: at 1e-12 their step-size choices
    # jitter with the perturbation by ~1e-12 / 1e-5 = 1e-7 of the difference quotient (6e-7
    # seen in Pi1), the bound below; at 1e-14 what is left is the STM's own error (~4e-9)
    kw = dict(kw, reconstruct=False, rtol=1e-14, atol=1e-14)
    j = contract.block("P").start  # moving P_x: the orbit's energy and eccentricity change
    h = 1e-5 * np.max(np.abs(z0[contract.block("P").slice]))
    zp, zm = z0.copy(), z0.copy()
    zp[j] += h
    zm[j] -= h
    fd = (_final_state(p, zp, t_eval, kw) - _final_state(p, zm, t_eval, kw)) / (2 * h)
    got = rec["stm"][-1, :, j]
    for b in contract.STATE_BLOCKS:
        scale = np.max(np.abs(fd[b.slice])) + 1e-300
        err = np.max(np.abs(got[b.slice] - fd[b.slice])) / scale
        assert err < 1e-7, (b.name, err)  # the STM (1e-12) against these differences: ~1e-8


def test_run_file_chaos_indicators_follow_their_definition(stm_run):
    rec, _ = stm_run
    z0 = rec["z"][0]
    d = np.ones(contract.NSTATE)  # block scales: the largest entry of each block at t0, R: 1
    for b in contract.STATE_BLOCKS:
        if b.name != "R":
            d[b.slice] = np.max(np.abs(z0[b.slice]))
    sig = np.array([np.linalg.svd(np.diag(1 / d) @ phi @ np.diag(d), compute_uv=False)[0]
                    for phi in rec["stm"]])
    np.testing.assert_allclose(rec["fli"], np.maximum.accumulate(np.log(sig)), rtol=1e-12,
                               atol=1e-12)
    dt = rec["t"] - rec["stm_t0"]
    assert np.isnan(rec["ftle"][0])
    np.testing.assert_allclose(rec["ftle"][1:], np.log(sig[1:]) / dt[1:], rtol=1e-12)


def test_printed_separation_sensitivities_match_the_stored_arrays(tmp_path, capsys):
    out = tmp_path / "run.npz"
    code, text, err = run_cli(capsys, "simulate", "didymos", "-o", out, *ARGS,
                              "--sensitivities", "m2")
    assert code == 0, err
    assert "R1 is not integrated" in err  # didymos reconstructs R1 by default
    rec = load_run(out)
    g = rec["z"][-1, contract.GAMMA]
    want = (g / np.linalg.norm(g)) @ rec["sensitivities"][-1, contract.GAMMA, 0]
    m = re.search(r"d\|Gamma\|/dm2 = (\S+) m per unit", text)
    assert m, text
    assert float(m.group(1)) == pytest.approx(want, rel=1e-5)
    assert "fast Lyapunov indicator" in text
    assert "R1" not in rec  # not integrated with the variational equations


@pytest.mark.parametrize("args, words", [
    (("dart", "--stm"), ["[[impact]]", "dart"]),
    (("didymos", "--stm", "--method", "splitting", "--h", "10"), ["'splitting'", "dop853"]),
    (("didymos", "--sensitivities", "m3"), ["'m3'", "m2"]),
    (("didymos", "--sensitivities", "m2,,I2"), ["--sensitivities", "comma-separated"]),
])
def test_variational_refusals_name_the_problem(tmp_path, capsys, args, words):
    code, _, err = run_cli(capsys, "simulate", args[0], "-o", tmp_path / "x.npz", *ARGS,
                           *args[1:])
    assert code == 2 and "Traceback" not in err
    for w in words:
        assert w in err, (w, err)
    assert not (tmp_path / "x.npz").exists()


def test_help_explains_the_variational_options(capsys):
    code, out, _ = run_cli(capsys, "simulate", "--help")
    assert code == 0
    for w in ("--stm", "--sensitivities", "state-transition matrix", "chaos.png",
              "sensitivity.png", "I2[0,1]"):
        assert w in out, w
