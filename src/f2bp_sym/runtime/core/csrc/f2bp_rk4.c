/*
 * f2bp_rk4.c -- classical fixed-step Runge-Kutta (see f2bp_integrators.h for the output rule).
 *
 * C99, C standard library only; compile without -ffast-math.
 */
#include "f2bp_internal.h"

/* integrator state at the head of the work buffer; y (n) and scratch (9 n) follow it */
typedef struct rk4_state {
    double t;             /* current time */
    f2bp_fixed_grid grid; /* step grid of the current output interval */
    f2bp_ev_memory mem;   /* event memory (terminal events) */
} rk4_state;

#define RK4_HDR F2BP_DOUBLES(sizeof(rk4_state))

typedef struct rk4_ctx {
    f2bp_rhs_fn f;
    const double *p;
    long n;
    double *y;                            /* the state */
    double *k1, *k2, *k3, *k4, *yt, *yn;  /* scratch (n each) */
    double *ys;                           /* the state at the start of the last step */
} rk4_ctx;

/* yout = one RK4 step of size dt from yin (yout may not be yin) */
static void rk4_from(const rk4_ctx *c, const double *yin, double dt, double *yout,
                     f2bp_stats *stats)
{
    const long n = c->n;
    double *k1 = c->k1, *k2 = c->k2, *k3 = c->k3, *k4 = c->k4, *yt = c->yt;
    long j;
    c->f(yin, c->p, k1);
    for (j = 0; j < n; ++j) {
        yt[j] = yin[j] + 0.5 * dt * k1[j];
    }
    c->f(yt, c->p, k2);
    for (j = 0; j < n; ++j) {
        yt[j] = yin[j] + 0.5 * dt * k2[j];
    }
    c->f(yt, c->p, k3);
    for (j = 0; j < n; ++j) {
        yt[j] = yin[j] + dt * k3[j];
    }
    c->f(yt, c->p, k4);
    for (j = 0; j < n; ++j) {
        yout[j] = yin[j] + dt / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
    }
    stats->nfev += 4;
}

static int rk4_step(void *vctx, double dt, int keep, f2bp_stats *stats)
{
    rk4_ctx *c = (rk4_ctx *)vctx;
    const long n = c->n;
    if (keep) {
        memcpy(c->ys, c->y, (size_t)n * sizeof(double));
    }
    rk4_from(c, c->y, dt, c->yn, stats);
    if (!f2bp_all_finite(c->yn, n)) {
        return F2BP_STATUS_NONFINITE; /* (t, y) stay at the last finite state */
    }
    memcpy(c->y, c->yn, (size_t)n * sizeof(double));
    return F2BP_STATUS_SUCCESS;
}

static void rk4_output(void *vctx, double *row)
{
    const rk4_ctx *c = (const rk4_ctx *)vctx;
    memcpy(row, c->y, (size_t)c->n * sizeof(double));
}

static void rk4_restep(void *vctx, double s, double *row, f2bp_stats *stats)
{
    const rk4_ctx *c = (const rk4_ctx *)vctx;
    rk4_from(c, c->ys, s, row, stats);
}

static void rk4_land(void *vctx, double s, f2bp_stats *stats)
{
    rk4_ctx *c = (rk4_ctx *)vctx;
    rk4_from(c, c->ys, s, c->y, stats);
}

long f2bp_rk4_work_size(long n)
{
    return RK4_HDR + 10 * n;
}

int f2bp_rk4_init(double *work, long n, double t0, const double *y0)
{
    rk4_state *st = (rk4_state *)(void *)work;
    memset(work, 0, (size_t)f2bp_rk4_work_size(n) * sizeof(double));
    st->t = t0;
    st->grid.on = 0;
    st->mem.index = -1;
    memcpy(work + RK4_HDR, y0, (size_t)n * sizeof(double));
    return F2BP_STATUS_SUCCESS;
}

int f2bp_rk4_run(double *work, f2bp_rhs_fn f, const double *p, long n,
                 const double *t_eval, long nout, double *yout,
                 const f2bp_options *opt, f2bp_stats *stats)
{
    rk4_state *st = (rk4_state *)(void *)work;
    double *y = work + RK4_HDR;
    rk4_ctx c;
    f2bp_fixed_method m;
    int status;
    if (!(n > 0 && nout >= 0 && opt->h > 0.0 && isfinite(opt->h) &&
          f2bp_check_times(t_eval, nout, st->t) && f2bp_events_valid(opt, n))) {
        stats->t = st->t;
        stats->status = F2BP_STATUS_BAD_INPUT;
        return F2BP_STATUS_BAD_INPUT;
    }
    c.f = f;
    c.p = p;
    c.n = n;
    c.y = y;
    c.k1 = y + n;
    c.k2 = c.k1 + n;
    c.k3 = c.k2 + n;
    c.k4 = c.k3 + n;
    c.yt = c.k4 + n;
    c.yn = c.yt + n;
    c.ys = c.yn + n;
    m.step = rk4_step;
    m.output = rk4_output;
    m.restep = rk4_restep;
    m.land = rk4_land;
    m.ctx = &c;
    m.dim = n;
    m.ya = c.ys + n;
    m.yb = m.ya + n;
    m.mem = &st->mem;
    status = f2bp_fixed_grid_run(&m, &st->t, &st->grid, t_eval, nout, yout, opt, stats);
    stats->t = st->t;
    stats->status = status;
    return status;
}

void f2bp_rk4_current(const double *work, long n, double *t, double *y)
{
    const rk4_state *st = (const rk4_state *)(const void *)work;
    *t = st->t;
    memcpy(y, work + RK4_HDR, (size_t)n * sizeof(double));
}
