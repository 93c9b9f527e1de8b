/*
 * f2bp_batch.c -- batched stepping: one call advances many independent states (see
 * f2bp_integrators.h, "Batched stepping").
 *
 * One job: loop over the selected states and call the existing steppers (dop853, gbs, rk4)
 * on each state's own work buffer with its own parameters, events, hit buffer, step limit and
 * statistics, so a state integrated here takes exactly the steps (and gives exactly the
 * bytes) of the same state run alone through f2bp_*_run with the same options.  A state that
 * fails (non-finite values, step limit, step too small) only records its status; the loop
 * goes on with the others.
 *
 * C99, C standard library only; compile without -ffast-math.
 */
#include "f2bp_internal.h"

#include <stdlib.h>

typedef long (*batch_size_fn)(long n);
typedef int (*batch_init_fn)(double *work, long n, double t0, const double *y0);
typedef int (*batch_run_fn)(double *work, f2bp_rhs_fn f, const double *p, long n,
                            const double *t_eval, long nout, double *yout,
                            const f2bp_options *opt, f2bp_stats *stats);
typedef void (*batch_current_fn)(const double *work, long n, double *t, double *y);

typedef struct batch_method {
    batch_size_fn size;
    batch_init_fn init;
    batch_run_fn run;
    batch_current_fn current;
} batch_method;

static int batch_lookup(int method, batch_method *m)
{
    switch (method) {
    case F2BP_BATCH_DOP853:
        m->size = f2bp_dop853_work_size;
        m->init = f2bp_dop853_init;
        m->run = f2bp_dop853_run;
        m->current = f2bp_dop853_current;
        return 1;
    case F2BP_BATCH_GBS:
        m->size = f2bp_gbs_work_size;
        m->init = f2bp_gbs_init;
        m->run = f2bp_gbs_run;
        m->current = f2bp_gbs_current;
        return 1;
    case F2BP_BATCH_RK4:
        m->size = f2bp_rk4_work_size;
        m->init = f2bp_rk4_init;
        m->run = f2bp_rk4_run;
        m->current = f2bp_rk4_current;
        return 1;
    default:
        return 0;
    }
}

long f2bp_batch_work_size(int method, long n)
{
    batch_method m;
    if (n < 1 || !batch_lookup(method, &m)) {
        return -1;
    }
    return m.size(n);
}

int f2bp_batch_init(int method, long n, long nidx, const long *idx, double *works,
                    long wsize, const double *t0, const double *y0, int setting, int *status)
{
    batch_method m;
    long k;
    if (n < 1 || nidx < 0 || !batch_lookup(method, &m) || wsize < m.size(n)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    for (k = 0; k < nidx; ++k) {
        const long i = idx[k];
        double *w = works + i * wsize;
        int st = m.init(w, n, t0[i], y0 + i * n);
        if (st == F2BP_STATUS_SUCCESS && method == F2BP_BATCH_DOP853) {
            st = f2bp_dop853_set_precision(w, setting);
        } else if (st == F2BP_STATUS_SUCCESS && method == F2BP_BATCH_GBS) {
            st = f2bp_gbs_set_sequence(w, setting);
        }
        status[i] = st;
    }
    return F2BP_STATUS_SUCCESS;
}

int f2bp_batch_current(int method, long n, long nidx, const long *idx, const double *works,
                       long wsize, double *t, double *y)
{
    batch_method m;
    long k;
    if (n < 1 || nidx < 0 || !batch_lookup(method, &m) || wsize < m.size(n)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    for (k = 0; k < nidx; ++k) {
        const long i = idx[k];
        m.current(works + i * wsize, n, t + i, y + i * n);
    }
    return F2BP_STATUS_SUCCESS;
}

/* state i's options, buffers and outputs for its run (as documented for f2bp_batch_run);
 * 0 (status BAD_INPUT in stats[i]) when done / nout are inconsistent */
typedef struct batch_job {
    f2bp_options o;
    double *work;
    const double *p, *t_eval;
    long nout;
    double *yout;
} batch_job;

static int batch_job_setup(long i, long n, double *works, long wsize, const double *P,
                           long p_stride, long atol_stride, const double *t_eval, long t_stride,
                           const long *nout, double *yout, long y_rows, const long *done,
                           const double *t_end, const double *hmax, const long *step_limit,
                           const f2bp_options *opt, const f2bp_event *events,
                           f2bp_event_hit *hits, double *hit_y, f2bp_stats *stats,
                           batch_job *job)
{
    const long d = done[i];
    f2bp_options *o = &job->o;
    if (d < 0 || d > nout[i] || nout[i] > y_rows || (t_stride > 0 && nout[i] > t_stride)) {
        stats[i].status = F2BP_STATUS_BAD_INPUT;
        return 0;
    }
    *o = *opt;
    o->t_end = t_end[i];
    o->hmax = hmax[i];
    o->max_steps = step_limit[i];
    if (opt->atol_vec != NULL) {
        o->atol_vec = opt->atol_vec + i * atol_stride;
    }
    if (o->nevents > 0) {
        o->events = events + i * o->nevents;
        o->hits = hits + i * o->max_hits;
        o->hit_y = hit_y + i * o->max_hits * n;
    } else {
        o->events = NULL;
        o->hits = NULL;
        o->hit_y = NULL;
    }
    job->work = works + i * wsize;
    job->p = P + i * p_stride;
    job->t_eval = t_eval + i * t_stride + d;
    job->nout = nout[i] - d;
    job->yout = yout + (i * y_rows + d) * n;
    return 1;
}

static int batch_args_ok(int method, long n, long nidx, long wsize, long p_stride,
                         long atol_stride, long t_stride, long y_rows, const f2bp_options *opt,
                         const f2bp_event *events, f2bp_event_hit *hits, double *hit_y,
                         batch_method *m)
{
    return !(n < 1 || nidx < 0 || p_stride < 0 || atol_stride < 0 || t_stride < 0 || y_rows < 0
             || !batch_lookup(method, m) || wsize < m->size(n)
             || (opt->nevents > 0 && (events == NULL || hits == NULL || hit_y == NULL)));
}

int f2bp_batch_run(int method, long n, long nidx, const long *idx, double *works, long wsize,
                   f2bp_rhs_fn f, const double *P, long p_stride, long atol_stride,
                   const double *t_eval, long t_stride, const long *nout, double *yout,
                   long y_rows, long *done, const double *t_end, const double *hmax,
                   const long *step_limit, const f2bp_options *opt, const f2bp_event *events,
                   f2bp_event_hit *hits, double *hit_y, f2bp_stats *stats)
{
    batch_method m;
    batch_job job;
    long k;
    if (!batch_args_ok(method, n, nidx, wsize, p_stride, atol_stride, t_stride, y_rows, opt,
                       events, hits, hit_y, &m)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    for (k = 0; k < nidx; ++k) {
        const long i = idx[k];
        long out0;
        if (!batch_job_setup(i, n, works, wsize, P, p_stride, atol_stride, t_eval, t_stride,
                             nout, yout, y_rows, done, t_end, hmax, step_limit, opt, events,
                             hits, hit_y, stats, &job)) {
            continue;
        }
        out0 = stats[i].nout;
        m.run(job.work, f, job.p, n, job.t_eval, job.nout, job.yout, &job.o, stats + i);
        done[i] += stats[i].nout - out0;
    }
    return F2BP_STATUS_SUCCESS;
}

int f2bp_batch_run_vec(long n, long nidx, const long *idx, double *works, long wsize,
                       f2bp_rhs_fn f, f2bp_rhs_vecp_fn fv, const double *P, long p_stride,
                       long atol_stride, const double *t_eval, long t_stride, const long *nout,
                       double *yout, long y_rows, long *done, const double *t_end,
                       const double *hmax, const long *step_limit, const f2bp_options *opt,
                       const f2bp_event *events, f2bp_event_hit *hits, double *hit_y,
                       f2bp_stats *stats)
{
    batch_method m;
    batch_job job;
    f2bp_dop_lane *lanes;
    double *scratch;
    long *ids, *out0, k, nl = 0;
    const long nb = nidx > 0 ? nidx : 1;
    if (!batch_args_ok(F2BP_BATCH_DOP853, n, nidx, wsize, p_stride, atol_stride, t_stride,
                       y_rows, opt, events, hits, hit_y, &m)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    /* everything is allocated before any state is touched */
    lanes = fv == NULL ? NULL : (f2bp_dop_lane *)malloc((size_t)nb * sizeof(f2bp_dop_lane));
    ids = (long *)malloc(2 * (size_t)nb * sizeof(long));
    scratch = (double *)malloc((size_t)f2bp_dop853_lockstep_scratch(nb, n, p_stride)
                               * sizeof(double));
    if (lanes == NULL || ids == NULL || scratch == NULL) { /* no vectorised rhs, or no memory */
        free(lanes);
        free(ids);
        free(scratch);
        return f2bp_batch_run(F2BP_BATCH_DOP853, n, nidx, idx, works, wsize, f, P, p_stride,
                              atol_stride, t_eval, t_stride, nout, yout, y_rows, done, t_end,
                              hmax, step_limit, opt, events, hits, hit_y, stats);
    }
    out0 = ids + nb;
    for (k = 0; k < nidx; ++k) {
        const long i = idx[k];
        if (!batch_job_setup(i, n, works, wsize, P, p_stride, atol_stride, t_eval, t_stride,
                             nout, yout, y_rows, done, t_end, hmax, step_limit, opt, events,
                             hits, hit_y, stats, &job)) {
            continue;
        }
        ids[nl] = i;
        out0[nl] = stats[i].nout;
        f2bp_dop_lane_open(lanes + nl, job.work, f, job.p, n, job.t_eval, job.nout, job.yout,
                           &job.o, stats + i);
        ++nl;
    }
    f2bp_dop853_lockstep(nl, lanes, n, fv, p_stride, scratch);
    for (k = 0; k < nl; ++k) {
        done[ids[k]] += stats[ids[k]].nout - out0[k];
    }
    free(lanes);
    free(ids);
    free(scratch);
    return F2BP_STATUS_SUCCESS;
}
