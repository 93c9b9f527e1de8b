/*
 * f2bp_taylor.c -- Taylor-series integrator over generated Taylor-coefficient functions
 * (see f2bp_integrators.h).
 *
 * Each step evaluates the normalised Taylor coefficients c_k = y^[k] (k = 0..p) of the
 * solution through the current state (one call of the generated f2bp_oN_taylor), chooses the
 * step from the last two coefficient orders and sums the polynomial:
 *
 *   N_m = max_i |c_{m,i}| / s_i,  s_i = atol_i + rtol |y_i|   (components of the error mask)
 *   h   = exp(-0.7 / (p - 1)) * min over m = p - 1, p of N_m^(-1/m)
 *
 * so that the last terms of the series are at most the tolerance on every component
 * (A. Jorba & M. Zou, Experimental Mathematics 14 (2005) 99-117, sec. 3.2, there with one
 * absolute or relative tolerance and the infinity norm; the componentwise scale here makes
 * the control independent of the units of each block, as the other methods' norms).  The
 * safety factor exp(-0.7/(p-1)) is Jorba-Zou's.  A step is never rejected: the coefficients
 * of the current point decide it.  y and t are carried with their rounding errors (hi + lo,
 * TwoSum) so that round-off does not random-walk over many steps.  Outputs inside a step are
 * the step's polynomial evaluated by Horner's rule: the steps never depend on the output
 * times.  Events are not supported (BAD_INPUT; the Python layer refuses them first).
 *
 * C99, C standard library only; compile without -ffast-math.
 */
#include "f2bp_internal.h"

#include <stdlib.h>

/* integrator state at the head of the work buffer; y, ylo (n each), coef ((p + 1) n) and the
 * coefficient function's work (nwork (p + 1)) follow it */
typedef struct taylor_state {
    double t, tlo; /* current time, hi + lo */
    double h;      /* last step taken (0 before the first) */
    long order;    /* Taylor order p */
    long nwork;    /* series per coefficient order of the coefficient function */
} taylor_state;

#define TAYLOR_HDR F2BP_DOUBLES(sizeof(taylor_state))

long f2bp_taylor_work_size(long n, int order, long nwork)
{
    if (n <= 0 || order < 2 || nwork < n) {
        return -1;
    }
    return TAYLOR_HDR + 2 * n + (long)(order + 1) * (n + nwork);
}

int f2bp_taylor_init(double *work, long n, int order, long nwork, double t0, const double *y0)
{
    taylor_state *s = (taylor_state *)work;
    if (n <= 0 || order < 2 || nwork < n || !isfinite(t0)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    s->t = t0;
    s->tlo = 0.0;
    s->h = 0.0;
    s->order = order;
    s->nwork = nwork;
    memcpy(work + TAYLOR_HDR, y0, (size_t)n * sizeof(double));
    memset(work + TAYLOR_HDR + n, 0, (size_t)n * sizeof(double));
    return F2BP_STATUS_SUCCESS;
}

void f2bp_taylor_current(const double *work, long n, double *t, double *y)
{
    const taylor_state *s = (const taylor_state *)work;
    const double *yh = work + TAYLOR_HDR, *yl = yh + n;
    long i;
    *t = s->t + s->tlo;
    for (i = 0; i < n; ++i) {
        y[i] = yh[i] + yl[i];
    }
}

/* the polynomial of the step at offset dt from its start: yh + (sum_k c_k dt^k - c_0 + ylo) */
static void taylor_eval(const double *coef, long n, long order, const double *yh,
                        const double *yl, double dt, double *out)
{
    long i, k;
    for (i = 0; i < n; ++i) {
        double s = coef[order * n + i];
        for (k = order - 1; k >= 1; --k) {
            s = s * dt + coef[k * n + i];
        }
        out[i] = yh[i] + (s * dt + yl[i]);
    }
}

/* the step size from the coefficients (see the file comment); HUGE_VAL when both orders vanish */
static double taylor_step_size(const double *coef, long n, long order, const double *y,
                               const f2bp_options *opt)
{
    double hmin = HUGE_VAL;
    long m, i;
    for (m = order - 1; m <= order; ++m) {
        double nm = 0.0;
        for (i = 0; i < n; ++i) {
            const double a = opt->atol_vec != NULL ? opt->atol_vec[i] : opt->atol;
            double r;
            if (opt->error_mask != NULL && !opt->error_mask[i]) {
                continue;
            }
            r = fabs(coef[m * n + i]) / (a + opt->rtol * fabs(y[i]));
            if (r > nm) {
                nm = r;
            }
        }
        if (nm > 0.0) {
            const double hm = pow(nm, -1.0 / (double)m);
            if (hm < hmin) {
                hmin = hm;
            }
        }
    }
    return hmin * exp(-0.7 / (double)(order - 1));
}

int f2bp_taylor_run(double *work, f2bp_taylor_fn f, const double *p, long n,
                    const double *t_eval, long nout, double *yout, const f2bp_options *opt,
                    f2bp_stats *stats)
{
    taylor_state *s = (taylor_state *)work;
    const long order = s->order;
    double *yh = work + TAYLOR_HDR, *yl = yh + n;
    double *coef = yl + n, *tw = coef + (order + 1) * n;
    const double hmax = opt->hmax > 0.0 ? opt->hmax : HUGE_VAL;
    const double t_end = opt->t_end;
    long i = 0, j;
    int status = F2BP_STATUS_SUCCESS;

    if (order < 2 || n <= 0 || opt->nevents != 0 ||
        !f2bp_adaptive_args_ok(n, nout, t_eval, s->t + s->tlo, t_end, opt) ||
        !(t_end >= s->t + s->tlo)) {
        stats->status = F2BP_STATUS_BAD_INPUT;
        return F2BP_STATUS_BAD_INPUT;
    }
    for (;;) {
        double h, tnew, tnewlo, dlo;
        /* outputs at the current time (the start of a run, or the end of the last step) */
        while (i < nout && t_eval[i] <= s->t + s->tlo) {
            for (j = 0; j < n; ++j) {
                yout[i * n + j] = yh[j] + yl[j];
            }
            ++i;
        }
        if (i >= nout || !(s->t + s->tlo < t_end)) {
            break;
        }
        if ((t_end - s->t) - s->tlo <= 4.0 * DBL_EPSILON * fabs(t_end)) {
            /* within rounding of t_end (the last step's hi + lo sum): that is t_end */
            s->t = t_end;
            s->tlo = 0.0;
            continue;
        }
        if (opt->max_steps > 0 && stats->nsteps >= opt->max_steps) {
            status = F2BP_STATUS_MAX_STEPS;
            break;
        }
        f((int)order, yh, p, tw, coef);
        stats->nfev += 1;
        if (!f2bp_all_finite(coef, (order + 1) * n)) {
            status = F2BP_STATUS_NONFINITE;
            break;
        }
        h = fmin(taylor_step_size(coef, n, order, yh, opt), hmax);
        if (opt->h > 0.0 && s->h == 0.0) {
            h = fmin(h, opt->h);
        }
        {
            const double rest = (t_end - s->t) - s->tlo;
            if (h >= rest) {
                h = rest;
            }
        }
        if (!(h > 0.0) || !isfinite(h) ||
            h <= 4.0 * DBL_EPSILON * fmax(fabs(s->t), DBL_MIN / DBL_EPSILON)) {
            status = F2BP_STATUS_STEP_TOO_SMALL;
            break;
        }
        stats->nsteps += 1;
        /* outputs strictly inside the step, from its polynomial */
        tnew = f2bp_two_sum(s->t, h, &dlo);
        tnewlo = dlo + s->tlo;
        tnew = f2bp_two_sum(tnew, tnewlo, &tnewlo);
        while (i < nout && t_eval[i] < tnew + tnewlo) {
            const double dt = (t_eval[i] - s->t) - s->tlo;
            taylor_eval(coef, n, order, yh, yl, dt, yout + i * n);
            ++i;
        }
        /* the step: y += sum_{k>=1} c_k h^k, compensated */
        for (j = 0; j < n; ++j) {
            double acc = coef[order * n + j], e;
            long k;
            for (k = order - 1; k >= 1; --k) {
                acc = acc * h + coef[k * n + j];
            }
            yh[j] = f2bp_two_sum(yh[j], acc * h + yl[j], &e);
            yl[j] = e;
        }
        s->t = tnew;
        s->tlo = tnewlo;
        s->h = h;
        stats->naccept += 1;
    }
    stats->nout += i;
    stats->t = s->t + s->tlo;
    stats->status = status;
    return status;
}
