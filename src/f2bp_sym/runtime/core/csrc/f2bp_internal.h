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

/* number of doubles that hold an object of `bytes` bytes at the head of a work buffer */
#define F2BP_DOUBLES(bytes) ((long)(((bytes) + sizeof(double) - 1) / sizeof(double)))

static inline int f2bp_all_finite(const double *v, long n)
{
    long i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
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

/* 1 when the stop condition on the separation |y[sep_index..+2]| < min_sep holds */
static inline int f2bp_below_floor(const double *y, const f2bp_options *opt)
{
    if (opt->sep_index < 0 || !(opt->min_sep > 0.0)) {
        return 0;
    }
    return f2bp_norm3(y + opt->sep_index) < opt->min_sep;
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
 * GBS.  The norm runs over all n components. */
double f2bp_hinit(f2bp_rhs_fn f, const double *p, long n, const double *y, const double *f0,
                  double hmax, double rtol, double atol, const double *atol_vec, double *y1,
                  double *f1, long *nfev);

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
    /* one step of size dt; F2BP_STATUS_SUCCESS, or a stop status with the state unchanged */
    int (*step)(void *ctx, double dt, f2bp_stats *stats);
    /* 1 when the stop condition on the separation holds for the current state */
    int (*collided)(void *ctx, const f2bp_options *opt);
    /* the current state as an output row (dim entries) */
    void (*output)(void *ctx, double *row);
    void *ctx;
    long dim;
} f2bp_fixed_method;

int f2bp_fixed_grid_run(const f2bp_fixed_method *m, double *t, f2bp_fixed_grid *grid,
                        const double *t_eval, long nout, double *yout, const f2bp_options *opt,
                        f2bp_stats *stats);

#endif /* F2BP_INTERNAL_H */
