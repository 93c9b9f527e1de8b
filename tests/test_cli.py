"""The f2bp command line, run files (atomic writes) and plots."""

from __future__ import annotations

import importlib.util
import io
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scenario_texts import SMALL

from f2bp_sym import contract
from f2bp_sym.runtime.app import cli
from f2bp_sym.runtime.app.output import load_run, run_record, save_run, write_npz_atomic
from f2bp_sym.runtime.app.scenario import G_SI, load_scenario, loads_scenario
from f2bp_sym.runtime.core import integrator as integrate_module
from f2bp_sym.runtime.core.params import Params
from f2bp_sym.runtime.core.solution import Solution

ROOT = Path(__file__).resolve().parents[1]
HAVE_MPL = importlib.util.find_spec("matplotlib") is not None


def _have_simulate() -> bool:
    try:
        from f2bp_sym import simulate  # noqa: F401
    except ImportError:
        return False
    return True





# ------------------------------------------------------------------------------ fakes
def kepler_fake(stop_after=None, status="success"):
    """A stand-in for simulate: rigid rotation of the circular orbit (exact for spheres),
    returned as a real Solution (its series evaluated by the NumPy backend)."""

    def simulate(z0, p, t_eval, **kw):
        r0 = z0[contract.GAMMA]
        P0 = z0[contract.P]
        m = p.m1 * p.m2 / (p.m1 + p.m2)
        n = np.linalg.norm(np.cross(r0, P0 / m)) / (r0 @ r0)
        t = np.asarray(t_eval)
        if stop_after is not None:
            t = t[:stop_after]
        z = np.repeat(z0[None, :], len(t), axis=0)
        c, s = np.cos(n * t), np.sin(n * t)
        z[:, 15] = c * r0[0] - s * r0[1]
        z[:, 16] = s * r0[0] + c * r0[1]
        z[:, 18] = c * P0[0] - s * P0[1]
        z[:, 19] = s * P0[0] + c * P0[1]
        R1 = np.repeat(np.eye(3)[None], len(t), axis=0) if kw.get("reconstruct") else None
        return Solution(t=t, z=z, status=status, message=status, method="dop853",
                        backend="numpy", nfev=10, nsteps=3, naccept=3, nreject=0,
                        t_reached=float(t[-1]) if len(t) else 0.0, params=p, z0=z0, R1=R1)

    return simulate


@pytest.fixture
def fake_core(monkeypatch):
    monkeypatch.setattr(integrate_module, "simulate", kepler_fake())
    return monkeypatch


def run_cli(*args, capsys=None):
    code = cli.main([str(a) for a in args])
    if capsys is None:
        return code
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------------------ help
@pytest.mark.parametrize("command, words", [
    ((), ["simulate", "scenarios", "show", "plot", "units", "SI"]),
    (("simulate",), ["--output", "--plot", "--method", "--rtol", "--atol", "--h", "--order",
                     "--backend", "--duration", "--outputs", "--min-separation",
                     "--no-reconstruct", "--quiet", "time unit", "exit codes", "Ctrl-C"]),
    (("show",), ["--order", "--method", "--duration", "SCENARIO", "units"]),
    (("plot",), ["RUN.npz", "DIR"]),
    (("scenarios",), ["shipped"]),
])
def test_help(capsys, command, words):
    code, out, err = run_cli(*command, "--help", capsys=capsys)
    assert code == 0
    for w in words:
        assert w in out, w


def test_help_via_entry_point():
    exe = Path(sys.executable).parent / "f2bp"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "f2bp_sym.runtime.app.cli"]
    res = subprocess.run([*cmd, "simulate", "--help"], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0 and "--rtol" in res.stdout


def test_no_command_is_usage_error(capsys):
    code, out, err = run_cli(capsys=capsys)
    assert code == 2 and "COMMAND" in err


# ------------------------------------------------------------------------------ scenarios / show
def test_scenarios_lists_shipped(capsys):
    code, out, _ = run_cli("scenarios", capsys=capsys)
    assert code == 0
    assert "didymos" in out and "triaxial_eccentric" in out


def test_show(capsys, small):
    code, out, _ = run_cli("show", "didymos", capsys=capsys)
    assert code == 0
    for w in ("Didymos", "Dimorphos", "1189", "period 2.26 h", "z0", "Pi1", "dop853"):
        assert w in out, w
    code, out, _ = run_cli("show", small, "--duration", "3 orbits", "--outputs", "7",
                           capsys=capsys)
    assert code == 0 and "3 orbits; 7 outputs" in out


@pytest.mark.parametrize("args, words", [
    (("show", "no_such_scenario"), ["no_such_scenario", "not a shipped scenario"]),
    (("simulate", "no_such.toml", "-o", "x.npz"), ["no_such.toml"]),
    (("plot", "missing_run.npz", "out"), ["missing_run.npz", "not found"]),
])
def test_bad_input_one_line_exit_2(capsys, args, words):
    code, out, err = run_cli(*args, capsys=capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("f2bp: error:")
    for w in words:
        assert w in err


def test_unknown_field_error_names_field_and_file(capsys, tmp_path):
    p = tmp_path / "typo.toml"
    p.write_text(SMALL.replace("separation = 1200.0", "separatoin = 1200.0"))
    code, out, err = run_cli("show", p, capsys=capsys)
    assert code == 2
    assert "orbit.separatoin" in err and str(p) in err
    assert len(err.strip().splitlines()) == 1


def test_bad_option_values(capsys, small):
    code, out, err = run_cli("simulate", small, "-o", "x.npz", "--rtol", "-1", capsys=capsys)
    assert code == 2 and "--rtol" in err
    code, out, err = run_cli("show", small, "--method", "rk4", capsys=capsys)
    assert code == 2 and "integrator.h" in err  # rk4 needs a step


@pytest.mark.parametrize("args, words", [
    (("simulate", "SMALL", "-o", "x.npz", "--order", "1"), ["--order", "must be >= 2", "'1'"]),
    (("simulate", "SMALL", "-o", "x.npz", "--outputs", "two"), ["--outputs", "not an integer"]),
    (("simulate", "SMALL", "-o", "x.npz", "--h", "inf"), ["--h", "positive number", "'inf'"]),
    (("equilibria", "SMALL", "--count", "1"), ["--count", "must be >= 2"]),
    (("equilibria", "SMALL", "--from", "nan"), ["--from", "positive number", "'nan'"]),
    (("ensemble", "SMALL", "-o", "x.zarr", "--samples", "0"), ["--samples", "must be >= 1"]),
    (("ensemble", "SMALL", "-o", "x.zarr", "--workers", "1.5"), ["--workers", "not an integer"]),
])
def test_bad_numeric_option_names_option_and_value(capsys, small, args, words):
    code, out, err = run_cli(*[small if a == "SMALL" else a for a in args], capsys=capsys)
    assert code == 2 and "Traceback" not in err
    for w in words:
        assert w in err, (w, err)


def test_plot_rejects_non_run_file(capsys, tmp_path):
    p = tmp_path / "junk.npz"
    p.write_bytes(b"not a zip file")
    code, out, err = run_cli("plot", p, tmp_path / "plots", capsys=capsys)
    assert code == 2 and "junk.npz" in err


# ------------------------------------------------------------------------------ run files
def test_atomic_write_leaves_no_partial_file(tmp_path, monkeypatch):
    target = tmp_path / "sub" / "run.npz"
    write_npz_atomic(target, {"a": np.arange(3)})
    before = target.read_bytes()

    def broken(fh, **arrays):
        fh.write(b"PK partial garbage")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", broken)
    with pytest.raises(OSError, match="disk full"):
        write_npz_atomic(target, {"a": np.arange(1000)})
    assert target.read_bytes() == before  # the old file is intact
    new = tmp_path / "sub" / "new.npz"
    with pytest.raises(OSError):
        write_npz_atomic(new, {"a": np.arange(5)})
    assert not new.exists()
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["run.npz"]  # no temp files
    monkeypatch.undo()
    np.testing.assert_array_equal(np.load(target)["a"], np.arange(3))


def test_atomic_write_interrupted(tmp_path, monkeypatch):
    def interrupted(fh, **arrays):
        fh.write(b"half")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_npz_atomic(tmp_path / "run.npz", {"a": np.zeros(2)})
    assert list(tmp_path.iterdir()) == []


def test_save_and_load_run(tmp_path):
    scen = loads_scenario(SMALL, source="small.toml")
    p = Params(**scen.params_kwargs())
    sol = kepler_fake()(scen.z0, p, scen.t_eval, reconstruct=True)
    path = save_run(tmp_path / "run.npz", sol, scenario=scen, settings=scen.simulate_kwargs())
    run = load_run(path)
    n = len(scen.t_eval)
    assert run["z"].shape == (n, 21) and run["t"].shape == (n,)
    assert run["status"] == "success" and run["scenario_name"] == "small"
    assert run["scenario_text"] == SMALL
    assert run["settings"]["rtol"] == 1e-11 and run["units"]["length"] == "m"
    np.testing.assert_array_equal(run["params_vector"], p.vector)
    assert run["G"] == pytest.approx(G_SI) and run["order"] == 2
    np.testing.assert_array_equal(run["I1"], scen.body1.inertia)
    assert run["m2"] == scen.body2.mass
    # the file holds the Solution's series and diagnostics, exactly
    for key, val in (("energy", sol.energy), ("casimir", sol.casimir),
                     ("energy_rel_error", sol.energy_rel_error),
                     ("casimir_rel_error", sol.casimir_rel_error),
                     ("orthogonality", sol.orthogonality), ("separation", sol.separation),
                     ("omega1", sol.omega1), ("omega2", sol.omega2), ("R1", sol.R1),
                     ("r1_inertial", sol.inertial_positions[0]),
                     ("r2_inertial", sol.inertial_positions[1])):
        np.testing.assert_array_equal(run[key], val, err_msg=key)
    assert run["diagnostics"] == sol.diagnostics
    assert run["energy_source"] == "numpy" and run["nfev"] == 10
    # a rigid rotation of a circular orbit of spheres conserves energy and Casimir
    assert np.max(np.abs(run["energy_rel_error"])) < 1e-12
    assert np.max(np.abs(run["casimir_rel_error"])) < 1e-12
    assert run["diagnostics"]["orthogonality_error"] < 1e-15
    # barycentre at the origin
    m1, m2 = run["m1"], run["m2"]
    np.testing.assert_allclose(m1 * run["r1_inertial"] + m2 * run["r2_inertial"], 0.0,
                               atol=1e-3)
    np.testing.assert_allclose(run["separation"], 1200.0)
    np.testing.assert_allclose(np.linalg.norm(run["omega1"], axis=1),
                               2 * math.pi / (2.26 * 3600))


def test_save_run_keeps_the_events(tmp_path):
    """Recorded events (objects with t, z, kind) are written and read back; a run without
    events has no event keys."""
    from types import SimpleNamespace

    scen = loads_scenario(SMALL, source="small.toml")
    sol = kepler_fake()(scen.z0, Params(**scen.params_kwargs()), scen.t_eval)
    assert not any(k.startswith("event_") for k in load_run(save_run(tmp_path / "a.npz", sol)))
    ev = (SimpleNamespace(t=1.5, z=sol.z[3], kind="radial_velocity", name="apo"),
          SimpleNamespace(t=7.25, z=sol.z[9], kind="time"))
    sol.events = ev
    run = load_run(save_run(tmp_path / "b.npz", sol, scenario=scen))
    np.testing.assert_array_equal(run["event_t"], [1.5, 7.25])
    np.testing.assert_array_equal(run["event_z"], np.stack([sol.z[3], sol.z[9]]))
    assert run["event_kind"].tolist() == ["radial_velocity", "time"]
    assert run["event_name"].tolist() == ["apo", ""]


def test_save_run_only_serialises(tmp_path, monkeypatch):
    """save_run and run_record compute nothing: with the generated functions disabled, a
    Solution whose series are already cached is written, and its record holds the very
    arrays the Solution owns."""
    from f2bp_sym.runtime.core import backends

    scen = loads_scenario(SMALL, source="small.toml")
    sol = kepler_fake()(scen.z0, Params(**scen.params_kwargs()), scen.t_eval, reconstruct=True)
    sol.diagnostics  # noqa: B018 - computes and caches every series the diagnostics need
    sol.velocities  # noqa: B018

    def forbidden(*args, **kwargs):
        raise AssertionError("save_run evaluated a generated function")

    monkeypatch.setattr(backends, "evaluate", forbidden)
    rec = run_record(sol, scenario=scen)
    assert np.shares_memory(rec["energy"], sol.energy)
    assert np.shares_memory(rec["omega1"], sol.velocities)
    save_run(tmp_path / "run.npz", sol, scenario=scen)
    assert load_run(tmp_path / "run.npz")["diagnostics"] == sol.diagnostics


def test_solution_spins_match_scenario():
    """Omega1, Omega2 of the generated velocities at z0 are the spins the scenario was given
    (a period about an axis for body 1, an explicit vector for body 2)."""
    scen = load_scenario("triaxial_eccentric")
    p = Params(**scen.params_kwargs())
    sol = Solution(t=np.zeros(1), z=scen.z0[None, :], status="success", message="",
                   method="dop853", backend="numpy", nfev=0, nsteps=0, naccept=0, nreject=0,
                   t_reached=0.0, params=p, z0=scen.z0)
    np.testing.assert_allclose(sol.omega1[0], scen.body1.omega, rtol=1e-12, atol=1e-20)
    np.testing.assert_allclose(sol.omega2[0], scen.body2.omega, rtol=1e-12, atol=1e-20)


def test_libration_angle():
    from f2bp_sym.runtime.app.plots import libration_angle

    scen = loads_scenario(SMALL + "\n[attitude]\nlocked = true\noffset_deg = 12.0\n")
    z = np.repeat(scen.z0[None], 3, axis=0)
    # turn body 2 by a further -30 and +100 degrees about the orbit normal (z)
    for k, ang in ((1, -30.0), (2, 100.0)):
        c, s = math.cos(math.radians(ang)), math.sin(math.radians(ang))
        Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        z[k, contract.R] = (Rz @ scen.z0[contract.R].reshape(3, 3)).ravel()
    lib = libration_angle(z)
    np.testing.assert_allclose(lib, [12.0, -18.0, 112.0 - 180.0], atol=1e-9)


# ------------------------------------------------------------------------------ progress bar
def test_progress_bar():
    buf = io.StringIO()
    bar = cli.ProgressBar(0.0, 100.0, stream=buf, delay=0.0, interval=0.0, force=True)
    bar(50.0)
    bar(100.0)
    bar.close(1.0)
    text = buf.getvalue()
    assert "50.0 %" in text and "100.0 %" in text and text.endswith("\n")
    quiet = io.StringIO()  # not a terminal: nothing written
    bar = cli.ProgressBar(0.0, 1.0, stream=quiet, delay=0.0, interval=0.0)
    bar(0.5)
    bar.close()
    assert quiet.getvalue() == ""


# ------------------------------------------------------------------------------ simulate (fake)
def test_simulate_with_fake_core(fake_core, capsys, small, tmp_path):
    out = tmp_path / "runs" / "run.npz"
    code, stdout, err = run_cli("simulate", small, "-o", out, capsys=capsys)
    assert code == 0, err
    assert out.is_file() and "saved" in stdout and "energy drift" in stdout
    run = load_run(out)
    assert run["z"].shape == (41, 21)


def test_simulate_collision_and_interrupt(fake_core, capsys, small, tmp_path):
    fake_core.setattr(integrate_module, "simulate", kepler_fake(stop_after=7, status="collision"))
    out = tmp_path / "c.npz"
    code, stdout, err = run_cli("simulate", small, "-o", out, capsys=capsys)
    assert code == 0 and "collision" in err and out.is_file()
    assert load_run(out)["status"] == "collision" and len(load_run(out)["t"]) == 7
    fake_core.setattr(integrate_module, "simulate", kepler_fake(stop_after=5, status="interrupted"))
    out = tmp_path / "i.npz"
    code, stdout, err = run_cli("simulate", small, "-o", out, "-q", capsys=capsys)
    assert code == 130 and "interrupted" in err and "partial trajectory" in err
    assert len(load_run(out)["t"]) == 5
    fake_core.setattr(integrate_module, "simulate", kepler_fake(stop_after=3, status="nonfinite"))
    code, stdout, err = run_cli("simulate", small, "-o", tmp_path / "n.npz", "-q", capsys=capsys)
    assert code == 1 and "nonfinite" in err and (tmp_path / "n.npz").is_file()


def test_simulate_keyboard_interrupt_escaping(fake_core, capsys, small, tmp_path):
    def boom(*a, **k):
        raise KeyboardInterrupt

    fake_core.setattr(integrate_module, "simulate", boom)
    code, stdout, err = run_cli("simulate", small, "-o", tmp_path / "r.npz", capsys=capsys)
    assert code == 130 and "interrupted" in err
    assert not (tmp_path / "r.npz").exists()


@pytest.mark.skipif(not HAVE_MPL, reason="matplotlib (the plot extra) is not installed")
def test_plots_from_fake_run(fake_core, capsys, small, tmp_path):
    out = tmp_path / "run.npz"
    code, stdout, err = run_cli("simulate", small, "-o", out, "--plot", tmp_path / "p", "-q",
                                capsys=capsys)
    assert code == 0, err
    from f2bp_sym.runtime.app.plots import PLOT_FILES

    for name in PLOT_FILES:
        png = tmp_path / "p" / name
        assert png.is_file() and png.read_bytes()[:4] == b"\x89PNG", name
    code, stdout, err = run_cli("plot", out, tmp_path / "q", capsys=capsys)
    assert code == 0 and len(list((tmp_path / "q").glob("*.png"))) == len(PLOT_FILES)


def test_runtime_modules_do_not_import_sympy():
    code = ("import sys; import f2bp_sym.runtime.app.cli, f2bp_sym.runtime.app.scenario, "
            "f2bp_sym.runtime.app.output, f2bp_sym.runtime.app.plots; "
            "bad = [m for m in ('sympy', 'jinja2', 'matplotlib') if m in sys.modules]; "
            "print(bad); sys.exit(1 if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr


# ------------------------------------------------------------------------------ end to end
@pytest.fixture
def require_simulate() -> None:
    """The package's own API: an ImportError is a failure, never a skip."""
    if not _have_simulate():
        pytest.fail("f2bp_sym.simulate is not importable")


needs_simulate = pytest.mark.usefixtures("require_simulate")


@needs_simulate
def test_end_to_end_small(tmp_path, capsys, small):
    out = tmp_path / "run.npz"
    code, stdout, err = run_cli("simulate", small, "-o", out, "--backend", "numpy",
                                capsys=capsys)
    assert code == 0, err
    run = load_run(out)
    assert run["status"] == "success" and run["z"].shape == (41, 21)
    # spheres on a circular orbit stay on it
    sep = np.linalg.norm(run["z"][:, contract.GAMMA], axis=1)
    assert np.max(np.abs(sep - 1200.0)) < 1e-6 * 1200.0
    assert run["diagnostics"]["energy_rel_drift"] < 1e-9
    assert run["diagnostics"]["casimir_rel_drift"] < 1e-9
    # after one orbit the inertial relative position R1 Gamma is back where it started (Gamma
    # itself is in the frame of body 1, which spins with a 2.26 h period)
    r = np.einsum("nij,nj->ni", run["R1"], run["z"][:, contract.GAMMA])
    np.testing.assert_allclose(r[-1], r[0], atol=1e-6 * 1200.0)
    np.testing.assert_allclose(run["r2_inertial"] - run["r1_inertial"], r, atol=1e-9)
    # body 1's spin is constant for spheres: the body-1 frame turns by Omega1 t
    w = 2 * math.pi / (2.26 * 3600)
    ang = w * run["t"]
    expect = np.column_stack([np.cos(ang) * r[:, 0] + np.sin(ang) * r[:, 1],
                              -np.sin(ang) * r[:, 0] + np.cos(ang) * r[:, 1], r[:, 2]])
    # measured max deviation 7.55e-7 (6.3e-10 * 1200)
    np.testing.assert_allclose(run["z"][:, contract.GAMMA], expect, rtol=0, atol=2.5e-9 * 1200.0)


@needs_simulate
def test_end_to_end_triaxial_with_plots(tmp_path, capsys):
    out = tmp_path / "run.npz"
    args = ["simulate", "triaxial_eccentric", "-o", out, "--duration", "0.5 orbits",
            "--outputs", "51", "-q"]
    if HAVE_MPL:
        args += ["--plot", tmp_path / "plots"]
    code, stdout, err = run_cli(*args, capsys=capsys)
    assert code == 0, err
    run = load_run(out)
    assert run["status"] == "success"
    assert run["diagnostics"]["energy_rel_drift"] < 1e-8
    if run.get("R1") is not None:
        np.testing.assert_allclose(run["R1"][0], np.eye(3), atol=1e-14)
    if HAVE_MPL:
        assert len(list((tmp_path / "plots").glob("*.png"))) == 5


@needs_simulate
def test_end_to_end_collision(tmp_path, capsys):
    """A radial plunge stops as a collision and keeps the trajectory up to it."""
    text = SMALL.replace('type = "circular"\nseparation = 1200.0',
                         'type = "state"\nposition = [1200.0, 0.0, 0.0]\n'
                         'velocity = [-0.05, 0.01, 0.0]')
    text = text.replace('duration = 1.0\nunit = "orbits"', 'duration = 40000.0\nunit = "s"')
    text = text.replace('spin = "synchronous"', "spin = [0.0, 0.0, 0.0]")
    # atol is absolute (SI): keep it above the round-off noise of the spheres' zero torque
    text = text.replace("rtol = 1e-11\natol = 1e-6", "rtol = 1e-10\natol = 1e-3")
    p = tmp_path / "plunge.toml"
    p.write_text(text)
    out = tmp_path / "run.npz"
    code, stdout, err = run_cli("simulate", p, "-o", out, "--backend", "numpy", "-q",
                                capsys=capsys)
    assert code == 0 and "collision" in err, err
    run = load_run(out)
    assert run["status"] == "collision"
    assert 2 <= len(run["t"]) < 1001
    assert np.linalg.norm(run["z"][-1, contract.GAMMA]) >= 475.0 - 1e-6
    # atol = "scaled" (relative to each state block) keeps the steps large at rtol = 1e-11
    # (a scalar atol of 1e-12 kg m^2/s is below the round-off of the spheres' zero torque)
    code, stdout, err = run_cli("simulate", p, "-o", out, "--rtol", "1e-11", "--atol", "scaled",
                                "-q", capsys=capsys)
    assert code == 0 and load_run(out)["status"] == "collision"
    assert load_run(out)["nsteps"] < 2000


def test_makefile_demo_command_parses():
    """`make demo` runs `f2bp simulate didymos -o out/didymos/run.npz --plot out/didymos`."""
    args = cli.build_parser().parse_args(
        ["simulate", "didymos", "-o", "out/didymos/run.npz", "--plot", "out/didymos"])
    assert args.scenario == "didymos" and args.plot == "out/didymos"
    assert "f2bp simulate didymos" in (ROOT / "Makefile").read_text()



@needs_simulate
def test_end_to_end_didymos_stays_circular(tmp_path, capsys):
    """The shipped scenario: the rotation-averaged circular speed keeps the orbit circular to
    ~0.1 % (the instantaneous one would give ~0.6 %) and Dimorphos locked to < 1 deg."""
    from f2bp_sym.runtime.app.plots import libration_angle

    out = tmp_path / "run.npz"
    code, stdout, err = run_cli("simulate", "didymos", "-o", out, "--duration", "2 orbits",
                                "-q", capsys=capsys)
    assert code == 0, err
    run = load_run(out)
    assert run["status"] == "success" and run["z"].shape == (401, 21)
    sep = run["separation"]
    assert np.ptp(sep) < 2.5 and abs(sep[0] - 1189.0) < 1e-9
    assert np.ptp(libration_angle(run["z"])) < 1.0
    d = run["diagnostics"]
    assert d["energy_rel_drift"] < 1e-10 and d["casimir_rel_drift"] < 1e-10


@needs_simulate
def test_ctrl_c_saves_partial_trajectory(tmp_path):
    """SIGINT during a long run: exit 130, the partial trajectory is written and reported.
    (C backend, compiled here first: the signal lands in the stepping loop, not in an import
    or a compilation.)"""
    import signal
    import time

    from f2bp_sym import simulate

    warm = load_scenario("didymos", {"time.duration": 0.01})
    z0, p, t, kw = warm.build()
    assert simulate(z0, p, t, **kw).success  # the C library is in the cache now
    out = tmp_path / "run.npz"
    code = ("import sys; from f2bp_sym.runtime.app.cli import main; "
            f"sys.exit(main(['simulate', 'didymos', '-o', {str(out)!r}, '--duration', "
            "'20000 orbits', '--outputs', '2001']))")  # ~1 min of stepping: SIGINT lands there
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stderr.readline()  # "f2bp: simulating didymos: ..." once it has started
        assert "simulating" in first, first
        time.sleep(1.5)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "partial trajectory" in stderr
    run = load_run(out)
    assert run["status"] == "interrupted" and 1 <= len(run["t"]) < 2001
    assert "Traceback" not in stderr


@needs_simulate
@pytest.mark.parametrize("order", [4, 6])
def test_end_to_end_didymos_higher_order(tmp_path, capsys, order):
    """`--order N` runs the order-N generated code from the CLI (ellipsoid inertia integrals):
    conserved quantities hold and the orbit differs from order 2 by a small amount."""
    runs = {}
    for o in (2, order):
        out = tmp_path / f"o{o}.npz"
        code, _, err = run_cli("simulate", "didymos", "-o", out, "--duration", "1 orbits",
                               "--order", str(o), "-q", capsys=capsys)
        assert code == 0, err
        runs[o] = load_run(out)
        assert runs[o]["status"] == "success"
        d = runs[o]["diagnostics"]
        # measured at orders 2, 4, 6: energy 2.44e-13, Casimir <= 3.3e-15
        assert d["energy_rel_drift"] < 1e-12 and d["casimir_rel_drift"] < 1.5e-14
    d_sep = np.abs(runs[order]["separation"] - runs[2]["separation"]).max()
    assert 1e-6 < d_sep < 5.0, d_sep


@needs_simulate
def test_end_to_end_gbs_method(tmp_path, capsys):
    out = tmp_path / "gbs.npz"
    code, _, err = run_cli("simulate", "didymos", "-o", out, "--duration", "0.5 orbits",
                           "--method", "gbs", "--rtol", "1e-13", "--atol", "1e-13", "-q",
                           capsys=capsys)
    assert code == 0, err
    run = load_run(out)
    assert run["status"] == "success"
    assert run["diagnostics"]["energy_rel_drift"] < 5e-15  # measured 8.5e-16
