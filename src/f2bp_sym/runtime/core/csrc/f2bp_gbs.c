/*
 * f2bp_gbs.c -- Gragg-Bulirsch-Stoer extrapolation (see f2bp_integrators.h).
 *
 * Reference
 *   [HNW] E. Hairer, S. P. Norsett, G. Wanner, Solving Ordinary Differential Equations I,
 *         2nd ed., Springer 1993, Sec. II.9 (GBS extrapolation: Gragg's midpoint rule,
 *         Aitken-Neville extrapolation, order and step-size control, dense output),
 *         implemented here from the book's description.
 *
 * C99, C standard library only; compile without -ffast-math.
 */
#include "f2bp_internal.h"

/* ------------------------------------------------------------------------------------------ */
/* GBS: Gragg-Bulirsch-Stoer extrapolation ([HNW] Sec. II.9)                                  */
/*                                                                                            */
/* One step of size H from (t, y):                                                            */
/*   row j (j = 1..k+1, n_j = 2j substeps of h = H / n_j): Gragg's explicit midpoint rule      */
/*       z_0 = 0,  z_1 = h f(y),  z_{i+1} = z_{i-1} + 2 h f(y + z_i)   (i = 1..n_j - 1),       */
/*   without the smoothing step, T_j1 = z_{n_j} (an increment: y is added at the end);         */
/*   Aitken-Neville extrapolation in h^2:                                                     */
/*       T_{j,l+1} = T_{j,l} + (T_{j,l} - T_{j-1,l}) / ((n_j / n_{j-l})^2 - 1);                 */
/*   error estimate err_j = || T_jj - T_{j,j-1} || (RMS norm scaled by atol + rtol |y|).       */
/* Order and step size control as described in [HNW] II.9: the step is accepted in line       */
/* k - 1, k or k + 1 of the tableau as soon as err_j <= 1 there, rejected early when the      */
/* convergence monitor predicts failure (err_{k-1} > (n_{k+1} n_k / n_1^2)^2, err_k >          */
/* (n_{k+1} / n_1)^2, err_{k+1} > 1); each row j gives the step H_j = H / fac_j with           */
/* fac_j = (err_j / S1)^(1/(2j-1)) / S2 (bounded) and the work per unit step                   */
/* W_j = A_j / H_j (A_j = right-hand side evaluations for rows 1..j, here 1 + j^2); the next  */
/* order is the neighbour of the accepted column with the least W_j.                          */
/* Asymptotic-regime check (ours, from the error expansion of the tableau in [HNW] II.9):     */
/* err_j estimates the error of T_{j,j-1}; the accepted T_jj is better only while the tableau */
/* is in its asymptotic regime.  q_j = (err_j / err_{j-1}) (n_j / n_1)^2 estimates the ratio  */
/* error(T_jj) / error(T_{j,j-1}); above QMAX err_j is multiplied by q_j / QMAX (on long steps */
/* of an e = 0.6 Kepler orbit the plain estimate let local errors of 3 x tol through).        */
/* Dense output: its error estimate (the interpolant minus the one of one degree less, at     */
/* theta = 1/4, 3/4) must be <= 1 in the norm of the tolerance (floor 4 eps relative) when an */
/* output lies inside the step; otherwise the step is redone shorter (H (1/e)^(1/(S+4))), and */
/* the next step is shortened or ends exactly on the output time by prediction.               */
/*                                                                                            */
/* Arithmetic: the midpoint chains and the tableau hold increments (small numbers), the       */
/* right-hand side is evaluated at y + (ylo + z_i); y and t are carried with their rounding    */
/* errors (TwoSum, as in the compensated DOP853), so that round-off per step is of the size    */
/* of eps |increment| instead of eps |y|.                                                      */
/*                                                                                            */
/* Dense output (after [HNW] II.9, "dense output"; our variant, no extra evaluations): at the  */
/* midpoint x + H/2 every row j has its own midpoint index m = j, whose parity alternates      */
/* with j; within one parity class the values z_m, f_m, (f_{m+1} - f_{m-1}) / (2h) and        */
/* (f_{m+2} - 2 f_m + f_{m-2}) / (2h)^2 (approximations of y, y', y'', y''' at the midpoint)   */
/* have expansions in h^2 and are extrapolated over the rows of the class of the accepted     */
/* column kc.  The interpolant P(theta), theta = (x - t) / H, of degree S + 4 (S <= 3) matches */
/* these S + 1 midpoint derivatives and y, H f at both ends of the step.  It is only built   */
/* when an output time falls in the step.                                                     */
/* With the odex sequence (n_j = 4 j - 2, all midpoints odd) the dense output is instead     */
/* Hairer & Ostermann's (gbs_dense_odd): midpoint derivatives up to 2 kc - 4 from central    */
/* differences of f along each row, built on every accepted step, its error estimate in the  */
/* step-size control (a step whose interpolant is not within the tolerance is rejected), so  */
/* the steps never depend on the output times.                                                */
/* ------------------------------------------------------------------------------------------ */

#define GBS_KMAX F2BP_GBS_KMAX
static const double GBS_S1 = 0.65;  /* safety factors in the step-size formula */
static const double GBS_S2 = 0.94;
static const double GBS_FMIN = 0.02; /* H_new / H <= 1 / FMIN^(1/(2j-1)) ... */
static const double GBS_FMAX = 4.0;  /* ... and >= 1 / (FMAX / FMIN^(1/(2j-1))) */
static const double GBS_FDEC = 0.9;  /* lower the order when W_{k-1} < FDEC W_k */
static const double GBS_FINC = 0.9;  /* raise the order when W_k < FINC W_{k-1} */
/* largest accepted q_j = (err_j / err_{j-1}) (n_j / n_1)^2, the estimated ratio of the errors
 * of T_jj and T_{j,j-1}; above it err_j is scaled by q_j / QMAX (see the header comment) */
static const double GBS_QMAX = 0.1;
static const double GBS_DSAFE = 0.9; /* safety factor of the dense-output step limit */
static const double GBS_DTOL = 1.0; /* accepted dense-output error estimate */
/* relative floor of the dense-output tolerance: an interpolated double is not more accurate */
static const double GBS_DEPS = 4.0 * DBL_EPSILON;

/* step-number sequences (F2BP_GBS_SEQ_*) and their number of rows */
static const int GBS_SEQ[4][GBS_KMAX] = {
    {2, 4, 6, 8, 10, 12, 14, 16, 18, 20},     /* harmonic (Deuflhard) */
    {2, 4, 6, 8, 12, 16, 24, 32, 48, 64},     /* Bulirsch */
    {2, 4, 8, 16, 32, 64, 128, 256, 0, 0},    /* Romberg */
    {2, 6, 10, 14, 18, 22, 26, 30, 34, 38},   /* n_j = 4 j - 2 ([HNW] II.9, odd n_j / 2) */
};
static const int GBS_ROWS[4] = {10, 10, 8, 10};
/* vectors of midpoint data per row: 4 for the parity-class dense output, 2 j for row j of the
 * odd-midpoint sequence (z_m and the 2 j - 1 derivative approximations) */
#define GBS_DSTRIDE (2 * GBS_KMAX)
/* the largest step count of a row, and the dense coefficients: mu + 1 <= 2 KMAX midpoint terms
 * and 4 Hermite terms */
#define GBS_NMAX 38
#define GBS_PCOUNT (2 * GBS_KMAX + 4)
/* odd-midpoint dense output: the highest midpoint derivative is mu = 2 kc - 1 - GBS_MUDIF (the
 * choice is explained at gbs_dense_odd) */
static const int GBS_MUDIF = 3;

/* work layout: header, then n-vectors */
typedef struct gbs_state {
    double t, tlo;         /* current time t + tlo */
    double H;              /* next step size */
    double t_old, tolo;    /* start of the last accepted step */
    double h_old;          /* size of the last accepted step */
    double eint, hint;     /* dense-output error estimate of the last step that built it, its H */
    int k;                 /* next order (tableau rows k - 1 .. k + 1) */
    int started, reject, nonfin;
    int dense;             /* dense output of [t_old, t] is available */
    int ds;                /* degree parameter S of that dense output */
    int sint;              /* S of the step of eint */
    int seq;               /* step-number sequence (F2BP_GBS_SEQ_*) */
    f2bp_ev_memory mem;    /* event memory (terminal events) */
} gbs_state;

#define GW_HDR F2BP_DOUBLES(sizeof(gbs_state))
enum {
    GV_Y = 0, GV_YLO, GV_F0, GV_YNEW, GV_YNEWLO, GV_FNEW, GV_ARG, GV_ZA, GV_ZB, GV_ZALO,
    GV_ZBLO, GV_SCAL, GV_T1LO, GV_YOLD, GV_YOLDLO, GV_T, /* tableau: GBS_KMAX vectors */
    GV_TL = GV_T + GBS_KMAX,                       /* its lo parts */
    GV_D = GV_TL + GBS_KMAX,                       /* midpoint data: GBS_DSTRIDE per row */
    GV_FQ = GV_D + GBS_DSTRIDE * GBS_KMAX,         /* f along one row's chain */
    GV_P = GV_FQ + GBS_NMAX,                       /* dense coefficients */
    GV_COUNT = GV_P + GBS_PCOUNT
};

long f2bp_gbs_work_size(long n)
{
    return GW_HDR + (long)GV_COUNT * n;
}

int f2bp_gbs_init(double *work, long n, double t0, const double *y0)
{
    gbs_state *st = (gbs_state *)(void *)work;
    memset(work, 0, (size_t)f2bp_gbs_work_size(n) * sizeof(double));
    st->t = t0;
    st->t_old = t0;
    st->seq = F2BP_GBS_SEQ_ROMBERG;
    st->mem.index = -1;
    memcpy(work + GW_HDR + GV_Y * n, y0, (size_t)n * sizeof(double));
    return F2BP_STATUS_SUCCESS;
}

int f2bp_gbs_set_sequence(double *work, int seq)
{
    gbs_state *st = (gbs_state *)(void *)work;
    if (seq < 0 || seq > 3 || (st->started && seq != st->seq)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    st->seq = seq;
    return F2BP_STATUS_SUCCESS;
}

void f2bp_gbs_current(const double *work, long n, double *t, double *y)
{
    const gbs_state *st = (const gbs_state *)(const void *)work;
    *t = st->t;
    memcpy(y, work + GW_HDR + GV_Y * n, (size_t)n * sizeof(double));
}

/* scratch of one row */
typedef struct gbs_chain {
    double *za, *zb, *zalo, *zblo, *arg, *t1, *t1lo;
    double *fq; /* f_1 .. f_{nj-1} of the row (odd-midpoint sequence), else NULL */
} gbs_chain;

/* row with nj substeps: the midpoint chain in increments, carried as hi + lo pairs (TwoSum,
 * fma), T_j1 = t1 + t1lo; and the midpoint data (D == NULL: none), m = nj / 2:
 * without c->fq: D[0] = z_m, D[1] = f_m, D[2] = f_{m+1} - f_{m-1},
 *                D[3] = f_{m+2} - 2 f_m + f_{m-2};
 * with c->fq (odd m, row j = (nj + 2) / 4): D[0] = z_m and, for d = 0 .. 2 j - 2,
 *   D[d + 1] = H^(d+1) / (d+1)! * delta^d f_m / (2h)^d = H m^d delta^d f_m / (d+1)!,
 *   delta g_i = g_{i+1} - g_{i-1} (the central difference of step 2h, [HNW] II.9), which
 *   uses f_{m-d} .. f_{m+d}, all inside f_1 .. f_{nj-1}; delta^d f_m / (2h)^d approximates
 *   y^(d+1)(x + H/2) with an error expansion in h^2 when m is odd in every row ([HNW] II.9,
 *   "Dense output"), so these values extrapolate in h^2 over the rows */
static void gbs_row(f2bp_rhs_fn f, const double *p, long n, const double *y, const double *ylo,
                    const double *f0, double H, int nj, const gbs_chain *c, double *D,
                    long *nfev)
{
    const int m = nj / 2;
    const double h = H / (double)nj, h2 = 2.0 * h;
    double *za = c->za, *zb = c->zb, *zalo = c->zalo, *zblo = c->zblo, *fq = c->t1;
    double *D0 = D, *D1 = D + n, *D2 = D + 2 * n, *D3 = D + 3 * n;
    const int odd = D != NULL && c->fq != NULL, plain = D != NULL && c->fq == NULL;
    long i;
    int q;
    for (i = 0; i < n; ++i) {
        za[i] = 0.0;
        zalo[i] = 0.0;
        zb[i] = h * f0[i];
        zblo[i] = fma(h, f0[i], -zb[i]);
    }
    if (plain) {
        for (i = 0; i < n; ++i) {
            D2[i] = 0.0;
            D3[i] = 0.0;
        }
    }
    if (!plain) {
        /* no parity-class data */
    } else if (m - 2 == 0) {
        memcpy(D3, f0, (size_t)n * sizeof(double));
    } else if (m - 1 == 0) {
        for (i = 0; i < n; ++i) {
            D2[i] = -f0[i];
        }
    }
    for (q = 1; q < nj; ++q) {
        if (q == m && D != NULL) {
            for (i = 0; i < n; ++i) {
                D0[i] = zb[i] + zblo[i];
            }
        }
        for (i = 0; i < n; ++i) {
            c->arg[i] = y[i] + (ylo[i] + zb[i]);
        }
        f(c->arg, p, fq);
        if (odd) {
            memcpy(c->fq + (long)(q - 1) * n, fq, (size_t)n * sizeof(double));
        } else if (plain && q >= m - 2 && q <= m + 2) {
            for (i = 0; i < n; ++i) {
                switch (q - m) {
                case -2: D3[i] = fq[i]; break;
                case -1: D2[i] = -fq[i]; break;
                case 0: D1[i] = fq[i]; D3[i] -= 2.0 * fq[i]; break;
                case 1: D2[i] += fq[i]; break;
                default: D3[i] += fq[i]; break;
                }
            }
        }
        for (i = 0; i < n; ++i) {
            /* z_{q+1} = z_{q-1} + 2 h f_q */
            const double pr = h2 * fq[i], pe = fma(h2, fq[i], -pr);
            double e, lo;
            const double s = f2bp_two_sum(za[i], pr, &e);
            lo = zalo[i] + (e + pe);
            za[i] = zb[i];
            zalo[i] = zblo[i];
            zb[i] = f2bp_two_sum(s, lo, &zblo[i]);
        }
    }
    *nfev += nj - 1;
    memcpy(c->t1, zb, (size_t)n * sizeof(double));
    memcpy(c->t1lo, zblo, (size_t)n * sizeof(double));
    if (odd) {
        const int dmax = (nj + 2) / 2 - 2; /* 2 j - 2 */
        double g[GBS_NMAX + 1], gn[GBS_NMAX + 1];
        int d, a;
        for (i = 0; i < n; ++i) {
            double sc = H; /* H m^d / (d+1)! */
            for (q = 1; q < nj; ++q) {
                g[q] = c->fq[(long)(q - 1) * n + i];
            }
            D[n + i] = H * g[m];
            for (d = 1; d <= dmax; ++d) {
                /* g holds delta^(d-1) f on indices d .. nj - d; now delta^d f on d+1 .. nj-d-1 */
                for (a = d + 1; a <= nj - d - 1; ++a) {
                    gn[a] = g[a + 1] - g[a - 1];
                }
                for (a = d + 1; a <= nj - d - 1; ++a) {
                    g[a] = gn[a];
                }
                sc *= (double)m / (double)(d + 1);
                D[(long)(d + 1) * n + i] = sc * g[m];
            }
        }
    }
}

/* insert row j (1-based; T_j1 = t1 + t1lo) into the tableau (T, TL): vectors l = 0..j-1 hold
 * T_{j-1,l+1} as hi + lo pairs before, T_{j,l+1} after */
static void gbs_extrapolate(long n, double *T, double *TL, int j, const int *seq,
                            const double *t1, const double *t1lo)
{
    long i;
    int l;
    for (i = 0; i < n; ++i) {
        double v = t1[i], vl = t1lo[i], e;
        for (l = 1; l < j; ++l) {
            const double r = (double)seq[j - 1] / (double)seq[j - 1 - l];
            const double old = T[(l - 1) * n + i], oldl = TL[(l - 1) * n + i];
            const double d = (v - old) + (vl - oldl);
            T[(l - 1) * n + i] = v;
            TL[(l - 1) * n + i] = vl;
            v = f2bp_two_sum(v, d / (r * r - 1.0), &e);
            vl += e;
        }
        T[(j - 1) * n + i] = f2bp_two_sum(v, vl, &TL[(j - 1) * n + i]);
    }
}

/* Neville extrapolation to h = 0 of v[0..L-1], computed with js[0..L-1] substeps (h ~ 1 / js) */
static double gbs_neville(double *v, const int *js, int L)
{
    int l, r;
    for (l = 1; l < L; ++l) {
        for (r = L - 1; r >= l; --r) {
            const double q = (double)js[r] / (double)js[r - l];
            v[r] = v[r] + (v[r] - v[r - 1]) / (q * q - 1.0);
        }
    }
    return v[L - 1];
}

/* Mi = M^-1 for a 4x4 matrix (Gauss-Jordan, partial pivoting) */
static void gbs_inv4(double M[4][4], double Mi[4][4])
{
    double a[4][8];
    int r, c, piv, rr;
    for (r = 0; r < 4; ++r) {
        for (c = 0; c < 4; ++c) {
            a[r][c] = M[r][c];
            a[r][4 + c] = (r == c) ? 1.0 : 0.0;
        }
    }
    for (c = 0; c < 4; ++c) {
        piv = c;
        for (r = c + 1; r < 4; ++r) {
            if (fabs(a[r][c]) > fabs(a[piv][c])) {
                piv = r;
            }
        }
        if (piv != c) {
            for (rr = 0; rr < 8; ++rr) {
                const double tmp = a[c][rr];
                a[c][rr] = a[piv][rr];
                a[piv][rr] = tmp;
            }
        }
        for (r = 0; r < 4; ++r) {
            if (r != c) {
                const double fct = a[r][c] / a[c][c];
                for (rr = c; rr < 8; ++rr) {
                    a[r][rr] -= fct * a[c][rr];
                }
            }
        }
    }
    for (r = 0; r < 4; ++r) {
        for (c = 0; c < 4; ++c) {
            Mi[r][c] = a[r][4 + c] / a[r][r];
        }
    }
}

/* dense output coefficients of the accepted step (column kc, increment dy, step H):
 * P(theta) = sum_{s<=S} B_s u^s + u^(S+1) (C_0 + C_1 u + C_2 u^2 + C_3 u^3), u = theta - 1/2,
 * stored in P[0..3] = B (zero above S), P[4..7] = C; returns S */
static int gbs_dense(long n, const unsigned char *mask, const double *D, int kc,
                     const int *seq, double H,
                     const double *f0, const double *fnew, const double *dy, double *P,
                     const double *scal, double *errint)
{
    static const double fact[4] = {1.0, 1.0, 2.0, 6.0};
    int js[GBS_KMAX], nrow[4], rows[4][GBS_KMAX], S = 0, s, j, l, q, r, c;
    const int par = (seq[kc - 1] / 2) % 2;
    double M[4][4], Mi[4][4], Ml[4][4], Mli[4][4], v[GBS_KMAX], esum = 0.0;
    long i;
    for (s = 0; s < 4; ++s) {
        nrow[s] = 0;
        for (j = 1; j <= kc; ++j) {
            const int m = seq[j - 1] / 2;
            if (m % 2 == par && m >= s) {
                rows[s][nrow[s]++] = j;
            }
        }
        if (nrow[s] > 0) {
            S = s;
        }
    }
    q = S + 1;
    for (r = 0; r < 2; ++r) {
        const double u = r == 0 ? -0.5 : 0.5;
        for (c = 0; c < 4; ++c) {
            M[2 * r][c] = pow(u, q + c);
            M[2 * r + 1][c] = (double)(q + c) * pow(u, q + c - 1);
        }
    }
    gbs_inv4(M, Mi);
    /* the interpolant of one degree less (without the midpoint derivative of order S) */
    for (r = 0; r < 2; ++r) {
        const double u = r == 0 ? -0.5 : 0.5;
        for (c = 0; c < 4; ++c) {
            Ml[2 * r][c] = pow(u, S + c);
            Ml[2 * r + 1][c] = (double)(S + c) * (S + c == 0 ? 0.0 : pow(u, S + c - 1));
        }
    }
    gbs_inv4(Ml, Mli);
    for (i = 0; i < n; ++i) {
        double B[4] = {0.0, 0.0, 0.0, 0.0}, rhs[4], Qm, Qp, dQm, dQp;
        for (s = 0; s <= S; ++s) {
            for (l = 0; l < nrow[s]; ++l) {
                const int jj = rows[s][l];
                const double half = 0.5 * (double)seq[jj - 1]; /* n_j / 2 */
                const double raw = D[((jj - 1) * GBS_DSTRIDE + s) * n + i];
                js[l] = seq[jj - 1];
                v[l] = s == 0 ? raw : s == 1 ? H * raw : s == 2 ? H * half * raw
                                                                : H * half * half * raw;
            }
            B[s] = gbs_neville(v, js, nrow[s]) / fact[s];
        }
        Qm = B[0] - 0.5 * B[1] + 0.25 * B[2] - 0.125 * B[3];
        Qp = B[0] + 0.5 * B[1] + 0.25 * B[2] + 0.125 * B[3];
        dQm = B[1] - B[2] + 0.75 * B[3];
        dQp = B[1] + B[2] + 0.75 * B[3];
        rhs[0] = -Qm;
        rhs[1] = H * f0[i] - dQm;
        rhs[2] = dy[i] - Qp;
        rhs[3] = H * fnew[i] - dQp;
        for (r = 0; r <= S; ++r) {
            P[r * n + i] = B[r];
        }
        for (r = 0; r < 4; ++r) {
            P[(q + r) * n + i] = Mi[r][0] * rhs[0] + Mi[r][1] * rhs[1] + Mi[r][2] * rhs[2] +
                                 Mi[r][3] * rhs[3];
        }
        {
            /* error estimate: the two interpolants at u = +-1/4 (P - Pl vanishes to second
             * order at both ends and to order S - 1 at the midpoint) */
            double Bl[4], Cl[4], rl[4], dmax = 0.0;
            int g;
            for (s = 0; s < 4; ++s) {
                Bl[s] = s < S ? B[s] : 0.0;
            }
            Qm = Bl[0] - 0.5 * Bl[1] + 0.25 * Bl[2] - 0.125 * Bl[3];
            Qp = Bl[0] + 0.5 * Bl[1] + 0.25 * Bl[2] + 0.125 * Bl[3];
            dQm = Bl[1] - Bl[2] + 0.75 * Bl[3];
            dQp = Bl[1] + Bl[2] + 0.75 * Bl[3];
            rl[0] = -Qm;
            rl[1] = H * f0[i] - dQm;
            rl[2] = dy[i] - Qp;
            rl[3] = H * fnew[i] - dQp;
            for (r = 0; r < 4; ++r) {
                Cl[r] = Mli[r][0] * rl[0] + Mli[r][1] * rl[1] + Mli[r][2] * rl[2] +
                        Mli[r][3] * rl[3];
            }
            for (g = 0; g < 2; ++g) {
                const double u = g == 0 ? -0.25 : 0.25;
                const double b = ((B[3] * u + B[2]) * u + B[1]) * u + B[0];
                const double bl = ((Bl[3] * u + Bl[2]) * u + Bl[1]) * u + Bl[0];
                const double cc = ((P[(q + 3) * n + i] * u + P[(q + 2) * n + i]) * u +
                                   P[(q + 1) * n + i]) * u + P[q * n + i];
                const double cl = ((Cl[3] * u + Cl[2]) * u + Cl[1]) * u + Cl[0];
                const double d = (b + pow(u, q) * cc) - (bl + pow(u, S) * cl);
                dmax = fmax(dmax, fabs(d));
            }
            if (mask == NULL || mask[i]) {
                esum += (dmax / scal[i]) * (dmax / scal[i]);
            }
        }
    }
    *errint = sqrt(esum / (double)f2bp_mask_count(mask, n));
    return S;
}

/* dense output of the odd-midpoint sequence (n_j = 4 j - 2), after Hairer & Ostermann (1990)
 * as given in [HNW] II.9, "Dense output", our implementation.  Accepted column kc:
 *   the midpoint derivative of order l (scaled, B_l = H^l y^(l)(x + H/2) / l!) is the
 *   Aitken-Neville extrapolation in h^2 of the row values D[l] over the rows j = lambda_l .. kc
 *   that have it (lambda_l = ceil((l + 1) / 2)), l = 0 .. mu,
 *   mu = max(1, 2 kc - 1 - GBS_MUDIF);
 *   P(theta), theta = (x - t) / H, u = theta - 1/2, of degree mu + 4 (Hermite):
 *   P(u) = sum_{l<=mu} B_l u^l + u^(mu+1) (C_0 + C_1 u + C_2 u^2 + C_3 u^3) with
 *   P(-1/2) = 0, P'(-1/2) = H f0, P(1/2) = dy, P'(1/2) = H fnew (y - y0 in increments);
 *   the interpolation error is O(H^(2 kc)) (Hairer & Ostermann 1990; measured slope 2 k in
 *   tests/test_gbs_dense.py), one order below the step's;
 *   error estimate (as in [HNW] II.9): the interpolant of degree mu + 3 (without B_mu) differs
 *   from P by C_3 u^mu (u^2 - 1/4)^2 exactly (both satisfy the same end conditions and agree
 *   in u^0 .. u^(mu-1)), so errint = || C_3 || max |u^mu (u^2 - 1/4)^2| in the scaled RMS
 *   norm, which scales like H^(mu + 4).
 * GBS_MUDIF = 3 (mu = 2 kc - 4, degree 2 kc) was chosen by measurement: the largest error of the
 * dense output between step ends, relative to the tolerance (local, against the exact solution
 * from the step's start; e = 0.6 Kepler, 3 orbits, tol 1e-8 .. 1e-15), and the steps:
 *   MUDIF 0: 7 .. 19 x tol, 48 .. 95 steps;  MUDIF 2: 4 .. 29 x tol, 48 .. 98 steps;
 *   MUDIF 3: 0.3 .. 2.4 x tol, 64 .. 163 steps;  MUDIF 4: 0.02 .. 4 x tol, 93 .. 745 steps
 * (larger mu: the estimate misses the O(H^(2 kc)) error of the extrapolated midpoint data;
 * smaller mu: the estimate, of order H^(mu + 4) < H^(2 kc), is pessimistic).
 * Stores P[0 .. mu + 4] and returns S = mu. */
static int gbs_dense_odd(long n, const unsigned char *mask, const double *D, int kc,
                         const int *seq, const double *f0, const double *fnew, double H,
                         const double *dy, double *P, const double *scal, double *errint)
{
    int mu = 2 * kc - 1 - GBS_MUDIF, js[GBS_KMAX], l, j, r, c, q;
    double M[4][4], Mi[4][4], v[GBS_KMAX], esum = 0.0, wmax, u2;
    long i;
    if (mu < 1) {
        mu = 1;
    }
    q = mu + 1;
    for (r = 0; r < 2; ++r) {
        const double u = r == 0 ? -0.5 : 0.5;
        for (c = 0; c < 4; ++c) {
            M[2 * r][c] = pow(u, q + c);
            M[2 * r + 1][c] = (double)(q + c) * pow(u, q + c - 1);
        }
    }
    gbs_inv4(M, Mi);
    /* max of |u^mu (u^2 - 1/4)^2| on [-1/2, 1/2]: at u^2 = mu / (4 (mu + 4)) */
    u2 = (double)mu / (4.0 * (double)(mu + 4));
    wmax = pow(u2, 0.5 * (double)mu) * (u2 - 0.25) * (u2 - 0.25);
    for (i = 0; i < n; ++i) {
        double pm = 0.0, pp = 0.0, dpm = 0.0, dpp = 0.0, rhs[4], sg = 1.0;
        for (l = 0; l <= mu; ++l) {
            const int lam = (l + 2) / 2;
            int L = 0;
            double b;
            for (j = lam; j <= kc; ++j) {
                js[L] = seq[j - 1];
                v[L++] = D[((long)(j - 1) * GBS_DSTRIDE + l) * n + i];
            }
            b = gbs_neville(v, js, L);
            P[(long)l * n + i] = b;
            /* P and dP/du of the midpoint part at u = -1/2 (sg = (-1)^l) and u = +1/2 */
            {
                const double ul = pow(0.5, l), dul = l > 0 ? (double)l * pow(0.5, l - 1) : 0.0;
                pp += b * ul;
                pm += sg * b * ul;
                dpp += b * dul;
                dpm -= sg * b * dul;
            }
            sg = -sg;
        }
        rhs[0] = -pm;
        rhs[1] = H * f0[i] - dpm;
        rhs[2] = dy[i] - pp;
        rhs[3] = H * fnew[i] - dpp;
        for (r = 0; r < 4; ++r) {
            P[(long)(q + r) * n + i] = Mi[r][0] * rhs[0] + Mi[r][1] * rhs[1] +
                                       Mi[r][2] * rhs[2] + Mi[r][3] * rhs[3];
        }
        if (mask == NULL || mask[i]) {
            const double e = fabs(P[(long)(q + 3) * n + i]) * wmax / scal[i];
            esum += e * e;
        }
    }
    *errint = sqrt(esum / (double)f2bp_mask_count(mask, n));
    return mu;
}

/* the dense output at te in the last step [t_old, t_old + h_old]: P(u) = sum of P_s u^s,
 * s = 0 .. S + 4 (Horner), u = theta - 1/2 */
static void gbs_dense_eval(const double *P, int S, long n, const double *yold,
                           const double *yoldlo, double t_old, double tolo, double h_old,
                           double te, double *out)
{
    const double u = ((te - t_old) - tolo) / h_old - 0.5;
    long i;
    int s;
    for (i = 0; i < n; ++i) {
        double b = P[(long)(S + 4) * n + i];
        for (s = S + 3; s >= 0; --s) {
            b = b * u + P[(long)s * n + i];
        }
        out[i] = yold[i] + (yoldlo[i] + b);
    }
}

static int gbs_output(const double *w, long n, double te, double *row)
{
    const gbs_state *st = (const gbs_state *)(const void *)w;
    const double *V = w + GW_HDR;
    const double t = st->t, tlo = st->tlo, t_old = st->t_old;
    const int dense = st->dense;
    if (te == t && tlo == 0.0) {
        memcpy(row, V + GV_Y * n, (size_t)n * sizeof(double));
    } else if (dense && te >= t_old) {
        gbs_dense_eval(V + GV_P * n, st->ds, n, V + GV_YOLD * n, V + GV_YOLDLO * n,
                       t_old, st->tolo, st->h_old, te, row);
    } else if (te == t) {
        memcpy(row, V + GV_Y * n, (size_t)n * sizeof(double));
    } else {
        return 0;
    }
    return 1;
}

/* events: the step being accepted.  Roots are located on its dense output (built for the
 * events when no output time needed it) when the dense output's error estimate is within the
 * tolerance, else by re-stepping: the state at t_a + s is the extrapolation step of size s from
 * the step's start with the same rows (the tableau and the midpoint data are scratch by then) */
typedef struct gbs_ev_ctx {
    long n;
    f2bp_rhs_fn f;
    const double *p;
    double *D, *T, *TL;
    const gbs_chain *ch;
    int kc;
    const int *seq;
    double H;
    const double *f0, *fnew, *dy;
    double *P, *scal;
    const double *y, *ylo, *ynew;
    double t, tlo, rtol, atol;
    const double *atol_vec;
    const unsigned char *mask;
    int S;
    double eint; /* error estimate of the dense output P */
} gbs_ev_ctx;

static void gbs_ev_prepare(void *vctx, f2bp_stats *stats)
{
    gbs_ev_ctx *c = (gbs_ev_ctx *)vctx;
    long i;
    (void)stats;
    for (i = 0; i < c->n; ++i) {
        c->scal[i] = (c->atol_vec ? c->atol_vec[i] : c->atol) +
                     fmax(c->rtol, GBS_DEPS) * fmax(fabs(c->y[i]), fabs(c->ynew[i]));
    }
    c->S = gbs_dense(c->n, c->mask, c->D, c->kc, c->seq, c->H, c->f0, c->fnew, c->dy, c->P, c->scal,
                     &c->eint);
}

static void gbs_ev_interp(void *vctx, double t, double *y, f2bp_stats *stats)
{
    const gbs_ev_ctx *c = (const gbs_ev_ctx *)vctx;
    const long n = c->n;
    double s;
    long i;
    int j;
    if (c->eint <= GBS_DTOL) {
        gbs_dense_eval(c->P, c->S, n, c->y, c->ylo, c->t, c->tlo, c->H, t, y);
        return;
    }
    s = (t - c->t) - c->tlo;
    for (j = 1; j <= c->kc; ++j) {
        gbs_row(c->f, c->p, n, c->y, c->ylo, c->f0, s, c->seq[j - 1], c->ch,
                c->D + (long)(j - 1) * GBS_DSTRIDE * n, &stats->nfev);
        gbs_extrapolate(n, c->T, c->TL, j, c->seq, c->ch->t1, c->ch->t1lo);
    }
    for (i = 0; i < n; ++i) {
        const long q = (long)(c->kc - 1) * n + i;
        y[i] = c->y[i] + (c->ylo[i] + (c->T[q] + c->TL[q]));
    }
}

int f2bp_gbs_run(double *work, f2bp_rhs_fn f, const double *p, long n,
                 const double *t_eval, long nout, double *yout,
                 const f2bp_options *opt, f2bp_stats *stats)
{
    gbs_state *st = (gbs_state *)(void *)work;
    double *V = work + GW_HDR;
    double *y = V + GV_Y * n, *ylo = V + GV_YLO * n, *f0 = V + GV_F0 * n;
    double *ynew = V + GV_YNEW * n, *ynewlo = V + GV_YNEWLO * n, *fnew = V + GV_FNEW * n;
    double *yold = V + GV_YOLD * n, *yoldlo = V + GV_YOLDLO * n, *T = V + GV_T * n;
    double *TL = V + GV_TL * n, *D = V + GV_D * n, *P = V + GV_P * n;
    const int sq = st->seq, *seq = GBS_SEQ[sq], kmax = GBS_ROWS[sq];
    /* odd midpoints in every row: the dense output of every step enters the step-size control
     * (outputs never change the steps); otherwise it is built for steps holding an output */
    const int odd = sq == F2BP_GBS_SEQ_ODEX;
    double A[GBS_KMAX + 1];
    gbs_chain ch;
    double t = st->t, tlo = st->tlo, H = st->H;
    int k = st->k;
    int reject = st->reject, nonfin = st->nonfin;
    const double hmax = opt->hmax > 0.0 ? opt->hmax : HUGE_VAL, t_end = opt->t_end;
    const double rtol = opt->rtol, atol = opt->atol, *atol_vec = opt->atol_vec;
    const unsigned char *mask = opt->error_mask;
    const long nmask = f2bp_mask_count(mask, n);
    int status = F2BP_STATUS_SUCCESS, j;
    long ev_hit;
    long i, c;

    ch.za = V + GV_ZA * n;
    ch.zb = V + GV_ZB * n;
    ch.zalo = V + GV_ZALO * n;
    ch.zblo = V + GV_ZBLO * n;
    ch.arg = V + GV_ARG * n;
    ch.t1 = V + GV_SCAL * n;
    ch.t1lo = V + GV_T1LO * n;
    ch.fq = odd ? V + GV_FQ * n : NULL;
    /* A_j: right-hand side evaluations for rows 1..j, f at the new point included */
    A[0] = 1.0;
    for (j = 1; j <= kmax; ++j) {
        A[j] = A[j - 1] + (double)(seq[j - 1] - 1);
    }
    if (!f2bp_adaptive_args_ok(n, nout, t_eval, st->dense ? st->t_old : t, t_end, opt)) {
        status = F2BP_STATUS_BAD_INPUT;
        goto done;
    }
    if (!st->started) {
        status = f2bp_adaptive_start(f, p, n, y, f0, opt, hmax, ch.arg, fnew, stats, &H);
        if (status != F2BP_STATUS_SUCCESS) {
            goto done;
        }
        k = (int)(-log10(rtol) * 0.6 + 1.5);
        k = k < 2 ? 2 : (k > kmax - 1 ? kmax - 1 : k);
        st->started = 1;
        st->dense = 0;
        reject = 0;
        nonfin = 0;
    }

    for (i = 0; i < nout; ++i) {
        const double te = t_eval[i];
        while (te > t) {
            double Hj[GBS_KMAX + 2], W[GBS_KMAX + 2], Hn, t_new, t_newlo = 0.0;
            double eprev = 0.0;
            int last = 0, land = 0, kc = 0, accept = 0, knew;
            if (opt->max_steps > 0 && stats->nsteps >= opt->max_steps) {
                status = F2BP_STATUS_MAX_STEPS;
                goto done;
            }
            if (f2bp_events_full(opt, stats)) {
                status = F2BP_STATUS_EVENT; /* the caller drains the hit buffer */
                goto done;
            }
            if (0.1 * fabs(H) <= fabs(t) * DBL_EPSILON || !(H > 0.0)) {
                status = nonfin ? F2BP_STATUS_NONFINITE : F2BP_STATUS_STEP_TOO_SMALL;
                goto done;
            }
            if (t + 1.01 * H >= t_end) {
                H = (t_end - t) - tlo;
                last = 1;
            }
            if (!odd && te < t + H && st->hint > 0.0) {
                /* an output inside the step: keep the dense output accurate (its error
                 * estimate, scaled from the last step that built it like H^(S+4)) */
                const double ex = (double)st->sint + 4.0;
                const double pred = st->eint * pow(H / st->hint, ex) / GBS_DTOL;
                if (pred > 1.0) {
                    const double hl = H * GBS_DSAFE * pow(pred, -1.0 / ex);
                    if (hl < te - t) {
                        H = (te - t) - tlo; /* land on te */
                        land = 1;
                        last = 0;
                    } else {
                        H = hl;
                        last = 0;
                    }
                }
            }
            stats->nsteps += 1;
            for (j = 1; j <= k + 1; ++j) {
                double err = 0.0;
                gbs_row(f, p, n, y, ylo, f0, H, seq[j - 1], &ch,
                        D + (long)(j - 1) * GBS_DSTRIDE * n, &stats->nfev);
                gbs_extrapolate(n, T, TL, j, seq, ch.t1, ch.t1lo);
                if (j == 1) {
                    continue;
                }
                for (c = 0; c < n; ++c) {
                    const double tj = T[(j - 1) * n + c];
                    double d, sk;
                    if (mask != NULL && !mask[c]) {
                        continue; /* not in the error norm */
                    }
                    d = (tj - T[(j - 2) * n + c]) + (TL[(j - 1) * n + c] - TL[(j - 2) * n + c]);
                    sk = (atol_vec ? atol_vec[c] : atol) + rtol * fmax(fabs(y[c]), fabs(y[c] + tj));
                    err += (d / sk) * (d / sk);
                }
                err = sqrt(err / (double)nmask);
                if (!isfinite(err)) {
                    kc = -1;
                    break;
                }
                {
                    const double raw = err;
                    if (j >= 3 && eprev > 0.0) {
                        const double r = (double)seq[j - 1] / (double)seq[0];
                        const double q = raw / eprev * r * r;
                        if (q > GBS_QMAX) {
                            err *= q / GBS_QMAX;
                        }
                    }
                    eprev = raw;
                }
                {
                    const double expo = 1.0 / (double)(2 * j - 1), fmin_ = pow(GBS_FMIN, expo);
                    const double fac = fmin(GBS_FMAX / fmin_,
                                            fmax(fmin_, pow(err / GBS_S1, expo) / GBS_S2));
                    Hj[j] = fmin(H / fac, hmax);
                    W[j] = A[j] / Hj[j];
                }
                if (j == k - 1) {
                    const double lim = (double)seq[k] * (double)seq[k - 1] /
                                       ((double)seq[0] * (double)seq[0]);
                    if (err <= 1.0) {
                        kc = j;
                        accept = 1;
                        break;
                    }
                    if (err > lim * lim) {
                        kc = j;
                        break;
                    }
                } else if (j == k) {
                    const double lim = (double)seq[k] / (double)seq[0];
                    if (err <= 1.0) {
                        kc = j;
                        accept = 1;
                        break;
                    }
                    if (err > lim * lim) {
                        kc = j;
                        break;
                    }
                } else if (j == k + 1) {
                    kc = j;
                    accept = err <= 1.0;
                }
            }
            if (kc < 0) {
                /* NaN/Inf inside the step: reject and retry with a much smaller step */
                nonfin = 1;
                reject = 1;
                stats->nreject += 1;
                H *= 0.1;
                continue;
            }
            if (!accept) {
                knew = kc < k ? kc : k;
                if (knew > 2 && W[knew - 1] < GBS_FDEC * W[knew]) {
                    knew -= 1;
                }
                reject = 1;
                nonfin = 0;
                stats->nreject += 1;
                k = knew;
                H = Hj[knew];
                continue;
            }
            /* accepted: the new state y + ylo + T_{kc,kc} */
            {
                const double *dy = T + (long)(kc - 1) * n, *dylo = TL + (long)(kc - 1) * n;
                for (c = 0; c < n; ++c) {
                    double v, ve;
                    v = f2bp_two_sum(y[c], dy[c], &ve);
                    ynew[c] = f2bp_two_sum(v, ve + (ylo[c] + dylo[c]), &ynewlo[c]);
                }
            }
            if (last) {
                t_new = t_end;
            } else if (land) {
                t_new = te;
            } else {
                double e;
                t_new = f2bp_two_sum(t, H, &e);
                t_new = f2bp_two_sum(t_new, e + tlo, &t_newlo);
            }
            f(ynew, p, fnew);
            stats->nfev += 1;
            if (!f2bp_all_finite(ynew, n) || !f2bp_all_finite(fnew, n)) {
                status = F2BP_STATUS_NONFINITE; /* y, t stay at the last finite state */
                goto done;
            }
            /* next order and step size */
            if (kc == 2) {
                knew = reject ? 2 : 3;
            } else if (kc <= k) {
                knew = kc;
                if (W[kc - 1] < GBS_FDEC * W[kc]) {
                    knew = kc - 1;
                } else if (W[kc] < GBS_FINC * W[kc - 1]) {
                    knew = kc + 1;
                }
            } else {
                knew = kc - 1;
                if (kc > 3 && W[kc - 2] < GBS_FDEC * W[kc - 1]) {
                    knew = kc - 2;
                }
                if (W[kc] < GBS_FINC * W[knew]) {
                    knew = kc;
                }
            }
            if (knew > kmax - 1) {
                knew = kmax - 1;
            }
            if (knew < 2) {
                knew = 2;
            }
            if (reject) {
                if (knew > kc) {
                    knew = kc;
                }
                Hn = fmin(H, Hj[knew]);
            } else if (knew <= kc) {
                Hn = Hj[knew];
            } else {
                Hn = Hj[kc] * A[knew] / A[kc];
            }
            Hn = fmin(Hn, hmax);
            if (odd) {
                /* the dense output of every step; a step whose interpolation error estimate is
                 * above the tolerance is rejected with a smaller H ([HNW] II.9, the step-size
                 * control with errint), and the next step is limited the same way */
                double eint, *scal = ch.arg, ex, fac;
                for (c = 0; c < n; ++c) {
                    scal[c] = (atol_vec ? atol_vec[c] : atol) +
                              fmax(rtol, GBS_DEPS) * fmax(fabs(y[c]), fabs(ynew[c]));
                }
                st->ds = gbs_dense_odd(n, mask, D, kc, seq, f0, fnew, H,
                                       T + (long)(kc - 1) * n, P, scal, &eint);
                st->eint = eint;
                st->hint = H;
                st->sint = st->ds;
                ex = (double)st->ds + 4.0;
                fac = eint > 0.0 ? GBS_DSAFE * pow(eint / GBS_DTOL, -1.0 / ex) : HUGE_VAL;
                if (eint > GBS_DTOL) {
                    H = H * fmax(0.2, fac);
                    k = knew;
                    reject = 1;
                    stats->nreject += 1;
                    st->dense = 0;
                    continue;
                }
                Hn = fmin(Hn, H * fac);
                st->dense = 1;
            } else if (te <= t_new) {
                /* dense output only when an output time falls inside this step; if its error
                 * estimate is above the tolerance, the step is redone shorter (or landing on
                 * te) */
                double eint, *scal = ch.arg;
                for (c = 0; c < n; ++c) {
                    scal[c] = (atol_vec ? atol_vec[c] : atol) +
                              fmax(rtol, GBS_DEPS) * fmax(fabs(y[c]), fabs(ynew[c]));
                }
                st->ds = gbs_dense(n, mask, D, kc, seq, H, f0, fnew,
                                                T + (long)(kc - 1) * n, P, scal, &eint);
                st->eint = eint;
                st->hint = H;
                st->sint = st->ds;
                if (te < t_new && eint > GBS_DTOL) {
                    const double ex = (double)st->ds + 4.0;
                    H = H * GBS_DSAFE * pow(eint / GBS_DTOL, -1.0 / ex);
                    k = knew;
                    reject = 1;
                    stats->nreject += 1;
                    st->dense = 0;
                    continue;
                }
                st->dense = 1;
            } else {
                st->dense = 0;
            }
            ev_hit = -1;
            if (opt->nevents > 0) {
                gbs_ev_ctx ec;
                ec.n = n;
                ec.f = f;
                ec.p = p;
                ec.T = T;
                ec.TL = TL;
                ec.ch = &ch;
                ec.eint = st->dense ? st->eint : 0.0;
                ec.D = D;
                ec.kc = kc;
                ec.seq = seq;
                ec.H = H;
                ec.f0 = f0;
                ec.fnew = fnew;
                ec.dy = T + (long)(kc - 1) * n;
                ec.P = P;
                ec.scal = ch.arg;
                ec.y = y;
                ec.ylo = ylo;
                ec.ynew = ynew;
                ec.t = t;
                ec.tlo = tlo;
                ec.rtol = rtol;
                ec.atol = atol;
                ec.atol_vec = atol_vec;
                ec.mask = mask;
                ec.S = st->ds;
                ev_hit = f2bp_events_step(opt, n, t, y, t_new, ynew, &st->mem,
                                          st->dense ? NULL : gbs_ev_prepare, gbs_ev_interp, &ec,
                                          stats);
                st->mem.index = -1;
            }
            stats->naccept += 1;
            memcpy(yold, y, (size_t)n * sizeof(double));
            memcpy(yoldlo, ylo, (size_t)n * sizeof(double));
            memcpy(y, ynew, (size_t)n * sizeof(double));
            memcpy(ylo, ynewlo, (size_t)n * sizeof(double));
            memcpy(f0, fnew, (size_t)n * sizeof(double));
            st->t_old = t;
            st->tolo = tlo;
            st->h_old = H;
            t = t_new;
            tlo = t_newlo;
            st->t = t;
            st->tlo = tlo;
            k = knew;
            H = Hn;
            reject = 0;
            nonfin = 0;
            if (ev_hit >= 0) {
                /* terminal event: the outputs up to it, then the state at the event */
                const f2bp_event_hit *hh = opt->hits + ev_hit;
                for (; i < nout && t_eval[i] <= hh->t; ++i) {
                    gbs_output(work, n, t_eval[i], yout + i * n);
                    stats->nout += 1;
                }
                t = hh->t;
                tlo = 0.0;
                memcpy(y, opt->hit_y + ev_hit * n, (size_t)n * sizeof(double));
                memset(ylo, 0, (size_t)n * sizeof(double));
                st->t_old = t;
                st->tolo = 0.0;
                st->dense = 0;
                st->mem.index = hh->index;
                st->mem.t = t;
                st->mem.side = hh->direction;
                f(y, p, f0);
                stats->nfev += 1;
                status = f2bp_all_finite(y, n) && f2bp_all_finite(f0, n) ? F2BP_STATUS_EVENT
                                                                         : F2BP_STATUS_NONFINITE;
                goto done;
            }
        }
        st->t = t;
        st->tlo = tlo;
        if (!gbs_output(work, n, te, yout + i * n)) {
            status = F2BP_STATUS_BAD_INPUT; /* cannot happen for sorted t_eval */
            goto done;
        }
        stats->nout += 1;
    }

done:
    st->t = t;
    st->tlo = tlo;
    st->H = H;
    st->k = k;
    st->reject = reject;
    st->nonfin = nonfin;
    stats->t = t;
    stats->status = status;
    return status;
}

long f2bp_gbs_step_work_size(long n, int k)
{
    return (long)(13 + 2 * (k > 0 ? k : 0)) * n;
}

/* One extrapolated step without error control: T_kk from rows 1..k of the step-number sequence,
 * built by the same midpoint chain (gbs_row) and Aitken-Neville tableau (gbs_extrapolate) as
 * f2bp_gbs_run.  The extrapolated midpoint rule T_kk is of order 2k (Hairer, Norsett & Wanner,
 * Solving ODEs I, Sec. II.9, Theorem 9.1), which is what a test of this function can pin.
 * work: f2bp_gbs_step_work_size(n, k) doubles; yout: n doubles (may not alias y). */
int f2bp_gbs_step(f2bp_rhs_fn f, const double *p, long n, const double *y, double H, int k,
                  int seq, double *work, double *yout, long *nfev)
{
    double *ylo, *f0, *D, *T, *TL;
    gbs_chain ch;
    long i;
    int j;
    if (n <= 0 || seq < 0 || seq > 3 || k < 1 || k > GBS_ROWS[seq] || !(H > 0.0)
        || !isfinite(H)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    ch.za = work;
    ch.zb = work + n;
    ch.zalo = work + 2 * n;
    ch.zblo = work + 3 * n;
    ch.arg = work + 4 * n;
    ch.t1 = work + 5 * n;
    ch.t1lo = work + 6 * n;
    ch.fq = NULL; /* D gets the 4-vector parity-class data of one row (unused) */
    ylo = work + 7 * n;
    f0 = work + 8 * n;
    D = work + 9 * n;  /* midpoint data: 4 vectors (unused here, written by gbs_row) */
    T = work + 13 * n; /* the tableau: k vectors, then their lo parts */
    TL = T + (long)k * n;
    for (i = 0; i < n; ++i) {
        ylo[i] = 0.0;
    }
    f(y, p, f0);
    ++*nfev;
    for (j = 1; j <= k; ++j) {
        gbs_row(f, p, n, y, ylo, f0, H, GBS_SEQ[seq][j - 1], &ch, D, nfev);
        gbs_extrapolate(n, T, TL, j, GBS_SEQ[seq], ch.t1, ch.t1lo);
    }
    for (i = 0; i < n; ++i) {
        const long q = (long)(k - 1) * n + i;
        yout[i] = y[i] + (T[q] + TL[q]);
        if (!isfinite(yout[i])) {
            return F2BP_STATUS_NONFINITE;
        }
    }
    return F2BP_STATUS_SUCCESS;
}

long f2bp_gbs_dense_step_work_size(long n, int k)
{
    const long kk = k > 0 ? (long)k : 0;
    return (11 + kk * GBS_DSTRIDE + GBS_NMAX + 2 * kk + GBS_PCOUNT) * n;
}

/* One step of the odex sequence (rows 1..k, no error control) from y over H and its dense output
 * (gbs_dense_odd, the interpolant of f2bp_gbs_run with that sequence, column k) at theta in
 * [0, 1]: yout = P(theta).  For tests of the interpolant's order ([HNW] II.9, "Dense output").
 * work: f2bp_gbs_dense_step_work_size(n, k) doubles; yout: n doubles. */
int f2bp_gbs_dense_step(f2bp_rhs_fn f, const double *p, long n, const double *y, double H, int k,
                        double theta, double *work, double *yout, long *nfev)
{
    const int *seq = GBS_SEQ[F2BP_GBS_SEQ_ODEX];
    double *ylo, *f0, *fnew, *D, *T, *TL, *P, *scal, *ye, eint;
    gbs_chain ch;
    long i;
    int j, S;
    if (n <= 0 || k < 1 || k > GBS_ROWS[F2BP_GBS_SEQ_ODEX] || !(H > 0.0) || !isfinite(H) ||
        !(theta >= 0.0 && theta <= 1.0)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    ch.za = work;
    ch.zb = work + n;
    ch.zalo = work + 2 * n;
    ch.zblo = work + 3 * n;
    ch.arg = work + 4 * n;
    ch.t1 = work + 5 * n;
    ch.t1lo = work + 6 * n;
    ylo = work + 7 * n;
    f0 = work + 8 * n;
    fnew = work + 9 * n;
    scal = work + 10 * n;
    D = work + 11 * n;
    ch.fq = D + (long)k * GBS_DSTRIDE * n;
    T = ch.fq + (long)GBS_NMAX * n;
    TL = T + (long)k * n;
    P = TL + (long)k * n;
    for (i = 0; i < n; ++i) {
        ylo[i] = 0.0;
        scal[i] = 1.0;
    }
    f(y, p, f0);
    ++*nfev;
    for (j = 1; j <= k; ++j) {
        gbs_row(f, p, n, y, ylo, f0, H, seq[j - 1], &ch, D + (long)(j - 1) * GBS_DSTRIDE * n,
                nfev);
        gbs_extrapolate(n, T, TL, j, seq, ch.t1, ch.t1lo);
    }
    ye = ch.arg;
    for (i = 0; i < n; ++i) {
        const long q = (long)(k - 1) * n + i;
        ye[i] = y[i] + (T[q] + TL[q]);
    }
    f(ye, p, fnew);
    ++*nfev;
    S = gbs_dense_odd(n, NULL, D, k, seq, f0, fnew, H, T + (long)(k - 1) * n, P, scal, &eint);
    gbs_dense_eval(P, S, n, y, ylo, 0.0, 0.0, H, theta * H, yout);
    for (i = 0; i < n; ++i) {
        if (!isfinite(yout[i])) {
            return F2BP_STATUS_NONFINITE;
        }
    }
    return F2BP_STATUS_SUCCESS;
}
