/*
 * f2bp_internal.h -- helpers shared by the steppers (not part of the public interface).
 *
 * Small functions are static inline here; the larger shared pieces (the adaptive start-up
 * step f2bp_hinit, the fixed-step grid driver) are f2bp_-prefixed functions in f2bp_common.c.
 * C99, C standard library only.
 */
#ifndef F2BP_INTERNAL_H
#define F2BP_INTERNAL_H

#include "f2bp_integrators.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#if F2BP_GAMMA_SIZE != 3 || F2BP_P_SIZE != 3 || F2BP_R1_SIZE != 9
#error "f2bp_contract.h: unexpected block sizes"
#endif

/* number of doubles that hold an object of `bytes` bytes at the head of a work buffer */
#define F2BP_DOUBLES(bytes) ((long)(((bytes) + sizeof(double) - 1) / sizeof(double)))

/* 1 when every v[i] is finite (|v[i]| <= DBL_MAX, false for NaN and Inf); no early exit, so
 * that the loop vectorises */
static inline int f2bp_all_finite(const double *v, long n)
{
    long i;
    int bad = 0;
    for (i = 0; i < n; ++i) {
        bad |= !(fabs(v[i]) <= DBL_MAX);
    }
    return !bad;
}

static inline double f2bp_norm3(const double *v)
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* A per-component absolute tolerance (NULL: none) must be finite and non-negative. */
static inline int f2bp_valid_atol(const double *atol_vec, long n)
{
    long j;
    if (atol_vec == NULL) {
        return 1;
    }
    for (j = 0; j < n; ++j) {
        if (!(atol_vec[j] >= 0.0) || !isfinite(atol_vec[j])) {
            return 0;
        }
    }
    return 1;
}

/* checks shared by all steppers: t_eval sorted, finite, >= t_first */
static inline int f2bp_check_times(const double *t_eval, long nout, double t_first)
{
    long i;
    for (i = 0; i < nout; ++i) {
        if (!isfinite(t_eval[i]) || t_eval[i] < t_first || (i > 0 && t_eval[i] < t_eval[i - 1])) {
            return 0;
        }
    }
    return 1;
}

/* number of equal steps of size <= h that cover an interval of length dt > 0 */
static inline long f2bp_n_substeps(double dt, double h)
{
    double k = ceil(dt / h - 1e-9);
    if (k < 1.0) {
        k = 1.0;
    }
    if (k > (double)LONG_MAX / 2) {
        return -1;
    }
    return (long)k;
}

/* s + e = a + b exactly (Knuth's TwoSum; no assumption on |a|, |b|) */
static inline double f2bp_two_sum(double a, double b, double *e)
{
    const double s = a + b, bb = s - a;
    *e = (a - (s - bb)) + (b - bb);
    return s;
}

/* ---- 3x3 linear algebra (row-major) ---- */

/* C = A B */
static inline void f2bp_mm3(const double *A, const double *B, double *C)
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
        }
    }
}

/* C = A^T B */
static inline void f2bp_mtm3(const double *A, const double *B, double *C)
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
        }
    }
}

/* C = A B^T */
static inline void f2bp_mmt3(const double *A, const double *B, double *C)
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = A[3 * i] * B[3 * j] + A[3 * i + 1] * B[3 * j + 1] +
                           A[3 * i + 2] * B[3 * j + 2];
        }
    }
}

/* w = A v */
static inline void f2bp_mv3(const double *A, const double *v, double *w)
{
    int i;
    for (i = 0; i < 3; ++i) {
        w[i] = A[3 * i] * v[0] + A[3 * i + 1] * v[1] + A[3 * i + 2] * v[2];
    }
}

/* w = A^T v */
static inline void f2bp_mtv3(const double *A, const double *v, double *w)
{
    int i;
    for (i = 0; i < 3; ++i) {
        w[i] = A[i] * v[0] + A[3 + i] * v[1] + A[6 + i] * v[2];
    }
}

/* w = a x b */
static inline void f2bp_cross3(const double *a, const double *b, double *w)
{
    w[0] = a[1] * b[2] - a[2] * b[1];
    w[1] = a[2] * b[0] - a[0] * b[2];
    w[2] = a[0] * b[1] - a[1] * b[0];
}

/* ---- shared adaptive start-up (f2bp_common.c) ---- */

/* Initial step size of an explicit method of order 8 from (y, f0 = f(y)), as hinit in
 * Hairer's dop853 (one extra evaluation f(y + h f0) into f1, y1 is scratch); also used by
 * GBS.  The norms run over the components with mask[i] != 0 (mask NULL: all n). */
double f2bp_hinit(f2bp_rhs_fn f, const double *p, long n, const double *y, const double *f0,
                  double hmax, double rtol, double atol, const double *atol_vec,
                  const unsigned char *mask, double *y1, double *f1, long *nfev);

/* Argument checks of the adaptive methods (dop853, gbs): 1 when n > 0, nout >= 0, rtol > 0,
 * atol >= 0, the events, t_eval (sorted, from t_first on, not beyond t_end), atol_vec and the
 * error mask (at least one component) are valid, else 0 (the caller returns BAD_INPUT). */
int f2bp_adaptive_args_ok(long n, long nout, const double *t_eval, double t_first,
                          double t_end, const f2bp_options *opt);

/* Start-up of an adaptive method at (t, y): f0 = f(y) (one evaluation), then the first step,
 * opt->h capped at hmax when given, else f2bp_hinit (w1, w2: n doubles of scratch).  Returns
 * F2BP_STATUS_NONFINITE when y or f0 is not finite, else SUCCESS with *h set. */
int f2bp_adaptive_start(f2bp_rhs_fn f, const double *p, long n, const double *y, double *f0,
                        const f2bp_options *opt, double hmax, double *w1, double *w2,
                        f2bp_stats *stats, double *h);

/* number of components in the error norm (mask NULL: n); 0 is rejected by the steppers */
static inline long f2bp_mask_count(const unsigned char *mask, long n)
{
    long i, c = 0;
    if (mask == NULL) {
        return n;
    }
    for (i = 0; i < n; ++i) {
        c += mask[i] != 0;
    }
    return c;
}

/* ---- events (f2bp_common.c) ----
 *
 * After each accepted step [ta, tb] the event functions g are evaluated at both ends; an
 * event is active in the step when g rises (g(ta) < 0 <= g(tb)) or falls (g(ta) > 0 >= g(tb))
 * and the direction matches (a root exactly at ta, e.g. at the start, is not a crossing).
 * Its root is located on the method's interpolant y(t) by the Illinois variant of regula
 * falsi with a bisection safeguard, to 4 eps |t|; the hit time is the end of
 * the final bracket on the after-crossing side.  Time events are located exactly (t = value).
 * The hits of the step are written to opt->hits[stats->nhits ..] (state to opt->hit_y) in
 * time order; hits after the first terminal one are dropped. */

/* after a terminal event at t, g of the event `index` counts as 0 there, whatever it evaluates
 * to (so that resuming does not fire the same root again); side: the crossing's direction */
typedef struct f2bp_ev_memory {
    long index; /* -1: none */
    double t;
    int side;
} f2bp_ev_memory;

/* the state at time t of the current step, from the method's interpolant */
typedef void (*f2bp_interp_fn)(void *ctx, double t, double *y, f2bp_stats *stats);
/* called once before the first root location of a step (e.g. builds the dense output) */
typedef void (*f2bp_prepare_fn)(void *ctx, f2bp_stats *stats);

/* 1 when the events in opt are consistent with a state of dim entries (kinds, sizes, buffers) */
int f2bp_events_valid(const f2bp_options *opt, long dim);

/* 1 when the hit buffer cannot hold the hits of one more step (the caller returns
 * F2BP_STATUS_EVENT so that the caller of the stepper drains it) */
int f2bp_events_full(const f2bp_options *opt, const f2bp_stats *stats);

/* Events of the accepted step [ta, tb] (states ya, yb, dim entries).  Returns the number of
 * the hit (index into opt->hits) of the terminal event that stops the run, or -1. */
long f2bp_events_step(const f2bp_options *opt, long dim, double ta, const double *ya, double tb,
                      const double *yb, const f2bp_ev_memory *mem, f2bp_prepare_fn prepare,
                      f2bp_interp_fn interp, void *ctx, f2bp_stats *stats);

/* ---- one dop853 run in phases (f2bp_dop853.c): the scalar f2bp_dop853_run and the lockstep
 * driver (f2bp_dop853_lockstep.c) both advance a state through these, so a state gives the
 * same bytes whichever drives it (the lockstep driver evaluates the stages of many lanes
 * through the vectorised rhs, whose values are those of the scalar rhs bit for bit).
 *
 *   f2bp_dop_lane_open      arguments checked, start-up (f(y), first step) with the scalar f
 *   f2bp_dop_lane_next      writes the outputs reached; 1: take a step of size h
 *   stages s = 1..11        f2bp_dop_lane_stage(L, s, arg) then k_s = f(arg) into L->k + s n
 *   f2bp_dop_lane_estimate  error control; 1: accepted, evaluate k_12 = f(L->ynew) into
 *                           L->k + 12 n; 0: rejected (back to next)
 *   f2bp_dop_lane_accepted  2: no dense output needed; 1: evaluate the stages s = 13..15 as
 *                           above, then f2bp_dop_lane_dense_end
 *   f2bp_dop_lane_finish    events (scalar f), the step taken; 1: back to next
 * A phase returning 0 has closed the lane: L->status is the run's status (written to the
 * work buffer and the stats as by f2bp_dop853_run); L->open is then 0. */
typedef struct f2bp_dop_lane {
    double *work;
    f2bp_rhs_fn f; /* the scalar rhs: start-up, events */
    const double *p;
    long n, nout, i; /* i: next output */
    const double *t_eval;
    double *yout;
    f2bp_options opt;
    f2bp_stats *stats;
    double *y, *ynew, *y1, *rc, *k, *ylo, *ynewlo;
    double t, tlo, h, t_old, tolo, h_old, hmax, hnew, t_new, t_newlo;
    long nmask;
    int reject, dense, nonfin, comp, last, want_dense, status, open;
} f2bp_dop_lane;

/* which instance of dop853's kernels over the components runs (f2bp_dop853.c): 2 the AVX2
 * one, 0 the compiler flags' baseline (no AVX2, not x86, or -DF2BP_DOP853_BASELINE); for tests
 * and benchmarks */
int f2bp_dop853_kernel_isa(void);

int f2bp_dop_lane_open(f2bp_dop_lane *L, double *work, f2bp_rhs_fn f, const double *p, long n,
                       const double *t_eval, long nout, double *yout, const f2bp_options *opt,
                       f2bp_stats *stats);
int f2bp_dop_lane_next(f2bp_dop_lane *L);
void f2bp_dop_lane_stage(const f2bp_dop_lane *L, int s, double *dst);
int f2bp_dop_lane_estimate(f2bp_dop_lane *L);
int f2bp_dop_lane_accepted(f2bp_dop_lane *L);
void f2bp_dop_lane_dense_end(f2bp_dop_lane *L);
int f2bp_dop_lane_finish(f2bp_dop_lane *L);

/* f2bp_dop853_lockstep.c: the open lanes lanes[0..nl-1] (state dimension n, each with its
 * own parameter row L->p of p_len doubles, or p_len = 0: one row shared by all) advanced in
 * lockstep until every lane is closed (in groups of a few lanes, one group after the other),
 * the stages evaluated by fv over all the lanes of the group concerned at once; scratch: f2bp_dop853_lockstep_scratch(nl, n, p_len) doubles */
long f2bp_dop853_lockstep_scratch(long nl, long n, long p_len);
void f2bp_dop853_lockstep(long nl, f2bp_dop_lane *lanes, long n, f2bp_rhs_vecp_fn fv,
                          long p_len, double *scratch);

/* ---- fixed-step driver (RK4 and splitting, f2bp_common.c) ---- */

/* The step grid of the current output interval, kept by the caller between calls so that a
 * run stopped by its step budget in the middle of an interval resumes on the same grid: the
 * interval [ts, te] is divided once, when it is entered, into k equal steps dt = (te - ts) / k
 * (k = f2bp_n_substeps), and step q ends at ts + q dt (exactly te for q = k).  The grid does
 * not depend on where calls end. */
typedef struct f2bp_fixed_grid {
    double ts, te, dt;
    long k, q;
    int on; /* an interval is being stepped */
} f2bp_fixed_grid;

typedef struct f2bp_fixed_method {
    /* one step of size dt; F2BP_STATUS_SUCCESS, or a stop status with the state unchanged.
     * With events (keep = 1) the method keeps the state at the start of the step, for
     * re-stepping */
    int (*step)(void *ctx, double dt, int keep, f2bp_stats *stats);
    /* the current state as an output row (dim entries) */
    void (*output)(void *ctx, double *row);
    /* the row at (start of the last step) + s, by one step of size s from its start state */
    void (*restep)(void *ctx, double s, double *row, f2bp_stats *stats);
    /* make the state the one at (start of the last step) + s (terminal events) */
    void (*land)(void *ctx, double s, f2bp_stats *stats);
    void *ctx;
    long dim;
    double *ya, *yb;       /* scratch rows (dim each; used with events) */
    f2bp_ev_memory *mem;   /* the method's event memory */
} f2bp_fixed_method;

int f2bp_fixed_grid_run(const f2bp_fixed_method *m, double *t, f2bp_fixed_grid *grid,
                        const double *t_eval, long nout, double *yout, const f2bp_options *opt,
                        f2bp_stats *stats);

#endif /* F2BP_INTERNAL_H */
