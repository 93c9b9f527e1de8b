"""Events in the C stepping loop (runtime/core/steppers.py, csrc/f2bp_common.c), against
Kepler's closed-form orbit.

Two homogeneous spheres with the order-2 generated code: the mutual potential is exactly
-G m1 m2 / r, and with no spin (Pi1 = Gamma x P, Pi2 = 0, R = R1 = I) the body frame stays
inertial, so Gamma(t) is the Kepler ellipse of the relative motion (mu = G (m1 + m2)), with
its periapsis on +x.  Event times are compared with Kepler's equation
M = E - e sin E = n (t - t_p).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from f2bp_sym import Params, contract
from f2bp_sym.runtime.core import backends, cabi, cbuild
from f2bp_sym.runtime.core import steppers as S
from f2bp_sym.runtime.core.errors import F2BPInputError

try:
    cbuild.find_compiler()
    HAS_CC = True
except cbuild.CompilerNotFoundError:
    HAS_CC = False

pytestmark = pytest.mark.skipif(not HAS_CC, reason="no C compiler")

G, M1, M2 = 1.0, 3.0, 1.0
MU = G * (M1 + M2)
MRED = M1 * M2 / (M1 + M2)
A, ECC = 4.0, 0.5
T = 2.0 * math.pi * math.sqrt(A**3 / MU)
NMOT = 2.0 * math.pi / T
M0 = 1.0  # mean anomaly at t = 0


def params() -> Params:
    return Params(G=G, m1=M1, m2=M2, I1=(0.4 * M1 * 0.8**2,) * 3, I2=(0.4 * M2 * 0.5**2,) * 3)


@pytest.fixture(scope="module")
def be():
    return backends.get_backend(2, "c")


def ecc_anomaly(M: float) -> float:
    E = M
    for _ in range(60):
        E -= (E - ECC * math.sin(E) - M) / (1.0 - ECC * math.cos(E))
    return E


def kepler_state(M: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity on the ellipse at mean anomaly M."""
    E = ecc_anomaly(M)
    b = A * math.sqrt(1.0 - ECC**2)
    Edot = NMOT / (1.0 - ECC * math.cos(E))
    r = np.array([A * (math.cos(E) - ECC), b * math.sin(E), 0.0])
    v = np.array([-A * math.sin(E) * Edot, b * math.cos(E) * Edot, 0.0])
    return r, v


def z0() -> np.ndarray:
    r, v = kepler_state(M0)
    z = np.zeros(contract.NSTATE)
    z[contract.R] = np.eye(3).ravel()
    z[contract.GAMMA] = r
    z[contract.P] = MRED * v
    z[contract.PI1] = np.cross(r, MRED * v)  # Lambda1 = Pi1 - Gamma x P = 0: no spin
    return z


def y0_attitude() -> np.ndarray:
    return np.concatenate([z0(), np.eye(3).ravel()])


def t_of_E(E: float, k: int) -> float:
    """Time at eccentric anomaly E on turn k (from the start at M0)."""
    return (E - ECC * math.sin(E) + 2.0 * math.pi * k - M0) / NMOT


def periapsis_times(t_end: float) -> np.ndarray:
    """Periapsis times in (0, t_end] (the first one is on turn 1: M0 < 2 pi)."""
    t = [t_of_E(0.0, k) for k in range(1, int(t_end / T) + 2)]
    return np.array([x for x in t if x <= t_end])


def apoapsis_times(t_end: float) -> np.ndarray:
    """Apoapsis times in (0, t_end] (M0 < pi: the first one is on turn 0)."""
    t = [t_of_E(math.pi, k) for k in range(int(t_end / T) + 2)]
    return np.array([x for x in t if x <= t_end])


def dop853(be, events, y0=None, rtol=1e-13, t_end=math.inf):
    y0 = z0() if y0 is None else y0
    fn = be.rhs_ptr if y0.size == contract.NSTATE else be.rhs_attitude_ptr
    return S.Dop853(be.lib, fn, params().vector, y0, 0.0, rtol=rtol, atol=rtol, t_end=t_end,
                    events=events)


def advance_to(st, t_end: float) -> int:
    y = np.empty((1, st.dim))
    return st.advance(np.array([t_end]), y)


# ---- dop853 against Kepler --------------------------------------------------------------------


def test_periapsis_apoapsis_times_match_keplers_equation(be):
    """Radial velocity Gamma . P: rising at periapsis, falling at apoapsis, at the times of
    Kepler's equation to ~1e-12 relative (rtol 1e-13), with the state at the hit on the
    apsides."""
    st = dop853(be, [S.EventSpec("radial_velocity")], t_end=3.2 * T)
    assert advance_to(st, 3.2 * T) == cabi.SUCCESS
    hits = st.take_events()
    peri = [h for h in hits if h.direction == 1]
    apo = [h for h in hits if h.direction == -1]
    tp, ta = periapsis_times(3.2 * T), apoapsis_times(3.2 * T)
    assert len(peri) == len(tp) == 3 and len(apo) == len(ta) == 3
    assert np.max(np.abs(np.array([h.t for h in peri]) - tp)) < 2e-12 * T
    assert np.max(np.abs(np.array([h.t for h in apo]) - ta)) < 2e-12 * T
    for h in peri:
        assert abs(np.linalg.norm(h.y[contract.GAMMA]) - A * (1 - ECC)) < 1e-11 * A
    for h in apo:
        assert abs(np.linalg.norm(h.y[contract.GAMMA]) - A * (1 + ECC)) < 1e-11 * A
    assert [h.t for h in hits] == sorted(h.t for h in hits)
    assert st.take_events() == []  # taken


def test_period_from_successive_periapses(be):
    st = dop853(be, [S.EventSpec("radial_velocity", direction=1)], t_end=5.5 * T)
    advance_to(st, 5.5 * T)
    t = np.array([h.t for h in st.take_events()])
    assert t.size == 5
    assert np.max(np.abs(np.diff(t) - T)) < 2e-12 * T


def test_time_event_is_exact_and_on_the_dense_output(be):
    tau = 0.7318 * T
    st = dop853(be, [S.EventSpec("time", tau)], t_end=T)
    ref = dop853(be, [], t_end=T)
    y = np.empty((2, contract.NSTATE))
    assert ref.advance(np.array([tau, T]), y) == cabi.SUCCESS
    assert advance_to(st, T) == cabi.SUCCESS
    (hit,) = st.take_events()
    assert hit.t == tau and hit.direction == 1 and hit.index == 0
    np.testing.assert_array_equal(hit.y, y[0])


def test_separation_crossings_match_r_of_t(be):
    """|Gamma| = a at E = pi/2 (outward, rising) and 3 pi/2 (inward, falling); the direction
    filter keeps one of them."""
    evs = [S.EventSpec("separation", A), S.EventSpec("separation", A, direction=-1)]
    st = dop853(be, evs, t_end=2.0 * T)
    advance_to(st, 2.0 * T)
    hits = st.take_events()
    both = [h for h in hits if h.index == 0]
    falling = [h for h in hits if h.index == 1]
    t_out = [t_of_E(math.pi / 2, k) for k in (0, 1)]
    t_in = [t_of_E(3 * math.pi / 2, k) for k in (0, 1)]
    t_in = [t for t in t_in if t < 2.0 * T]
    expected = sorted([(t, 1) for t in t_out if t < 2.0 * T] + [(t, -1) for t in t_in])
    assert [h.direction for h in both] == [d for _, d in expected]
    assert np.max(np.abs(np.array([h.t for h in both]) - [t for t, _ in expected])) < 2e-12 * T
    assert [h.direction for h in falling] == [-1] * len(t_in)
    assert np.max(np.abs(np.array([h.t for h in falling]) - t_in)) < 2e-12 * T
    for h in hits:
        assert abs(np.linalg.norm(h.y[contract.GAMMA]) - A) < 1e-11 * A


def test_half_plane_crossings_give_the_sidereal_period(be):
    """The attitude-augmented state: the +x half of the plane y = 0 is crossed (rising, the
    orbit turns counter-clockwise) at each periapsis; the -x half (apoapsis) is not counted."""
    ev = S.EventSpec("half_plane", normal=(0.0, 1.0, 0.0), inplane=(1.0, 0.0, 0.0))
    st = dop853(be, [ev], y0=y0_attitude(), t_end=3.2 * T)
    assert st.dim == contract.NSTATE_ATTITUDE
    advance_to(st, 3.2 * T)
    hits = st.take_events()
    assert [h.direction for h in hits] == [1, 1, 1]
    assert np.max(np.abs(np.array([h.t for h in hits]) - periapsis_times(3.2 * T))) < 2e-12 * T
    # a 21-dim state has no R1: bad input
    st = dop853(be, [ev], t_end=T)
    assert advance_to(st, T) == cabi.BAD_INPUT


def test_terminal_event_stops_there_and_resumes_without_double_firing(be):
    t_eval = np.linspace(0.0, 2.5 * T, 251)
    ev = S.EventSpec("separation", A, direction=-1, terminal=True)
    st = dop853(be, [ev], t_end=t_eval[-1])
    y = np.empty((t_eval.size, contract.NSTATE))
    assert st.advance(t_eval, y) == cabi.EVENT
    (hit,) = st.take_events()
    t1 = t_of_E(3 * math.pi / 2, 0)
    assert abs(hit.t - t1) < 2e-12 * T
    n = st.stats.nout
    assert t_eval[n - 1] <= hit.t < t_eval[n]
    t, yc = st.current()
    assert t == hit.t == st.stats.t
    np.testing.assert_array_equal(yc, hit.y)
    # the outputs before the event are those of a run without it
    ref = dop853(be, [], t_end=t_eval[-1])
    yr = np.empty_like(y)
    ref.advance(t_eval, yr)
    np.testing.assert_array_equal(y[:n], yr[:n])
    # resume: the next stop is one orbit later, not the same root again
    assert st.advance(t_eval[n:], y[n:]) == cabi.EVENT
    (hit2,) = st.take_events()
    assert abs(hit2.t - (t1 + T)) < 4e-12 * T
    n2 = st.stats.nout
    assert t_eval[n2 - 1] <= hit2.t < t_eval[n2]
    assert st.advance(t_eval[n2:], y[n2:]) == cabi.SUCCESS
    assert st.take_events() == [] and st.stats.nout == t_eval.size
    # after the stops the orbit goes on as before (to the tolerance)
    assert np.max(np.abs(y[-1, contract.GAMMA] - yr[-1, contract.GAMMA])) < 1e-9 * A


def test_terminal_event_at_the_state_reached_by_reset_is_not_repeated(be):
    ev = S.EventSpec("radial_velocity", direction=1, terminal=True)
    st = dop853(be, [ev], t_end=3 * T)
    assert advance_to(st, 3 * T) == cabi.EVENT
    (hit,) = st.take_events()
    # reset at the periapsis itself: a root at the start is not a crossing
    st.reset(hit.t, hit.y)
    assert advance_to(st, 3 * T) == cabi.EVENT
    (hit2,) = st.take_events()
    assert abs(hit2.t - hit.t - T) < 4e-12 * T


def test_direction_filters(be):
    evs = [S.EventSpec("radial_velocity", direction=d) for d in (1, -1, 0)]
    st = dop853(be, evs, t_end=2.2 * T)
    advance_to(st, 2.2 * T)
    hits = st.take_events()
    by = {i: [h for h in hits if h.index == i] for i in range(3)}
    assert all(h.direction == 1 for h in by[0]) and len(by[0]) == periapsis_times(2.2 * T).size
    assert all(h.direction == -1 for h in by[1]) and len(by[1]) == apoapsis_times(2.2 * T).size
    assert len(by[0]) == len(by[1]) == 2
    assert sorted(h.t for h in by[2]) == sorted(h.t for h in by[0] + by[1])


def test_many_hits_drain_the_buffer(be):
    """60 apsides in one advance call (the C hit buffer holds 16): every one recorded once,
    in time order, at the right time."""
    st = dop853(be, [S.EventSpec("radial_velocity")], rtol=1e-11, t_end=30.1 * T)
    assert advance_to(st, 30.1 * T) == cabi.SUCCESS
    t = np.array([h.t for h in st.take_events()])
    expected = np.sort(np.concatenate([periapsis_times(30.1 * T), apoapsis_times(30.1 * T)]))
    assert t.size == expected.size == 60
    assert np.all(np.diff(t) > 0)
    assert np.max(np.abs(t - expected)) < 1e-8 * T


def test_non_terminal_events_do_not_change_the_trajectory(be):
    """Bit for bit, for every method: the outputs and step counts with events active equal
    those without."""
    t_eval = np.linspace(0.0, 1.7 * T, 37)
    p = params().vector
    evs = [S.EventSpec("radial_velocity"), S.EventSpec("separation", A),
           S.EventSpec("time", 0.4 * T), S.EventSpec("time", t_eval[5])]
    h = T / 600

    def make(method, events):
        if method == "dop853":
            return S.Dop853(be.lib, be.rhs_ptr, p, z0(), 0.0, rtol=1e-12, atol=1e-12,
                            t_end=t_eval[-1], events=events)
        if method in ("gbs", "gbs_odex"):
            return S.Gbs(be.lib, be.rhs_ptr, p, z0(), 0.0, rtol=1e-12, atol=1e-12,
                         t_end=t_eval[-1], events=events,
                         sequence="odex" if method == "gbs_odex" else "romberg")
        if method == "rk4":
            return S.Rk4(be.lib, be.rhs_ptr, p, z0(), 0.0, h=h, events=events)
        return S.Splitting(be.lib, be.potential_ptr, p, z0(), 0.0, h=h, events=events)

    for method in ("dop853", "gbs", "gbs_odex", "rk4", "splitting"):
        a, b = make(method, []), make(method, evs)
        ya, yb = np.empty((t_eval.size, a.dim)), np.empty((t_eval.size, b.dim))
        assert a.advance(t_eval, ya) == b.advance(t_eval, yb) == cabi.SUCCESS
        np.testing.assert_array_equal(ya, yb, err_msg=method)
        sa, sb = a.stats, b.stats
        assert (sa.nsteps, sa.naccept, sa.nreject) == (sb.nsteps, sb.naccept, sb.nreject)
        assert len(b.take_events()) >= 5, method


@pytest.mark.parametrize("method,tol", [("gbs", 2e-12), ("gbs_odex", 2e-12), ("rk4", 1e-9),
                                        ("splitting", 1e-5)])
def test_event_times_of_the_other_methods(be, method, tol):
    """Periapsis/apoapsis times (radial velocity) and a terminal separation stop of gbs, rk4
    (re-stepping) and splitting (re-stepping, Strang) against Kepler's equation; the tolerance
    follows each method's accuracy (rk4, splitting: h = T/2000)."""
    p = params().vector
    h = T / 2000
    t_end = 2.2 * T

    def make(events):
        if method in ("gbs", "gbs_odex"):
            return S.Gbs(be.lib, be.rhs_ptr, p, z0(), 0.0, rtol=1e-13, atol=1e-13, t_end=t_end,
                         events=events,
                         sequence="odex" if method == "gbs_odex" else "romberg")
        if method == "rk4":
            return S.Rk4(be.lib, be.rhs_ptr, p, z0(), 0.0, h=h, events=events)
        return S.Splitting(be.lib, be.potential_ptr, p, z0(), 0.0, h=h, events=events)

    st = make([S.EventSpec("radial_velocity")])
    assert advance_to(st, t_end) == cabi.SUCCESS
    hits = st.take_events()
    expected = sorted([(t, 1) for t in periapsis_times(t_end)]
                      + [(t, -1) for t in apoapsis_times(t_end)])
    assert [h.direction for h in hits] == [d for _, d in expected]
    assert np.max(np.abs(np.array([h.t for h in hits]) - [t for t, _ in expected])) < tol * T
    # terminal: stops at the root, the state there is on the circle |Gamma| = a
    st = make([S.EventSpec("separation", A, direction=-1, terminal=True)])
    assert advance_to(st, t_end) == cabi.EVENT
    (hit,) = st.take_events()
    assert abs(hit.t - t_of_E(3 * math.pi / 2, 0)) < tol * T
    t, y = st.current()
    assert t == hit.t
    np.testing.assert_array_equal(y, hit.y)
    assert abs(np.linalg.norm(y[contract.GAMMA]) - A) < 1e-9 * A  # 4 eps |t| on the interpolant
    assert advance_to(st, t_end) == cabi.EVENT  # the next orbit's crossing, not this one
    (hit2,) = st.take_events()
    assert abs(hit2.t - hit.t - T) < 2 * tol * T


def test_event_specs_are_validated(be):
    with pytest.raises(F2BPInputError, match="kind"):
        dop853(be, [S.EventSpec("collision_course")])
    with pytest.raises(F2BPInputError, match="direction"):
        dop853(be, [S.EventSpec("time", 1.0, direction=2)])
