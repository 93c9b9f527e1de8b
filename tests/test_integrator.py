"""The public resumable integrator (f2bp_sym.Integrator) and its events, against Kepler's
closed-form orbit (two homogeneous spheres: the order-2 mutual potential is exactly -G m1 m2 / r).

Body 1 may spin about the orbit normal: with spheres the spin stays constant, so the body-1
frame turns at a known rate and the inertial orbit is Kepler's (tests/oracles/analytic.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles import analytic

import f2bp_sym
from f2bp_sym import Event, Integrator, Params, contract, simulate

G, M1, M2 = 1.0, 3.0, 1.0
MU = G * (M1 + M2)
MRED = M1 * M2 / (M1 + M2)
A, E = 4.0, 0.5
T = 2.0 * math.pi * math.sqrt(A**3 / MU)
N = 2.0 * math.pi / T


def spheres() -> Params:
    return Params(G=G, m1=M1, m2=M2, I1=(0.4 * M1 * 0.8**2,) * 3, I2=(0.4 * M2 * 0.5**2,) * 3)


def state(r0, v0, spin1: float = 0.0) -> np.ndarray:
    """z for inertial (r0, v0) at R1 = I, body 1 spinning at ``spin1`` about z, body 2 still."""
    p = spheres()
    z = np.zeros(contract.NSTATE)
    z[contract.R] = np.eye(3).ravel()
    gam = np.asarray(r0, float)
    P = MRED * np.asarray(v0, float)  # P = m (Gammadot + Omega1 x Gamma) = m v at R1 = I
    z[contract.GAMMA] = gam
    z[contract.P] = P
    z[contract.PI1] = p.I1 @ np.array([0.0, 0.0, spin1]) + np.cross(gam, P)
    return z


def apoapsis_state(spin1: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start at apoapsis on -x, moving in -y (counter-clockwise about +z)."""
    ra = A * (1.0 + E)
    va = math.sqrt(MU / A * (1.0 - E) / (1.0 + E))
    r0, v0 = np.array([-ra, 0.0, 0.0]), np.array([0.0, -va, 0.0])
    return state(r0, v0, spin1), r0, v0


def kepler_at(r0, v0, t):
    pos, vel = analytic.kepler(r0, v0, MU, np.atleast_1d(t))
    return pos, vel


def test_propagate_until_matches_kepler():
    z0, r0, v0 = apoapsis_state()
    integ = Integrator(z0, spheres(), rtol=1e-13, atol=1e-13)
    assert integ.propagate_until(2.37 * T) == "success"
    assert integ.t == 2.37 * T
    pos, vel = kepler_at(r0, v0, 2.37 * T)
    assert np.allclose(integ.z[contract.GAMMA], pos[0], rtol=0, atol=1e-9 * A)
    assert np.allclose(integ.z[contract.P] / MRED, vel[0], rtol=0, atol=1e-9 * N * A)
    assert integ.stats["nsteps"] > 0


def test_propagate_grid_in_pieces_is_the_same_orbit():
    z0, r0, v0 = apoapsis_state()
    grid = np.linspace(0.0, 2.0 * T, 101)
    whole = Integrator(z0, spheres(), rtol=1e-13, atol=1e-13).propagate_grid(grid)
    integ = Integrator(z0, spheres(), rtol=1e-13, atol=1e-13)
    a = integ.propagate_grid(grid[:40])
    b = integ.propagate_grid(grid[40:])
    assert a.success and b.success and whole.success
    assert np.array_equal(np.concatenate([a.t, b.t]), grid)
    pos, _ = kepler_at(r0, v0, grid)
    pieces = np.concatenate([a.z, b.z])[:, contract.GAMMA]
    assert np.max(np.abs(pieces - pos)) < 1e-9 * A
    assert np.max(np.abs(whole.z[:, contract.GAMMA] - pos)) < 1e-9 * A
    # each Solution counts the work of its own call
    assert a.nsteps + b.nsteps == integ.stats["nsteps"]


def test_simulate_is_keyword_only_and_wraps_the_integrator():
    z0, _, _ = apoapsis_state()
    t = np.linspace(0.0, T, 11)
    with pytest.raises(TypeError):
        simulate(z0, spheres(), t, "dop853")  # the method is keyword-only
    sol = simulate(z0, spheres(), t, rtol=1e-12, atol=1e-12)
    ref = Integrator(z0, spheres(), rtol=1e-12, atol=1e-12).propagate_grid(t)
    assert np.array_equal(sol.z, ref.z) and sol.nsteps == ref.nsteps


def test_writable_state_restarts_on_the_new_orbit():
    """An impulse between calls: the motion afterwards is Kepler's orbit of the new state."""
    z0, r0, v0 = apoapsis_state()
    integ = Integrator(z0, spheres(), rtol=1e-13, atol=1e-13)
    t1 = 0.3 * T
    integ.propagate_until(t1)
    z = integ.z
    dv = np.array([0.01, -0.02, 0.005])
    # an impulse on body 2's centre: P changes by m dv, and Pi1 = I1 Omega1 + Gamma x P by
    # Gamma x (m dv) (body 1's spin Omega1 = 0 is unchanged)
    z[contract.P] += MRED * dv
    z[contract.PI1] += np.cross(z[contract.GAMMA], MRED * dv)
    r1, v1 = z[contract.GAMMA].copy(), z[contract.P] / MRED
    integ.z = z
    assert np.array_equal(integ.z, z) and integ.t == t1
    integ.propagate_until(t1 + 1.5 * T)
    pos, _ = kepler_at(r1, v1, 1.5 * T)
    assert np.allclose(integ.z[contract.GAMMA], pos[0], rtol=0, atol=1e-9 * A)
    with pytest.raises(f2bp_sym.F2BPInputError, match="z"):
        integ.z = np.zeros(contract.NSTATE)


def test_periapsis_and_apoapsis_events():
    z0, r0, v0 = apoapsis_state()
    events = [Event.periapsis(), Event.apoapsis()]
    integ = Integrator(z0, spheres(), rtol=1e-13, atol=1e-13, events=events)
    sol = integ.propagate_grid(np.linspace(0.0, 3.2 * T, 50))
    assert sol.success
    peri = [r for r in integ.events if r.name == "periapsis"]
    apo = [r for r in integ.events if r.name == "apoapsis"]
    # from apoapsis at t = 0 (not counted: the crossing starts there): periapsis at T/2 + kT
    assert [round((r.t - T / 2) / T, 6) for r in peri] == [0.0, 1.0, 2.0]
    assert [round(r.t / T, 6) for r in apo] == [1.0, 2.0, 3.0]
    for r in peri:
        assert abs((r.t - T / 2) / T - round((r.t - T / 2) / T)) < 1e-11
        assert abs(np.linalg.norm(r.z[contract.GAMMA]) - A * (1 - E)) < 1e-10 * A
        assert r.direction == 1 and r.kind == "radial_velocity"
    for r in apo:
        assert abs(r.t / T - round(r.t / T)) < 1e-11
        assert abs(np.linalg.norm(r.z[contract.GAMMA]) - A * (1 + E)) < 1e-10 * A
        assert r.direction == -1
    assert [r.t for r in integ.events] == sorted(r.t for r in integ.events)
    assert tuple(sol.events) == tuple(integ.events)


def _time_at_radius(r: float, outward: bool, k: int) -> float:
    """Time (from the apoapsis start, M0 = pi) at which |r| = r, on turn k."""
    E_ = math.acos((1.0 - r / A) / E)  # in (0, pi): outward branch
    if not outward:
        E_ = 2.0 * math.pi - E_
    M = E_ - E * math.sin(E_)
    return ((M - math.pi) % (2.0 * math.pi)) / N + k * T


def test_terminal_event_stops_and_resumes_without_double_firing():
    z0, _, _ = apoapsis_state()
    ev = Event.separation(A, direction=+1, terminal=True, name="outward")
    integ = Integrator(z0, spheres(), rtol=1e-13, atol=1e-13, events=[ev])
    assert integ.propagate_until(3.0 * T) == "event"
    t1 = _time_at_radius(A, outward=True, k=0)
    assert abs(integ.t - t1) < 1e-11 * T
    assert abs(np.linalg.norm(integ.z[contract.GAMMA]) - A) < 1e-11 * A
    assert integ.propagate_until(3.0 * T) == "event"
    assert abs(integ.t - (t1 + T)) < 1e-10 * T
    assert len(integ.events) == 2 and all(r.terminal for r in integ.events)
    # a grid run stops at the event and keeps the outputs before it
    integ2 = Integrator(z0, spheres(), rtol=1e-13, atol=1e-13, events=[ev])
    sol = integ2.propagate_grid(np.linspace(0.0, T, 101))
    assert sol.status == "event" and sol.t[-1] <= t1 < sol.t[-1] + T / 100 + 1e-12
    assert sol.t_reached == integ2.t


def test_min_separation_is_a_terminal_collision_event():
    z0, r0, v0 = apoapsis_state()
    floor = A
    t_c = _time_at_radius(floor, outward=False, k=0)
    sol = simulate(z0, spheres(), np.linspace(0.0, T, 201), rtol=1e-13, atol=1e-13,
                   min_separation=floor)
    assert sol.status == "collision" and "collision" in sol.message
    assert abs(sol.t_reached - t_c) < 1e-11 * T
    assert sol.t[-1] <= t_c and sol.t.size == int(t_c // (T / 200)) + 1
    with pytest.raises(f2bp_sym.F2BPInputError, match="min_separation"):
        simulate(z0, spheres(), [0.0, 1.0], min_separation=10 * A)


def test_half_plane_events_give_the_sidereal_period():
    """Body 1 spins at 3 n: the body-frame Gamma turns, the inertial crossings of the half-plane
    {y = 0, x > 0} still come once per orbital period (at periapsis here); the -x half is not
    counted."""
    z0, _, _ = apoapsis_state(spin1=3.0 * N)
    ev = Event.half_plane(normal=(0.0, 1.0, 0.0), inplane=(1.0, 0.0, 0.0), direction=+1)
    integ = Integrator(z0, spheres(), rtol=1e-13, atol=1e-13, attitude=True, events=[ev])
    integ.propagate_until(4.1 * T)
    times = np.array([r.t for r in integ.events])
    assert times.size == 4
    assert np.max(np.abs(times - (T / 2 + T * np.arange(4)))) < 1e-10 * T
    # the attitude at the event is body 1's spin angle
    for r in integ.events:
        ang = 3.0 * N * r.t
        Rz = np.array([[math.cos(ang), -math.sin(ang), 0], [math.sin(ang), math.cos(ang), 0],
                       [0, 0, 1]])
        assert np.allclose(r.R1, Rz, atol=1e-9)
    with pytest.raises(f2bp_sym.F2BPInputError, match="attitude"):
        Integrator(z0, spheres(), events=[ev])


def test_time_event_is_exact_and_on_the_trajectory():
    z0, r0, v0 = apoapsis_state()
    integ = Integrator(z0, spheres(), rtol=1e-13, atol=1e-13, events=[Event.time(1.234)])
    integ.propagate_until(3.0)
    (rec,) = integ.events
    assert rec.t == 1.234
    pos, _ = kepler_at(r0, v0, 1.234)
    assert np.allclose(rec.z[contract.GAMMA], pos[0], rtol=0, atol=1e-10 * A)


@pytest.mark.parametrize("method,h,tol", [("rk4", T / 4000, 1e-7), ("splitting", T / 4000, 1e-5),
                                          ("gbs", None, 1e-10)])
def test_events_of_every_method(method, h, tol):
    z0, _, _ = apoapsis_state()
    kw = dict(rtol=1e-13, atol=1e-13) if h is None else {}
    integ = Integrator(z0, spheres(), method, h=h, events=[Event.periapsis()], **kw)
    integ.propagate_until(2.2 * T)
    times = np.array([r.t for r in integ.events])
    assert times.size == 2
    assert np.max(np.abs(times - (T / 2 + T * np.arange(2)))) < tol * T


def test_event_validation_names_the_field():
    with pytest.raises(f2bp_sym.F2BPInputError, match="kind"):
        Event("collision")
    with pytest.raises(f2bp_sym.F2BPInputError, match="direction"):
        Event.separation(1.0, direction=2)
    with pytest.raises(f2bp_sym.F2BPInputError, match="value"):
        Event.separation(-1.0)
    with pytest.raises(f2bp_sym.F2BPInputError, match="parallel"):
        Event.half_plane((0, 0, 1), (0, 0, 2))
    z0, _, _ = apoapsis_state()
    with pytest.raises(f2bp_sym.F2BPInputError, match=r"events\[0\]"):
        Integrator(z0, spheres(), events=["periapsis"])
    with pytest.raises(f2bp_sym.F2BPInputError, match="before the current time"):
        Integrator(z0, spheres()).propagate_until(-1.0)
