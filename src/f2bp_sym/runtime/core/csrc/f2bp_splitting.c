/*
 * f2bp_splitting.c -- Lie-group splitting for the F2BP (see f2bp_integrators.h).
 *
 * References
 *   [DLM] A. Dullweber, B. Leimkuhler, R. McLachlan, "Symplectic splitting methods for rigid
 *         body molecular dynamics", J. Chem. Phys. 107 (1997) 5840.
 *   [TW]  J. Touma, J. Wisdom, "Lie-Poisson integrators for rigid body dynamics in the solar
 *         system", Astron. J. 107 (1994) 1189.
 *   [Y]   H. Yoshida, "Construction of higher order symplectic integrators", Phys. Lett. A 150
 *         (1990) 262 (triple jump).
 *
 * C99, C standard library only; compile without -ffast-math.
 */
#include "f2bp_internal.h"

/* ------------------------------------------------------------------------------------------ */
/* Lie-group splitting                                                                        */
/*                                                                                            */
/* Inertial variables: r = R1 Gamma, pl = R1 P (relative linear momentum), spatial spin       */
/* angular momenta L1 = R1 Lambda1 with Lambda1 = Pi1 - Gamma x P = I1 Omega1 and             */
/* L2 = R2 Pi2 = R2 I2 Omega2, attitudes R1 and R2 = R1 R.  Then                               */
/*     H = |pl|^2 / (2 m) + L1.(R1 I1^-1 R1^T L1) / 2 + L2.(R2 I2^-1 R2^T L2) / 2 + V,          */
/*     V = V(Gamma, R) = V(R1^T r, R1^T R2).                                                  */
/* Exact sub-flows:                                                                           */
/*   drift  (|pl|^2/2m):  r += tau pl / m.                                                    */
/*   rotor  (T_rot, per body, in the principal frame B = R Q with I = Q diag(D) Q^T): the      */
/*          free-body Hamiltonian sum_k Lambda_k^2 / (2 D_k) (Lambda = B^T L) is split into    */
/*          its three terms; the flow of Lambda_k^2/(2 D_k) keeps L fixed and turns           */
/*          B <- B exp(theta hat(e_k)), theta = tau Lambda_k / D_k [DLM, TW]; the symmetric    */
/*          sequence 1(tau/2) 2(tau/2) 3(tau) 2(tau/2) 1(tau/2) is second order.               */
/*   kick   (V): configuration fixed, and in body frames (R1 constant)                        */
/*          dP/dt = -dV/dGamma, dPi2/dt = {Pi2,V},                                            */
/*          d(Lambda1)/dt = d(Pi1 - Gamma x P)/dt = {Pi1,V} - Gamma x dP/dt                   */
/*                        = {Pi1,V} + Gamma x dV/dGamma                                       */
/*          (Gamma and R do not move under V), so in inertial variables                       */
/*          pl += -tau R1 dV/dGamma, L1 += tau R1 ({Pi1,V} + Gamma x dV/dGamma),               */
/*          L2 += tau R2 {Pi2,V}.                                                             */
/*          Check: the total angular momentum L1 + L2 + r x pl = R1 (Pi1 + R Pi2) changes by    */
/*          tau R1 ({Pi1,V} + R {Pi2,V}), which vanishes because |Pi1 + R Pi2|^2 is a Casimir.  */
/* S2(tau) = kick(tau/2) o [rotor1, rotor2, drift](tau) o kick(tau/2) (the three middle flows  */
/* act on disjoint variables and commute); the force of the final half kick is cached for the */
/* first half kick of the next step, so one potential evaluation per S2.                      */
/* S4(h) = S2(w1 h) S2(w0 h) S2(w1 h), w1 = 1/(2 - 2^(1/3)), w0 = 1 - 2 w1 [Y].               */
/* After each step B1, B2 get one Newton-Schulz correction of round-off size (spl_reorth).     */
/* ------------------------------------------------------------------------------------------ */

/* integrator state (the whole work buffer, f2bp_splitting_work_size() doubles) */
enum { X_B1 = 0, X_B2 = 9, X_L1 = 18, X_L2 = 21, X_R = 24, X_PL = 27, X_N = 30 };
enum { K_FP = 0, K_F1 = 3, K_F2 = 6, K_N = 9 };
typedef struct spl_state {
    double t;
    /* the evolving state: B1 = R1 Q1 (9), B2 = R2 Q2 (9), L1 (3), L2 (3), r (3), pl (3) */
    double x[X_N];
    /* cached kick rates: -R1 dV/dGamma, R1 ({Pi1,V} + Gamma x dV/dGamma), R2 {Pi2,V} */
    double fk[K_N];
    int fvalid;       /* fk holds the rates at the current configuration */
    double Q1[9], Q2[9]; /* principal axes of I1, I2 in the body frames */
    double D1[3], D2[3]; /* principal moments */
    double m;         /* reduced mass */
    double z[F2BP_NSTATE]; /* scratch z */
    double pot[19];   /* scratch potential output */
    double bak[X_N];  /* backup of x */
    f2bp_fixed_grid grid; /* step grid of the current output interval */
    /* events: the state at the start of the last step, a backup of the current one, the
     * memory of the last terminal event and two scratch output rows */
    double evs_x[X_N], evs_fk[K_N], evb_x[X_N], evb_fk[K_N];
    int evs_fvalid, evb_fvalid;
    f2bp_ev_memory mem;
    double ya[F2BP_NSTATE_ATTITUDE], yb[F2BP_NSTATE_ATTITUDE];
} spl_state;

long f2bp_splitting_work_size(void)
{
    return F2BP_DOUBLES(sizeof(spl_state));
}

/* z (21) and R1 (9) from the inertial state */
static void spl_to_z(const spl_state *w, double *z, double *R1)
{
    double R2[9], R[9], P[3], G[3], gxp[3], tmp[3];
    int i;
    f2bp_mmt3(w->x + X_B1, w->Q1, R1); /* R1 = B1 Q1^T */
    f2bp_mmt3(w->x + X_B2, w->Q2, R2);
    f2bp_mtm3(R1, R2, R);                /* R = R1^T R2 */
    f2bp_mtv3(R1, w->x + X_R, G);
    f2bp_mtv3(R1, w->x + X_PL, P);
    f2bp_cross3(G, P, gxp);
    f2bp_mtv3(R1, w->x + X_L1, tmp);
    for (i = 0; i < 9; ++i) {
        z[i] = R[i];
    }
    for (i = 0; i < 3; ++i) {
        z[F2BP_PI1_OFFSET + i] = tmp[i] + gxp[i];
        z[F2BP_GAMMA_OFFSET + i] = G[i];
        z[F2BP_P_OFFSET + i] = P[i];
    }
    f2bp_mtv3(R2, w->x + X_L2, z + F2BP_PI2_OFFSET);
}

int f2bp_splitting_init(double *work, const double *z0, const double *R1_0, const double *p,
                        double t0)
{
    spl_state *w = (spl_state *)(void *)work;
    double R1[9], R2[9], lam[3], gxp[3];
    int i;
    memset(work, 0, (size_t)f2bp_splitting_work_size() * sizeof(double));
    w->t = t0;
    for (i = 0; i < 9; ++i) {
        R1[i] = R1_0 ? R1_0[i] : ((i % 4 == 0) ? 1.0 : 0.0);
    }
    f2bp_sym3_eigen(p + F2BP_PARAM_I1_OFFSET, w->D1, w->Q1);
    f2bp_sym3_eigen(p + F2BP_PARAM_I2_OFFSET, w->D2, w->Q2);
    for (i = 0; i < 3; ++i) {
        if (!(w->D1[i] > 0.0) || !(w->D2[i] > 0.0)) {
            return F2BP_STATUS_BAD_INPUT;
        }
    }
    if (!(p[F2BP_PARAM_M1_OFFSET] > 0.0) || !(p[F2BP_PARAM_M2_OFFSET] > 0.0)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    w->m = p[F2BP_PARAM_M1_OFFSET] * p[F2BP_PARAM_M2_OFFSET] /
           (p[F2BP_PARAM_M1_OFFSET] + p[F2BP_PARAM_M2_OFFSET]);
    f2bp_mm3(R1, z0, R2); /* R2 = R1 R */
    f2bp_mv3(R1, z0 + F2BP_GAMMA_OFFSET, w->x + X_R);
    f2bp_mv3(R1, z0 + F2BP_P_OFFSET, w->x + X_PL);
    f2bp_cross3(z0 + F2BP_GAMMA_OFFSET, z0 + F2BP_P_OFFSET, gxp);
    for (i = 0; i < 3; ++i) {
        lam[i] = z0[F2BP_PI1_OFFSET + i] - gxp[i];
    }
    f2bp_mv3(R1, lam, w->x + X_L1);
    f2bp_mv3(R2, z0 + F2BP_PI2_OFFSET, w->x + X_L2);
    f2bp_mm3(R1, w->Q1, w->x + X_B1);
    f2bp_mm3(R2, w->Q2, w->x + X_B2);
    w->fvalid = 0;
    w->mem.index = -1;
    return (isfinite(w->t) && f2bp_all_finite(w->x, X_N) && f2bp_all_finite(w->Q1, 9) &&
            f2bp_all_finite(w->Q2, 9) && f2bp_all_finite(w->D1, 3) && f2bp_all_finite(w->D2, 3) &&
            isfinite(w->m))
               ? F2BP_STATUS_SUCCESS
               : F2BP_STATUS_NONFINITE;
}

void f2bp_splitting_current(const double *work, double *t, double *y30)
{
    const spl_state *w = (const spl_state *)(const void *)work;
    *t = w->t;
    spl_to_z(w, y30, y30 + F2BP_R1_OFFSET);
}

/* evaluate the potential at the current configuration and cache the kick rates */
static void spl_force(spl_state *w, f2bp_rhs_fn potential, const double *p, f2bp_stats *stats)
{
    double R1[9], R2[9], tmp[3], gxd[3];
    double *z = w->z, *pot = w->pot;
    int i;
    spl_to_z(w, z, R1);
    f2bp_mm3(R1, z, R2);
    potential(z, p, pot);
    stats->nfev += 1;
    /* pot: [V, dV/dGamma 1..3, dV/dR 4..12, {Pi1,V} 13..15, {Pi2,V} 16..18] */
    f2bp_mv3(R1, pot + 1, tmp);
    for (i = 0; i < 3; ++i) {
        w->fk[K_FP + i] = -tmp[i];
    }
    f2bp_cross3(z + F2BP_GAMMA_OFFSET, pot + 1, gxd);
    for (i = 0; i < 3; ++i) {
        tmp[i] = pot[13 + i] + gxd[i];
    }
    f2bp_mv3(R1, tmp, w->fk + K_F1);
    f2bp_mv3(R2, pot + 16, w->fk + K_F2);
    w->fvalid = 1.0;
}

static void spl_kick(spl_state *w, double tau)
{
    int i;
    for (i = 0; i < 3; ++i) {
        w->x[X_PL + i] += tau * w->fk[K_FP + i];
        w->x[X_L1 + i] += tau * w->fk[K_F1 + i];
        w->x[X_L2 + i] += tau * w->fk[K_F2 + i];
    }
}

/* B <- B exp(theta hat(e_k)), theta = tau (B^T L)_k / D_k */
static void spl_axis(double *B, const double *L, const double *D, int k, double tau)
{
    const int a = (k + 1) % 3, b = (k + 2) % 3;
    const double lam = B[k] * L[0] + B[3 + k] * L[1] + B[6 + k] * L[2];
    const double theta = tau * lam / D[k], c = cos(theta), s = sin(theta);
    int row;
    for (row = 0; row < 3; ++row) {
        const double ba = B[3 * row + a], bb = B[3 * row + b];
        B[3 * row + a] = c * ba + s * bb;
        B[3 * row + b] = -s * ba + c * bb;
    }
}

static void spl_rotor(double *B, const double *L, const double *D, double tau)
{
    spl_axis(B, L, D, 0, 0.5 * tau);
    spl_axis(B, L, D, 1, 0.5 * tau);
    spl_axis(B, L, D, 2, tau);
    spl_axis(B, L, D, 1, 0.5 * tau);
    spl_axis(B, L, D, 0, 0.5 * tau);
}

/* one Newton-Schulz step towards the nearest orthogonal matrix, B <- B (3 I - B^T B) / 2.
 * B is orthogonal up to the round-off of the rotations applied to it, so this is a correction
 * of round-off size: it keeps the attitude orthogonal to ~1e-16 instead of letting the
 * round-off random-walk away over millions of steps, without changing the method otherwise. */
static void spl_reorth(double *B)
{
    double BtB[9], E[9], BE[9];
    int i;
    f2bp_mtm3(B, B, BtB);
    for (i = 0; i < 9; ++i) {
        E[i] = ((i % 4 == 0) ? 1.0 : 0.0) - BtB[i];
    }
    f2bp_mm3(B, E, BE);
    for (i = 0; i < 9; ++i) {
        B[i] += 0.5 * BE[i];
    }
}

static void spl_s2(spl_state *w, f2bp_rhs_fn potential, const double *p, double tau,
                   f2bp_stats *stats)
{
    int i;
    const double im = tau / w->m;
    if (w->fvalid == 0.0) {
        spl_force(w, potential, p, stats);
    }
    spl_kick(w, 0.5 * tau);
    spl_rotor(w->x + X_B1, w->x + X_L1, w->D1, tau);
    spl_rotor(w->x + X_B2, w->x + X_L2, w->D2, tau);
    for (i = 0; i < 3; ++i) {
        w->x[X_R + i] += im * w->x[X_PL + i];
    }
    spl_force(w, potential, p, stats);
    spl_kick(w, 0.5 * tau);
}

typedef struct spl_ctx {
    spl_state *w;
    f2bp_rhs_fn potential;
    const double *p;
    double w0, w1; /* Yoshida weights */
    int order;
} spl_ctx;

/* the composition of one step of size dt (no check) */
static void spl_advance(const spl_ctx *c, double dt, f2bp_stats *stats)
{
    spl_state *w = c->w;
    if (c->order == 2) {
        spl_s2(w, c->potential, c->p, dt, stats);
    } else {
        spl_s2(w, c->potential, c->p, c->w1 * dt, stats);
        spl_s2(w, c->potential, c->p, c->w0 * dt, stats);
        spl_s2(w, c->potential, c->p, c->w1 * dt, stats);
    }
    spl_reorth(w->x + X_B1);
    spl_reorth(w->x + X_B2);
}

static int spl_step(void *vctx, double dt, int keep, f2bp_stats *stats)
{
    spl_ctx *c = (spl_ctx *)vctx;
    spl_state *w = c->w;
    memcpy(w->bak, w->x, sizeof w->x);
    if (keep) {
        memcpy(w->evs_x, w->x, sizeof w->x);
        memcpy(w->evs_fk, w->fk, sizeof w->fk);
        w->evs_fvalid = w->fvalid;
    }
    spl_advance(c, dt, stats);
    if (!f2bp_all_finite(w->x, X_N) || !f2bp_all_finite(w->fk, K_N)) {
        /* restore the last finite state */
        memcpy(w->x, w->bak, sizeof w->x);
        w->fvalid = 0;
        return F2BP_STATUS_NONFINITE;
    }
    return F2BP_STATUS_SUCCESS;
}

static void spl_output(void *vctx, double *row)
{
    spl_to_z(((spl_ctx *)vctx)->w, row, row + F2BP_R1_OFFSET);
}

/* the current state := the state at the start of the last step advanced by s */
static void spl_land(void *vctx, double s, f2bp_stats *stats)
{
    spl_ctx *c = (spl_ctx *)vctx;
    spl_state *w = c->w;
    memcpy(w->x, w->evs_x, sizeof w->x);
    memcpy(w->fk, w->evs_fk, sizeof w->fk);
    w->fvalid = w->evs_fvalid;
    spl_advance(c, s, stats);
}

static void spl_restep(void *vctx, double s, double *row, f2bp_stats *stats)
{
    spl_ctx *c = (spl_ctx *)vctx;
    spl_state *w = c->w;
    memcpy(w->evb_x, w->x, sizeof w->x);
    memcpy(w->evb_fk, w->fk, sizeof w->fk);
    w->evb_fvalid = w->fvalid;
    spl_land(vctx, s, stats);
    spl_output(vctx, row);
    memcpy(w->x, w->evb_x, sizeof w->x);
    memcpy(w->fk, w->evb_fk, sizeof w->fk);
    w->fvalid = w->evb_fvalid;
}

int f2bp_splitting_run(double *work, f2bp_rhs_fn potential, const double *p,
                       const double *t_eval, long nout, double *yout,
                       const f2bp_options *opt, f2bp_stats *stats)
{
    const double h = opt->h;
    spl_ctx c;
    f2bp_fixed_method m;
    int status;

    c.w = (spl_state *)(void *)work;
    c.potential = potential;
    c.p = p;
    c.w1 = 1.0 / (2.0 - cbrt(2.0));
    c.w0 = 1.0 - 2.0 * c.w1;
    c.order = opt->order;
    m.step = spl_step;
    m.output = spl_output;
    m.restep = spl_restep;
    m.land = spl_land;
    m.ctx = &c;
    m.dim = F2BP_NSTATE_ATTITUDE;
    m.ya = c.w->ya;
    m.yb = c.w->yb;
    m.mem = &c.w->mem;
    if (nout < 0 || !(h > 0.0) || !isfinite(h) || (opt->order != 2 && opt->order != 4) ||
        !f2bp_check_times(t_eval, nout, c.w->t) ||
        !f2bp_events_valid(opt, F2BP_NSTATE_ATTITUDE)) {
        status = F2BP_STATUS_BAD_INPUT;
    } else {
        status = f2bp_fixed_grid_run(&m, &c.w->t, &c.w->grid, t_eval, nout, yout, opt, stats);
    }
    stats->t = c.w->t;
    stats->status = status;
    return status;
}

