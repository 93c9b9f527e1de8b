/*
 * f2bp_common.c -- pieces shared by the steppers (see f2bp_internal.h): the adaptive start-up
 * step and the fixed-step grid driver.
 *
 * C99, C standard library only; compile without -ffast-math.
 */
#include "f2bp_internal.h"

double f2bp_hinit(f2bp_rhs_fn f, const double *p, long n, const double *y, const double *f0,
                  double hmax, double rtol, double atol, const double *atol_vec,
                  const unsigned char *mask, double *y1, double *f1, long *nfev)
{
    double dnf = 0.0, dny = 0.0, der2 = 0.0, der12, h, h1, sk;
    long i;
    for (i = 0; i < n; ++i) {
        if (mask != NULL && !mask[i]) {
            continue;
        }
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
        if (mask != NULL && !mask[i]) {
            continue;
        }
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

/* ---- events ------------------------------------------------------------------------------ */

static double ev_g(const f2bp_event *ev, double t, const double *y)
{
    const double *G = y + F2BP_GAMMA_OFFSET;
    switch (ev->kind) {
    case F2BP_EVENT_SEPARATION:
        return f2bp_norm3(G) - ev->value;
    case F2BP_EVENT_RADIAL_VELOCITY: {
        const double *P = y + F2BP_P_OFFSET;
        return G[0] * P[0] + G[1] * P[1] + G[2] * P[2];
    }
    case F2BP_EVENT_HALF_PLANE: {
        double r[3];
        f2bp_mv3(y + F2BP_R1_OFFSET, G, r);
        return ev->normal[0] * r[0] + ev->normal[1] * r[1] + ev->normal[2] * r[2];
    }
    default: /* F2BP_EVENT_TIME */
        return t - ev->value;
    }
}

/* half-plane events count only where inplane . (R1 Gamma) > 0 */
static int ev_counts(const f2bp_event *ev, const double *y)
{
    double r[3];
    if (ev->kind != F2BP_EVENT_HALF_PLANE) {
        return 1;
    }
    f2bp_mv3(y + F2BP_R1_OFFSET, y + F2BP_GAMMA_OFFSET, r);
    return ev->inplane[0] * r[0] + ev->inplane[1] * r[1] + ev->inplane[2] * r[2] > 0.0;
}

int f2bp_adaptive_args_ok(long n, long nout, const double *t_eval, double t_first,
                          double t_end, const f2bp_options *opt)
{
    if (n <= 0 || nout < 0 || !(opt->rtol > 0.0) || !(opt->atol >= 0.0) ||
        !f2bp_events_valid(opt, n) || !f2bp_check_times(t_eval, nout, t_first) ||
        (nout > 0 && t_eval[nout - 1] > t_end)) {
        return 0;
    }
    return f2bp_valid_atol(opt->atol_vec, n) && f2bp_mask_count(opt->error_mask, n) > 0;
}

int f2bp_adaptive_start(f2bp_rhs_fn f, const double *p, long n, const double *y, double *f0,
                        const f2bp_options *opt, double hmax, double *w1, double *w2,
                        f2bp_stats *stats, double *h)
{
    f(y, p, f0);
    stats->nfev += 1;
    if (!f2bp_all_finite(y, n) || !f2bp_all_finite(f0, n)) {
        return F2BP_STATUS_NONFINITE;
    }
    if (opt->h > 0.0) {
        *h = fmin(opt->h, hmax);
    } else {
        *h = f2bp_hinit(f, p, n, y, f0, hmax, opt->rtol, opt->atol, opt->atol_vec,
                        opt->error_mask, w1, w2, &stats->nfev);
    }
    return F2BP_STATUS_SUCCESS;
}

int f2bp_events_valid(const f2bp_options *opt, long dim)
{
    long i;
    if (opt->nevents == 0) {
        return 1;
    }
    if (opt->nevents < 0 || opt->events == NULL || opt->hits == NULL || opt->hit_y == NULL ||
        opt->max_hits < opt->nevents) {
        return 0;
    }
    for (i = 0; i < opt->nevents; ++i) {
        const f2bp_event *ev = opt->events + i;
        if (ev->direction < -1 || ev->direction > 1 || !isfinite(ev->value)) {
            return 0;
        }
        switch (ev->kind) {
        case F2BP_EVENT_SEPARATION:
        case F2BP_EVENT_RADIAL_VELOCITY:
            if (dim < F2BP_NSTATE) {
                return 0;
            }
            break;
        case F2BP_EVENT_HALF_PLANE:
            if (dim < F2BP_NSTATE_ATTITUDE || !f2bp_all_finite(ev->normal, 3) ||
                !f2bp_all_finite(ev->inplane, 3)) {
                return 0;
            }
            break;
        case F2BP_EVENT_TIME:
            break;
        default:
            return 0;
        }
    }
    return 1;
}

int f2bp_events_full(const f2bp_options *opt, const f2bp_stats *stats)
{
    return opt->nevents > 0 && opt->max_hits - stats->nhits < opt->nevents;
}

/* the root of g(t, y(t)) in [a, b] with g(a) = fa before the crossing and g(b) = fb after it
 * (rising: fa < 0 <= fb; falling: fa > 0 >= fb): Illinois regula falsi, bisection when the
 * bracket does not halve in two iterations; returns the end of the final bracket on the
 * after-crossing side */
static double ev_root(const f2bp_event *ev, int dir, double a, double fa, double b, double fb,
                      f2bp_interp_fn interp, void *ctx, double *y, f2bp_stats *stats)
{
    int side = 0, it, slow = 0;
    double width = b - a;
    if (ev->kind == F2BP_EVENT_TIME) {
        return ev->value; /* in (a, b]: t - value reaches 0 there */
    }
    for (it = 0; it < 200; ++it) {
        double c, fc;
        if (!(b - a > 4.0 * DBL_EPSILON * fmax(fabs(a), fabs(b)))) {
            break;
        }
        if (slow >= 2) {
            c = a + 0.5 * (b - a);
            slow = 0;
        } else {
            c = b - fb * ((b - a) / (fb - fa));
            if (!(c > a && c < b)) {
                c = a + 0.5 * (b - a);
            }
        }
        interp(ctx, c, y, stats);
        fc = ev_g(ev, c, y);
        if (dir > 0 ? fc >= 0.0 : fc <= 0.0) { /* after the crossing */
            b = c;
            fb = fc;
            if (side == 1) {
                fa *= 0.5;
            }
            side = 1;
        } else {
            a = c;
            fa = fc;
            if (side == -1) {
                fb *= 0.5;
            }
            side = -1;
        }
        if (b - a > 0.5 * width) {
            slow += 1;
        } else {
            slow = 0;
            width = b - a;
        }
    }
    return b;
}

static void swap_hits(const f2bp_options *opt, long dim, long i, long j)
{
    f2bp_event_hit h = opt->hits[i];
    double *yi = opt->hit_y + i * dim, *yj = opt->hit_y + j * dim;
    long k;
    opt->hits[i] = opt->hits[j];
    opt->hits[j] = h;
    for (k = 0; k < dim; ++k) {
        const double v = yi[k];
        yi[k] = yj[k];
        yj[k] = v;
    }
}

long f2bp_events_step(const f2bp_options *opt, long dim, double ta, const double *ya, double tb,
                      const double *yb, const f2bp_ev_memory *mem, f2bp_prepare_fn prepare,
                      f2bp_interp_fn interp, void *ctx, f2bp_stats *stats)
{
    const long first = stats->nhits;
    long e, i, j, end;
    int prepared = 0;
    for (e = 0; e < opt->nevents; ++e) {
        const f2bp_event *ev = opt->events + e;
        double ga = ev_g(ev, ta, ya), gb = ev_g(ev, tb, yb), t_ev;
        int dir;
        double *y = opt->hit_y + stats->nhits * dim;
        if (mem != NULL && mem->index == e && mem->t == ta) {
            ga = 0.0; /* the root just fired by a terminal event: neither side */
        }
        dir = (ga < 0.0 && gb >= 0.0) ? 1 : (ga > 0.0 && gb <= 0.0) ? -1 : 0;
        if (dir == 0 || (ev->direction != 0 && ev->direction != dir)) {
            continue;
        }
        if (!prepared && prepare != NULL) {
            prepare(ctx, stats);
        }
        prepared = 1;
        t_ev = ev_root(ev, dir, ta, ga, tb, gb, interp, ctx, y, stats);
        interp(ctx, t_ev, y, stats);
        if (!ev_counts(ev, y)) {
            continue;
        }
        opt->hits[stats->nhits].t = t_ev;
        opt->hits[stats->nhits].index = e;
        opt->hits[stats->nhits].direction = dir;
        stats->nhits += 1;
    }
    /* time order (insertion sort; ties keep the order of the events) */
    for (i = first + 1; i < stats->nhits; ++i) {
        for (j = i; j > first && opt->hits[j].t < opt->hits[j - 1].t; --j) {
            swap_hits(opt, dim, j, j - 1);
        }
    }
    end = stats->nhits;
    for (i = first; i < end; ++i) {
        if (opt->events[opt->hits[i].index].terminal) {
            stats->nhits = i + 1; /* the run stops here: later hits did not happen */
            return i;
        }
    }
    return -1;
}

/* ---- fixed-step driver ----------------------------------------------------------------------- */

typedef struct fixed_interp {
    const f2bp_fixed_method *m;
    double ta;
} fixed_interp;

static void fixed_restep(void *vctx, double t, double *y, f2bp_stats *stats)
{
    const fixed_interp *c = (const fixed_interp *)vctx;
    c->m->restep(c->m->ctx, t - c->ta, y, stats);
}

int f2bp_fixed_grid_run(const f2bp_fixed_method *m, double *t, f2bp_fixed_grid *grid,
                        const double *t_eval, long nout, double *yout, const f2bp_options *opt,
                        f2bp_stats *stats)
{
    const int events = opt->nevents > 0;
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
                const double ta = *t;
                if (opt->max_steps > 0 && stats->nsteps >= opt->max_steps) {
                    return F2BP_STATUS_MAX_STEPS;
                }
                if (events && f2bp_events_full(opt, stats)) {
                    return F2BP_STATUS_EVENT; /* the caller drains the hit buffer */
                }
                if (events) {
                    m->output(m->ctx, m->ya);
                }
                status = m->step(m->ctx, dt, events, stats);
                stats->nsteps += 1;
                stats->naccept += 1;
                if (status != F2BP_STATUS_SUCCESS) {
                    return status;
                }
                q += 1;
                grid->q = q;
                *t = (q == k) ? te : ts + (double)q * dt;
                if (events) {
                    fixed_interp fi;
                    long hit;
                    fi.m = m;
                    fi.ta = ta;
                    m->output(m->ctx, m->yb);
                    hit = f2bp_events_step(opt, m->dim, ta, m->ya, *t, m->yb, m->mem, NULL,
                                           fixed_restep, &fi, stats);
                    m->mem->index = -1;
                    if (hit >= 0) {
                        const f2bp_event_hit *h = opt->hits + hit;
                        m->land(m->ctx, h->t - ta, stats);
                        *t = h->t;
                        m->mem->index = h->index;
                        m->mem->t = h->t;
                        m->mem->side = h->direction;
                        grid->on = 0;
                        for (; i < nout && t_eval[i] <= *t; ++i) {
                            m->output(m->ctx, yout + i * m->dim);
                            stats->nout += 1;
                        }
                        return F2BP_STATUS_EVENT;
                    }
                }
            }
            grid->on = 0;
        }
        m->output(m->ctx, yout + i * m->dim);
        stats->nout += 1;
    }
    return F2BP_STATUS_SUCCESS;
}
