"""Python ports of the C steppers: the line-by-line reference the C is tested against.

Ports of the algorithms in ``src/f2bp_sym/runtime/core/csrc/`` (same coefficients, step control,
output rules and stop conditions, so that a test can compare step counts, evaluation counts and
states with the C): :class:`PyDop853` (Dormand-Prince 8(5,3) with Hairer's step control and
dense output), :class:`PyRK4`, :class:`PySplitting` (the Lie-group splitting, the only
independent implementation of it besides the C) and :func:`sym3_eigen`.  They were the runtime's
compiler-less fallback; the runtime now falls back to SciPy's DOP853
(``f2bp_sym.runtime.core.fallback``) and nothing in ``src/`` imports this module.

Unlike the other oracles this module shares numbers with the runtime on purpose: the status
codes come from :mod:`f2bp_sym.contract` (pure Python, the interface of the C steppers).  The
DOP853 tables are public (``DOP853_A`` ...) so that tests can compare them with SciPy's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from f2bp_sym import contract
from f2bp_sym.contract import GAMMA, NSTATE, NSTATE_ATTITUDE, R1, STATUS_CODES
from f2bp_sym.contract import P as P_BLOCK

# blocks of the generated outputs and of p (f2bp_sym.contract)
DV_DGAMMA = contract.output_block("potential", "dV_dGamma").slice
PI1_V = contract.output_block("potential", "Pi1_V").slice
PI2_V = contract.output_block("potential", "Pi2_V").slice
P_I1 = contract.param_block("I1").slice
P_I2 = contract.param_block("I2").slice

__all__ = [
    "DOP853_A",
    "DOP853_B",
    "DOP853_BHH",
    "DOP853_DD",
    "DOP853_ER",
    "Hit",
    "PyDop853",
    "PyRK4",
    "PySplitting",
    "StepStats",
    "crossing",
    "event_g",
    "events_step",
    "sym3_eigen",
]

SUCCESS = STATUS_CODES["success"]
MAX_STEPS = STATUS_CODES["max_steps"]
NONFINITE = STATUS_CODES["nonfinite"]
STEP_TOO_SMALL = STATUS_CODES["step_too_small"]
BAD_INPUT = STATUS_CODES["bad_input"]
EVENT = STATUS_CODES["event"]


@dataclass
class StepStats:
    """Cumulative counters, as the C ``f2bp_stats``."""

    nfev: int = 0
    nsteps: int = 0
    naccept: int = 0
    nreject: int = 0
    nout: int = 0
    t: float = math.nan
    status: int = SUCCESS


# DOP853 coefficients [Hairer, Norsett, Wanner; dop853], same layout as in f2bp_integrators.c:
# stage 0 = f(y), 1..11 = stages 2..12, 12 = f(y_new), 13..15 = extra stages of dense output.

_A = np.zeros((16, 16))
_A[1, 0] = 5.26001519587677318785587544488e-2
_A[2, :2] = [1.97250569845378994544595329183e-2, 5.91751709536136983633785987549e-2]
_A[3, [0, 2]] = [2.95875854768068491816892993775e-2, 8.87627564304205475450678981324e-2]
_A[4, [0, 2, 3]] = [2.41365134159266685502369798665e-1, -8.84549479328286085344864962717e-1,
                    9.24834003261792003115737966543e-1]
_A[5, [0, 3, 4]] = [3.7037037037037037037037037037e-2, 1.70828608729473871279604482173e-1,
                    1.25467687566822425016691814123e-1]
_A[6, [0, 3, 4, 5]] = [3.7109375e-2, 1.70252211019544039314978060272e-1,
                       6.02165389804559606850219397283e-2, -1.7578125e-2]
_A[7, [0, 3, 4, 5, 6]] = [3.70920001185047927108779319836e-2, 1.70383925712239993810214054705e-1,
                          1.07262030446373284651809199168e-1, -1.53194377486244017527936158236e-2,
                          8.27378916381402288758473766002e-3]
_A[8, [0, 3, 4, 5, 6, 7]] = [6.24110958716075717114429577812e-1, -3.36089262944694129406857109825,
                             -8.68219346841726006818189891453e-1, 2.75920996994467083049415600797e1,
                             2.01540675504778934086186788979e1, -4.34898841810699588477366255144e1]
_A[9, [0, 3, 4, 5, 6, 7, 8]] = [
    4.77662536438264365890433908527e-1, -2.48811461997166764192642586468,
    -5.90290826836842996371446475743e-1, 2.12300514481811942347288949897e1,
    1.52792336328824235832596922938e1, -3.32882109689848629194453265587e1,
    -2.03312017085086261358222928593e-2]
_A[10, [0, 3, 4, 5, 6, 7, 8, 9]] = [
    -9.3714243008598732571704021658e-1, 5.18637242884406370830023853209,
    1.09143734899672957818500254654, -8.14978701074692612513997267357,
    -1.85200656599969598641566180701e1, 2.27394870993505042818970056734e1,
    2.49360555267965238987089396762, -3.0467644718982195003823669022]
_A[11, [0, 3, 4, 5, 6, 7, 8, 9, 10]] = [
    2.27331014751653820792359768449, -1.05344954667372501984066689879e1,
    -2.00087205822486249909675718444, -1.79589318631187989172765950534e1,
    2.79488845294199600508499808837e1, -2.85899827713502369474065508674,
    -8.87285693353062954433549289258, 1.23605671757943030647266201528e1,
    6.43392746015763530355970484046e-1]
_A[13, [0, 6, 7, 8, 9, 10, 11, 12]] = [
    5.61675022830479523392909219681e-2, 2.53500210216624811088794765333e-1,
    -2.46239037470802489917441475441e-1, -1.24191423263816360469010140626e-1,
    1.5329179827876569731206322685e-1, 8.20105229563468988491666602057e-3,
    7.56789766054569976138603589584e-3, -8.298e-3]
_A[14, [0, 5, 6, 7, 10, 11, 12, 13]] = [
    3.18346481635021405060768473261e-2, 2.83009096723667755288322961402e-2,
    5.35419883074385676223797384372e-2, -5.49237485713909884646569340306e-2,
    -1.08347328697249322858509316994e-4, 3.82571090835658412954920192323e-4,
    -3.40465008687404560802977114492e-4, 1.41312443674632500278074618366e-1]
_A[15, [0, 5, 6, 7, 8, 12, 13, 14]] = [
    -4.28896301583791923408573538692e-1, -4.69762141536116384314449447206,
    7.68342119606259904184240953878, 4.06898981839711007970213554331,
    3.56727187455281109270669543021e-1, -1.39902416515901462129418009734e-3,
    2.9475147891527723389556272149, -9.15095847217987001081870187138]
_B = np.zeros(12)
_B[[0, 5, 6, 7, 8, 9, 10, 11]] = [
    5.42937341165687622380535766363e-2, 4.45031289275240888144113950566,
    1.89151789931450038304281599044, -5.8012039600105847814672114227,
    3.1116436695781989440891606237e-1, -1.52160949662516078556178806805e-1,
    2.01365400804030348374776537501e-1, 4.47106157277725905176885569043e-2]
_BHH = (0.244094488188976377952755905512, 0.733846688281611857341361741547,
        0.220588235294117647058823529412e-1)
_ER = np.zeros(12)
_ER[[0, 5, 6, 7, 8, 9, 10, 11]] = [
    0.1312004499419488073250102996e-1, -0.1225156446376204440720569753e1,
    -0.4957589496572501915214079952, 0.1664377182454986536961530415e1,
    -0.3503288487499736816886487290, 0.3341791187130174790297318841,
    0.8192320648511571246570742613e-1, -0.2235530786388629525884427845e-1]
_DD = np.zeros((4, 16))
_DENSE_COLS = [0, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15]
_DD[0, _DENSE_COLS] = [
    -0.84289382761090128651353491142e1, 0.56671495351937776962531783590,
    -0.30689499459498916912797304727e1, 0.23846676565120698287728149680e1,
    0.21170345824450282767155149946e1, -0.87139158377797299206789907490,
    0.22404374302607882758541771650e1, 0.63157877876946881815570249290,
    -0.88990336451333310820698117400e-1, 0.18148505520854727256656404962e2,
    -0.91946323924783554000451984436e1, -0.44360363875948939664310572000e1]
_DD[1, _DENSE_COLS] = [
    0.10427508642579134603413151009e2, 0.24228349177525818288430175319e3,
    0.16520045171727028198505394887e3, -0.37454675472269020279518312152e3,
    -0.22113666853125306036270938578e2, 0.77334326684722638389603898808e1,
    -0.30674084731089398182061213626e2, -0.93321305264302278729567221706e1,
    0.15697238121770843886131091075e2, -0.31139403219565177677282850411e2,
    -0.93529243588444783865713862664e1, 0.35816841486394083752465898540e2]
_DD[2, _DENSE_COLS] = [
    0.19985053242002433820987653617e2, -0.38703730874935176555105901742e3,
    -0.18917813819516756882830838328e3, 0.52780815920542364900561016686e3,
    -0.11573902539959630126141871134e2, 0.68812326946963000169666922661e1,
    -0.10006050966910838403183860980e1, 0.77771377980534432092869265740,
    -0.27782057523535084065932004339e1, -0.60196695231264120758267380846e2,
    0.84320405506677161018159903784e2, 0.11992291136182789328035130030e2]
_DD[3, _DENSE_COLS] = [
    -0.25693933462703749003312586129e2, -0.15418974869023643374053993627e3,
    -0.23152937917604549567536039109e3, 0.35763911791061412378285349910e3,
    0.93405324183624310003907691704e2, -0.37458323136451633156875139351e2,
    0.10409964950896230045147246184e3, 0.29840293426660503123344363579e2,
    -0.43533456590011143754432175058e2, 0.96324553959188282948394950600e2,
    -0.39177261675615439165231486172e2, -0.14972683625798562581422125276e3]
#: the DOP853 tables (stage matrix incl. the dense-output stages, weights, error weights of
#: the 3rd- and 5th-order estimators, dense-output coefficients)
DOP853_A, DOP853_B, DOP853_BHH, DOP853_ER, DOP853_DD = _A, _B, _BHH, _ER, _DD
_SAFE, _FAC1, _FAC2 = 0.9, 0.333, 6.0
_EPS = np.finfo(float).eps


def _n_substeps(dt: float, h: float) -> int:
    return max(1, math.ceil(dt / h - 1e-9))


def _check_times(t_eval: np.ndarray, t_first: float) -> bool:
    return bool(np.all(np.isfinite(t_eval)) and (t_eval.size == 0 or t_eval[0] >= t_first)
                and np.all(np.diff(t_eval) >= 0))


# ---- events: port of f2bp_common.c (ev_g, ev_counts, ev_root, f2bp_events_step) ----------------


@dataclass
class Hit:
    """An event found: time, index of the event, crossing direction, state there."""

    t: float
    index: int
    direction: int
    y: np.ndarray = field(repr=False)


def event_g(ev, t: float, y: np.ndarray) -> float:
    """g of an event (objects with ``kind``, ``value``, ``normal``): separation |Gamma| - value,
    radial velocity Gamma . P, half-plane normal . (R1 Gamma), time t - value."""
    if ev.kind == "separation":
        g = y[GAMMA]
        return math.sqrt(float(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])) - ev.value
    if ev.kind == "radial_velocity":
        g, pp = y[GAMMA], y[P_BLOCK]
        return float(g[0] * pp[0] + g[1] * pp[1] + g[2] * pp[2])
    if ev.kind == "half_plane":
        return _dot3(ev.normal, _r_inertial(y))
    return t - ev.value


def _r_inertial(y: np.ndarray) -> list[float]:
    """r = R1 Gamma, summed left to right as ``f2bp_mv3``."""
    a, g = y[R1], y[GAMMA]
    return [float(a[3 * i] * g[0] + a[3 * i + 1] * g[1] + a[3 * i + 2] * g[2]) for i in range(3)]


def _dot3(u, v) -> float:
    return float(u[0] * v[0] + u[1] * v[1] + u[2] * v[2])


def _event_counts(ev, y: np.ndarray) -> bool:
    if ev.kind != "half_plane":
        return True
    return _dot3(ev.inplane, _r_inertial(y)) > 0.0


def _event_root(ev, d: int, a: float, fa: float, b: float, fb: float, interp) -> float:
    """Illinois regula falsi on g(t, y(t)) in [a, b] (g(a) = fa before the crossing, g(b) = fb
    after it; ``d`` = +1 rising: fa < 0 <= fb, -1 falling: fa > 0 >= fb), bisection when the
    bracket does not halve in two iterations; the end of the final bracket on the
    after-crossing side (g >= 0 rising, g <= 0 falling), as ``ev_root`` in f2bp_common.c."""
    side = slow = 0
    width = b - a
    if ev.kind == "time":
        return ev.value
    for _ in range(200):
        if not (b - a > 4.0 * _EPS * max(abs(a), abs(b))):
            break
        if slow >= 2:
            c = a + 0.5 * (b - a)
            slow = 0
        else:
            c = b - fb * ((b - a) / (fb - fa))
            if not (a < c < b):
                c = a + 0.5 * (b - a)
        fc = event_g(ev, c, interp(c))
        if (fc >= 0.0) if d > 0 else (fc <= 0.0):  # after the crossing
            b, fb = c, fc
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = c, fc
            if side == -1:
                fb *= 0.5
            side = -1
        if b - a > 0.5 * width:
            slow += 1
        else:
            slow = 0
            width = b - a
    return b


def crossing(ga: float, gb: float) -> int:
    """The crossing of g over a step from g(ta) = ga to g(tb) = gb, as ``f2bp_events_step``:
    +1 rising (ga < 0 <= gb), -1 falling (ga > 0 >= gb), 0 none (a root exactly at ta, e.g.
    at the start of a run, is not a crossing)."""
    if ga < 0.0 and gb >= 0.0:
        return 1
    if ga > 0.0 and gb <= 0.0:
        return -1
    return 0


def events_step(events, ta: float, ya: np.ndarray, tb: float, yb: np.ndarray, mem, prepare,
                interp) -> tuple[list[Hit], int]:
    """The hits of the accepted step [ta, tb] in time order, cut after the first terminal one,
    and the position of that one (-1: none).  ``mem`` = (index, t, side) of the event that
    stopped the run at t, or None: when t == ta that event's g counts as 0 at ta, whatever it
    evaluates to (the root just fired is not found again); ``prepare()`` is called before the
    first root search."""
    hits: list[Hit] = []
    prepared = False
    for e, ev in enumerate(events):
        ga, gb = event_g(ev, ta, ya), event_g(ev, tb, yb)
        if mem is not None and mem[0] == e and mem[1] == ta:
            ga = 0.0  # the root just fired by a terminal event: neither side
        d = crossing(ga, gb)
        if d == 0 or (ev.direction != 0 and ev.direction != d):
            continue
        if not prepared and prepare is not None:
            prepare()
        prepared = True
        t_ev = _event_root(ev, d, ta, ga, tb, gb, interp)
        y = interp(t_ev)
        if not _event_counts(ev, y):
            continue
        hits.append(Hit(t_ev, e, d, y))
    hits.sort(key=lambda h: h.t)  # stable: ties keep the order of the events
    for i, h in enumerate(hits):
        if events[h.index].terminal:
            return hits[: i + 1], i
    return hits, -1


def _check_events(events, dim: int) -> list:
    events = list(events)
    for ev in events:
        need = NSTATE_ATTITUDE if ev.kind == "half_plane" else NSTATE
        if ev.kind != "time" and dim < need:
            raise ValueError(f"event {ev.kind!r} needs a state of {need} entries, got {dim}")
    return events


class PyDop853:
    """NumPy port of the C DOP853 (``f(y) -> ydot``), plain double arithmetic (the C's
    ``precision="plain"``, its default for rtol >= 1e-13), with the C's events."""

    def __init__(self, f, y0, t0: float, *, rtol: float, atol: float, t_end: float,
                 h0: float = 0.0, hmax: float = 0.0, events=()) -> None:
        self.f = f
        self.y = np.array(y0, dtype=np.float64)
        self.dim = self.y.size
        self.events = _check_events(events, self.dim)
        self.hits: list[Hit] = []
        self.mem = None
        self.t = float(t0)
        self.t_old = self.t
        self.h = 0.0
        self.h_old = 0.0
        self.h0 = h0 or 0.0
        self.hmax = hmax if hmax and hmax > 0 else math.inf
        self.t_end = t_end
        self.rtol = rtol
        self.atol = np.array(atol, dtype=np.float64) if np.ndim(atol) > 0 else float(atol)
        self.k = np.zeros((16, self.dim))
        self.rc = np.zeros((8, self.dim))
        self.started = self.reject = self.dense = self.nonfin = False
        self.stats = StepStats(t=self.t)

    def current(self) -> tuple[float, np.ndarray]:
        return self.t, self.y.copy()

    def take_events(self) -> list[Hit]:
        hits, self.hits = self.hits, []
        return hits

    def _hinit(self) -> float:
        y, f0, rtol, atol = self.y, self.k[0], self.rtol, self.atol
        sk = atol + rtol * np.abs(y)
        dnf = float(np.sum((f0 / sk) ** 2))
        dny = float(np.sum((y / sk) ** 2))
        h = 1.0e-6 if (dnf <= 1e-10 or dny <= 1e-10) else math.sqrt(dny / dnf) * 0.01
        h = min(h, self.hmax)
        f1 = self.f(y + h * f0)
        self.stats.nfev += 1
        with np.errstate(all="ignore"):
            der2 = math.sqrt(float(np.sum(((f1 - f0) / sk) ** 2))) / h
        der12 = max(abs(der2), math.sqrt(dnf)) if math.isfinite(der2) else math.sqrt(dnf)
        h1 = max(1.0e-6, abs(h) * 1.0e-3) if not der12 > 1e-15 else (0.01 / der12) ** (1 / 8)
        return min(100 * abs(h), h1, self.hmax)

    def _dense(self, te: float, t_old: float | None = None, h: float | None = None) -> np.ndarray:
        s = (te - (self.t_old if t_old is None else t_old)) / (self.h_old if h is None else h)
        s1 = 1.0 - s
        r = self.rc
        return r[0] + s * (r[1] + s1 * (r[2] + s * (r[3] + s1 * (r[4] + s * (
            r[5] + s1 * (r[6] + s * r[7]))))))

    def advance(self, t_eval, yout: np.ndarray, step_limit: int = 0) -> int:
        st = self.stats
        t_eval = np.asarray(t_eval, dtype=np.float64)
        status = self._advance(t_eval, yout, step_limit, st)
        st.t = self.t
        st.status = status
        return status

    def _advance(self, t_eval, yout, step_limit, st) -> int:
        f, k, n = self.f, self.k, self.dim
        if (not _check_times(t_eval, self.t_old if self.dense else self.t)
                or (t_eval.size and t_eval[-1] > self.t_end)):
            return BAD_INPUT
        if not self.started:
            k[0] = f(self.y)
            st.nfev += 1
            if not (np.all(np.isfinite(self.y)) and np.all(np.isfinite(k[0]))):
                return NONFINITE
            self.h = min(self.h0, self.hmax) if self.h0 > 0 else self._hinit()
            self.started = True
        i = 0
        with np.errstate(all="ignore"):
            while i < t_eval.size:
                te = float(t_eval[i])
                while te > self.t:
                    if step_limit and st.nsteps >= step_limit:
                        return MAX_STEPS
                    h, t, y = self.h, self.t, self.y
                    if 0.1 * abs(h) <= abs(t) * _EPS or not h > 0:
                        return NONFINITE if self.nonfin else STEP_TOO_SMALL
                    last = False
                    if t + 1.01 * h >= self.t_end:
                        h = self.t_end - t
                        last = True
                    st.nsteps += 1
                    for s in range(1, 12):
                        k[s] = f(y + h * (_A[s, :s] @ k[:s]))
                    st.nfev += 11
                    kb = _B @ k[:12]
                    ynew = y + h * kb
                    sk = self.atol + self.rtol * np.maximum(np.abs(y), np.abs(ynew))
                    e3 = kb - _BHH[0] * k[0] - _BHH[1] * k[8] - _BHH[2] * k[11]
                    e5 = _ER @ k[:12]
                    err2 = float(np.sum((e3 / sk) ** 2))
                    err = float(np.sum((e5 / sk) ** 2))
                    deno = err + 0.01 * err2
                    if deno <= 0.0:
                        deno = 1.0
                    err = abs(h) * err * math.sqrt(1.0 / (n * deno))
                    if not math.isfinite(err):
                        self.nonfin = self.reject = True
                        st.nreject += 1
                        self.h = 0.1 * h
                        continue
                    fac11 = err ** 0.125
                    fac = max(1.0 / _FAC2, min(1.0 / _FAC1, fac11 / _SAFE))
                    hnew = h / fac
                    if err <= 1.0:
                        t_new = self.t_end if last else t + h
                        st.naccept += 1
                        kn = f(ynew)
                        st.nfev += 1
                        if not (np.all(np.isfinite(ynew)) and np.all(np.isfinite(kn))):
                            self.h = h
                            return NONFINITE
                        k[12] = kn
                        want_dense = te <= t_new

                        def build_dense(y=y, ynew=ynew, h=h, kn=kn):
                            rc = self.rc
                            ydiff = ynew - y
                            bspl = h * k[0] - ydiff
                            rc[0] = y
                            rc[1] = ydiff
                            rc[2] = bspl
                            rc[3] = ydiff - h * kn - bspl
                            rc[4:8] = _DD[:, :12] @ k[:12]
                            for s in range(13, 16):
                                k[s] = f(y + h * (_A[s, :s] @ k[:s]))
                            st.nfev += 3
                            rc[4:8] = h * (rc[4:8] + _DD[:, 12:] @ k[12:])

                        if want_dense:
                            build_dense()
                        hit = None
                        if self.events:
                            found, pos = events_step(
                                self.events, t, y, t_new, ynew, self.mem,
                                None if want_dense else build_dense,
                                lambda tt, t=t, h=h: self._dense(tt, t, h))
                            self.mem = None
                            self.hits.extend(found)
                            hit = found[pos] if pos >= 0 else None
                        self.t_old, self.h_old, self.t = t, h, t_new
                        self.y = ynew
                        k[0] = kn
                        self.dense = want_dense
                        hnew = min(hnew, self.hmax)
                        if self.reject:
                            hnew = min(abs(hnew), abs(h))
                        self.reject = self.nonfin = False
                        self.h = hnew
                        if hit is not None:  # terminal: the outputs up to it, then the event
                            while i < t_eval.size and t_eval[i] <= hit.t:
                                te_i = float(t_eval[i])
                                yout[i] = self.y if te_i == self.t else self._dense(te_i)
                                st.nout += 1
                                i += 1
                            self.t, self.y = hit.t, hit.y.copy()
                            self.t_old = self.t
                            self.dense = False
                            self.mem = (hit.index, self.t, hit.direction)
                            k[0] = f(self.y)  # first-same-as-last: f at the new state
                            st.nfev += 1
                            ok = np.all(np.isfinite(self.y)) and np.all(np.isfinite(k[0]))
                            return EVENT if ok else NONFINITE
                    else:
                        self.h = h / min(1.0 / _FAC1, fac11 / _SAFE)
                        self.reject = True
                        st.nreject += 1
                if te == self.t:
                    yout[i] = self.y
                elif self.dense and te >= self.t_old:
                    yout[i] = self._dense(te)
                else:
                    return BAD_INPUT
                st.nout += 1
                i += 1
        return SUCCESS


class PyRK4:
    """NumPy port of the C RK4 (``f(y) -> ydot``): the fixed-step grid driver of
    f2bp_common.c (the step grid of an output interval survives the end of a call) with the
    C's events, located by bisection-style Illinois on re-steps from the step's start state."""

    def __init__(self, f, y0, t0: float, *, h: float, events=()) -> None:
        self.f = f
        self.y = np.array(y0, dtype=np.float64)
        self.dim = self.y.size
        self.t = float(t0)
        self.hstep = h
        self.events = _check_events(events, self.dim)
        self.hits: list[Hit] = []
        self.mem = None
        self.grid = None  # [ts, te, dt, k, q] of the output interval being stepped
        self.stats = StepStats(t=self.t)

    def current(self) -> tuple[float, np.ndarray]:
        return self.t, self.y.copy()

    def take_events(self) -> list[Hit]:
        hits, self.hits = self.hits, []
        return hits

    def advance(self, t_eval, yout: np.ndarray, step_limit: int = 0) -> int:
        st = self.stats
        status = self._advance(np.asarray(t_eval, dtype=np.float64), yout, step_limit, st)
        st.t = self.t
        st.status = status
        return status

    def _from(self, y: np.ndarray, dt: float) -> np.ndarray:
        f = self.f
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        self.stats.nfev += 4
        return y + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)

    def _advance(self, t_eval, yout, step_limit, st) -> int:
        if not (self.hstep > 0 and math.isfinite(self.hstep)) or not _check_times(t_eval, self.t):
            return BAD_INPUT
        n = t_eval.size
        i = 0
        with np.errstate(all="ignore"):
            while i < n:
                te = float(t_eval[i])
                if self.grid is not None and self.grid[1] != te:
                    self.grid = None  # not the interval being stepped: start afresh
                if self.grid is None and te > self.t:
                    k = _n_substeps(te - self.t, self.hstep)
                    self.grid = [self.t, te, (te - self.t) / k, k, 0]
                if self.grid is not None:
                    ts, _, dt, k, q = self.grid
                    while q < k:
                        if step_limit and st.nsteps >= step_limit:
                            return MAX_STEPS
                        ta, ya = self.t, self.y
                        yn = self._from(ya, dt)
                        st.nsteps += 1
                        st.naccept += 1
                        if not np.all(np.isfinite(yn)):
                            return NONFINITE
                        self.y = yn
                        q += 1
                        self.grid[4] = q
                        self.t = te if q == k else ts + q * dt
                        if self.events:
                            found, pos = events_step(
                                self.events, ta, ya, self.t, self.y, self.mem, None,
                                lambda tt, ta=ta, ya=ya: self._from(ya, tt - ta))
                            self.mem = None
                            self.hits.extend(found)
                            if pos >= 0:  # terminal: land on the event, outputs up to it
                                hit = found[pos]
                                self.y = self._from(ya, hit.t - ta)
                                self.t = hit.t
                                self.mem = (hit.index, hit.t, hit.direction)
                                self.grid = None
                                while i < n and t_eval[i] <= self.t:
                                    yout[i] = self.y
                                    st.nout += 1
                                    i += 1
                                return EVENT
                    self.grid = None
                yout[i] = self.y
                st.nout += 1
                i += 1
        return SUCCESS


def sym3_eigen(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Port of f2bp_sym3_eigen: cyclic Jacobi, A = Q diag(d) Q^T, det Q = +1."""
    a = np.array(A, dtype=np.float64).reshape(3, 3).copy()
    a = 0.5 * (a + a.T)
    v = np.eye(3)
    for _ in range(60):
        if a[0, 1] == 0.0 and a[0, 2] == 0.0 and a[1, 2] == 0.0:
            break
        for pp, qq in ((0, 1), (0, 2), (1, 2)):
            apq, app, aqq = a[pp, qq], a[pp, pp], a[qq, qq]
            if apq == 0.0:
                continue
            if abs(apq) <= 1e-18 * (abs(app) + abs(aqq)):
                a[pp, qq] = a[qq, pp] = 0.0
                continue
            theta = (aqq - app) / (2.0 * apq)
            if abs(theta) > 1e150:
                tt = 0.5 / theta
            else:
                tt = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1))
            c = 1.0 / math.sqrt(tt * tt + 1.0)
            s = tt * c
            J = np.eye(3)
            J[pp, pp] = J[qq, qq] = c
            J[pp, qq] = s
            J[qq, pp] = -s
            a = J.T @ a @ J
            a[pp, qq] = a[qq, pp] = 0.0
            v = v @ J
    if np.linalg.det(v) < 0:
        v[:, 2] = -v[:, 2]
    return np.diag(a).copy(), v


def _reorth(B: np.ndarray) -> np.ndarray:
    """One Newton-Schulz step B (3 I - B^T B) / 2 (a round-off-size correction)."""
    return B + 0.5 * (B @ (np.eye(3) - B.T @ B))


class PySplitting:
    """NumPy port of the C splitting (``potential(z) -> 19 values``); rows z (21) + R1 (9).
    The fixed-step grid driver and the events as :class:`PyRK4` (re-steps restart from the
    inertial state saved at the step's start)."""

    dim = 30

    def __init__(self, potential, p, z0, t0: float, *, h: float, order: int = 2,
                 R1_0=None, events=()) -> None:
        p = np.asarray(p, dtype=np.float64)
        z0 = np.asarray(z0, dtype=np.float64)
        self.pot = potential
        self.events = _check_events(events, self.dim)
        self.hits: list[Hit] = []
        self.mem = None
        self.grid = None
        self.t = float(t0)
        self.hstep, self.order = h, order
        self.D1, self.Q1 = sym3_eigen(p[P_I1])
        self.D2, self.Q2 = sym3_eigen(p[P_I2])
        if not (np.all(self.D1 > 0) and np.all(self.D2 > 0) and p[1] > 0 and p[2] > 0):
            raise ValueError("splitting: masses and principal moments must be positive")
        self.m = p[1] * p[2] / (p[1] + p[2])
        R1 = np.eye(3) if R1_0 is None else np.asarray(R1_0, dtype=np.float64).reshape(3, 3)
        R = z0[contract.R].reshape(3, 3)
        G, P = z0[contract.GAMMA], z0[contract.P]
        R2 = R1 @ R
        self.r = R1 @ G
        self.pl = R1 @ P
        self.L1 = R1 @ (z0[contract.PI1] - np.cross(G, P))
        self.L2 = R2 @ z0[contract.PI2]
        self.B1 = R1 @ self.Q1
        self.B2 = R2 @ self.Q2
        self.F = None
        self.stats = StepStats(t=self.t)

    def _z(self) -> tuple[np.ndarray, np.ndarray]:
        R1 = self.B1 @ self.Q1.T
        R2 = self.B2 @ self.Q2.T
        G = R1.T @ self.r
        P = R1.T @ self.pl
        z = np.concatenate([(R1.T @ R2).ravel(), R1.T @ self.L1 + np.cross(G, P),
                            R2.T @ self.L2, G, P])
        return z, R1

    def current(self) -> tuple[float, np.ndarray]:
        z, R1 = self._z()
        return self.t, np.concatenate([z, R1.ravel()])

    def _force(self) -> None:
        z, R1 = self._z()
        R2 = R1 @ z[contract.R].reshape(3, 3)
        pot = self.pot(z)
        self.stats.nfev += 1
        dvdg = pot[DV_DGAMMA]
        self.F = (-(R1 @ dvdg), R1 @ (pot[PI1_V] + np.cross(z[contract.GAMMA], dvdg)),
                  R2 @ pot[PI2_V])

    def _kick(self, tau: float) -> None:
        fp, f1, f2 = self.F
        self.pl = self.pl + tau * fp
        self.L1 = self.L1 + tau * f1
        self.L2 = self.L2 + tau * f2

    @staticmethod
    def _rotor(B: np.ndarray, L: np.ndarray, D: np.ndarray, tau: float) -> np.ndarray:
        B = B.copy()
        for kax, frac in ((0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)):
            a, b = (kax + 1) % 3, (kax + 2) % 3
            lam = B[0, kax] * L[0] + B[1, kax] * L[1] + B[2, kax] * L[2]
            theta = frac * tau * lam / D[kax]
            c, s = math.cos(theta), math.sin(theta)
            ba, bb = B[:, a].copy(), B[:, b].copy()
            B[:, a] = c * ba + s * bb
            B[:, b] = -s * ba + c * bb
        return B

    def _s2(self, tau: float) -> None:
        if self.F is None:
            self._force()
        self._kick(0.5 * tau)
        self.B1 = self._rotor(self.B1, self.L1, self.D1, tau)
        self.B2 = self._rotor(self.B2, self.L2, self.D2, tau)
        self.r = self.r + (tau / self.m) * self.pl
        self._force()
        self._kick(0.5 * tau)

    def _state(self):
        return (self.B1, self.B2, self.L1, self.L2, self.r, self.pl, self.F)

    def _set_state(self, state) -> None:
        (self.B1, self.B2, self.L1, self.L2, self.r, self.pl, self.F) = state

    def take_events(self) -> list[Hit]:
        hits, self.hits = self.hits, []
        return hits

    def _row(self) -> np.ndarray:
        z, R1 = self._z()
        return np.concatenate([z, R1.ravel()])

    def _compose(self, dt: float) -> None:
        """One step of size dt: Strang or Yoshida's triple jump, then the re-orthogonalisation."""
        if self.order == 2:
            self._s2(dt)
        else:
            w1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
            w0 = 1.0 - 2.0 * w1
            self._s2(w1 * dt)
            self._s2(w0 * dt)
            self._s2(w1 * dt)
        self.B1 = _reorth(self.B1)
        self.B2 = _reorth(self.B2)

    def _restep(self, start, s: float) -> np.ndarray:
        """The row at the step's start state advanced by s (the current state kept)."""
        keep = self._state()
        self._set_state(start)
        self._compose(s)
        row = self._row()
        self._set_state(keep)
        return row

    def advance(self, t_eval, yout: np.ndarray, step_limit: int = 0) -> int:
        st = self.stats
        status = self._advance(np.asarray(t_eval, dtype=np.float64), yout, step_limit, st)
        st.t = self.t
        st.status = status
        return status

    def _advance(self, t_eval, yout, step_limit, st) -> int:
        h = self.hstep
        if (not (h > 0 and math.isfinite(h)) or self.order not in (2, 4)
                or not _check_times(t_eval, self.t)):
            return BAD_INPUT
        n = t_eval.size
        i = 0
        with np.errstate(all="ignore"):
            while i < n:
                te = float(t_eval[i])
                if self.grid is not None and self.grid[1] != te:
                    self.grid = None
                if self.grid is None and te > self.t:
                    k = _n_substeps(te - self.t, h)
                    self.grid = [self.t, te, (te - self.t) / k, k, 0]
                if self.grid is not None:
                    ts, _, dt, k, q = self.grid
                    while q < k:
                        if step_limit and st.nsteps >= step_limit:
                            return MAX_STEPS
                        ta = self.t
                        ya = self._row() if self.events else None
                        backup = self._state()
                        self._compose(dt)
                        st.nsteps += 1
                        st.naccept += 1
                        vals = [self.B1, self.B2, self.L1, self.L2, self.r, self.pl, *self.F]
                        if not all(np.all(np.isfinite(v)) for v in vals):
                            self._set_state(backup)
                            self.F = None
                            return NONFINITE
                        q += 1
                        self.grid[4] = q
                        self.t = te if q == k else ts + q * dt
                        if self.events:
                            found, pos = events_step(
                                self.events, ta, ya, self.t, self._row(), self.mem, None,
                                lambda tt, ta=ta, b=backup: self._restep(b, tt - ta))
                            self.mem = None
                            self.hits.extend(found)
                            if pos >= 0:  # terminal: land on the event, outputs up to it
                                hit = found[pos]
                                self._set_state(backup)
                                self._compose(hit.t - ta)
                                self.t = hit.t
                                self.mem = (hit.index, hit.t, hit.direction)
                                self.grid = None
                                while i < n and t_eval[i] <= self.t:
                                    yout[i] = self._row()
                                    st.nout += 1
                                    i += 1
                                return EVENT
                    self.grid = None
                yout[i] = self._row()
                st.nout += 1
                i += 1
        return SUCCESS
