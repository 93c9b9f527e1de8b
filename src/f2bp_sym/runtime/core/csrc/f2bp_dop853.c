/*
 * f2bp_dop853.c -- DOP853: Dormand-Prince 8(5,3) with Hairer-Norsett-Wanner step control and
 * the 7th-order dense output (see f2bp_integrators.h).
 *
 * Reference
 *   [HNW] E. Hairer, S. P. Norsett, G. Wanner, Solving Ordinary Differential Equations I,
 *         2nd ed., Springer 1993, Sec. II.5 (DOP853) and II.6 (dense output); coefficients,
 *         error estimator and step-size control as in Hairer's published code dop853
 *         (http://www.unige.ch/~hairer/software.html).
 *
 * C99, C standard library only; compile without -ffast-math (the step control relies on IEEE
 * semantics of NaN and Inf).
 */
#include "f2bp_internal.h"

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF /* as GCC with -std=c99: no fused multiply-adds but fma() */
#endif

/* ------------------------------------------------------------------------------------------ */
/* DOP853 coefficients [HNW], as published in Hairer's dop853.                                */
/* Stage s (0-based) uses k_j for j < s.  Index 0 is f(y), 1..11 the stages 2..12, 12 is      */
/* f(y_new) (stage 13, first-same-as-last), 13..15 the three extra stages of dense output.    */
/* ------------------------------------------------------------------------------------------ */

static const double DOP_A[16][15] = {
    {0.0},
    {[0] = 5.26001519587677318785587544488e-2},
    {[0] = 1.97250569845378994544595329183e-2, [1] = 5.91751709536136983633785987549e-2},
    {[0] = 2.95875854768068491816892993775e-2, [2] = 8.87627564304205475450678981324e-2},
    {[0] = 2.41365134159266685502369798665e-1, [2] = -8.84549479328286085344864962717e-1,
     [3] = 9.24834003261792003115737966543e-1},
    {[0] = 3.7037037037037037037037037037e-2, [3] = 1.70828608729473871279604482173e-1,
     [4] = 1.25467687566822425016691814123e-1},
    {[0] = 3.7109375e-2, [3] = 1.70252211019544039314978060272e-1,
     [4] = 6.02165389804559606850219397283e-2, [5] = -1.7578125e-2},
    {[0] = 3.70920001185047927108779319836e-2, [3] = 1.70383925712239993810214054705e-1,
     [4] = 1.07262030446373284651809199168e-1, [5] = -1.53194377486244017527936158236e-2,
     [6] = 8.27378916381402288758473766002e-3},
    {[0] = 6.24110958716075717114429577812e-1, [3] = -3.36089262944694129406857109825e0,
     [4] = -8.68219346841726006818189891453e-1, [5] = 2.75920996994467083049415600797e1,
     [6] = 2.01540675504778934086186788979e1, [7] = -4.34898841810699588477366255144e1},
    {[0] = 4.77662536438264365890433908527e-1, [3] = -2.48811461997166764192642586468e0,
     [4] = -5.90290826836842996371446475743e-1, [5] = 2.12300514481811942347288949897e1,
     [6] = 1.52792336328824235832596922938e1, [7] = -3.32882109689848629194453265587e1,
     [8] = -2.03312017085086261358222928593e-2},
    {[0] = -9.3714243008598732571704021658e-1, [3] = 5.18637242884406370830023853209e0,
     [4] = 1.09143734899672957818500254654e0, [5] = -8.14978701074692612513997267357e0,
     [6] = -1.85200656599969598641566180701e1, [7] = 2.27394870993505042818970056734e1,
     [8] = 2.49360555267965238987089396762e0, [9] = -3.0467644718982195003823669022e0},
    {[0] = 2.27331014751653820792359768449e0, [3] = -1.05344954667372501984066689879e1,
     [4] = -2.00087205822486249909675718444e0, [5] = -1.79589318631187989172765950534e1,
     [6] = 2.79488845294199600508499808837e1, [7] = -2.85899827713502369474065508674e0,
     [8] = -8.87285693353062954433549289258e0, [9] = 1.23605671757943030647266201528e1,
     [10] = 6.43392746015763530355970484046e-1},
    {0.0}, /* stage 13 = f(y_new), weights DOP_B */
    {[0] = 5.61675022830479523392909219681e-2, [6] = 2.53500210216624811088794765333e-1,
     [7] = -2.46239037470802489917441475441e-1, [8] = -1.24191423263816360469010140626e-1,
     [9] = 1.5329179827876569731206322685e-1, [10] = 8.20105229563468988491666602057e-3,
     [11] = 7.56789766054569976138603589584e-3, [12] = -8.298e-3},
    {[0] = 3.18346481635021405060768473261e-2, [5] = 2.83009096723667755288322961402e-2,
     [6] = 5.35419883074385676223797384372e-2, [7] = -5.49237485713909884646569340306e-2,
     [10] = -1.08347328697249322858509316994e-4, [11] = 3.82571090835658412954920192323e-4,
     [12] = -3.40465008687404560802977114492e-4, [13] = 1.41312443674632500278074618366e-1},
    {[0] = -4.28896301583791923408573538692e-1, [5] = -4.69762141536116384314449447206e0,
     [6] = 7.68342119606259904184240953878e0, [7] = 4.06898981839711007970213554331e0,
     [8] = 3.56727187455281109270669543021e-1, [12] = -1.39902416515901462129418009734e-3,
     [13] = 2.9475147891527723389556272149e0, [14] = -9.15095847217987001081870187138e0},
};

/* 8th-order weights */
static const double DOP_B[12] = {
    5.42937341165687622380535766363e-2, 0.0, 0.0, 0.0, 0.0,
    4.45031289275240888144113950566e0, 1.89151789931450038304281599044e0,
    -5.8012039600105847814672114227e0, 3.1116436695781989440891606237e-1,
    -1.52160949662516078556178806805e-1, 2.01365400804030348374776537501e-1,
    4.47106157277725905176885569043e-2};

/* 3rd-order error estimator: b - bhh on stages 1, 9, 12 */
static const double DOP_BHH1 = 0.244094488188976377952755905512;
static const double DOP_BHH2 = 0.733846688281611857341361741547;
static const double DOP_BHH3 = 0.220588235294117647058823529412e-1;

/* 5th-order error estimator */
static const double DOP_ER[12] = {
    0.1312004499419488073250102996e-1, 0.0, 0.0, 0.0, 0.0,
    -0.1225156446376204440720569753e1, -0.4957589496572501915214079952e0,
    0.1664377182454986536961530415e1, -0.3503288487499736816886487290e0,
    0.3341791187130174790297318841e0, 0.8192320648511571246570742613e-1,
    -0.2235530786388629525884427845e-1};

/* dense output: rows d4*, d5*, d6*, d7* over the 16 stages */
static const double DOP_D[4][16] = {
    {-0.84289382761090128651353491142e1, 0.0, 0.0, 0.0, 0.0,
     0.56671495351937776962531783590e0, -0.30689499459498916912797304727e1,
     0.23846676565120698287728149680e1, 0.21170345824450282767155149946e1,
     -0.87139158377797299206789907490e0, 0.22404374302607882758541771650e1,
     0.63157877876946881815570249290e0, -0.88990336451333310820698117400e-1,
     0.18148505520854727256656404962e2, -0.91946323924783554000451984436e1,
     -0.44360363875948939664310572000e1},
    {0.10427508642579134603413151009e2, 0.0, 0.0, 0.0, 0.0,
     0.24228349177525818288430175319e3, 0.16520045171727028198505394887e3,
     -0.37454675472269020279518312152e3, -0.22113666853125306036270938578e2,
     0.77334326684722638389603898808e1, -0.30674084731089398182061213626e2,
     -0.93321305264302278729567221706e1, 0.15697238121770843886131091075e2,
     -0.31139403219565177677282850411e2, -0.93529243588444783865713862664e1,
     0.35816841486394083752465898540e2},
    {0.19985053242002433820987653617e2, 0.0, 0.0, 0.0, 0.0,
     -0.38703730874935176555105901742e3, -0.18917813819516756882830838328e3,
     0.52780815920542364900561016686e3, -0.11573902539959630126141871134e2,
     0.68812326946963000169666922661e1, -0.10006050966910838403183860980e1,
     0.77771377980534432092869265740e0, -0.27782057523535084065932004339e1,
     -0.60196695231264120758267380846e2, 0.84320405506677161018159903784e2,
     0.11992291136182789328035130030e2},
    {-0.25693933462703749003312586129e2, 0.0, 0.0, 0.0, 0.0,
     -0.15418974869023643374053993627e3, -0.23152937917604549567536039109e3,
     0.35763911791061412378285349910e3, 0.93405324183624310003907691704e2,
     -0.37458323136451633156875139351e2, 0.10409964950896230045147246184e3,
     0.29840293426660503123344363579e2, -0.43533456590011143754432175058e2,
     0.96324553959188282948394950600e2, -0.39177261675615439165231486172e2,
     -0.14972683625798562581422125276e3},
};

/* step-size control constants of dop853 (defaults): safety factor, bounds on h_new / h */
static const double DOP_SAFE = 0.9;
static const double DOP_FAC1 = 0.333; /* h_new / h >= FAC1 */
static const double DOP_FAC2 = 6.0;   /* h_new / h <= FAC2 */

/* ------------------------------------------------------------------------------------------ */
/* Compensated path (F2BP_DOP853_COMPENSATED, see f2bp_integrators.h).                        */
/*                                                                                            */
/* In double, the rounding of the tableau (row sums of DOP_A off their nodes c_s by up to     */
/* ~40 eps, sum(DOP_B) - 1 = 7e-17) and the rounding of y + h sum b_i k_i and of t + h add a  */
/* bias and a random walk per step that over 1e4..1e5 steps dominate the error at rtol        */
/* <= 1e-14 (issue 4: a 1e-10 drift along the orbit after 100 Didymos orbits).  The           */
/* compensated path computes the same method with                                             */
/*   - the stage sums and the weights in increment form: with d_j = k_j - k_0,                 */
/*         sum_j a_sj k_j = c_s k_0 + sum_{j>=1} a_sj d_j,   sum_i b_i k_i = k_0 + sum b_i d_i, */
/*     the node c_s as a hi + lo pair and sum(b) = 1 exactly, so that the rounding of a_sj and */
/*     b_i (and of the products) only touches the O(h) differences d_j; the lo parts of a_sj  */
/*     and b_i are added as well (DOP_A_LO, DOP_B_LO);                                         */
/*   - y carried as y + ylo (a double-double): y_new = y + ylo + h k_0 + h sum b_i d_i with    */
/*     h k_0 exact (fma) and TwoSum additions;                                                */
/*   - t carried as t + tlo (TwoSum), so that the last step ends at t_end after exactly        */
/*     t_end - t0 of integrated time.                                                         */
/* The right-hand side and the error estimate stay in plain double.                           */
/* ------------------------------------------------------------------------------------------ */

/* DOP_A_LO, DOP_B_LO, DOP_C_HI, DOP_C_LO (written by tools/dop853_coefficients.py) */
#include "f2bp_dop853_lo.h"

/* integrator state at the head of the work buffer; the n-vectors follow it */
typedef struct dop_state {
    double t;     /* current time (compensated path: t + tlo) */
    double tlo;
    double h;     /* next step size */
    double t_old; /* start of the last accepted step (t_old + tolo) */
    double tolo;
    double h_old; /* size of the last accepted step */
    int started;  /* f(y) evaluated, initial step chosen */
    int reject;   /* the last attempt was rejected */
    int dense;    /* dense output of [t_old, t] is available */
    int nonfin;   /* the last rejection came from non-finite values */
    int prec;     /* requested precision mode (F2BP_DOP853_AUTO, ...) */
    f2bp_ev_memory mem; /* event memory (terminal events) */
} dop_state;

#define DOP_HDR F2BP_DOUBLES(sizeof(dop_state))

long f2bp_dop853_work_size(long n)
{
    return DOP_HDR + 29 * n; /* y, y_new, y1, rcont (8 n), k (16 n), ylo, ynewlo */
}

int f2bp_dop853_init(double *work, long n, double t0, const double *y0)
{
    dop_state *st = (dop_state *)(void *)work;
    memset(work, 0, (size_t)f2bp_dop853_work_size(n) * sizeof(double));
    st->t = t0;
    st->t_old = t0;
    st->prec = F2BP_DOP853_AUTO;
    st->mem.index = -1;
    memcpy(work + DOP_HDR, y0, (size_t)n * sizeof(double));
    return F2BP_STATUS_SUCCESS;
}

int f2bp_dop853_set_precision(double *work, int mode)
{
    dop_state *st = (dop_state *)(void *)work;
    if (mode != F2BP_DOP853_AUTO && mode != F2BP_DOP853_PLAIN &&
        mode != F2BP_DOP853_COMPENSATED) {
        return F2BP_STATUS_BAD_INPUT;
    }
    if (st->started && mode != st->prec) {
        return F2BP_STATUS_BAD_INPUT; /* only before the first step */
    }
    st->prec = mode;
    return F2BP_STATUS_SUCCESS;
}

void f2bp_dop853_current(const double *work, long n, double *t, double *y)
{
    const dop_state *st = (const dop_state *)(const void *)work;
    *t = st->t;
    memcpy(y, work + DOP_HDR, (size_t)n * sizeof(double));
}

/* ------------------------------------------------------------------------------------------ */
/* Kernels over the components: the stage arguments, the 8th-order solution with its error     */
/* estimates, the dense-output coefficients.  Each is written so that its sums over the stages  */
/* unroll with the tableau folded in and its loop over the components vectorises; each         */
/* component's operations are those of the sum taken component by component, in the same       */
/* order, so a vectorised and a scalar instance give the same bytes.  They are instantiated     */
/* twice (DOP_KERNELS below): for the compiler flags' baseline and, on x86 with GCC or Clang,   */
/* for AVX2 (4 doubles a vector instead of SSE2's 2), chosen at run time by the CPU's features  */
/* (-DF2BP_DOP853_BASELINE: the baseline only).  No fused multiply-add is formed: AVX2 does     */
/* not include FMA, -std=c99 keeps GCC from contracting (the pragma above, Clang); only the     */
/* compensated solution's explicit fma() runs on the FMA instructions in its AVX2 instance.     */
/* ------------------------------------------------------------------------------------------ */

#if defined(__GNUC__)
#define DOP_INLINE static inline __attribute__((always_inline))
#else
#define DOP_INLINE static inline
#endif
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__)) && \
    !defined(F2BP_DOP853_BASELINE)
#define DOP_X86 1
#endif

/* y1 = y + h sum_{j < s} a_sj k_j; per component the sum runs over j ascending from 0.0
 * (the nonzero a_sj only).  Called with a constant s (dop_stage_arg_k below), so that the loop
 * over j unrolls with its coefficients folded in and the sum stays in a register: the loop
 * over the components then vectorises with each component's operations those of a sum taken
 * component by component, in the same order. */
DOP_INLINE void dop_stage_arg_s(long n, const double *restrict y, double h,
                                const double *restrict k, int s, double *restrict y1)
{
    long i;
    int j;
    for (i = 0; i < n; ++i) {
        double acc = 0.0;
        for (j = 0; j < s; ++j) {
            if (DOP_A[s][j] != 0.0) {
                acc += DOP_A[s][j] * k[j * n + i];
            }
        }
        y1[i] = y[i] + h * acc;
    }
}

/* compensated: y1 = y + (ylo + h (c_s k_0 + sum_{0 < j < s} a_sj (k_j - k_0))), s = 1..11
 * (constant s as above) */
DOP_INLINE void dop_stage_arg_comp_s(long n, const double *restrict y,
                                     const double *restrict ylo, double h,
                                     const double *restrict k, int s, double *restrict y1)
{
    long i;
    int j;
    for (i = 0; i < n; ++i) {
        const double k0 = k[i];
        double acc = 0.0, lo = DOP_C_LO[s] * k0;
        for (j = 1; j < s; ++j) {
            if (DOP_A[s][j] != 0.0) {
                const double d = k[j * n + i] - k0;
                acc += DOP_A[s][j] * d;
                lo += DOP_A_LO[s][j] * d;
            }
        }
        acc += lo;
        acc += DOP_C_HI[s] * k0;
        y1[i] = y[i] + (ylo[i] + h * acc);
    }
}

/* the stage argument of stage s = 1..15 (each case an instance with its s constant) */
#define DOP_STAGE_CASE(S)                                                                     \
    case S:                                                                                   \
        dop_stage_arg_s(n, y, h, k, S, y1);                                                   \
        break
DOP_INLINE void dop_stage_arg_k(long n, const double *y, double h, const double *k, int s,
                                double *y1)
{
    switch (s) {
    DOP_STAGE_CASE(1); DOP_STAGE_CASE(2); DOP_STAGE_CASE(3); DOP_STAGE_CASE(4);
    DOP_STAGE_CASE(5); DOP_STAGE_CASE(6); DOP_STAGE_CASE(7); DOP_STAGE_CASE(8);
    DOP_STAGE_CASE(9); DOP_STAGE_CASE(10); DOP_STAGE_CASE(11); DOP_STAGE_CASE(12);
    DOP_STAGE_CASE(13); DOP_STAGE_CASE(14); DOP_STAGE_CASE(15);
    default:
        break;
    }
}
#undef DOP_STAGE_CASE

#define DOP_STAGE_CASE(S)                                                                     \
    case S:                                                                                   \
        dop_stage_arg_comp_s(n, y, ylo, h, k, S, y1);                                         \
        break
DOP_INLINE void dop_stage_arg_comp_k(long n, const double *y, const double *ylo, double h,
                                     const double *k, int s, double *y1)
{
    switch (s) {
    DOP_STAGE_CASE(1); DOP_STAGE_CASE(2); DOP_STAGE_CASE(3); DOP_STAGE_CASE(4);
    DOP_STAGE_CASE(5); DOP_STAGE_CASE(6); DOP_STAGE_CASE(7); DOP_STAGE_CASE(8);
    DOP_STAGE_CASE(9); DOP_STAGE_CASE(10); DOP_STAGE_CASE(11);
    default:
        break;
    }
}
#undef DOP_STAGE_CASE

/* 7th-order continuous extension on [t_old, t_old + h_old] (t_old + tolo: compensated start) */
static void dop_dense(const double *rc, long n, double t_old, double tolo, double h_old,
                      double te, double *out)
{
    const double s = ((te - t_old) - tolo) / h_old, s1 = 1.0 - s;
    long i;
    for (i = 0; i < n; ++i) {
        const double *r = rc + i;
        out[i] = r[0] + s * (r[n] + s1 * (r[2 * n] + s * (r[3 * n] + s1 * (r[4 * n] +
                 s * (r[5 * n] + s1 * (r[6 * n] + s * r[7 * n]))))));
    }
}

/* the state at an output time te in [t_old, t]: y itself at te == t (exactly, tlo = 0), else
 * the dense output of the last step; 0 when neither is available */
static int dop_output(const double *y, const double *rc, long n, double t, double tlo,
                      double t_old, double tolo, double h_old, int dense, double te, double *row)
{
    if (te == t && tlo == 0.0) {
        memcpy(row, y, (size_t)n * sizeof(double));
    } else if (dense && te >= t_old) {
        dop_dense(rc, n, t_old, tolo, h_old, te, row);
    } else if (te == t) {
        memcpy(row, y, (size_t)n * sizeof(double));
    } else {
        return 0;
    }
    return 1;
}


/* the 7th-order dense output of the accepted step [t, t + h] from y to ynew (stages k, with
 * k_12 = f(ynew)) into rc (8 n), in three parts: dop_dense_begin (from the stages 0..12), the
 * three extra stages k_13..k_15 (arguments dop_stage_arg), dop_dense_end.  Row r of the
 * coefficients d_r* is summed over the stages in order per component; the helpers take r
 * constant, so that the stage loop unrolls with its coefficients folded in and the loop over
 * the components vectorises. */
DOP_INLINE void dop_dense_row_begin(long n, int r, const double *restrict k,
                                    double *restrict out)
{
    long j;
    int s;
    for (j = 0; j < n; ++j) {
        double acc = 0.0;
        for (s = 0; s < 12; ++s) {
            acc += DOP_D[r][s] * k[s * n + j];
        }
        out[j] = acc;
    }
}

DOP_INLINE void dop_dense_row_end(long n, int r, double h, const double *restrict k,
                                  double *restrict out)
{
    long j;
    int s;
    for (j = 0; j < n; ++j) {
        double acc = out[j];
        for (s = 12; s < 16; ++s) {
            acc += DOP_D[r][s] * k[s * n + j];
        }
        out[j] = h * acc;
    }
}

DOP_INLINE void dop_dense_begin_k(long n, double h, const double *restrict y,
                                  const double *restrict ynew, const double *restrict k,
                                  double *restrict rc)
{
    const double *restrict kn = k + 12 * n;
    long j;
    for (j = 0; j < n; ++j) {
        const double ydiff = ynew[j] - y[j], bspl = h * k[j] - ydiff;
        rc[j] = y[j];
        rc[n + j] = ydiff;
        rc[2 * n + j] = bspl;
        rc[3 * n + j] = ydiff - h * kn[j] - bspl;
    }
    dop_dense_row_begin(n, 0, k, rc + 4 * n);
    dop_dense_row_begin(n, 1, k, rc + 5 * n);
    dop_dense_row_begin(n, 2, k, rc + 6 * n);
    dop_dense_row_begin(n, 3, k, rc + 7 * n);
}

DOP_INLINE void dop_dense_end_k(long n, double h, const double *restrict k,
                                double *restrict rc)
{
    dop_dense_row_end(n, 0, h, k, rc + 4 * n);
    dop_dense_row_end(n, 1, h, k, rc + 5 * n);
    dop_dense_row_end(n, 2, h, k, rc + 6 * n);
    dop_dense_row_end(n, 3, h, k, rc + 7 * n);
}

/* the 8th-order solution ynew (compensated: ynew + ynewlo) of the step of size h from y and the
 * two error estimates per component, e3 (3rd order) and e5 (5th order), into e3[0..n-1],
 * e5[0..n-1].  With comp constant the stage sums unroll and the loops over the components
 * vectorise; e5 has a loop of its own (it shares no partial result with the rest), which keeps
 * each loop body small enough to unroll. */
DOP_INLINE void dop_solution_s(long n, int comp, double h, const double *restrict k,
                               const double *restrict y, const double *restrict ylo,
                               double *restrict ynew, double *restrict ynewlo,
                               double *restrict e3, double *restrict e5)
{
    long j;
    int s;
    for (j = 0; j < n; ++j) {
        double e = 0.0;
        for (s = 0; s < 12; ++s) {
            e += DOP_ER[s] * k[s * n + j];
        }
        e5[j] = e;
    }
    for (j = 0; j < n; ++j) {
        double kb = 0.0;
        if (comp) {
            const double k0 = k[j];
            double acc = 0.0, lo = 0.0, pr, pe, u, ue, v, ve;
            for (s = 5; s < 12; ++s) { /* b_1 .. b_4 = 0 */
                const double d = k[s * n + j] - k0;
                acc += DOP_B[s] * d;
                lo += DOP_B_LO[s] * d;
            }
            acc += lo;
            kb = k0 + acc;
            /* y + ylo + h k0 + h acc */
            pr = h * k0;
            pe = fma(h, k0, -pr);
            u = f2bp_two_sum(pr, h * acc, &ue);
            v = f2bp_two_sum(y[j], u, &ve);
            ynew[j] = f2bp_two_sum(v, ve + (ue + pe + ylo[j]), &ynewlo[j]);
        } else {
            for (s = 0; s < 12; ++s) {
                kb += DOP_B[s] * k[s * n + j];
            }
            ynew[j] = y[j] + h * kb;
        }
        e3[j] = kb - DOP_BHH1 * k[j] - DOP_BHH2 * k[8 * n + j] - DOP_BHH3 * k[11 * n + j];
    }
}

/* the kernels instantiated with the target attribute ATTR, names suffixed by SUF */
#define DOP_KERNELS(SUF, ATTR)                                                                \
    ATTR static void dop_stage_arg##SUF(long n, const double *y, double h, const double *k,  \
                                        int s, double *y1)                                    \
    {                                                                                         \
        dop_stage_arg_k(n, y, h, k, s, y1);                                                   \
    }                                                                                         \
    ATTR static void dop_stage_arg_comp##SUF(long n, const double *y, const double *ylo,     \
                                             double h, const double *k, int s, double *y1)    \
    {                                                                                         \
        dop_stage_arg_comp_k(n, y, ylo, h, k, s, y1);                                         \
    }                                                                                         \
    ATTR static void dop_solution_plain##SUF(long n, double h, const double *restrict k,     \
                                             const double *restrict y, double *restrict ynew, \
                                             double *restrict e3, double *restrict e5)        \
    {                                                                                         \
        dop_solution_s(n, 0, h, k, y, NULL, ynew, NULL, e3, e5);                              \
    }                                                                                         \
    ATTR static void dop_dense_begin##SUF(long n, double h, const double *y,                 \
                                          const double *ynew, const double *k, double *rc)    \
    {                                                                                         \
        dop_dense_begin_k(n, h, y, ynew, k, rc);                                              \
    }                                                                                         \
    ATTR static void dop_dense_end##SUF(long n, double h, const double *k, double *rc)       \
    {                                                                                         \
        dop_dense_end_k(n, h, k, rc);                                                         \
    }

DOP_KERNELS(_base, )
#ifdef DOP_X86
DOP_KERNELS(_avx2, __attribute__((target("avx2"))))
#define DOP_PICK(name, args)                                                                  \
    do {                                                                                      \
        if (__builtin_cpu_supports("avx2")) {                                                 \
            name##_avx2 args;                                                                 \
        } else {                                                                              \
            name##_base args;                                                                 \
        }                                                                                     \
    } while (0)
#else
#define DOP_PICK(name, args) name##_base args
#endif

int f2bp_dop853_kernel_isa(void)
{
#ifdef DOP_X86
    return __builtin_cpu_supports("avx2") ? 2 : 0;
#else
    return 0;
#endif
}

static void dop_stage_arg(long n, const double *y, double h, const double *k, int s,
                          double *y1)
{
    DOP_PICK(dop_stage_arg, (n, y, h, k, s, y1));
}

static void dop_stage_arg_comp(long n, const double *y, const double *ylo, double h,
                               const double *k, int s, double *y1)
{
    DOP_PICK(dop_stage_arg_comp, (n, y, ylo, h, k, s, y1));
}

static void dop_dense_begin(long n, double h, const double *y, const double *ynew,
                            const double *k, double *rc)
{
    DOP_PICK(dop_dense_begin, (n, h, y, ynew, k, rc));
}

static void dop_dense_end(long n, double h, const double *k, double *rc)
{
    DOP_PICK(dop_dense_end, (n, h, k, rc));
}

/* the compensated solution calls fma(): its AVX2 instance needs the FMA instructions too (fma()
 * is exact whichever computes it; nothing else is contracted, see above) */
static void dop_solution_comp_base(long n, double h, const double *restrict k,
                                   const double *restrict y, const double *restrict ylo,
                                   double *restrict ynew, double *restrict ynewlo,
                                   double *restrict e3, double *restrict e5)
{
    dop_solution_s(n, 1, h, k, y, ylo, ynew, ynewlo, e3, e5);
}
#ifdef DOP_X86
__attribute__((target("avx2,fma")))
static void dop_solution_comp_avx2(long n, double h, const double *restrict k,
                                   const double *restrict y, const double *restrict ylo,
                                   double *restrict ynew, double *restrict ynewlo,
                                   double *restrict e3, double *restrict e5)
{
    dop_solution_s(n, 1, h, k, y, ylo, ynew, ynewlo, e3, e5);
}
#endif

/* ynew, e3, e5 of the lane's step (dop_solution_s) */
static void dop_lane_solution(f2bp_dop_lane *L, double *e3, double *e5)
{
    if (L->comp) {
#ifdef DOP_X86
        if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
            dop_solution_comp_avx2(L->n, L->h, L->k, L->y, L->ylo, L->ynew, L->ynewlo, e3, e5);
            return;
        }
#endif
        dop_solution_comp_base(L->n, L->h, L->k, L->y, L->ylo, L->ynew, L->ynewlo, e3, e5);
    } else {
        DOP_PICK(dop_solution_plain, (L->n, L->h, L->k, L->y, L->ynew, e3, e5));
    }
}

/* the whole dense output with the scalar f (y1 scratch) */
static void dop_build_dense(long n, f2bp_rhs_fn f, const double *p, double h, const double *y,
                            const double *ynew, double *k, double *rc, double *y1,
                            f2bp_stats *stats)
{
    int s;
    dop_dense_begin(n, h, y, ynew, k, rc);
    for (s = 13; s < 16; ++s) {
        dop_stage_arg(n, y, h, k, s, y1);
        f(y1, p, k + s * n);
    }
    stats->nfev += 3;
    dop_dense_end(n, h, k, rc);
}

/* events: the step being accepted and its dense output */
typedef struct dop_ev_ctx {
    long n;
    f2bp_rhs_fn f;
    const double *p;
    double h, t_old, tolo;
    const double *y, *ynew;
    double *k, *rc, *y1;
} dop_ev_ctx;

static void dop_ev_prepare(void *vctx, f2bp_stats *stats)
{
    dop_ev_ctx *c = (dop_ev_ctx *)vctx;
    dop_build_dense(c->n, c->f, c->p, c->h, c->y, c->ynew, c->k, c->rc, c->y1, stats);
}

static void dop_ev_interp(void *vctx, double t, double *y, f2bp_stats *stats)
{
    const dop_ev_ctx *c = (const dop_ev_ctx *)vctx;
    (void)stats;
    dop_dense(c->rc, c->n, c->t_old, c->tolo, c->h, t, y);
}

/* ------------------------------------------------------------------------------------------ */
/* One state's run as a sequence of phases (f2bp_dop_lane, f2bp_internal.h): f2bp_dop853_run    */
/* below drives one lane with the scalar f; f2bp_dop853_lockstep.c drives many in lockstep     */
/* with the vectorised rhs.  The arithmetic of a lane is the same in both.                     */
/* ------------------------------------------------------------------------------------------ */

/* the lane's variables back into its work buffer; the lane is closed with `status` */
static int dop_lane_close(f2bp_dop_lane *L, int status)
{
    dop_state *st = (dop_state *)(void *)L->work;
    st->t = L->t;
    st->h = L->h;
    st->t_old = L->t_old;
    st->h_old = L->h_old;
    st->reject = L->reject;
    st->dense = L->dense;
    st->nonfin = L->nonfin;
    st->tlo = L->tlo;
    st->tolo = L->tolo;
    L->stats->t = L->t;
    L->stats->status = status;
    L->status = status;
    L->open = 0;
    return 0;
}

int f2bp_dop_lane_open(f2bp_dop_lane *L, double *work, f2bp_rhs_fn f, const double *p, long n,
                       const double *t_eval, long nout, double *yout, const f2bp_options *opt,
                       f2bp_stats *stats)
{
    dop_state *st = (dop_state *)(void *)work;
    int status;
    L->work = work;
    L->f = f;
    L->p = p;
    L->n = n;
    L->t_eval = t_eval;
    L->nout = nout;
    L->i = 0;
    L->yout = yout;
    L->opt = *opt;
    L->stats = stats;
    L->y = work + DOP_HDR;
    L->ynew = L->y + n;
    L->y1 = L->ynew + n;
    L->rc = L->y1 + n;
    L->k = L->rc + 8 * n;
    L->ylo = L->k + 16 * n;
    L->ynewlo = L->ylo + n;
    L->t = st->t;
    L->h = st->h;
    L->t_old = st->t_old;
    L->h_old = st->h_old;
    L->tlo = st->tlo;
    L->tolo = st->tolo;
    L->reject = st->reject;
    L->dense = st->dense;
    L->nonfin = st->nonfin;
    L->hmax = opt->hmax > 0.0 ? opt->hmax : HUGE_VAL;
    L->nmask = f2bp_mask_count(opt->error_mask, n);
    L->comp = st->prec == F2BP_DOP853_COMPENSATED ||
              (st->prec == F2BP_DOP853_AUTO && opt->rtol < F2BP_DOP853_COMPENSATED_RTOL);
    L->last = 0;
    L->want_dense = 0;
    L->t_new = L->t_newlo = L->hnew = 0.0;
    L->status = F2BP_STATUS_SUCCESS;
    L->open = 1;
    if (!f2bp_adaptive_args_ok(n, nout, t_eval, L->dense ? L->t_old : L->t, opt->t_end, opt)) {
        return dop_lane_close(L, F2BP_STATUS_BAD_INPUT);
    }
    if (!st->started) {
        status = f2bp_adaptive_start(f, p, n, L->y, L->k, opt, L->hmax, L->y1, L->k + n, stats,
                                     &L->h);
        if (status != F2BP_STATUS_SUCCESS) {
            return dop_lane_close(L, status);
        }
        st->started = 1;
        L->reject = 0;
        L->dense = 0;
        L->nonfin = 0;
    }
    return 1;
}

int f2bp_dop_lane_next(f2bp_dop_lane *L)
{
    const long n = L->n;
    f2bp_stats *stats = L->stats;
    /* the outputs reached (te <= t), from y itself or the dense output of the last step */
    while (L->i < L->nout && !(L->t_eval[L->i] > L->t)) {
        if (!dop_output(L->y, L->rc, n, L->t, L->tlo, L->t_old, L->tolo, L->h_old, L->dense,
                        L->t_eval[L->i], L->yout + L->i * n)) {
            return dop_lane_close(L, F2BP_STATUS_BAD_INPUT); /* cannot happen (sorted t_eval) */
        }
        stats->nout += 1;
        L->i += 1;
    }
    if (L->i >= L->nout) {
        return dop_lane_close(L, F2BP_STATUS_SUCCESS);
    }
    if (L->opt.max_steps > 0 && stats->nsteps >= L->opt.max_steps) {
        return dop_lane_close(L, F2BP_STATUS_MAX_STEPS);
    }
    if (f2bp_events_full(&L->opt, stats)) {
        return dop_lane_close(L, F2BP_STATUS_EVENT); /* the caller drains the hit buffer */
    }
    if (0.1 * fabs(L->h) <= fabs(L->t) * DBL_EPSILON || !(L->h > 0.0)) {
        return dop_lane_close(L, L->nonfin ? F2BP_STATUS_NONFINITE
                                           : F2BP_STATUS_STEP_TOO_SMALL);
    }
    L->last = 0;
    if (L->t + 1.01 * L->h >= L->opt.t_end) {
        L->h = (L->opt.t_end - L->t) - L->tlo;
        L->last = 1;
    }
    stats->nsteps += 1;
    return 1;
}

void f2bp_dop_lane_stage(const f2bp_dop_lane *L, int s, double *dst)
{
    if (L->comp && s < 12) {
        dop_stage_arg_comp(L->n, L->y, L->ylo, L->h, L->k, s, dst);
    } else {
        dop_stage_arg(L->n, L->y, L->h, L->k, s, dst);
    }
}

/* fmax(fabs(a), fabs(b)), inline (C99 fmax: with one NaN argument, the other) */
static inline double dop_absmax(double a, double b)
{
    const double x = fabs(a), y = fabs(b);
    return (x < y || x != x) ? y : x;
}

int f2bp_dop_lane_estimate(f2bp_dop_lane *L)
{
    const long n = L->n;
    const double *y = L->y, *ynew = L->ynew;
    /* scratch for the error estimates: y1 and k_13 (both rewritten before their next use) */
    double *e3 = L->y1, *e5 = L->k + 13 * n;
    const double h = L->h, rtol = L->opt.rtol, atol = L->opt.atol;
    const double *atol_vec = L->opt.atol_vec;
    const unsigned char *mask = L->opt.error_mask;
    const double facc1 = 1.0 / DOP_FAC1, facc2 = 1.0 / DOP_FAC2, expo1 = 1.0 / 8.0;
    const int comp = L->comp;
    f2bp_stats *stats = L->stats;
    double err = 0.0, err2 = 0.0, deno, fac11, fac;
    long j;
    stats->nfev += 11; /* the stages 1..11 */
    dop_lane_solution(L, e3, e5);
    /* the error norms, summed over the components in order */
    for (j = 0; j < n; ++j) {
        double sk;
        if (mask != NULL && !mask[j]) {
            continue; /* not in the error norm */
        }
        sk = (atol_vec ? atol_vec[j] : atol) + rtol * dop_absmax(y[j], ynew[j]);
        err2 += (e3[j] / sk) * (e3[j] / sk);
        err += (e5[j] / sk) * (e5[j] / sk);
    }
    deno = err + 0.01 * err2;
    if (deno <= 0.0) {
        deno = 1.0;
    }
    err = fabs(h) * err * sqrt(1.0 / ((double)L->nmask * deno));
    if (!isfinite(err)) {
        /* NaN/Inf inside the step: reject and retry with a much smaller step */
        L->nonfin = 1;
        L->reject = 1;
        stats->nreject += 1;
        L->h = h * 0.1;
        return 0;
    }
    fac11 = pow(err, expo1);
    fac = fmax(facc2, fmin(facc1, fac11 / DOP_SAFE));
    if (err <= 1.0) {
        /* accepted: the caller evaluates f(ynew) into k_12, then f2bp_dop_lane_accepted */
        L->hnew = h / fac;
        L->t_newlo = 0.0;
        if (L->last) {
            L->t_new = L->opt.t_end;
        } else if (comp) {
            double e;
            L->t_new = f2bp_two_sum(L->t, h, &e);
            L->t_new = f2bp_two_sum(L->t_new, e + L->tlo, &L->t_newlo);
        } else {
            L->t_new = L->t + h;
        }
        stats->naccept += 1;
        return 1;
    }
    /* rejected */
    L->reject = 1;
    stats->nreject += 1;
    L->h = h / fmin(facc1, fac11 / DOP_SAFE);
    return 0;
}

int f2bp_dop_lane_accepted(f2bp_dop_lane *L)
{
    const long n = L->n;
    L->stats->nfev += 1; /* k_12 = f(ynew) */
    if (!f2bp_all_finite(L->ynew, n) || !f2bp_all_finite(L->k + 12 * n, n)) {
        return dop_lane_close(L, F2BP_STATUS_NONFINITE); /* y, t stay at the last finite state */
    }
    /* dense output only when an output time falls inside this step */
    L->want_dense = L->t_eval[L->i] <= L->t_new;
    if (!L->want_dense) {
        return 2;
    }
    dop_dense_begin(n, L->h, L->y, L->ynew, L->k, L->rc);
    return 1;
}

void f2bp_dop_lane_dense_end(f2bp_dop_lane *L)
{
    L->stats->nfev += 3; /* the stages 13..15 */
    dop_dense_end(L->n, L->h, L->k, L->rc);
}

int f2bp_dop_lane_finish(f2bp_dop_lane *L)
{
    const long n = L->n;
    const f2bp_options *opt = &L->opt;
    dop_state *st = (dop_state *)(void *)L->work;
    f2bp_stats *stats = L->stats;
    const double h = L->h;
    double hnew = L->hnew;
    long ev_hit = -1;
    if (opt->nevents > 0) {
        dop_ev_ctx ec;
        ec.n = n;
        ec.f = L->f;
        ec.p = L->p;
        ec.h = h;
        ec.t_old = L->t;
        ec.tolo = L->tlo;
        ec.y = L->y;
        ec.ynew = L->ynew;
        ec.k = L->k;
        ec.rc = L->rc;
        ec.y1 = L->y1;
        ev_hit = f2bp_events_step(opt, n, L->t, L->y, L->t_new, L->ynew, &st->mem,
                                  L->want_dense ? NULL : dop_ev_prepare, dop_ev_interp, &ec,
                                  stats);
        st->mem.index = -1;
    }
    L->t_old = L->t;
    L->tolo = L->tlo;
    L->h_old = h;
    L->t = L->t_new;
    L->tlo = L->t_newlo;
    memcpy(L->y, L->ynew, (size_t)n * sizeof(double));
    if (L->comp) {
        memcpy(L->ylo, L->ynewlo, (size_t)n * sizeof(double));
    }
    memcpy(L->k, L->k + 12 * n, (size_t)n * sizeof(double));
    L->dense = L->want_dense;
    if (fabs(hnew) > L->hmax) {
        hnew = L->hmax;
    }
    if (L->reject) {
        hnew = fmin(fabs(hnew), fabs(h));
    }
    L->reject = 0;
    L->nonfin = 0;
    L->h = hnew;
    if (ev_hit >= 0) {
        /* terminal event: the outputs up to it, then the state at the event */
        const f2bp_event_hit *hh = opt->hits + ev_hit;
        for (; L->i < L->nout && L->t_eval[L->i] <= hh->t; ++L->i) {
            dop_output(L->y, L->rc, n, L->t, L->tlo, L->t_old, L->tolo, L->h_old, 1,
                       L->t_eval[L->i], L->yout + L->i * n);
            stats->nout += 1;
        }
        L->t = hh->t;
        L->tlo = 0.0;
        memcpy(L->y, opt->hit_y + ev_hit * n, (size_t)n * sizeof(double));
        memset(L->ylo, 0, (size_t)n * sizeof(double));
        L->t_old = L->t;
        L->tolo = 0.0;
        L->dense = 0;
        st->mem.index = hh->index;
        st->mem.t = L->t;
        st->mem.side = hh->direction;
        L->f(L->y, L->p, L->k); /* first-same-as-last: f at the new state */
        stats->nfev += 1;
        return dop_lane_close(L, f2bp_all_finite(L->y, n) && f2bp_all_finite(L->k, n)
                                     ? F2BP_STATUS_EVENT
                                     : F2BP_STATUS_NONFINITE);
    }
    return 1;
}

int f2bp_dop853_run(double *work, f2bp_rhs_fn f, const double *p, long n,
                    const double *t_eval, long nout, double *yout,
                    const f2bp_options *opt, f2bp_stats *stats)
{
    f2bp_dop_lane L;
    int s, a;
    if (!f2bp_dop_lane_open(&L, work, f, p, n, t_eval, nout, yout, opt, stats)) {
        return L.status;
    }
    while (f2bp_dop_lane_next(&L)) {
        /* the twelve stages (k_0 = f(y) is known) */
        for (s = 1; s < 12; ++s) {
            f2bp_dop_lane_stage(&L, s, L.y1);
            f(L.y1, p, L.k + s * n);
        }
        if (!f2bp_dop_lane_estimate(&L)) {
            continue; /* rejected */
        }
        f(L.ynew, p, L.k + 12 * n);
        a = f2bp_dop_lane_accepted(&L);
        if (a == 0) {
            break; /* closed */
        }
        if (a == 1) { /* the three extra stages of the dense output */
            for (s = 13; s < 16; ++s) {
                f2bp_dop_lane_stage(&L, s, L.y1);
                f(L.y1, p, L.k + s * n);
            }
            f2bp_dop_lane_dense_end(&L);
        }
        if (!f2bp_dop_lane_finish(&L)) {
            break; /* closed (terminal event) */
        }
    }
    return L.status;
}
