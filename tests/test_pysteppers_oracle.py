"""The C DOP853's events against the line-by-line Python port (``oracles/pysteppers.py``).

Same right-hand side (the generated order-2 code, C and NumPy: equal to round-off), same
algorithm: the same steps and evaluations, the same events (kind, direction, order) at the
same times to round-off, the same terminal stop and resume.  The port locates the roots with
its own transcription of the C's Illinois iteration, so a change in the C's event logic that
is not mirrored in the port (or vice versa) fails here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles import pysteppers as PS
from test_fallback import kepler_case

from f2bp_sym import contract
from f2bp_sym.runtime.core import backends, steppers
from f2bp_sym.runtime.core.steppers import EventSpec

STATUS = contract.STATUS_CODES
PERI = EventSpec("radial_velocity", 0.0, 1)
APO = EventSpec("radial_velocity", 0.0, -1)


def _backends():
    try:
        c = backends.get_backend(2, "c")
        n = backends.get_backend(2, "numpy")
    except Exception:  # noqa: BLE001 - no compiler or no generated code: nothing to compare
        return None
    return (c, n) if c.name == "c" else None


BE = _backends()
pytestmark = pytest.mark.skipif(BE is None, reason="needs the C and NumPy backends of order 2")


def _pair(events, t_end, attitude=False, rtol=1e-11):
    c_be, n_be = BE
    p, z0, *_ = kepler_case()
    y0 = np.concatenate([z0, np.eye(3).ravel()]) if attitude else z0
    fn = c_be.rhs_attitude_ptr if attitude else c_be.rhs_ptr
    f = n_be.rhs_attitude_fn(p.vector) if attitude else n_be.rhs_fn(p.vector)
    c = steppers.Dop853(c_be.lib, fn, p.vector, y0, 0.0, rtol=rtol, atol=rtol, t_end=t_end,
                        events=events)
    py = PS.PyDop853(f, y0, 0.0, rtol=rtol, atol=rtol, t_end=t_end, events=events)
    return c, py


def _same_hits(hc, hp, T):
    assert [(h.index, h.direction) for h in hc] == [(h.index, h.direction) for h in hp]
    for a, b in zip(hc, hp, strict=True):
        assert abs(a.t - b.t) <= 1e-13 * T, (a, b)
        assert np.abs(a.y - b.y).max() < 1e-12


def test_dop853_events_match_the_port():
    """Periapsis, apoapsis, a separation and a time event, non-terminal, over 3 orbits."""
    T = 2 * math.pi / math.sqrt(1.001)
    events = [PERI, APO, EventSpec("separation", 1.0), EventSpec("time", 1.7 * T, 1)]
    c, py = _pair(events, 3 * T)
    t = np.linspace(0.0, 3 * T, 31)
    yc, yp = np.empty((t.size, c.dim)), np.empty((t.size, py.dim))
    assert c.advance(t, yc) == py.advance(t, yp) == STATUS["success"]
    assert (c.stats.nfev, c.stats.nsteps, c.stats.nreject) == (
        py.stats.nfev, py.stats.nsteps, py.stats.nreject)
    assert np.abs(yc - yp).max() < 1e-12
    hc, hp = c.take_events(), py.take_events()
    assert len(hc) == 3 * 4 + 1
    _same_hits(hc, hp, T)


def test_dop853_terminal_event_and_resume_match_the_port():
    """A terminal apoapsis with a non-terminal periapsis: both stop at the same apoapsis, with
    the same outputs, and resume identically (the root does not fire again)."""
    T = 2 * math.pi / math.sqrt(1.001)
    events = [PERI, EventSpec("radial_velocity", 0.0, -1, terminal=True)]
    c, py = _pair(events, 2.5 * T)
    t = np.linspace(0.0, 2.5 * T, 26)
    yc, yp = np.empty((t.size, c.dim)), np.empty((t.size, py.dim))
    stops = 0
    while True:
        kc, kp = c.stats.nout, py.stats.nout
        assert kc == kp
        sc, sp = c.advance(t[kc:], yc[kc:]), py.advance(t[kp:], yp[kp:])
        assert sc == sp
        _same_hits(c.take_events(), py.take_events(), T)
        tc, yc_now = c.current()
        tp, yp_now = py.current()
        assert abs(tc - tp) <= 1e-13 * T and np.abs(yc_now - yp_now).max() < 1e-12
        if sc != STATUS["event"]:
            break
        stops += 1
    assert sc == STATUS["success"] and stops == 3
    assert c.stats.nfev == py.stats.nfev
    assert np.abs(yc - yp).max() < 1e-12


def test_dop853_half_plane_matches_the_port():
    T = 2 * math.pi / math.sqrt(1.001)
    events = [EventSpec("half_plane", 0.0, 0, False, (0.0, 1.0, 0.0), (1.0, 0.0, 0.0))]
    c, py = _pair(events, 2 * T, attitude=True)
    t = np.array([2 * T])
    assert c.advance(t, np.empty((1, c.dim))) == py.advance(t, np.empty((1, py.dim))) == 0
    hc, hp = c.take_events(), py.take_events()
    assert len(hc) == 2
    _same_hits(hc, hp, T)


def test_rk4_events_and_budgets_match_the_port():
    """RK4 (h = T/400) with a non-terminal periapsis and a terminal separation crossing, run in
    step budgets of 37: the same stops, steps, evaluations, events (located on re-steps from
    the step's start) and outputs as the port, which keeps the step grid across budgets too."""
    c_be, n_be = BE
    p, z0, *_ = kepler_case()
    T = 2 * math.pi / math.sqrt(1.001)
    events = [PERI, EventSpec("separation", 1.2, 1, terminal=True)]
    c = steppers.Rk4(c_be.lib, c_be.rhs_ptr, p.vector, z0, 0.0, h=T / 400, events=events)
    py = PS.PyRK4(n_be.rhs_fn(p.vector), z0, 0.0, h=T / 400, events=events)
    t = np.linspace(0.0, 2.5 * T, 11)
    yc, yp = np.empty((t.size, c.dim)), np.empty((t.size, py.dim))
    statuses = []
    while True:
        k = c.stats.nout
        assert py.stats.nout == k
        sc = c.advance(t[k:], yc[k:], c.stats.nsteps + 37)
        sp = py.advance(t[k:], yp[k:], py.stats.nsteps + 37)
        assert sc == sp
        statuses.append(sc)
        _same_hits(c.take_events(), py.take_events(), T)
        if sc == STATUS["success"]:
            break
    assert statuses.count(STATUS["event"]) == 3 and STATUS["max_steps"] in statuses
    assert (c.stats.nfev, c.stats.nsteps) == (py.stats.nfev, py.stats.nsteps)
    assert np.abs(yc - yp).max() < 1e-12


@pytest.mark.parametrize("order", [2, 4])
def test_splitting_events_match_the_port(order):
    """The Lie-group splitting with a terminal periapsis and a non-terminal half-plane event
    (its rows carry R1): the same stops, evaluations, hits and rows as the port."""
    c_be, n_be = BE
    p, z0, *_ = kepler_case()
    T = 2 * math.pi / math.sqrt(1.001)
    events = [EventSpec("radial_velocity", 0.0, 1, terminal=True),
              EventSpec("half_plane", 0.0, 0, False, (0.0, 1.0, 0.0), (-1.0, 0.0, 0.0))]
    h = T / 300
    c = steppers.Splitting(c_be.lib, c_be.potential_ptr, p.vector, z0, 0.0, h=h, order=order,
                           events=events)
    py = PS.PySplitting(n_be.potential_fn(p.vector), p.vector, z0, 0.0, h=h, order=order,
                        events=events)
    t = np.linspace(0.0, 2.2 * T, 12)
    yc, yp = np.empty((t.size, c.dim)), np.empty((t.size, py.dim))
    stops, kinds = 0, []
    while True:
        k = c.stats.nout
        assert py.stats.nout == k
        sc, sp = c.advance(t[k:], yc[k:]), py.advance(t[k:], yp[k:])
        assert sc == sp
        hc, hp = c.take_events(), py.take_events()
        _same_hits(hc, hp, T)
        kinds += [h.index for h in hc]
        if sc != STATUS["event"]:
            break
        stops += 1
    assert sc == STATUS["success"] and stops == 2
    assert kinds.count(0) == 2 and kinds.count(1) == 2
    assert c.stats.nfev == py.stats.nfev
    assert np.abs(yc - yp).max() < 1e-12
