"""The ensemble layer (f2bp_sym.runtime.app.ensemble, docs/ensemble.md): the [ensemble] table,
counter-based per-sample values, the Zarr store and its completion flags, resume, failing
samples, the missing-extra error, Solution.to_xarray; and (slow) the Dask runs: a 2-worker
local cluster bitwise equal to a serial run, also with a worker killed mid-run, and the CLI
stopped by SIGINT then resumed.

The independent reference for the outputs is Kepler: two spheres on a circular orbit, kicked
against their motion by dp (Cheng et al. 2023, eq. 1 with the ejecta along -U: dp = beta m U),
have the relative velocity change dv = dp / m2 and then the period 2 pi sqrt(a'^3 / mu) with
1 / a' = 2 / r - v'^2 / mu (vis-viva); the sidereal period of a Keplerian orbit is that period.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from f2bp_sym.runtime.app.ensemble import Ensemble
from f2bp_sym.runtime.app.ensemble.outputs import STATUS_CODES, run_sample
from f2bp_sym.runtime.core.errors import F2BPInputError

zarr = pytest.importorskip("zarr", reason="the ensemble extra is installed by make venv")
xr = pytest.importorskip("xarray")

from f2bp_sym.runtime.app.ensemble.execute import Payload, run_chunk, run_serial  # noqa: E402
from f2bp_sym.runtime.app.ensemble.store import (  # noqa: E402
    ATTRS_KEY,
    COMPLETE,
    StoreMismatch,
    create_store,
    pending_chunks,
)

G_SI = 6.6743e-11
M1, M2, SEP = 5.0e11, 4.0e9, 1200.0
SC_MASS, SC_SPEED = 579.4, 6144.9

BASE = f"""
name = "kicked-spheres"
[body1]
mass = {M1}
radius = 400.0
period_hours = 2.26
[body2]
mass = {M2}
radius = 75.0
spin = "synchronous"
[orbit]
type = "circular"
separation = {SEP}
[time]
duration = 4.0
unit = "orbits"
n_outputs = 81
[integrator]
rtol = 1e-12
atol = "scaled"
[output]
reconstruct = true
[[impact]]
name = "kick"
after_orbits = 1.5
frame = "orbit"
mass = {SC_MASS}
velocity = [0.0, -{SC_SPEED}, 0.0]
beta = 3.0
"""

ENSEMBLE = BASE + """
[ensemble]
samples = 10
seed = 7
chunk = 3
[ensemble.vary]
"impact.beta" = { uniform = [1.0, 5.0] }
body2.mass = { normal = [4.0e9, 2.0e8] }
"""


def kepler_period_change(beta: float, m2: float) -> float:
    """T' - T for the kick of the module docstring (circular orbit of radius SEP)."""
    mu = G_SI * (M1 + m2)
    v = math.sqrt(mu / SEP)
    dv = beta * SC_MASS * SC_SPEED / m2
    a = 1.0 / (2.0 / SEP - (v - dv) ** 2 / mu)
    return 2 * math.pi * (math.sqrt(a**3 / mu) - math.sqrt(SEP**3 / mu))


# ------------------------------------------------------------------ the specification

def test_values_are_functions_of_seed_and_index_alone():
    ens = Ensemble(ENSEMBLE)
    again = Ensemble(ENSEMBLE, samples=3)  # fewer samples: the first ones, same values
    reordered = Ensemble(ENSEMBLE.replace("chunk = 3", "chunk = 1"))
    backwards = [reordered.sample(i) for i in reversed(range(10))][::-1]
    assert [ens.sample(i) for i in range(3)] == [again.sample(i) for i in range(3)]
    assert [ens.sample(i) for i in range(10)] == backwards
    other = Ensemble(ENSEMBLE.replace("seed = 7", "seed = 8"))
    assert other.sample(0) != ens.sample(0)
    # adding a varied field leaves the other fields' streams unchanged
    more = Ensemble(ENSEMBLE + '"body1.radius" = { uniform = [390.0, 410.0] }\n')
    assert all(more.sample(i)["impact.beta"] == ens.sample(i)["impact.beta"] for i in range(5))
    # sample i's stream is independent of which other samples exist (Philox(SeedSequence))
    ss = np.random.SeedSequence(7, spawn_key=(4, __import__("zlib").crc32(b"impact.beta")))
    assert ens.sample(4)["impact.beta"] == np.random.Generator(np.random.Philox(ss)).uniform(
        1.0, 5.0)


def test_distributions_have_their_moments_and_ranges():
    text = BASE + """
[ensemble]
samples = 4000
[ensemble.vary]
"impact.beta" = { normal = [3.0, 0.5] }
"impact.mass" = { uniform = [500.0, 600.0] }
"integrator.method" = { choice = ["dop853", "gbs"] }
"""
    ens = Ensemble(text)
    s = [ens.sample(i) for i in range(4000)]
    beta = np.array([x["impact.beta"] for x in s])
    mass = np.array([x["impact.mass"] for x in s])
    meth = [x["integrator.method"] for x in s]
    # 4000 draws: the standard error of the mean is 0.5 / 63 = 0.008; 5 sigma bounds
    assert abs(beta.mean() - 3.0) < 0.04 and abs(beta.std() - 0.5) < 0.03
    assert mass.min() >= 500.0 and mass.max() < 600.0 and abs(mass.mean() - 550.0) < 2.5
    assert abs(meth.count("gbs") / 4000 - 0.5) < 0.04


def test_grids_are_a_full_factorial_in_mixed_radix_order():
    text = BASE + """
[ensemble]
samples = 6
[ensemble.vary]
"impact.beta" = { grid = [1.0, 3.0, 3] }
"impact.mass" = { values = [500, 600] }
"""
    ens = Ensemble(text)
    got = [(ens.sample(i)["impact.beta"], ens.sample(i)["impact.mass"]) for i in range(6)]
    assert got == [(1.0, 500), (2.0, 500), (3.0, 500), (1.0, 600), (2.0, 600), (3.0, 600)]


@pytest.mark.parametrize("table, needle", [
    ('"impact.beta" = { gauss = [1, 2] }', "impact.beta"),
    ('"impact.beta" = { normal = [1.0, -2.0] }', "standard deviation"),
    ('"impact.beta" = { uniform = [5.0, 1.0] }', "low <= high"),
    ('"impact.beta" = { grid = [1.0, 2.0, 0] }', "count >= 1"),
    ('"impact.beta" = { choice = [] }', "non-empty"),
    ('"impact.beta" = { values = [1.0, "x"] }', "all be numbers"),
    ('"body2.colour" = { uniform = [1.0, 2.0] }', "colour"),
    ('"impact.3.beta" = { uniform = [1.0, 2.0] }', "impact.3"),
    ('"beta" = { uniform = [1.0, 2.0] }', "dotted path"),
])
def test_bad_ensemble_tables_name_the_path_and_value(table, needle):
    with pytest.raises(F2BPInputError, match=needle):
        Ensemble(BASE + f"\n[ensemble]\nsamples = 2\n[ensemble.vary]\n{table}\n")


def test_missing_pieces_of_the_table_are_named():
    with pytest.raises(F2BPInputError, match=r"no \[ensemble\] table"):
        Ensemble(BASE)
    with pytest.raises(F2BPInputError, match="missing samples"):
        Ensemble(BASE + '[ensemble]\n[ensemble.vary]\n"impact.beta" = { values = [1.0] }\n')
    with pytest.raises(F2BPInputError, match="unknown key.*sampels"):
        Ensemble(BASE + '[ensemble]\nsampels = 3\n')
    with pytest.raises(F2BPInputError, match="empty"):
        Ensemble(BASE + "[ensemble]\nsamples = 3\n[ensemble.vary]\n")


# ------------------------------------------------------------------ one sample, the store

def test_sample_period_change_matches_kepler():
    ens = Ensemble(ENSEMBLE)
    for i in (0, 1):
        vals = ens.sample(i)
        res = run_sample(ens, i)
        assert res["status"] == STATUS_CODES["success"]
        want = kepler_period_change(vals["impact.beta"], vals["body2.mass"])
        assert want < 0  # a kick against the motion shortens the period
        assert res["period_change"] == pytest.approx(want, rel=1e-6)
        assert res["final_e"] > 0 and res["energy_drift"] > 0  # the kick changed H


def _serial_store(tmp_path: Path, text: str = ENSEMBLE, name: str = "serial.zarr") -> Path:
    store = tmp_path / name
    run_serial(Ensemble(text), store)
    return store


@pytest.fixture(scope="module")
def serial_store(tmp_path_factory) -> Path:
    return _serial_store(tmp_path_factory.mktemp("ens"))


def test_store_opens_with_xarray_with_every_variable(serial_store):
    ds = xr.open_zarr(serial_store)
    assert ds.sizes["sample"] == 10
    assert list(ds["sample"].values) == list(range(10))
    for name in ("status", "impact.beta", "body2.mass", "period_change", "final_a", "final_e",
                 "libration_amplitude", "energy_drift"):
        assert ds[name].dims == ("sample",), name
    assert (ds["status"].values == STATUS_CODES["success"]).all()
    assert (ds[COMPLETE].values == 1).all()
    ens = Ensemble(ENSEMBLE)
    assert ds["impact.beta"].values.tolist() == [ens.sample(i)["impact.beta"] for i in range(10)]
    want = [kepler_period_change(b, m) for b, m in zip(ds["impact.beta"].values,
                                                        ds["body2.mass"].values, strict=True)]
    np.testing.assert_allclose(ds["period_change"].values, want, rtol=1e-6)
    meta = ds.attrs[ATTRS_KEY]
    assert meta["scenario_text"] == ENSEMBLE and meta["seed"] == 7 and meta["chunk"] == 3
    assert meta["generated_sha256"] and meta["package_version"]
    assert zarr.open_group(str(serial_store))["status"].chunks == (3,)


def test_resume_completes_an_interrupted_store_bitwise(tmp_path, serial_store):
    ens = Ensemble(ENSEMBLE)
    store = tmp_path / "part.zarr"
    create_store(store, ens)
    payload = Payload.of(ens, store)
    run_chunk(payload, 2)  # as if only chunk 2 finished before Ctrl-C
    assert pending_chunks(store) == [0, 1, 3]
    part = xr.open_zarr(store)
    assert (part["status"].values[6:9] == 0).all() and (part["status"].values[:6] == -1).all()
    done = run_serial(ens, store, resume=True)
    assert sorted(d.chunk for d in done) == [0, 1, 3]
    a, b = xr.open_zarr(store), xr.open_zarr(serial_store)
    for name in b.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def test_resume_refuses_a_store_of_another_scenario(tmp_path, serial_store):
    other = Ensemble(ENSEMBLE.replace("beta = 3.0", "beta = 3.5"))
    with pytest.raises(StoreMismatch, match="another scenario"):
        run_serial(other, serial_store, resume=True)
    fewer = Ensemble(ENSEMBLE, samples=4)
    with pytest.raises(StoreMismatch, match="samples"):
        run_serial(fewer, serial_store, resume=True)
    with pytest.raises(F2BPInputError, match="not an ensemble store"):
        run_serial(Ensemble(ENSEMBLE), tmp_path / "nothing.zarr", resume=True)


def test_failing_samples_get_their_status_and_the_rest_runs(tmp_path):
    text = BASE + """
[ensemble]
samples = 4
chunk = 4
[ensemble.vary]
"orbit.separation" = { values = [1200.0, 300.0] }
"body2.mass" = { values = [4.0e9, -1.0] }
"""
    ds = xr.open_zarr(_serial_store(tmp_path, text))
    st = ds["status"].values.tolist()
    assert st[0] == STATUS_CODES["success"]
    assert st[1] in (STATUS_CODES["collision"], STATUS_CODES["invalid_input"])  # 300 < 475
    assert st[2] == st[3] == STATUS_CODES["invalid_input"]  # negative mass
    assert np.isfinite(ds["period_change"].values[0])
    assert np.isnan(ds["period_change"].values[2:]).all()


def test_missing_extra_names_it(monkeypatch, tmp_path, capsys):
    from f2bp_sym.runtime.app.cli import main
    from f2bp_sym.runtime.app.ensemble import deps

    scen = tmp_path / "ens.toml"
    scen.write_text(ENSEMBLE)
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main(["ensemble", str(scen), "-o", str(tmp_path / "x.zarr")]) == 1
    assert "pip install 'f2bp-sym[ensemble]'" in capsys.readouterr().err

    for name in ("zarr", "dask", "distributed", "xarray"):
        monkeypatch.setitem(sys.modules, name, None)
    for fn in (deps.import_zarr, deps.import_distributed, deps.import_xarray):
        with pytest.raises(ImportError, match=r"f2bp-sym\[ensemble\]"):
            fn()


def test_solution_to_xarray_keeps_the_state_blocks():
    from f2bp_sym.runtime.app.scenario import loads_scenario
    from f2bp_sym.runtime.core.integrator import simulate

    z0, params, t_eval, kwargs = loads_scenario(BASE.split("[[impact]]")[0]).build()
    sol = simulate(z0, params, t_eval, **kwargs)
    ds = sol.to_xarray()
    np.testing.assert_array_equal(ds["z"].values, sol.z)
    np.testing.assert_array_equal(ds["t"].values, sol.t)
    np.testing.assert_array_equal(ds["Gamma"].values, sol.z[:, 15:18])
    np.testing.assert_array_equal(ds["R"].values[3], sol.z[3, :9].reshape(3, 3))
    assert list(ds["state"].values[15:18]) == ["Gamma_x", "Gamma_y", "Gamma_z"]
    np.testing.assert_array_equal(ds["R1"].values, sol.R1)
    assert ds.attrs["status"] == "success"


# ------------------------------------------------------------------ Dask (slow: run in CI)

def _assert_same_store(a: Path, b: Path) -> None:
    da, db = xr.open_zarr(a), xr.open_zarr(b)
    assert set(da.data_vars) == set(db.data_vars)
    for name in db.data_vars:
        np.testing.assert_array_equal(da[name].values, db[name].values, err_msg=name)
    assert da["sample"].values.tolist() == list(range(db.sizes["sample"]))  # each once
    assert (da[COMPLETE].values == 1).all()


@pytest.mark.slow
def test_two_workers_with_one_killed_mid_run_match_the_serial_run(tmp_path):
    from f2bp_sym.runtime.app.ensemble.execute import cluster_client, run_ensemble

    text = ENSEMBLE.replace("samples = 10", "samples = 12").replace("chunk = 3", "chunk = 1")
    serial = _serial_store(tmp_path, text)
    ens = Ensemble(text)
    store = tmp_path / "dask.zarr"
    killed: list[tuple[str, int]] = []
    with cluster_client(workers=2, local_directory=tmp_path / "dask") as client:
        pids = client.run(os.getpid)
        assert len(pids) == 2

        def kill_one(done, n_done, total):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:  # a worker with a task running: kill its process (the nanny restarts it)
                killed.append((busy[0], pids[busy[0]]))
                os.kill(pids[busy[0]], signal.SIGKILL)

        done = run_ensemble(ens, store, client, progress=kill_one)
    assert killed, "no worker was busy when the first task finished"
    assert sorted(d.chunk for d in done) == list(range(12))  # every chunk once
    _assert_same_store(store, serial)


def _f2bp(*args: str, **kw) -> subprocess.Popen:
    exe = Path(sys.executable).with_name("f2bp")
    return subprocess.Popen([str(exe), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **kw)


@pytest.mark.slow
def test_cli_sigint_keeps_finished_chunks_and_resume_completes(tmp_path):
    text = ENSEMBLE.replace("samples = 10", "samples = 24").replace("chunk = 3", "chunk = 2")
    scen = tmp_path / "kick.toml"
    scen.write_text(text)
    store = tmp_path / "cli.zarr"
    proc = _f2bp("ensemble", str(scen), "-o", str(store), "--workers", "1", cwd=tmp_path)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if (store / COMPLETE).exists() and len(pending_chunks(store)) < 12:
            break
        time.sleep(0.2)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "--resume" in err
    left = pending_chunks(store)
    assert 0 < len(left) < 12, left
    part = xr.open_zarr(store)  # the finished chunks are readable
    finished = sorted(set(range(12)) - set(left))
    for k in finished:
        assert (part["status"].values[2 * k:2 * k + 2] == 0).all()
    # a different scenario is refused on resume, with exit code 2
    other = tmp_path / "other.toml"
    other.write_text(text.replace("beta = 3.0", "beta = 3.5"))
    bad = _f2bp("ensemble", str(other), "-o", str(store), "--resume", "--workers", "1")
    _, err_bad = bad.communicate(timeout=240)
    assert bad.returncode == 2 and "another scenario" in err_bad
    res = _f2bp("ensemble", str(scen), "-o", str(store), "--resume", "--workers", "1")
    _, err2 = res.communicate(timeout=240)
    assert res.returncode == 0, err2
    _assert_same_store(store, _serial_store(tmp_path, text))


def test_kept_trajectories_match_an_independent_run(tmp_path):
    """``trajectory_every``: every k-th output of the sample's run; the reference is the run of
    the scenario text with the sample's values written into it (not the ensemble's override)."""
    from f2bp_sym.runtime.app.impacts import run_scenario
    from f2bp_sym.runtime.app.scenario import loads_scenario

    text = ENSEMBLE.replace("chunk = 3", "chunk = 3\ntrajectory_every = 20")
    ens = Ensemble(text, samples=2)
    ds = xr.open_zarr(_serial_store(tmp_path, text.replace("samples = 10", "samples = 2")))
    assert ds["z"].dims == ("sample", "time", "state") and ds.sizes["time"] == 5  # 81 / 20
    vals = ens.sample(1)
    own = BASE.replace("beta = 3.0", f"beta = {vals['impact.beta']!r}").replace(
        f"mass = {M2}", f"mass = {vals['body2.mass']!r}")
    scen = loads_scenario(own)
    sol, _ = run_scenario(scen, *scen.build())
    np.testing.assert_array_equal(ds["z"].values[1], sol.z[::20])
    np.testing.assert_array_equal(ds["t"].values[1], sol.t[::20])


def test_cli_refuses_bad_input_before_starting_a_cluster(tmp_path, capsys):
    from f2bp_sym.runtime.app.cli import main

    plain = tmp_path / "plain.toml"
    plain.write_text(BASE)
    assert main(["ensemble", str(plain), "-o", str(tmp_path / "x.zarr")]) == 2
    assert "no [ensemble] table" in capsys.readouterr().err
    scen = tmp_path / "ens.toml"
    scen.write_text(ENSEMBLE)
    assert main(["ensemble", str(scen), "-o", str(tmp_path / "none.zarr"), "--resume"]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["ensemble", str(scen), "-o", "x.zarr", "--samples", "0"]) == 2


def test_summary_plots_are_written(serial_store, tmp_path):
    pytest.importorskip("matplotlib")
    from f2bp_sym.runtime.app.ensemble.plots import HISTOGRAMS, plot_ensemble

    paths = plot_ensemble(serial_store, tmp_path / "plots")
    names = sorted(p.name for p in paths)
    assert names == sorted([f"hist_{h}.png" for h in HISTOGRAMS]
                           + ["scatter_period_change_vs_impact.beta.png",
                              "scatter_period_change_vs_body2.mass.png"])
    assert all(p.stat().st_size > 1000 and p.read_bytes()[:4] == b"\x89PNG" for p in paths)
    with pytest.raises(ValueError, match="output must be one of"):
        plot_ensemble(serial_store, tmp_path / "plots", output="nope")
