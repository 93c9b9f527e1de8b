/*
 * f2bp_common.c -- pieces shared by the steppers (see f2bp_internal.h): the adaptive start-up
 * step and the fixed-step grid driver.
 *
 * C99, C standard library only; compile without -ffast-math.
 */
#include "f2bp_internal.h"

double f2bp_hinit(f2bp_rhs_fn f, const double *p, long n, const double *y, const double *f0,
                  double hmax, double rtol, double atol, const double *atol_vec, double *y1,
                  double *f1, long *nfev)
{
    double dnf = 0.0, dny = 0.0, der2 = 0.0, der12, h, h1, sk;
    long i;
    for (i = 0; i < n; ++i) {
        sk = (atol_vec ? atol_vec[i] : atol) + rtol * fabs(y[i]);
        dnf += (f0[i] / sk) * (f0[i] / sk);
        dny += (y[i] / sk) * (y[i] / sk);
    }
    if (dnf <= 1e-10 || dny <= 1e-10) {
        h = 1.0e-6;
    } else {
        h = sqrt(dny / dnf) * 0.01;
    }
    h = fmin(h, hmax);
    for (i = 0; i < n; ++i) {
        y1[i] = y[i] + h * f0[i];
    }
    f(y1, p, f1);
    *nfev += 1;
    for (i = 0; i < n; ++i) {
        sk = (atol_vec ? atol_vec[i] : atol) + rtol * fabs(y[i]);
        der2 += ((f1[i] - f0[i]) / sk) * ((f1[i] - f0[i]) / sk);
    }
    der2 = sqrt(der2) / h;
    der12 = fmax(fabs(der2), sqrt(dnf));
    if (!(der12 > 1e-15)) { /* also catches NaN */
        h1 = fmax(1.0e-6, fabs(h) * 1.0e-3);
    } else {
        h1 = pow(0.01 / der12, 1.0 / 8.0);
    }
    return fmin(100.0 * fabs(h), fmin(h1, hmax));
}

int f2bp_fixed_grid_run(const f2bp_fixed_method *m, double *t, f2bp_fixed_grid *grid,
                        const double *t_eval, long nout, double *yout, const f2bp_options *opt,
                        f2bp_stats *stats)
{
    long i;
    for (i = 0; i < nout; ++i) {
        const double te = t_eval[i];
        if (grid->on && grid->te != te) {
            grid->on = 0; /* not the interval being stepped: start afresh from *t */
        }
        if (!grid->on && te > *t) {
            const long k = f2bp_n_substeps(te - *t, opt->h);
            if (k < 0) {
                return F2BP_STATUS_MAX_STEPS;
            }
            grid->ts = *t;
            grid->te = te;
            grid->dt = (te - *t) / (double)k;
            grid->k = k;
            grid->q = 0;
            grid->on = 1;
        }
        if (grid->on) {
            const double ts = grid->ts, dt = grid->dt;
            const long k = grid->k;
            long q = grid->q;
            while (q < k) {
                int status;
                if (opt->max_steps > 0 && stats->nsteps >= opt->max_steps) {
                    return F2BP_STATUS_MAX_STEPS;
                }
                status = m->step(m->ctx, dt, stats);
                stats->nsteps += 1;
                stats->naccept += 1;
                if (status != F2BP_STATUS_SUCCESS) {
                    return status;
                }
                q += 1;
                grid->q = q;
                *t = (q == k) ? te : ts + (double)q * dt;
                if (m->collided(m->ctx, opt)) {
                    return F2BP_STATUS_COLLISION;
                }
            }
            grid->on = 0;
        }
        m->output(m->ctx, yout + i * m->dim);
        stats->nout += 1;
    }
    return F2BP_STATUS_SUCCESS;
}
