/*
 * f2bp_dop853_lockstep.c -- DOP853 for many states in lockstep (see f2bp_integrators.h,
 * "Batched stepping", f2bp_batch_run_vec).
 *
 * One job: advance lanes (opened f2bp_dop_lane, one per state) together, round by round, in
 * groups of LOCKSTEP_GROUP lanes (one group after the other).  In a round every open lane takes one step attempt of its own size h: the twelve stage
 * evaluations, k_12 = f(y_new) of the accepted lanes and the three dense-output stages of the
 * lanes that need them are each done for all the lanes of the group concerned in one call of the
 * vectorised rhs (states and parameter rows gathered into contiguous arrays); everything else
 * (error control, accept/reject, outputs, events, step limit, t_end) is the lane's own, in the
 * phases of f2bp_dop853.c shared with f2bp_dop853_run.  As the vectorised rhs gives the
 * values of the scalar rhs bit for bit, a lane's results are those of f2bp_dop853_run on that
 * state alone.  A lane that closes (done, failed, step limit) leaves the others unchanged.
 *
 * C99, C standard library only; compile without -ffast-math.
 */
#include "f2bp_internal.h"

typedef struct lockstep_bufs {
    double *zb, *ob, *pb; /* stage arguments, stage values (m x n), parameter rows (m x p_len) */
    long *gathered;       /* the lanes whose rows are in pb (ngathered of them) */
    long ngathered;
} lockstep_bufs;

/* stage s (1..15; 12: f(y_new)) of the lanes lanes[sel[0..m-1]] through one call of fv */
static void lockstep_eval(f2bp_dop_lane *lanes, const long *sel, long m, int s, long n,
                          f2bp_rhs_vecp_fn fv, long p_len, lockstep_bufs *b)
{
    long a;
    int same;
    if (m == 0) {
        return;
    }
    for (a = 0; a < m; ++a) {
        const f2bp_dop_lane *L = lanes + sel[a];
        if (s == 12) {
            memcpy(b->zb + a * n, L->ynew, (size_t)n * sizeof(double));
        } else {
            f2bp_dop_lane_stage(L, s, b->zb + a * n);
        }
    }
    if (p_len > 0) { /* one parameter row per lane, gathered when the set of lanes changed */
        same = b->ngathered == m;
        for (a = 0; same && a < m; ++a) {
            same = b->gathered[a] == sel[a];
        }
        if (!same) {
            for (a = 0; a < m; ++a) {
                memcpy(b->pb + a * p_len, lanes[sel[a]].p, (size_t)p_len * sizeof(double));
                b->gathered[a] = sel[a];
            }
            b->ngathered = m;
        }
        fv(m, b->zb, b->pb, p_len, b->ob);
    } else {
        fv(m, b->zb, lanes[sel[0]].p, 0, b->ob);
    }
    for (a = 0; a < m; ++a) {
        memcpy(lanes[sel[a]].k + s * n, b->ob + a * n, (size_t)n * sizeof(double));
    }
}

long f2bp_dop853_lockstep_scratch(long nl, long n, long p_len)
{
    const long nb = nl > 0 ? nl : 1;
    /* zb, ob (nb n each), pb (nb p_len), gathered, act, sub, dns (nb longs each) */
    return nb * (2 * n + (p_len > 0 ? p_len : 0)) + 4 * nb * F2BP_DOUBLES(sizeof(long));
}

/* The lanes are advanced in groups of LOCKSTEP_GROUP, one group after the other, so that the
 * working set of a group (a lane's work buffer is 29 n doubles, 4.9 kB for n = 21) stays in
 * the inner caches: with 256 lanes at once the stage combinations and error norms ran ~20 %
 * slower per lane than with 16 (benchmarks/dop853_overhead.py); groups of 4, 8 and 16
 * measured alike.  The lanes are independent, so the grouping changes no lane's results. */
#define LOCKSTEP_GROUP 16

static void lockstep_group(long nl, f2bp_dop_lane *lanes, long n, f2bp_rhs_vecp_fn fv,
                           long p_len, double *scratch);

void f2bp_dop853_lockstep(long nl, f2bp_dop_lane *lanes, long n, f2bp_rhs_vecp_fn fv,
                          long p_len, double *scratch)
{
    long g;
    for (g = 0; g < nl; g += LOCKSTEP_GROUP) {
        lockstep_group(nl - g < LOCKSTEP_GROUP ? nl - g : LOCKSTEP_GROUP, lanes + g, n, fv,
                       p_len, scratch);
    }
}

static void lockstep_group(long nl, f2bp_dop_lane *lanes, long n, f2bp_rhs_vecp_fn fv,
                           long p_len, double *scratch)
{
    lockstep_bufs b;
    long *act, *sub, *dns;
    long na = 0, m, md, a;
    int s;
    const long nb = nl > 0 ? nl : 1;
    b.zb = scratch;
    b.ob = b.zb + nb * n;
    b.pb = b.ob + nb * n;
    b.gathered = (long *)(void *)(b.pb + nb * (p_len > 0 ? p_len : 0));
    b.ngathered = 0;
    act = b.gathered + nb;
    sub = act + nb;
    dns = sub + nb;
    for (a = 0; a < nl; ++a) {
        if (lanes[a].open) {
            act[na++] = a;
        }
    }
    while (na > 0) {
        m = 0;
        for (a = 0; a < na; ++a) { /* outputs reached; who steps */
            if (f2bp_dop_lane_next(lanes + act[a])) {
                act[m++] = act[a];
            }
        }
        na = m;
        for (s = 1; s < 12; ++s) {
            lockstep_eval(lanes, act, na, s, n, fv, p_len, &b);
        }
        m = 0;
        for (a = 0; a < na; ++a) {
            if (f2bp_dop_lane_estimate(lanes + act[a])) {
                sub[m++] = act[a];
            }
        }
        lockstep_eval(lanes, sub, m, 12, n, fv, p_len, &b);
        md = 0;
        for (a = 0; a < m; ++a) {
            if (f2bp_dop_lane_accepted(lanes + sub[a]) == 1) {
                dns[md++] = sub[a];
            }
        }
        for (s = 13; s < 16; ++s) {
            lockstep_eval(lanes, dns, md, s, n, fv, p_len, &b);
        }
        for (a = 0; a < md; ++a) {
            f2bp_dop_lane_dense_end(lanes + dns[a]);
        }
        for (a = 0; a < m; ++a) {
            if (lanes[sub[a]].open) {
                f2bp_dop_lane_finish(lanes + sub[a]);
            }
        }
        m = 0;
        for (a = 0; a < na; ++a) {
            if (lanes[act[a]].open) {
                act[m++] = act[a];
            }
        }
        na = m;
    }
}
