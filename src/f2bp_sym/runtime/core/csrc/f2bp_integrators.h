/*
 * f2bp_integrators.h -- time steppers of the f2bp-sym runtime (C99, C standard library only).
 *
 * Every stepper is generic over a right-hand side
 *
 *     void f(const double *y, const double *p, double *out);     (autonomous: no t argument)
 *
 * and a state dimension n, so the 21-dimensional reduced F2BP state and augmented systems
 * (z plus the 9 entries of R1, n = 30) are integrated by the same code.  The stepping loop
 * runs in C: the caller (Python via ctypes) asks for a chunk of output times per call.
 * One method per source file (f2bp_dop853.c, f2bp_gbs.c, f2bp_rk4.c, f2bp_splitting.c,
 * f2bp_taylor.c; the
 * batched driver over many states in f2bp_batch.c; shared
 * helpers in f2bp_common.c / f2bp_internal.h, f2bp_sym3_eigen in f2bp_linalg.c).  Each stepper
 * keeps its whole state in a caller-owned work buffer of *_work_size doubles (a typed state
 * struct at its head, the n-vectors after it).
 *
 * Conventions shared by all steppers
 *   - outputs: the state at t_eval[i] is written to yout[i*n .. i*n+n-1] for i < nout,
 *     t_eval sorted ascending; time runs forward only;
 *   - statistics are cumulative: a stepper adds to *stats, so one stats struct follows a run
 *     over many calls; stats->nout counts the outputs written (also cumulative: a caller that
 *     passes yout = start of the next unwritten row and the remaining t_eval can resume after
 *     any return); stats->t is the time reached (end of the last accepted step);
 *   - opt->max_steps bounds the cumulative stats->nsteps: a caller can run in step budgets
 *     (status F2BP_STATUS_MAX_STEPS) and call again with the remaining outputs to continue;
 *   - non-finite values stop the run (F2BP_STATUS_NONFINITE) at the last finite state;
 *   - events (opt->events, see below) are checked after every accepted step;
 *   - return value = stats->status (F2BP_STATUS_*).
 *
 * Events.  Kinds (g(t, y), state offsets from f2bp_contract.h):
 *   F2BP_EVENT_SEPARATION       g = |Gamma| - value                   (n >= F2BP_NSTATE)
 *   F2BP_EVENT_RADIAL_VELOCITY  g = Gamma . P = m |Gamma| d|Gamma|/dt  (n >= F2BP_NSTATE):
 *                               rising at periapsis, falling at apoapsis
 *   F2BP_EVENT_HALF_PLANE       g = normal . r, r = R1 Gamma (R1 = y[F2BP_R1_OFFSET..], row-major;
 *                               n >= F2BP_NSTATE_ATTITUDE), counted only where inplane . r > 0
 *   F2BP_EVENT_TIME             g = t - value
 * A crossing in an accepted step [ta, tb] is a rise (g(ta) < 0 <= g(tb)) or a fall
 * (g(ta) > 0 >= g(tb)); a root exactly at the start of a run is not one.  direction +1 keeps
 * the rising crossings, -1 the falling ones, 0 both.
 * The root is located on the method's interpolant (dop853: its 7th-order dense output; gbs:
 * its dense output, built for the step when needed without changing the step; rk4 and
 * splitting: re-stepping from the step's start state) to ~4 eps |t|.  Each hit is written to
 * opt->hits[stats->nhits] with the state at its time in opt->hit_y[stats->nhits * dim ..]
 * (dim = n; 30 for the splitting) and stats->nhits is incremented; before a step, when fewer
 * than nevents slots are free, the run returns F2BP_STATUS_EVENT so that the caller drains
 * the buffer (copies the hits, sets nhits = 0) and calls again (no hit is lost or repeated).
 * A terminal hit stops the run at its time t_ev: the state becomes (t_ev, y(t_ev)) (dop853
 * and gbs evaluate f there afresh), the outputs with t_eval <= t_ev are written, and the
 * status is F2BP_STATUS_EVENT; a resumed run does not fire the same root again.  Events
 * never change the steps taken (non-terminal ones only cost the root location).
 */
#ifndef F2BP_INTEGRATORS_H
#define F2BP_INTEGRATORS_H

#include "f2bp_contract.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef void (*f2bp_rhs_fn)(const double *z, const double *p, double *out);

/* status codes F2BP_STATUS_* (SUCCESS, MAX_STEPS, NONFINITE, STEP_TOO_SMALL, BAD_INPUT, EVENT;
 * COLLISION is reserved and no longer returned), event kinds F2BP_EVENT_* and the state
 * offsets F2BP_*_OFFSET: printed from f2bp_sym/contract.py */
typedef struct f2bp_stats {
    long nfev;    /* right-hand side (splitting: potential) evaluations, cumulative */
    long nsteps;  /* attempted steps, cumulative */
    long naccept; /* accepted steps, cumulative */
    long nreject; /* rejected steps, cumulative (dop853 and gbs) */
    long nout;    /* outputs written, cumulative */
    double t;     /* time reached */
    int status;   /* F2BP_STATUS_* of the last call */
    long nhits;   /* event hits in opt->hits (the caller drains them and resets nhits to 0) */
} f2bp_stats;

/* An event function g(t, y) watched after every accepted step (see "Events" below). */
typedef struct f2bp_event {
    int kind;          /* F2BP_EVENT_* */
    int direction;     /* +1: rising crossings only (g from < 0 to >= 0), -1 falling, 0 both */
    int terminal;      /* 1: stop the run at the event (status F2BP_STATUS_EVENT) */
    double value;      /* separation: the radius; time: the time */
    double normal[3];  /* half_plane: normal of the plane (inertial frame) */
    double inplane[3]; /* half_plane: direction in the plane that selects the half-plane */
} f2bp_event;

/* A located event: the time, the index of the event in opt->events and the direction of the
 * crossing; the state at t is in opt->hit_y[(hit number) * dim ..]. */
typedef struct f2bp_event_hit {
    double t;
    long index;
    int direction;
} f2bp_event_hit;

typedef struct f2bp_options {
    double rtol;     /* dop853, gbs: relative tolerance */
    double atol;     /* dop853, gbs: absolute tolerance */
    double h;        /* rk4 / splitting: largest step; dop853, gbs: initial step (0 = automatic) */
    double hmax;     /* dop853, gbs: largest step (0 = no limit) */
    double t_end;    /* dop853, gbs: steps never go beyond t_end (the last output time) */
    long max_steps;  /* limit on the cumulative stats->nsteps (0 = no limit) */
    int order;       /* splitting: 2 (Strang) or 4 (Yoshida triple jump) */
    const double *atol_vec; /* dop853, gbs: per-component absolute tolerances (n), NULL = atol */
    const unsigned char *error_mask; /* dop853, gbs: n flags, 1 = the component enters the error
                                      * norm; NULL = all components */
    const f2bp_event *events; /* nevents events (NULL when nevents = 0) */
    long nevents;
    f2bp_event_hit *hits;     /* caller-owned buffer of max_hits hits (>= nevents) */
    double *hit_y;            /* max_hits * dim doubles: the state at each hit */
    long max_hits;
} f2bp_options;

/* ---- DOP853: Dormand-Prince 8(5,3), Hairer-Norsett-Wanner step control, 7th-order dense output.
 * work is caller-owned, f2bp_dop853_work_size(n) doubles, and carries the integrator state
 * (current t, y, f(y), next step size, dense output of the last step) from one call to the
 * next.  f2bp_dop853_init sets t0, y0; the following calls of f2bp_dop853_run continue the
 * integration.  The current time and state are read with f2bp_dop853_current. */
long f2bp_dop853_work_size(long n);
int f2bp_dop853_init(double *work, long n, double t0, const double *y0);
int f2bp_dop853_run(double *work, f2bp_rhs_fn f, const double *p, long n,
                    const double *t_eval, long nout, double *yout,
                    const f2bp_options *opt, f2bp_stats *stats);
void f2bp_dop853_current(const double *work, long n, double *t, double *y);

/* Precision of the DOP853 arithmetic (the method, its step control and its RHS calls are the
 * same in every mode):
 *   F2BP_DOP853_PLAIN        double arithmetic with the tableau rounded to double;
 *   F2BP_DOP853_COMPENSATED  the stage sums and the solution in increment form (differences
 *                            k_j - k_0) with the tableau as hi + lo double pairs, y and t
 *                            carried with their rounding errors (double-double, TwoSum): removes
 *                            the round-off drift that limits long runs at rtol <= 1e-14;
 *   F2BP_DOP853_AUTO         (default) compensated when rtol < F2BP_DOP853_COMPENSATED_RTOL,
 *                            else plain.
 * f2bp_dop853_set_precision is called after f2bp_dop853_init and before the first run;
 * returns F2BP_STATUS_BAD_INPUT for an unknown mode or once the run has started. */
#define F2BP_DOP853_AUTO 0
#define F2BP_DOP853_PLAIN 1
#define F2BP_DOP853_COMPENSATED 2
#define F2BP_DOP853_COMPENSATED_RTOL 1e-13
int f2bp_dop853_set_precision(double *work, int mode);

/* ---- GBS: Gragg-Bulirsch-Stoer extrapolation (HNW Sec. II.9): Gragg's explicit midpoint rule
 * with n_j substeps (sequences below; default Romberg 2, 4, 8, 16, ...), Aitken-Neville
 * extrapolation in h^2 over up to
 * F2BP_GBS_KMAX rows (order 2 k for column k), adaptive order and step size (rtol, atol or
 * atol_vec, h = initial step or 0, hmax, t_end as for DOP853), y and t carried with their
 * rounding errors (TwoSum), dense output of degree <= 7 from midpoint derivatives (no extra
 * evaluations; built only for steps that contain an output time; when its error estimate is
 * above the tolerance such a step is shortened or ends on the output time; with the odex
 * sequence: Hairer & Ostermann's dense output on every step instead, see below).  Work:
 * f2bp_gbs_work_size(n) doubles holding the whole integrator state between calls (results do
 * not depend on where calls end).  opt->error_mask (dop853 and gbs): the error norms (steps,
 * start-up step, gbs's dense-output estimate) run over the flagged components only, so a
 * longer state (e.g. with variational equations) can be integrated with error control on
 * its physical blocks; NULL = all components. */
#define F2BP_GBS_KMAX 10
long f2bp_gbs_work_size(long n);
int f2bp_gbs_init(double *work, long n, double t0, const double *y0);
int f2bp_gbs_run(double *work, f2bp_rhs_fn f, const double *p, long n,
                 const double *t_eval, long nout, double *yout,
                 const f2bp_options *opt, f2bp_stats *stats);
void f2bp_gbs_current(const double *work, long n, double *t, double *y);
/* step-number sequence, set after f2bp_gbs_init and before the first run (BAD_INPUT otherwise):
 * harmonic 2, 4, 6, 8, ..., Bulirsch 2, 4, 6, 8, 12, 16, 24, ..., Romberg 2, 4, 8, ... (default),
 * odex 2, 6, 10, 14, ... (n_j = 4 j - 2, odd midpoints: the Hairer-Ostermann dense output of
 * degree 2 kc (column kc) on every step, its error estimate in the step-size control, so the
 * steps do not depend on the output times; HNW II.9 "Dense output").
 * The harmonic sequence is cheapest per order, but its extrapolation weights amplify round-off
 * (sum |weights| = 256 for 9 rows, vs 8 for Bulirsch and 2 for Romberg): below rtol ~ 1e-15 its
 * error estimates hit that noise and the steps collapse. */
#define F2BP_GBS_SEQ_HARMONIC 0
#define F2BP_GBS_SEQ_BULIRSCH 1
#define F2BP_GBS_SEQ_ROMBERG 2
#define F2BP_GBS_SEQ_ODEX 3
int f2bp_gbs_set_sequence(double *work, int seq);
/* One extrapolated step T_kk (rows 1..k of sequence seq, no error control) from y with step H,
 * autonomous f; work: f2bp_gbs_step_work_size(n, k) doubles; *nfev is incremented by the
 * evaluations made.  BAD_INPUT for k outside 1..rows of seq or H <= 0; NONFINITE if the result
 * is not finite.  The order of T_kk is 2k (HNW I, Theorem II.9.1): for tests of the tableau. */
long f2bp_gbs_step_work_size(long n, int k);
int f2bp_gbs_step(f2bp_rhs_fn f, const double *p, long n, const double *y, double H, int k,
                  int seq, double *work, double *yout, long *nfev);
/* One odex-sequence step (rows 1..k, no error control) from y over H and its dense output at
 * theta in [0, 1] (the interpolant f2bp_gbs_run builds with that sequence): for tests of the
 * interpolant's order.  BAD_INPUT for k outside 1..10, H <= 0 or theta outside [0, 1]. */
long f2bp_gbs_dense_step_work_size(long n, int k);
int f2bp_gbs_dense_step(f2bp_rhs_fn f, const double *p, long n, const double *y, double H, int k,
                        double theta, double *work, double *yout, long *nfev);

/* ---- RK4: classical fixed-step Runge-Kutta.  From the time t_a where an output interval starts
 * (t0 or the previous output time) to t_eval[i] the stepper takes
 * k = max(1, ceil((t_eval[i] - t_a) / h - 1e-9)) equal steps of (t_eval[i] - t_a) / k, so the
 * step never exceeds h (beyond a relative 1e-9) and every output is a grid point; with t_eval on
 * a grid of multiples of h all steps are h.
 * f2bp_rk4_init / f2bp_rk4_run keep the state and the step grid of the current interval in
 * work (f2bp_rk4_work_size(n) doubles): a run stopped by its step budget inside an interval
 * resumes on the same grid, so the results do not depend on where calls end. */
long f2bp_rk4_work_size(long n);
int f2bp_rk4_init(double *work, long n, double t0, const double *y0);
int f2bp_rk4_run(double *work, f2bp_rhs_fn f, const double *p, long n,
                 const double *t_eval, long nout, double *yout,
                 const f2bp_options *opt, f2bp_stats *stats);
void f2bp_rk4_current(const double *work, long n, double *t, double *y);

/* ---- Lie-group splitting for the F2BP (21-dim state z of the architecture contract).
 * potential(z, p, out) returns out[19] = [V, dV/dGamma (3), dV/dR (9), {Pi1,V} (3), {Pi2,V} (3)].
 * The state is kept in inertial variables in work (f2bp_splitting_work_size() doubles):
 *     r = R1 Gamma, pl = R1 P, L1 = R1 (Pi1 - Gamma x P), L2 = R2 Pi2, R1, R2 = R1 R,
 * with R1(t0) = R1_0 (NULL: identity).  H = |pl|^2/(2m) + T_rot1 + T_rot2 + V is split into
 * the exact flows: drift of r, free rotation of each body (principal-axis rotations, symmetric
 * sequence 1,2,3,2,1) and the potential kick; Strang (order 2) or Yoshida (order 4) composition.
 * Step rule for outputs as for RK4 (the grid of the current interval is kept in work, so a resumed
 * run continues on it).  Each output row has 30 entries: z (21) then R1 (9, row-major). */
long f2bp_splitting_work_size(void);
int f2bp_splitting_init(double *work, const double *z0, const double *R1_0, const double *p,
                        double t0);
int f2bp_splitting_run(double *work, f2bp_rhs_fn potential, const double *p,
                       const double *t_eval, long nout, double *yout,
                       const f2bp_options *opt, f2bp_stats *stats);
/* current time and state: z (21) followed by R1 (9) */
void f2bp_splitting_current(const double *work, double *t, double *y30);

/* ---- Taylor series (f2bp_taylor.c): Taylor method of order p (>= 2) over a generated
 * Taylor-coefficient function f(order, y, p, work, coef) (f2bp_oN_taylor: coef[k*n + i] =
 * y_i^[k], k = 0..order, with nwork * (order + 1) doubles of its own work, nwork =
 * F2BP_ON_TAYLOR_NWORK).  Step size from the last two coefficient orders with the
 * componentwise scale atol_i + rtol |y_i| over the error mask and Jorba & Zou's safety factor
 * (no rejected steps); y and t carried with their rounding errors (TwoSum); outputs from the
 * step's polynomial (Horner), so outputs never change the steps; steps never go beyond
 * t_end; h (> 0) caps the first step, hmax every step.  No events (BAD_INPUT when
 * opt->nevents != 0).  nfev counts coefficient evaluations (one per step).  Work:
 * f2bp_taylor_work_size(n, order, nwork) doubles (-1 for bad arguments) holding the whole
 * state between calls (results do not depend on where calls end). */
typedef void (*f2bp_taylor_fn)(int order, const double *y, const double *p, double *work,
                               double *coef);
long f2bp_taylor_work_size(long n, int order, long nwork);
int f2bp_taylor_init(double *work, long n, int order, long nwork, double t0, const double *y0);
int f2bp_taylor_run(double *work, f2bp_taylor_fn f, const double *p, long n,
                    const double *t_eval, long nout, double *yout,
                    const f2bp_options *opt, f2bp_stats *stats);
void f2bp_taylor_current(const double *work, long n, double *t, double *y);

/* ---- Batched stepping (f2bp_batch.c): many independent states, one call.
 * The states i = idx[0..nidx-1] of a batch each own a work buffer works[i * wsize ..] of
 * wsize >= f2bp_batch_work_size(method, n) doubles (method F2BP_BATCH_DOP853, _GBS or _RK4;
 * the layout of that method's own work buffer) and their own parameters P[i * p_stride ..]
 * (p_stride = 0: one row shared by all).  f2bp_batch_init starts state i at (t0[i],
 * y0[i * n ..]) and applies `setting` (dop853: the precision mode F2BP_DOP853_*; gbs: the
 * sequence F2BP_GBS_SEQ_*; rk4: ignored), status[i] = the result.  f2bp_batch_current writes
 * the time and state reached to t[i], y[i * n ..].  f2bp_batch_run advances each selected
 * state i through its sorted output times t_eval[i * t_stride + done[i] .. i * t_stride +
 * nout[i] - 1] (t_stride = 0: times shared by all), writing the row of output j to
 * yout[(i * y_rows + j) * n ..], and adds the outputs written to done[i] (so a state stopped
 * early is resumed by calling again); per state it runs the method with *opt except t_end =
 * t_end[i], hmax = hmax[i], max_steps = step_limit[i], atol_vec = opt->atol_vec + i *
 * atol_stride (when opt->atol_vec is set; stride 0 = shared) and, when opt->nevents > 0, the
 * events events[i * nevents ..] with the hit buffer hits[i * max_hits ..], hit_y[i * max_hits *
 * n ..] (max_hits = opt->max_hits; drained by the caller as for a single run); stats[i] is
 * that state's f2bp_stats (status in stats[i].status; BAD_INPUT for inconsistent done / nout).
 * A failing state never stops the others.  Each state takes exactly the steps of the same
 * call sequence on a single stepper: the results are bitwise those of f2bp_*_run.  The
 * functions return F2BP_STATUS_BAD_INPUT for an unknown method, n < 1, a negative stride or
 * a work size too small, else F2BP_STATUS_SUCCESS.
 *
 * f2bp_batch_run_vec is f2bp_batch_run for dop853 with the states advanced in lockstep
 * (f2bp_dop853_lockstep.c): each state keeps its own step size, error control, outputs,
 * events, t_end and step limit, but the stage evaluations of all the states stepping are done
 * together by fv, the vectorised rhs with one parameter row per state (f2bp_oN_rhs_vecp:
 * state k reads P + k p_stride), whose values are those of f (the same rhs, scalar) bit for
 * bit; f itself serves the start-up and the events.  The results are bitwise those of
 * f2bp_batch_run.  The states idx[] must be distinct.  With fv NULL, or when the buffers
 * cannot be allocated, it is f2bp_batch_run (one state after the other). */
typedef void (*f2bp_rhs_vecp_fn)(long n, const double *z, const double *P, long p_stride,
                                 double *out);

#define F2BP_BATCH_DOP853 0
#define F2BP_BATCH_GBS 1
#define F2BP_BATCH_RK4 2
long f2bp_batch_work_size(int method, long n);
int f2bp_batch_init(int method, long n, long nidx, const long *idx, double *works,
                    long wsize, const double *t0, const double *y0, int setting, int *status);
int f2bp_batch_current(int method, long n, long nidx, const long *idx, const double *works,
                       long wsize, double *t, double *y);
int f2bp_batch_run(int method, long n, long nidx, const long *idx, double *works, long wsize,
                   f2bp_rhs_fn f, const double *P, long p_stride, long atol_stride,
                   const double *t_eval, long t_stride, const long *nout, double *yout,
                   long y_rows, long *done, const double *t_end, const double *hmax,
                   const long *step_limit, const f2bp_options *opt, const f2bp_event *events,
                   f2bp_event_hit *hits, double *hit_y, f2bp_stats *stats);

int f2bp_batch_run_vec(long n, long nidx, const long *idx, double *works, long wsize,
                       f2bp_rhs_fn f, f2bp_rhs_vecp_fn fv, const double *P, long p_stride,
                       long atol_stride, const double *t_eval, long t_stride, const long *nout,
                       double *yout, long y_rows, long *done, const double *t_end,
                       const double *hmax, const long *step_limit, const f2bp_options *opt,
                       const f2bp_event *events, f2bp_event_hit *hits, double *hit_y,
                       f2bp_stats *stats);

/* Symmetric 3x3 eigen-decomposition (cyclic Jacobi): A = Q diag(d) Q^T, det Q = +1.
 * A diagonal matrix gives Q = identity exactly. */
void f2bp_sym3_eigen(const double *A, double *d, double *Q);

#ifdef __cplusplus
}
#endif

#endif /* F2BP_INTEGRATORS_H */
