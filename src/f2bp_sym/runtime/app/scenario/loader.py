"""Reading scenarios: the TOML text (a file or a shipped name), overrides, validation of every
table, and the assembly of the :class:`~.system.Scenario` with its initial state ``z0``."""

from __future__ import annotations

import dataclasses
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .... import contract
from ...core.errors import F2BPInputError
from .fields import Reader
from .geometry import ATTITUDE_KEYS
from .impacts import read_impacts
from .orbits import ORBIT_KEYS, equilibrium_start, initial_orbit
from .settings import integrator_settings, reconstruct_setting, time_grid
from .solar import read_sun
from .system import (
    BODY_KEYS,
    G_SI,
    Body,
    Scenario,
    body_inertia,
    body_shape_and_mass,
    make_shape,
    resolve_masses,
    spin_spec,
)
from .tides import read_tides

__all__ = [
    "LENGTH_UNITS",
    "MASS_UNITS",
    "TIME_UNITS",
    "build_scenario",
    "load_scenario",
    "loads_scenario",
    "resolve_scenario",
    "resolve_scenario_file",
    "shipped_scenarios",
]

LENGTH_UNITS = {"m": 1.0, "km": 1.0e3, "cm": 1.0e-2, "au": 1.495978707e11}
MASS_UNITS = {"kg": 1.0, "g": 1.0e-3, "t": 1.0e3}
TIME_UNITS = {
    "s": 1.0, "min": 60.0, "h": 3600.0, "hour": 3600.0, "hours": 3600.0,
    "day": 86400.0, "days": 86400.0, "d": 86400.0,
}

#: "ensemble": read by f2bp_sym.runtime.app.ensemble (f2bp ensemble); a single run ignores it
TOP_KEYS = {"name", "description", "order", "units", "system", "body1", "body2", "attitude",
            "orbit", "time", "integrator", "output", "impact", "ensemble", "tides", "sun"}
TABLE_KEYS = {
    "units": {"length", "mass", "time", "G"},
    "system": {"mass"},
    "body": BODY_KEYS,
    "attitude": ATTITUDE_KEYS,
    "time": {"duration", "unit", "outputs_per_orbit", "n_outputs", "output_step"},
    "integrator": {"method", "rtol", "atol", "h", "steps_per_orbit", "backend",
                   "min_separation"},
    "output": {"reconstruct"},
}


# --------------------------------------------------------------------------------------------
# finding scenarios
# --------------------------------------------------------------------------------------------

def _shipped_dir() -> Any:
    return resources.files("f2bp_sym.runtime.app").joinpath("scenarios")


def shipped_scenarios() -> dict[str, str]:
    """``{name: description}`` of the scenarios shipped with the package."""
    out: dict[str, str] = {}
    folder = _shipped_dir()
    if not folder.is_dir():
        return out
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            name = entry.name[:-5]
            try:
                data = tomllib.loads(entry.read_text(encoding="utf-8"))
                out[name] = str(data.get("description", ""))
            except (tomllib.TOMLDecodeError, OSError, UnicodeDecodeError):
                out[name] = "(unreadable)"
    return out


def resolve_scenario_file(spec: str | Path) -> tuple[str, str, Path]:
    """``(text, source, folder)`` of a scenario given as a path to a .toml file or a shipped
    name; ``folder``: where relative paths in it resolve (the file's folder)."""
    path = Path(spec)
    if path.is_file():
        try:
            return path.read_text(encoding="utf-8"), str(path), path.parent
        except (OSError, UnicodeDecodeError) as exc:
            raise F2BPInputError(f"{path}: cannot read scenario file: {exc}") from None
    name = str(spec)
    if "/" not in name and "\\" not in name and not name.endswith(".toml"):
        entry = _shipped_dir().joinpath(f"{name}.toml")
        if entry.is_file():
            return (entry.read_text(encoding="utf-8"), f"{name} (shipped: {entry})",
                    Path(str(entry)).parent)
    names = ", ".join(shipped_scenarios()) or "none"
    raise F2BPInputError(f"scenario {str(spec)!r}: no such file and not a shipped scenario "
                         f"(shipped: {names})")


def resolve_scenario(spec: str | Path) -> tuple[str, str]:
    """``(text, source)`` of a scenario given as a path to a .toml file or a shipped name."""
    text, source, _ = resolve_scenario_file(spec)
    return text, source


def load_scenario(spec: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Load and validate a scenario: a path to a TOML file or a shipped name (``"didymos"``).

    ``overrides``: ``{"table.key": value}`` (or ``{"order": 3}``) applied before validation, e.g.
    ``{"integrator.method": "rk4", "integrator.h": 10.0}``."""
    text, source, folder = resolve_scenario_file(spec)
    name = Path(str(spec)).stem
    return loads_scenario(text, source=source, overrides=overrides, default_name=name,
                          folder=folder)


def loads_scenario(text: str, source: str = "<string>", overrides: dict[str, Any] | None = None,
                   default_name: str = "scenario", folder: str | Path | None = None
                   ) -> Scenario:
    """Validate a scenario given as TOML text; ``source`` names it in error messages;
    ``folder``: where relative paths in it resolve (default: the working directory)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise F2BPInputError(f"{source}: invalid TOML: {exc}") from None
    for key, value in (overrides or {}).items():
        parts = key.split(".")
        target = data
        for p in parts[:-1]:
            nxt = target.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise F2BPInputError(f"{source}: cannot override {key!r}: {p!r} is not a table")
            target = nxt
        if value is None:
            target.pop(parts[-1], None)
        else:
            target[parts[-1]] = value
    return build_scenario(data, source=source, text=text, default_name=default_name,
                          folder=Path.cwd() if folder is None else Path(folder))


# --------------------------------------------------------------------------------------------
# assembly
# --------------------------------------------------------------------------------------------

def build_scenario(data: dict, *, source: str, text: str, default_name: str,
                   folder: Path) -> Scenario:
    """Validate the parsed TOML ``data`` and assemble the :class:`Scenario` (units, bodies,
    orbit and attitude, spins, time grid, integrator and output settings, z0)."""
    f = Reader(data, source)
    d = data
    f.check_keys(d, "", TOP_KEYS)
    for k in TOP_KEYS - {"name", "description", "order", "impact"}:
        if k in d and not isinstance(d[k], dict):
            raise f.err(f"{k} must be a table ([{k}]), got {d[k]!r}")
    name = f.string(d, "", "name", default_name)
    description = f.string(d, "", "description", "")
    order = f.integer(d, "", "order", 2, minimum=2)

    # units
    ut = f.table("units", False, TABLE_KEYS["units"])
    lname, L = f.unit(ut, "length", LENGTH_UNITS, "m")
    mname, M = f.unit(ut, "mass", MASS_UNITS, "kg")
    tname, T = f.unit(ut, "time", TIME_UNITS, "s")
    G = f.number(ut, "units", "G", G_SI * M * T * T / L**3, positive=True)
    units = {"length": lname, "mass": mname, "time": tname, "length_m": L, "mass_kg": M,
             "time_s": T}

    # bodies: masses and shapes first (a body may need the other's mass), then a polyhedron's
    # inertia integrals (once, up to the order) and the inertia tensors
    raw = {}
    for key in ("body1", "body2"):
        bt = f.table(key, True, TABLE_KEYS["body"])
        raw[key] = body_shape_and_mass(f, bt, key, folder)
    resolve_masses(f, f.table("system", False, TABLE_KEYS["system"]), raw)
    for b in raw.values():
        b["shape"] = None if b["mesh"] is None else make_shape(b["mesh"], b["mass"], order)
    inertia = {key: body_inertia(f, d[key], key, raw[key]) for key in raw}

    # orbit direction, plane and attitude, then speed
    ot = f.table("orbit", True)
    otype = f.string(ot, "orbit", "type", None, choices=tuple(ORBIT_KEYS))
    if otype is None:
        raise f.err("missing field orbit.type (\"state\", \"circular\", \"keplerian\" or "
                    "\"equilibrium\")")
    f.check_keys(ot, "orbit", ORBIT_KEYS[otype])
    m1, m2 = raw["body1"]["mass"], raw["body2"]["mass"]
    I1, I2 = inertia["body1"][0], inertia["body2"][0]
    spins = {key: spin_spec(f, d[key], key, T) for key in raw}
    at = f.table("attitude", False, TABLE_KEYS["attitude"])
    orb = initial_orbit(f, ot, otype, G=G, m1=m1, m2=m2, I1=I1, I2=I2, spins=spins,
                        attitude=at)
    Gamma, vel, R, period = orb.Gamma, orb.velocity, orb.R, orb.period

    # spins
    r2 = float(Gamma @ Gamma)
    n_vec = np.cross(Gamma, vel) / r2  # angular velocity of the line of centres
    omegas = {}
    for key in ("body1", "body2"):
        kind, w = spins[key]
        if kind == "synchronous":
            if not np.linalg.norm(n_vec) > 0:
                raise f.err(f"{key}.spin = \"synchronous\": the initial orbit has no "
                            "angular velocity (radial motion)")
            w = n_vec.copy() if key == "body1" else R.T @ n_vec
        omegas[key] = (kind, w)

    bodies = {}
    for key in ("body1", "body2"):
        b = raw[key]
        bodies[key] = Body(name=b["name"], mass=b["mass"], inertia=inertia[key][0],
                           semi_axes=b["semi_axes"], density=b["density"],
                           omega=np.asarray(omegas[key][1], float),
                           inertia_from=inertia[key][1], spin_from=omegas[key][0],
                           shape=b["shape"])

    # time grid, integrator, output
    duration, t_eval = time_grid(f, f.table("time", True, TABLE_KEYS["time"]), period, T)
    integ = integrator_settings(
        f, f.table("integrator", False, TABLE_KEYS["integrator"]), period=period,
        radii=(bodies["body1"].bounding_radius, bodies["body2"].bounding_radius),
        separation=float(np.linalg.norm(Gamma)))
    tides = read_tides(f, d)
    out_table = f.table("output", False, TABLE_KEYS["output"])
    # with [tides] the attitude is not integrated unless asked for (and then refused below)
    reconstruct = reconstruct_setting(f, out_table) if tides is None or "reconstruct" in \
        out_table else False
    impacts = read_impacts(f, d, period)
    sun = read_sun(f, d, units)
    if sun is not None and integ.method == "splitting":
        raise f.err("[sun]: integrator.method = \"splitting\" cannot take the Sun's "
                    "time-dependent tide; use \"dop853\", \"gbs\" or \"rk4\"")
    if not reconstruct and any(s.at == "sidereal" or s.frame == "inertial" for s in impacts):
        raise f.err("impact: at = \"sidereal\" and frame = \"inertial\" need body 1's "
                    "attitude ([output] reconstruct = true)")

    if tides is not None and sun is not None:
        raise f.err("[tides] and [sun] cannot be combined yet (each has its own generated "
                    "right-hand side)")
    if tides is not None and integ.method == "splitting":
        raise f.err("[tides]: integrator.method = \"splitting\" (symplectic) cannot integrate "
                    "the dissipative tidal torques; use \"dop853\", \"gbs\" or \"rk4\"")
    if tides is not None and reconstruct:
        raise f.err("[tides] cannot be combined with [output] reconstruct = true (the "
                    "attitude-augmented equations are conservative)")

    # state vector
    m = m1 * m2 / (m1 + m2)
    P = m * vel
    Pi1 = I1 @ bodies["body1"].omega + np.cross(Gamma, P)
    Pi2 = I2 @ bodies["body2"].omega
    z0 = np.empty(contract.NSTATE)
    z0[contract.R] = R.reshape(-1)
    z0[contract.PI1], z0[contract.PI2] = Pi1, Pi2
    z0[contract.GAMMA], z0[contract.P] = Gamma, P

    scen = Scenario(
        name=name, description=description, source=source, text=text,
        units=units, G=G, order=order, body1=bodies["body1"], body2=bodies["body2"], R=R,
        Gamma=np.asarray(Gamma, float), velocity=np.asarray(vel, float), orbit=orb.info,
        period=period, duration=duration, t_eval=t_eval, method=integ.method, rtol=integ.rtol,
        atol=integ.atol, h=integ.h, backend=integ.backend, min_separation=integ.min_separation,
        reconstruct=reconstruct, z0=z0, folder=folder, impacts=impacts, tides=tides, sun=sun)
    if otype == "equilibrium":  # the solved state, and the time grid of its period
        new = equilibrium_start(scen)
        duration, t_eval = time_grid(f, f.table("time", True, TABLE_KEYS["time"]),
                                     new["period"], T)
        integ = integrator_settings(
            f, f.table("integrator", False, TABLE_KEYS["integrator"]), period=new["period"],
            radii=(scen.body1.bounding_radius, scen.body2.bounding_radius),
            separation=float(np.linalg.norm(new["Gamma"])))
        scen = dataclasses.replace(scen, duration=duration, t_eval=t_eval, h=integ.h, **new)
    return scen
