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
from oracles import analytic
from oracles import pysteppers as PS
from test_fallback import apsis_start, inward_start, kepler_case, separation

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


# ---- roots exactly at the start of a run, at a step end, at a restart -------------------------
#
# The C's crossing rule (rise g(ta) < 0 <= g(tb), fall g(ta) > 0 >= g(tb); a root exactly at the
# start is not a crossing; after a terminal event the fired event's g counts as 0 at the
# restart) against the port.  Under the port's old sign-class rule (g >= 0 / g < 0, -DBL_MIN on
# a falling event at restart) each of these fails.


def test_crossing_rule_of_the_port():
    """The classification itself, at the exact zeros where the old rule differed."""
    assert PS.crossing(-1.0, 0.0) == 1 and PS.crossing(-1.0, 2.0) == 1
    assert PS.crossing(1.0, 0.0) == -1 and PS.crossing(1.0, -2.0) == -1
    assert PS.crossing(0.0, -1.0) == PS.crossing(0.0, 1.0) == PS.crossing(0.0, 0.0) == 0
    assert PS.crossing(-1.0, -0.5) == PS.crossing(1.0, 0.5) == 0


def _run_all(st, t, budget=0):
    """Advance through t, resuming after terminal events (and budgets); returns (statuses,
    hits, rows)."""
    yout = np.empty((t.size, st.dim))
    statuses, hits = [], []
    for _ in range(100):
        k = st.stats.nout
        s = st.advance(t[k:], yout[k:], st.stats.nsteps + budget if budget else 0)
        statuses.append(s)
        hits += st.take_events()
        if s not in (STATUS["event"], STATUS["max_steps"]):
            break
    return statuses, hits, yout


@pytest.mark.parametrize("kind", ["apoapsis", "periapsis"])
def test_dop853_root_exactly_at_the_start_matches_the_port(kind):
    """Started exactly at an apsis (Gamma . P = 0): the events of that apsis (its direction
    and 0) first fire one period later, the other apsis' event at T/2, a time event at t = 0
    never; C and port: the same steps and hits."""
    c_be, n_be = BE
    p, z0, _, T = apsis_start(kind)
    d = -1 if kind == "apoapsis" else 1
    events = [EventSpec("radial_velocity", 0.0, d), EventSpec("radial_velocity", 0.0, 0),
              EventSpec("radial_velocity", 0.0, -d), EventSpec("time", 0.0)]
    t = np.linspace(0.0, 2.2 * T, 12)
    c = steppers.Dop853(c_be.lib, c_be.rhs_ptr, p.vector, z0, 0.0, rtol=1e-12, atol=1e-12,
                        t_end=t[-1], events=events)
    py = PS.PyDop853(n_be.rhs_fn(p.vector), z0, 0.0, rtol=1e-12, atol=1e-12, t_end=t[-1],
                     events=events)
    (sc, *_), hc, yc = _run_all(c, t)
    (sp, *_), hp, yp = _run_all(py, t)
    assert sc == sp == STATUS["success"]
    assert (c.stats.nfev, c.stats.nsteps) == (py.stats.nfev, py.stats.nsteps)
    _same_hits(hc, hp, T)
    assert np.abs(yc - yp).max() < 1e-12
    own = [h.t for h in hc if h.index == 0]
    np.testing.assert_allclose(own, [T, 2 * T], rtol=0, atol=1e-9 * T)
    np.testing.assert_allclose([h.t for h in hc if h.index == 1], np.arange(1, 5) * T / 2,
                               rtol=0, atol=1e-9 * T)
    np.testing.assert_allclose([h.t for h in hc if h.index == 2], [0.5 * T, 1.5 * T], rtol=0,
                               atol=1e-9 * T)
    assert not [h for h in hc if h.index == 3]


def test_dop853_falling_root_exactly_at_the_end_matches_the_port():
    """A separation event at |Gamma(t_end)| of each stepper's own event-free run (non-terminal
    events do not change the steps: g(t_end) = 0 exactly): found at t_end as a fall (direction
    -1 and 0, not +1), with a time event at t_end, by the C and the port alike."""
    c_be, n_be = BE
    p, z0, _, T = apsis_start("apoapsis")
    t_end = 0.2 * T

    def make(which, events=()):
        if which == "c":
            return steppers.Dop853(c_be.lib, c_be.rhs_ptr, p.vector, z0, 0.0, rtol=1e-11,
                                   atol=1e-11, t_end=t_end, events=events)
        return PS.PyDop853(n_be.rhs_fn(p.vector), z0, 0.0, rtol=1e-11, atol=1e-11,
                           t_end=t_end, events=events)

    got = {}
    for which in ("c", "py"):
        plain = make(which)
        assert plain.advance(np.array([t_end]), np.empty((1, plain.dim))) == STATUS["success"]
        y_end = plain.current()[1]
        v = separation(y_end)
        st = make(which, [EventSpec("separation", v, -1), EventSpec("separation", v, 0),
                          EventSpec("separation", v, 1), EventSpec("time", t_end)])
        assert st.advance(np.array([t_end]), np.empty((1, st.dim))) == STATUS["success"]
        np.testing.assert_array_equal(st.current()[1], y_end)
        got[which] = st.take_events()
        assert [(h.index, h.direction) for h in got[which]] == [(0, -1), (1, -1), (3, 1)]
        assert all(abs(h.t - t_end) <= 8 * np.finfo(float).eps * t_end for h in got[which])
    _same_hits(got["c"], got["py"], T)


def test_dop853_terminal_resume_from_a_root_at_the_start_matches_the_port():
    """|Gamma(0)| = 1.25 exactly, moving inwards, a terminal separation event at 1.25 with a
    non-terminal time event: no stop at t = 0, then a stop at each crossing; every resumed
    run restarts on the root (g counts as 0 there) and does not fire it again."""
    c_be, n_be = BE
    p, z0, mu, pos, vel = inward_start()
    a, *_ = analytic.kepler_elements(pos, vel, mu)
    T = 2 * math.pi * math.sqrt(a**3 / mu)
    events = [EventSpec("separation", 1.25, 0, terminal=True), EventSpec("time", 0.0),
              EventSpec("time", 3.0)]
    t = np.linspace(0.0, 2.3 * T, 24)
    c = steppers.Dop853(c_be.lib, c_be.rhs_ptr, p.vector, z0, 0.0, rtol=1e-12, atol=1e-12,
                        t_end=t[-1], events=events)
    py = PS.PyDop853(n_be.rhs_fn(p.vector), z0, 0.0, rtol=1e-12, atol=1e-12, t_end=t[-1],
                     events=events)
    stc, hc, yc = _run_all(c, t)
    stp, hp, yp = _run_all(py, t)
    assert stc == stp == [STATUS["event"]] * 4 + [STATUS["success"]]
    _same_hits(hc, hp, T)
    assert [(h.index, h.direction) for h in hc] == [(2, 1), (0, 1), (0, -1), (0, 1), (0, -1)]
    assert hc[0].t == 3.0 and all(h.t > 0 for h in hc)
    assert (c.stats.nfev, c.stats.nsteps) == (py.stats.nfev, py.stats.nsteps)
    assert np.abs(yc - yp).max() < 1e-12


@pytest.mark.parametrize("method", ["rk4", "splitting"])
def test_fixed_step_roots_exactly_on_step_ends_match_the_port(method):
    """h divides the output spacing, so step ends fall on the outputs.  A terminal time event
    on the output t[2] stops exactly there after 2 * 8 steps; a terminal separation event at
    |Gamma(t[5])| of the event-free run (falling there) stops exactly at t[5] after 5 * 8 steps
    (the old rule found this fall one step later); a time event at t = 0 never fires; the
    resumed runs do not fire either root again.  C and port: the same stops, hits and work."""
    c_be, n_be = BE
    p, z0, _, T = apsis_start("apoapsis")
    t = np.linspace(0.0, 2.0, 9)
    h = (t[1] - t[0]) / 8

    def make(which, events=()):
        if method == "rk4":
            if which == "c":
                return steppers.Rk4(c_be.lib, c_be.rhs_ptr, p.vector, z0, 0.0, h=h,
                                    events=events)
            return PS.PyRK4(n_be.rhs_fn(p.vector), z0, 0.0, h=h, events=events)
        if which == "c":
            return steppers.Splitting(c_be.lib, c_be.potential_ptr, p.vector, z0, 0.0, h=h,
                                      events=events)
        return PS.PySplitting(n_be.potential_fn(p.vector), p.vector, z0, 0.0, h=h,
                              events=events)

    got = {}
    for which in ("c", "py"):
        plain = make(which)
        _, _, rows = _run_all(plain, t)
        v = separation(rows[5])
        assert separation(rows[4]) > v > separation(rows[6])  # falling through v at t[5]
        st = make(which, [EventSpec("time", t[2], 1, terminal=True),
                          EventSpec("separation", v, 0, terminal=True),
                          EventSpec("time", 0.0)])
        yout = np.empty((t.size, st.dim))
        stops = []
        for _ in range(5):
            k = st.stats.nout
            s = st.advance(t[k:], yout[k:])
            hits = st.take_events()
            stops.append((s, st.stats.nsteps, st.stats.nout, st.current()[0],
                          [(x.index, x.direction, x.t) for x in hits]))
            if s != STATUS["event"]:
                break
        assert stops == [
            (STATUS["event"], 16, 3, t[2], [(0, 1, t[2])]),
            (STATUS["event"], 40, 6, t[5], [(1, -1, t[5])]),
            (STATUS["success"], 64, 9, t[-1], []),
        ]
        np.testing.assert_array_equal(yout[:5], rows[:5])
        got[which] = (st.stats.nfev, yout)
    assert got["c"][0] == got["py"][0]
    assert np.abs(got["c"][1] - got["py"][1]).max() < 1e-12
