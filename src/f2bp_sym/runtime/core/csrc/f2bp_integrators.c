/*
 * f2bp_integrators.c -- DOP853, GBS extrapolation, RK4 and a Lie-group splitting method (see
 * f2bp_integrators.h).
 *
 * References
 *   [HNW] E. Hairer, S. P. Norsett, G. Wanner, Solving Ordinary Differential Equations I,
 *         2nd ed., Springer 1993, Sec. II.5 (DOP853) and II.6 (dense output); coefficients,
 *         error estimator and step-size control as in Hairer's published code dop853
 *         (http://www.unige.ch/~hairer/software.html); Sec. II.9 (GBS extrapolation: Gragg's
 *         midpoint rule, Aitken-Neville extrapolation, order and step-size control, dense
 *         output), implemented here from the book's description.
 *   [DLM] A. Dullweber, B. Leimkuhler, R. McLachlan, "Symplectic splitting methods for rigid
 *         body molecular dynamics", J. Chem. Phys. 107 (1997) 5840.
 *   [TW]  J. Touma, J. Wisdom, "Lie-Poisson integrators for rigid body dynamics in the solar
 *         system", Astron. J. 107 (1994) 1189.
 *   [Y]   H. Yoshida, "Construction of higher order symplectic integrators", Phys. Lett. A 150
 *         (1990) 262 (triple jump).
 *
 * C99, C standard library only; compile without -ffast-math (the step control relies on IEEE
 * semantics of NaN and Inf).
 */
#include "f2bp_integrators.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------------------------------ */
/* small helpers                                                                              */
/* ------------------------------------------------------------------------------------------ */

static int all_finite(const double *v, long n)
{
    long i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

static double norm3(const double *v)
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* 1 when the stop condition on the separation |y[sep_index..+2]| < min_sep holds */
/* A per-component absolute tolerance (NULL: none) must be finite and non-negative. */
static int valid_atol(const double *atol_vec, int n)
{
    int j;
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

static int below_floor(const double *y, const f2bp_options *opt)
{
    if (opt->sep_index < 0 || !(opt->min_sep > 0.0)) {
        return 0;
    }
    return norm3(y + opt->sep_index) < opt->min_sep;
}

/* checks shared by all steppers: t_eval sorted, finite, >= t_first */
static int check_times(const double *t_eval, long nout, double t_first)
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
static long n_substeps(double dt, double h)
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

/* BEGIN dop853_coefficients.py: lo parts of the DOP853 tableau, do not edit by hand */
/* DOP_A_LO[s][j] = a_sj - DOP_A[s][j] (stages 0..11) */
static const double DOP_A_LO[12][12] = {
    {0.0},
    {[0] = 2.2355514829149388e-18},
    {[0] = -8.96391669883705e-19, [1] = -2.689175009651115e-18},
    {[0] = -1.3445875048255075e-18, [2] = 2.905131389430606e-18},
    {[0] = -6.624152203916624e-18, [2] = 7.016246096573124e-18, [3] = 1.0537371249772312e-17},
    {[0] = 2.055968564120623e-18, [3] = 8.175883949864783e-18, [4] = 8.271864563100202e-18},
    {[3] = -8.139510062367305e-18, [4] = 1.2006161584603762e-18},
    {[0] = 3.4253328451425882e-18, [3] = 1.2967148331612122e-17, [4] = 4.772385209399161e-18,
     [5] = 2.8475137341766893e-19, [6] = -3.660555130834814e-19},
    {[0] = 2.492689915630562e-17, [3] = 1.5456576283941173e-16, [4] = -3.718582587865727e-17,
     [5] = -1.2881343059163701e-15, [6] = -4.800642775601694e-16, [7] = 1.9413089553812176e-15},
    {[0] = 2.5724262912655348e-17, [3] = 7.616377660551361e-17, [4] = -2.1870450269554425e-17,
     [5] = 1.1824507909843185e-15, [6] = 1.6175344620758999e-16, [7] = 3.9439004961642045e-16,
     [8] = 7.661055475764465e-19},
    {[0] = -2.660163817828355e-17, [3] = -8.942575540409293e-17, [4] = 7.207295585396141e-17,
     [5] = 6.712606849485736e-16, [6] = -7.798463984469516e-16, [7] = -8.796132218075033e-16,
     [8] = 5.2481978128364214e-17, [9] = 1.3907396197551354e-16},
    {[0] = 1.7007512072370059e-16, [3] = -7.40073388060864e-16, [4] = -2.823131109979535e-17,
     [5] = 3.8189608367611925e-16, [6] = 1.1856623515433554e-16, [7] = -1.7007630722635992e-16,
     [8] = -2.2457366408213776e-16, [9] = -1.3158566470097505e-16, [10] = -4.213091915914117e-17},
};
/* DOP_B_LO[i] = b_i - DOP_B[i] */
static const double DOP_B_LO[12] = {
    -2.564525917607828e-18,
    0.0,
    0.0,
    0.0,
    0.0,
    -2.737092775581909e-16,
    6.581122499260484e-17,
    1.3317442893008373e-16,
    -1.0104455449341739e-17,
    8.776696451848075e-18,
    6.12257216002761e-18,
    3.1043973515105385e-18,
};
/* nodes c_s = sum_j a_sj (closed forms) as hi + lo */
static const double DOP_C_HI[12] = {
    0.0,
    0.05260015195876773,
    0.0789002279381516,
    0.1183503419072274,
    0.2816496580927726,
    0.3333333333333333,
    0.25,
    0.3076923076923077,
    0.6512820512820513,
    0.6,
    0.8571428571428571,
    1.0,
};
static const double DOP_C_LO[12] = {
    0.0,
    2.2355514829149407e-18,
    -3.585566679534818e-18,
    -5.3783500193022265e-18,
    1.092946514242801e-17,
    1.850371707708594e-17,
    0.0,
    -1.708035422500241e-17,
    -1.764969936583582e-17,
    2.2204460492503132e-17,
    4.7580986769649563e-17,
    0.0,
};
/* END dop853_coefficients.py */

/* s + e = a + b exactly (Knuth's TwoSum; no assumption on |a|, |b|) */
static double two_sum(double a, double b, double *e)
{
    const double s = a + b, bb = s - a;
    *e = (a - (s - bb)) + (b - bb);
    return s;
}

/* work layout */
enum {
    DW_T = 0,    /* current time */
    DW_H,        /* next step size */
    DW_TOLD,     /* start of the last accepted step */
    DW_HOLD,     /* size of the last accepted step */
    DW_STARTED,  /* f(y) evaluated, initial step chosen */
    DW_REJECT,   /* the last attempt was rejected */
    DW_DENSE,    /* dense output of [t_old, t] is available */
    DW_NONFIN,   /* the last rejection came from non-finite values */
    DW_TLO,      /* compensated path: t + tlo is the current time */
    DW_TOLDLO,   /* compensated path: t_old + toldlo is the start of the last step */
    DW_PREC,     /* requested precision mode (F2BP_DOP853_AUTO, ...) */
    DW_HDR
};

long f2bp_dop853_work_size(long n)
{
    return DW_HDR + 29 * n; /* y, y_new, y1, rcont (8 n), k (16 n), ylo, ynewlo */
}

int f2bp_dop853_init(double *work, long n, double t0, const double *y0)
{
    memset(work, 0, (size_t)f2bp_dop853_work_size(n) * sizeof(double));
    work[DW_T] = t0;
    work[DW_TOLD] = t0;
    memcpy(work + DW_HDR, y0, (size_t)n * sizeof(double));
    return F2BP_STATUS_SUCCESS;
}

int f2bp_dop853_set_precision(double *work, int mode)
{
    if (mode != F2BP_DOP853_AUTO && mode != F2BP_DOP853_PLAIN &&
        mode != F2BP_DOP853_COMPENSATED) {
        return F2BP_STATUS_BAD_INPUT;
    }
    if (work[DW_STARTED] != 0.0 && (double)mode != work[DW_PREC]) {
        return F2BP_STATUS_BAD_INPUT; /* only before the first step */
    }
    work[DW_PREC] = (double)mode;
    return F2BP_STATUS_SUCCESS;
}

void f2bp_dop853_current(const double *work, long n, double *t, double *y)
{
    *t = work[DW_T];
    memcpy(y, work + DW_HDR, (size_t)n * sizeof(double));
}

/* y1 = y + h * sum_{j < s} A[s][j] k_j */
static void dop_stage_arg(long n, const double *y, double h, const double *k, int s, double *y1)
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

/* compensated: y1 = y + (ylo + h (c_s k_0 + sum_{0 < j < s} a_sj (k_j - k_0))), s = 1..11 */
static void dop_stage_arg_comp(long n, const double *y, const double *ylo, double h,
                               const double *k, int s, double *y1)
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

/* initial step size, as hinit in dop853 (order 8) */
static double dop_hinit(f2bp_rhs_fn f, const double *p, long n, const double *y, const double *f0,
                        double hmax, double rtol, double atol, const double *atol_vec,
                        double *y1, double *f1, long *nfev)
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

int f2bp_dop853_run(double *work, f2bp_rhs_fn f, const double *p, long n,
                    const double *t_eval, long nout, double *yout,
                    const f2bp_options *opt, f2bp_stats *stats)
{
    double *y = work + DW_HDR, *ynew = y + n, *y1 = ynew + n, *rc = y1 + n, *k = rc + 8 * n;
    double *ylo = k + 16 * n, *ynewlo = ylo + n;
    double t = work[DW_T], h = work[DW_H], t_old = work[DW_TOLD], h_old = work[DW_HOLD];
    double tlo = work[DW_TLO], tolo = work[DW_TOLDLO];
    int reject = work[DW_REJECT] != 0.0, dense = work[DW_DENSE] != 0.0;
    int nonfin = work[DW_NONFIN] != 0.0;
    const double hmax = opt->hmax > 0.0 ? opt->hmax : HUGE_VAL, t_end = opt->t_end;
    const double rtol = opt->rtol, atol = opt->atol, *atol_vec = opt->atol_vec;
    const double facc1 = 1.0 / DOP_FAC1, facc2 = 1.0 / DOP_FAC2, expo1 = 1.0 / 8.0;
    const int prec = (int)work[DW_PREC];
    const int comp = prec == F2BP_DOP853_COMPENSATED ||
                     (prec == F2BP_DOP853_AUTO && rtol < F2BP_DOP853_COMPENSATED_RTOL);
    int status = F2BP_STATUS_SUCCESS;
    long i, j;
    int s, r;

    if (n <= 0 || nout < 0 || !(rtol > 0.0) || !(atol >= 0.0) ||
        (opt->sep_index >= 0 && opt->sep_index + 3 > n) ||
        !check_times(t_eval, nout, dense ? t_old : t) || (nout > 0 && t_eval[nout - 1] > t_end)) {
        status = F2BP_STATUS_BAD_INPUT;
        goto done;
    }
    if (!valid_atol(atol_vec, n)) {
        status = F2BP_STATUS_BAD_INPUT;
        goto done;
    }
    if (work[DW_STARTED] == 0.0) {
        f(y, p, k);
        stats->nfev += 1;
        if (!all_finite(y, n) || !all_finite(k, n)) {
            status = F2BP_STATUS_NONFINITE;
            goto done;
        }
        if (below_floor(y, opt)) {
            status = F2BP_STATUS_COLLISION;
            goto done;
        }
        if (opt->h > 0.0) {
            h = fmin(opt->h, hmax);
        } else {
            h = dop_hinit(f, p, n, y, k, hmax, rtol, atol, atol_vec, y1, k + n, &stats->nfev);
        }
        work[DW_STARTED] = 1.0;
        reject = 0;
        dense = 0;
        nonfin = 0;
    }

    for (i = 0; i < nout; ++i) {
        const double te = t_eval[i];
        while (te > t) {
            double err = 0.0, err2 = 0.0, deno, fac11, fac, hnew, t_new, t_newlo = 0.0;
            int last = 0;
            if (opt->max_steps > 0 && stats->nsteps >= opt->max_steps) {
                status = F2BP_STATUS_MAX_STEPS;
                goto done;
            }
            if (0.1 * fabs(h) <= fabs(t) * DBL_EPSILON || !(h > 0.0)) {
                status = nonfin ? F2BP_STATUS_NONFINITE : F2BP_STATUS_STEP_TOO_SMALL;
                goto done;
            }
            if (t + 1.01 * h >= t_end) {
                h = (t_end - t) - tlo;
                last = 1;
            }
            stats->nsteps += 1;
            /* the twelve stages (k_0 = f(y) is known) */
            for (s = 1; s < 12; ++s) {
                if (comp) {
                    dop_stage_arg_comp(n, y, ylo, h, k, s, y1);
                } else {
                    dop_stage_arg(n, y, h, k, s, y1);
                }
                f(y1, p, k + s * n);
            }
            stats->nfev += 11;
            /* 8th-order solution and the two error estimates */
            for (j = 0; j < n; ++j) {
                double kb = 0.0, e5 = 0.0, e3, sk;
                if (comp) {
                    const double k0 = k[j];
                    double acc = 0.0, lo = 0.0, pr, pe, u, ue, v, ve;
                    for (s = 5; s < 12; ++s) { /* b_1 .. b_4 = 0 */
                        const double d = k[s * n + j] - k0;
                        acc += DOP_B[s] * d;
                        lo += DOP_B_LO[s] * d;
                    }
                    acc += lo;
                    for (s = 0; s < 12; ++s) {
                        e5 += DOP_ER[s] * k[s * n + j];
                    }
                    kb = k0 + acc;
                    /* y + ylo + h k0 + h acc */
                    pr = h * k0;
                    pe = fma(h, k0, -pr);
                    u = two_sum(pr, h * acc, &ue);
                    v = two_sum(y[j], u, &ve);
                    ynew[j] = two_sum(v, ve + (ue + pe + ylo[j]), &ynewlo[j]);
                } else {
                    for (s = 0; s < 12; ++s) {
                        kb += DOP_B[s] * k[s * n + j];
                        e5 += DOP_ER[s] * k[s * n + j];
                    }
                    ynew[j] = y[j] + h * kb;
                }
                sk = (atol_vec ? atol_vec[j] : atol) + rtol * fmax(fabs(y[j]), fabs(ynew[j]));
                e3 = kb - DOP_BHH1 * k[j] - DOP_BHH2 * k[8 * n + j] - DOP_BHH3 * k[11 * n + j];
                err2 += (e3 / sk) * (e3 / sk);
                err += (e5 / sk) * (e5 / sk);
            }
            deno = err + 0.01 * err2;
            if (deno <= 0.0) {
                deno = 1.0;
            }
            err = fabs(h) * err * sqrt(1.0 / ((double)n * deno));
            if (!isfinite(err)) {
                /* NaN/Inf inside the step: reject and retry with a much smaller step */
                nonfin = 1;
                reject = 1;
                stats->nreject += 1;
                h *= 0.1;
                continue;
            }
            fac11 = pow(err, expo1);
            fac = fmax(facc2, fmin(facc1, fac11 / DOP_SAFE));
            hnew = h / fac;
            if (err <= 1.0) {
                /* accepted */
                int want_dense;
                double *kn = k + 12 * n;
                if (last) {
                    t_new = t_end;
                } else if (comp) {
                    double e;
                    t_new = two_sum(t, h, &e);
                    t_new = two_sum(t_new, e + tlo, &t_newlo);
                } else {
                    t_new = t + h;
                }
                stats->naccept += 1;
                f(ynew, p, kn);
                stats->nfev += 1;
                if (!all_finite(ynew, n) || !all_finite(kn, n)) {
                    status = F2BP_STATUS_NONFINITE; /* y, t stay at the last finite state */
                    goto done;
                }
                /* dense output only when an output time falls inside this step */
                want_dense = te <= t_new;
                if (want_dense) {
                    for (j = 0; j < n; ++j) {
                        const double ydiff = ynew[j] - y[j], bspl = h * k[j] - ydiff;
                        rc[j] = y[j];
                        rc[n + j] = ydiff;
                        rc[2 * n + j] = bspl;
                        rc[3 * n + j] = ydiff - h * kn[j] - bspl;
                        for (r = 0; r < 4; ++r) {
                            double acc = 0.0;
                            for (s = 0; s < 12; ++s) {
                                acc += DOP_D[r][s] * k[s * n + j];
                            }
                            rc[(4 + r) * n + j] = acc;
                        }
                    }
                    for (s = 13; s < 16; ++s) {
                        dop_stage_arg(n, y, h, k, s, y1);
                        f(y1, p, k + s * n);
                    }
                    stats->nfev += 3;
                    for (j = 0; j < n; ++j) {
                        for (r = 0; r < 4; ++r) {
                            double acc = rc[(4 + r) * n + j];
                            for (s = 12; s < 16; ++s) {
                                acc += DOP_D[r][s] * k[s * n + j];
                            }
                            rc[(4 + r) * n + j] = h * acc;
                        }
                    }
                }
                t_old = t;
                tolo = tlo;
                h_old = h;
                t = t_new;
                tlo = t_newlo;
                memcpy(y, ynew, (size_t)n * sizeof(double));
                if (comp) {
                    memcpy(ylo, ynewlo, (size_t)n * sizeof(double));
                }
                memcpy(k, kn, (size_t)n * sizeof(double));
                dense = want_dense;
                if (fabs(hnew) > hmax) {
                    hnew = hmax;
                }
                if (reject) {
                    hnew = fmin(fabs(hnew), fabs(h));
                }
                reject = 0;
                nonfin = 0;
                h = hnew;
                if (below_floor(y, opt)) {
                    /* outputs inside this step, as long as the interpolant is above the floor */
                    if (dense) {
                        for (; i < nout && t_eval[i] <= t; ++i) {
                            double *row = yout + i * n;
                            dop_output(y, rc, n, t, tlo, t_old, tolo, h_old, dense, t_eval[i],
                                       row);
                            if (below_floor(row, opt)) {
                                break;
                            }
                            stats->nout += 1;
                        }
                    }
                    status = F2BP_STATUS_COLLISION;
                    goto done;
                }
            } else {
                /* rejected */
                hnew = h / fmin(facc1, fac11 / DOP_SAFE);
                reject = 1;
                stats->nreject += 1;
                h = hnew;
            }
        }
        if (!dop_output(y, rc, n, t, tlo, t_old, tolo, h_old, dense, te, yout + i * n)) {
            status = F2BP_STATUS_BAD_INPUT; /* cannot happen for sorted t_eval */
            goto done;
        }
        stats->nout += 1;
    }

done:
    work[DW_T] = t;
    work[DW_H] = h;
    work[DW_TOLD] = t_old;
    work[DW_HOLD] = h_old;
    work[DW_REJECT] = reject;
    work[DW_DENSE] = dense;
    work[DW_NONFIN] = nonfin;
    work[DW_TLO] = tlo;
    work[DW_TOLDLO] = tolo;
    stats->t = t;
    stats->status = status;
    return status;
}

/* ------------------------------------------------------------------------------------------ */
/* Fixed-step driver (RK4 and splitting)                                                      */
/* ------------------------------------------------------------------------------------------ */

/* The step grid of the current output interval, kept by the caller between calls so that a
 * run stopped by its step budget in the middle of an interval resumes on the same grid: the
 * interval [ts, te] is divided once, when it is entered, into k equal steps dt = (te - ts) / k
 * (k = n_substeps), and step q ends at ts + q dt (exactly te for q = k).  The grid does not
 * depend on where calls end. */
enum { FG_TS = 0, FG_TE, FG_DT, FG_K, FG_Q, FG_ON, FG_SIZE };

typedef struct fixed_method {
    /* one step of size dt; F2BP_STATUS_SUCCESS, or a stop status with the state unchanged */
    int (*step)(void *ctx, double dt, f2bp_stats *stats);
    /* 1 when the stop condition on the separation holds for the current state */
    int (*collided)(void *ctx, const f2bp_options *opt);
    /* the current state as an output row (dim entries) */
    void (*output)(void *ctx, double *row);
    void *ctx;
    long dim;
} fixed_method;

static int fixed_grid_run(const fixed_method *m, double *t, double *grid, const double *t_eval,
                          long nout, double *yout, const f2bp_options *opt, f2bp_stats *stats)
{
    long i;
    for (i = 0; i < nout; ++i) {
        const double te = t_eval[i];
        if (grid[FG_ON] != 0.0 && grid[FG_TE] != te) {
            grid[FG_ON] = 0.0; /* not the interval being stepped: start afresh from *t */
        }
        if (grid[FG_ON] == 0.0 && te > *t) {
            const long k = n_substeps(te - *t, opt->h);
            if (k < 0) {
                return F2BP_STATUS_MAX_STEPS;
            }
            grid[FG_TS] = *t;
            grid[FG_TE] = te;
            grid[FG_DT] = (te - *t) / (double)k;
            grid[FG_K] = (double)k;
            grid[FG_Q] = 0.0;
            grid[FG_ON] = 1.0;
        }
        if (grid[FG_ON] != 0.0) {
            const double ts = grid[FG_TS], dt = grid[FG_DT];
            const long k = (long)grid[FG_K];
            long q = (long)grid[FG_Q];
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
                grid[FG_Q] = (double)q;
                *t = (q == k) ? te : ts + (double)q * dt;
                if (m->collided(m->ctx, opt)) {
                    return F2BP_STATUS_COLLISION;
                }
            }
            grid[FG_ON] = 0.0;
        }
        m->output(m->ctx, yout + i * m->dim);
        stats->nout += 1;
    }
    return F2BP_STATUS_SUCCESS;
}

/* ------------------------------------------------------------------------------------------ */
/* RK4                                                                                        */
/* ------------------------------------------------------------------------------------------ */

typedef struct rk4_ctx {
    f2bp_rhs_fn f;
    const double *p;
    long n;
    double *y, *k1, *k2, *k3, *k4, *yt, *yn; /* y: the state; the rest scratch (n each) */
} rk4_ctx;

static int rk4_step(void *vctx, double dt, f2bp_stats *stats)
{
    rk4_ctx *c = (rk4_ctx *)vctx;
    const long n = c->n;
    double *y = c->y, *k1 = c->k1, *k2 = c->k2, *k3 = c->k3, *k4 = c->k4, *yt = c->yt;
    long j;
    c->f(y, c->p, k1);
    for (j = 0; j < n; ++j) {
        yt[j] = y[j] + 0.5 * dt * k1[j];
    }
    c->f(yt, c->p, k2);
    for (j = 0; j < n; ++j) {
        yt[j] = y[j] + 0.5 * dt * k2[j];
    }
    c->f(yt, c->p, k3);
    for (j = 0; j < n; ++j) {
        yt[j] = y[j] + dt * k3[j];
    }
    c->f(yt, c->p, k4);
    for (j = 0; j < n; ++j) {
        c->yn[j] = y[j] + dt / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
    }
    stats->nfev += 4;
    if (!all_finite(c->yn, n)) {
        return F2BP_STATUS_NONFINITE; /* (t, y) stay at the last finite state */
    }
    memcpy(y, c->yn, (size_t)n * sizeof(double));
    return F2BP_STATUS_SUCCESS;
}

static int rk4_collided(void *vctx, const f2bp_options *opt)
{
    return below_floor(((rk4_ctx *)vctx)->y, opt);
}

static void rk4_output(void *vctx, double *row)
{
    const rk4_ctx *c = (const rk4_ctx *)vctx;
    memcpy(row, c->y, (size_t)c->n * sizeof(double));
}

/* RK4 from (*t, y) with the grid state `grid` and scratch (6 n doubles) */
static int rk4_run(f2bp_rhs_fn f, const double *p, long n, double *t, double *y, double *grid,
                   double *scratch, const double *t_eval, long nout, double *yout,
                   const f2bp_options *opt, f2bp_stats *stats)
{
    rk4_ctx c;
    fixed_method m;
    int status;
    c.f = f;
    c.p = p;
    c.n = n;
    c.y = y;
    c.k1 = scratch;
    c.k2 = c.k1 + n;
    c.k3 = c.k2 + n;
    c.k4 = c.k3 + n;
    c.yt = c.k4 + n;
    c.yn = c.yt + n;
    m.step = rk4_step;
    m.collided = rk4_collided;
    m.output = rk4_output;
    m.ctx = &c;
    m.dim = n;
    if (below_floor(y, opt)) {
        status = F2BP_STATUS_COLLISION;
    } else {
        status = fixed_grid_run(&m, t, grid, t_eval, nout, yout, opt, stats);
    }
    stats->t = *t;
    stats->status = status;
    return status;
}

static int rk4_check(long n, const double *t_eval, long nout, double t, const f2bp_options *opt)
{
    return n > 0 && nout >= 0 && opt->h > 0.0 && isfinite(opt->h) &&
           !(opt->sep_index >= 0 && opt->sep_index + 3 > n) && check_times(t_eval, nout, t);
}

int f2bp_rk4_run(f2bp_rhs_fn f, const double *p, long n, double *t, double *y,
                 const double *t_eval, long nout, double *yout,
                 const f2bp_options *opt, f2bp_stats *stats)
{
    double grid[FG_SIZE] = {0.0}, *buf;
    int status;
    if (!rk4_check(n, t_eval, nout, *t, opt) ||
        (buf = (double *)malloc((size_t)(6 * n) * sizeof(double))) == NULL) {
        stats->t = *t;
        stats->status = F2BP_STATUS_BAD_INPUT;
        return F2BP_STATUS_BAD_INPUT;
    }
    status = rk4_run(f, p, n, t, y, grid, buf, t_eval, nout, yout, opt, stats);
    free(buf);
    return status;
}

/* work: [t, grid (FG_SIZE), y (n), scratch (6 n)] */
enum { RW_T = 0, RW_GRID = 1, RW_Y = RW_GRID + FG_SIZE };

long f2bp_rk4_work_size(long n)
{
    return RW_Y + 7 * n;
}

int f2bp_rk4_init(double *work, long n, double t0, const double *y0)
{
    memset(work, 0, (size_t)f2bp_rk4_work_size(n) * sizeof(double));
    work[RW_T] = t0;
    memcpy(work + RW_Y, y0, (size_t)n * sizeof(double));
    return F2BP_STATUS_SUCCESS;
}

int f2bp_rk4_run_work(double *work, f2bp_rhs_fn f, const double *p, long n,
                      const double *t_eval, long nout, double *yout,
                      const f2bp_options *opt, f2bp_stats *stats)
{
    if (!rk4_check(n, t_eval, nout, work[RW_T], opt)) {
        stats->t = work[RW_T];
        stats->status = F2BP_STATUS_BAD_INPUT;
        return F2BP_STATUS_BAD_INPUT;
    }
    return rk4_run(f, p, n, work + RW_T, work + RW_Y, work + RW_GRID, work + RW_Y + n, t_eval,
                   nout, yout, opt, stats);
}

void f2bp_rk4_current(const double *work, long n, double *t, double *y)
{
    *t = work[RW_T];
    memcpy(y, work + RW_Y, (size_t)n * sizeof(double));
}

/* ------------------------------------------------------------------------------------------ */
/* 3x3 linear algebra (row-major)                                                             */
/* ------------------------------------------------------------------------------------------ */

/* C = A B */
static void mm3(const double *A, const double *B, double *C)
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
        }
    }
}

/* C = A^T B */
static void mtm3(const double *A, const double *B, double *C)
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
        }
    }
}

/* C = A B^T */
static void mmt3(const double *A, const double *B, double *C)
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
static void mv3(const double *A, const double *v, double *w)
{
    int i;
    for (i = 0; i < 3; ++i) {
        w[i] = A[3 * i] * v[0] + A[3 * i + 1] * v[1] + A[3 * i + 2] * v[2];
    }
}

/* w = A^T v */
static void mtv3(const double *A, const double *v, double *w)
{
    int i;
    for (i = 0; i < 3; ++i) {
        w[i] = A[i] * v[0] + A[3 + i] * v[1] + A[6 + i] * v[2];
    }
}

/* w = a x b */
static void cross3(const double *a, const double *b, double *w)
{
    w[0] = a[1] * b[2] - a[2] * b[1];
    w[1] = a[2] * b[0] - a[0] * b[2];
    w[2] = a[0] * b[1] - a[1] * b[0];
}

void f2bp_sym3_eigen(const double *A, double *d, double *Q)
{
    double a[9], v[9], tmp[9], J[9];
    int sweep, pq, i;
    static const int P[3] = {0, 0, 1}, Qi[3] = {1, 2, 2};
    for (i = 0; i < 9; ++i) {
        a[i] = A[i];
        v[i] = (i % 4 == 0) ? 1.0 : 0.0;
    }
    /* use the symmetric part */
    a[1] = a[3] = 0.5 * (A[1] + A[3]);
    a[2] = a[6] = 0.5 * (A[2] + A[6]);
    a[5] = a[7] = 0.5 * (A[5] + A[7]);
    for (sweep = 0; sweep < 60; ++sweep) {
        if (a[1] == 0.0 && a[2] == 0.0 && a[5] == 0.0) {
            break;
        }
        for (pq = 0; pq < 3; ++pq) {
            const int pp = P[pq], qq = Qi[pq];
            const double apq = a[3 * pp + qq], app = a[4 * pp], aqq = a[4 * qq];
            double theta, tt, c, sn;
            if (apq == 0.0) {
                continue;
            }
            if (fabs(apq) <= 1e-18 * (fabs(app) + fabs(aqq))) {
                a[3 * pp + qq] = a[3 * qq + pp] = 0.0;
                continue;
            }
            /* Jacobi rotation annihilating a_pq (Golub & Van Loan, Alg. 8.4.1) */
            theta = (aqq - app) / (2.0 * apq);
            if (fabs(theta) > 1e150) {
                tt = 0.5 / theta;
            } else {
                tt = (theta >= 0.0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
            }
            c = 1.0 / sqrt(tt * tt + 1.0);
            sn = tt * c;
            for (i = 0; i < 9; ++i) {
                J[i] = (i % 4 == 0) ? 1.0 : 0.0;
            }
            J[4 * pp] = c;
            J[4 * qq] = c;
            J[3 * pp + qq] = sn;
            J[3 * qq + pp] = -sn;
            mtm3(J, a, tmp); /* J^T a */
            mm3(tmp, J, a);  /* J^T a J */
            a[3 * pp + qq] = a[3 * qq + pp] = 0.0;
            mm3(v, J, tmp);
            memcpy(v, tmp, sizeof tmp);
        }
    }
    for (i = 0; i < 3; ++i) {
        d[i] = a[4 * i];
    }
    /* det(v) = +1 */
    if (v[0] * (v[4] * v[8] - v[5] * v[7]) - v[1] * (v[3] * v[8] - v[5] * v[6]) +
            v[2] * (v[3] * v[7] - v[4] * v[6]) < 0.0) {
        v[2] = -v[2];
        v[5] = -v[5];
        v[8] = -v[8];
    }
    memcpy(Q, v, sizeof v);
}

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

enum {
    SW_T = 0,
    SW_B1 = 1,    /* R1 Q1 (9) */
    SW_B2 = 10,   /* R2 Q2 (9) */
    SW_L1 = 19,   /* (3) */
    SW_L2 = 22,   /* (3) */
    SW_R = 25,    /* r (3) */
    SW_PL = 28,   /* pl (3) */
    SW_NSTATE = 30, /* entries 1..30 are the evolving state */
    SW_Q1 = 31,   /* principal axes of I1 in body-1 frame (9) */
    SW_Q2 = 40,
    SW_D1 = 49,   /* principal moments (3) */
    SW_D2 = 52,
    SW_FP = 55,   /* cached kick rates: -R1 dV/dGamma (3) */
    SW_F1 = 58,   /* R1 ({Pi1,V} + Gamma x dV/dGamma) (3) */
    SW_F2 = 61,   /* R2 {Pi2,V} (3) */
    SW_FVALID = 64,
    SW_M = 65,    /* reduced mass */
    SW_Z = 66,    /* scratch z (21) */
    SW_POT = 87,  /* scratch potential output (19) */
    SW_BAK = 106, /* backup of the state 1..30 + cached force (31) */
    SW_GRID = 137, /* step grid of the current output interval (FG_SIZE) */
    SW_SIZE = 143
};

long f2bp_splitting_work_size(void)
{
    return SW_SIZE;
}

/* z (21) and R1 (9) from the inertial state */
static void spl_to_z(const double *w, double *z, double *R1)
{
    double R2[9], R[9], P[3], G[3], gxp[3], tmp[3];
    int i;
    mmt3(w + SW_B1, w + SW_Q1, R1); /* R1 = B1 Q1^T */
    mmt3(w + SW_B2, w + SW_Q2, R2);
    mtm3(R1, R2, R);                /* R = R1^T R2 */
    mtv3(R1, w + SW_R, G);
    mtv3(R1, w + SW_PL, P);
    cross3(G, P, gxp);
    mtv3(R1, w + SW_L1, tmp);
    for (i = 0; i < 9; ++i) {
        z[i] = R[i];
    }
    for (i = 0; i < 3; ++i) {
        z[9 + i] = tmp[i] + gxp[i];
        z[15 + i] = G[i];
        z[18 + i] = P[i];
    }
    mtv3(R2, w + SW_L2, z + 12);
}

int f2bp_splitting_init(double *work, const double *z0, const double *R1_0, const double *p,
                        double t0)
{
    double R1[9], R2[9], lam[3], gxp[3];
    int i;
    memset(work, 0, SW_SIZE * sizeof(double));
    work[SW_T] = t0;
    for (i = 0; i < 9; ++i) {
        R1[i] = R1_0 ? R1_0[i] : ((i % 4 == 0) ? 1.0 : 0.0);
    }
    f2bp_sym3_eigen(p + 3, work + SW_D1, work + SW_Q1);
    f2bp_sym3_eigen(p + 12, work + SW_D2, work + SW_Q2);
    for (i = 0; i < 3; ++i) {
        if (!(work[SW_D1 + i] > 0.0) || !(work[SW_D2 + i] > 0.0)) {
            return F2BP_STATUS_BAD_INPUT;
        }
    }
    if (!(p[1] > 0.0) || !(p[2] > 0.0)) {
        return F2BP_STATUS_BAD_INPUT;
    }
    work[SW_M] = p[1] * p[2] / (p[1] + p[2]);
    mm3(R1, z0, R2); /* R2 = R1 R */
    mv3(R1, z0 + 15, work + SW_R);
    mv3(R1, z0 + 18, work + SW_PL);
    cross3(z0 + 15, z0 + 18, gxp);
    for (i = 0; i < 3; ++i) {
        lam[i] = z0[9 + i] - gxp[i];
    }
    mv3(R1, lam, work + SW_L1);
    mv3(R2, z0 + 12, work + SW_L2);
    mm3(R1, work + SW_Q1, work + SW_B1);
    mm3(R2, work + SW_Q2, work + SW_B2);
    work[SW_FVALID] = 0.0;
    return all_finite(work, SW_SIZE) ? F2BP_STATUS_SUCCESS : F2BP_STATUS_NONFINITE;
}

void f2bp_splitting_current(const double *work, double *t, double *y30)
{
    *t = work[SW_T];
    spl_to_z(work, y30, y30 + 21);
}

/* evaluate the potential at the current configuration and cache the kick rates */
static void spl_force(double *w, f2bp_rhs_fn potential, const double *p, f2bp_stats *stats)
{
    double R1[9], R2[9], tmp[3], gxd[3];
    double *z = w + SW_Z, *pot = w + SW_POT;
    int i;
    spl_to_z(w, z, R1);
    mm3(R1, z, R2);
    potential(z, p, pot);
    stats->nfev += 1;
    /* pot: [V, dV/dGamma 1..3, dV/dR 4..12, {Pi1,V} 13..15, {Pi2,V} 16..18] */
    mv3(R1, pot + 1, tmp);
    for (i = 0; i < 3; ++i) {
        w[SW_FP + i] = -tmp[i];
    }
    cross3(z + 15, pot + 1, gxd);
    for (i = 0; i < 3; ++i) {
        tmp[i] = pot[13 + i] + gxd[i];
    }
    mv3(R1, tmp, w + SW_F1);
    mv3(R2, pot + 16, w + SW_F2);
    w[SW_FVALID] = 1.0;
}

static void spl_kick(double *w, double tau)
{
    int i;
    for (i = 0; i < 3; ++i) {
        w[SW_PL + i] += tau * w[SW_FP + i];
        w[SW_L1 + i] += tau * w[SW_F1 + i];
        w[SW_L2 + i] += tau * w[SW_F2 + i];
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
    mtm3(B, B, BtB);
    for (i = 0; i < 9; ++i) {
        E[i] = ((i % 4 == 0) ? 1.0 : 0.0) - BtB[i];
    }
    mm3(B, E, BE);
    for (i = 0; i < 9; ++i) {
        B[i] += 0.5 * BE[i];
    }
}

static void spl_s2(double *w, f2bp_rhs_fn potential, const double *p, double tau,
                   f2bp_stats *stats)
{
    int i;
    const double im = tau / w[SW_M];
    if (w[SW_FVALID] == 0.0) {
        spl_force(w, potential, p, stats);
    }
    spl_kick(w, 0.5 * tau);
    spl_rotor(w + SW_B1, w + SW_L1, w + SW_D1, tau);
    spl_rotor(w + SW_B2, w + SW_L2, w + SW_D2, tau);
    for (i = 0; i < 3; ++i) {
        w[SW_R + i] += im * w[SW_PL + i];
    }
    spl_force(w, potential, p, stats);
    spl_kick(w, 0.5 * tau);
}

typedef struct spl_ctx {
    double *w;
    f2bp_rhs_fn potential;
    const double *p;
    double w0, w1; /* Yoshida weights */
    int order;
} spl_ctx;

static int spl_step(void *vctx, double dt, f2bp_stats *stats)
{
    spl_ctx *c = (spl_ctx *)vctx;
    double *w = c->w;
    memcpy(w + SW_BAK, w + 1, SW_NSTATE * sizeof(double));
    w[SW_BAK + SW_NSTATE] = w[SW_FVALID];
    if (c->order == 2) {
        spl_s2(w, c->potential, c->p, dt, stats);
    } else {
        spl_s2(w, c->potential, c->p, c->w1 * dt, stats);
        spl_s2(w, c->potential, c->p, c->w0 * dt, stats);
        spl_s2(w, c->potential, c->p, c->w1 * dt, stats);
    }
    spl_reorth(w + SW_B1);
    spl_reorth(w + SW_B2);
    if (!all_finite(w + 1, SW_NSTATE) || !all_finite(w + SW_FP, 9)) {
        /* restore the last finite state */
        memcpy(w + 1, w + SW_BAK, SW_NSTATE * sizeof(double));
        w[SW_FVALID] = 0.0;
        return F2BP_STATUS_NONFINITE;
    }
    return F2BP_STATUS_SUCCESS;
}

static int spl_collided(void *vctx, const f2bp_options *opt)
{
    const double *w = ((const spl_ctx *)vctx)->w;
    return opt->min_sep > 0.0 && norm3(w + SW_R) < opt->min_sep;
}

static void spl_output(void *vctx, double *row)
{
    spl_to_z(((spl_ctx *)vctx)->w, row, row + 21);
}

int f2bp_splitting_run(double *work, f2bp_rhs_fn potential, const double *p,
                       const double *t_eval, long nout, double *yout,
                       const f2bp_options *opt, f2bp_stats *stats)
{
    const double h = opt->h;
    spl_ctx c;
    fixed_method m;
    int status;

    c.w = work;
    c.potential = potential;
    c.p = p;
    c.w1 = 1.0 / (2.0 - cbrt(2.0));
    c.w0 = 1.0 - 2.0 * c.w1;
    c.order = opt->order;
    m.step = spl_step;
    m.collided = spl_collided;
    m.output = spl_output;
    m.ctx = &c;
    m.dim = 30;
    if (nout < 0 || !(h > 0.0) || !isfinite(h) || (opt->order != 2 && opt->order != 4) ||
        !check_times(t_eval, nout, work[SW_T])) {
        status = F2BP_STATUS_BAD_INPUT;
    } else if (spl_collided(&c, opt)) {
        status = F2BP_STATUS_COLLISION;
    } else {
        status = fixed_grid_run(&m, work + SW_T, work + SW_GRID, t_eval, nout, yout, opt, stats);
    }
    stats->t = work[SW_T];
    stats->status = status;
    return status;
}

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
static const int GBS_SEQ[3][GBS_KMAX] = {
    {2, 4, 6, 8, 10, 12, 14, 16, 18, 20},     /* harmonic (Deuflhard) */
    {2, 4, 6, 8, 12, 16, 24, 32, 48, 64},     /* Bulirsch */
    {2, 4, 8, 16, 32, 64, 128, 256, 0, 0},    /* Romberg */
};
static const int GBS_ROWS[3] = {10, 10, 8};

/* work layout: header, then n-vectors */
enum {
    GW_T = 0, GW_TLO, GW_H, GW_K, GW_STARTED, GW_REJECT, GW_NONFIN, GW_DENSE,
    GW_TOLD, GW_TOLDLO, GW_HOLD, GW_DS, GW_SEQ, GW_EINT, GW_HINT, GW_SINT, GW_HDR
};
enum {
    GV_Y = 0, GV_YLO, GV_F0, GV_YNEW, GV_YNEWLO, GV_FNEW, GV_ARG, GV_ZA, GV_ZB, GV_ZALO,
    GV_ZBLO, GV_SCAL, GV_T1LO, GV_YOLD, GV_YOLDLO, GV_T, /* tableau: GBS_KMAX vectors */
    GV_TL = GV_T + GBS_KMAX,                       /* its lo parts */
    GV_D = GV_TL + GBS_KMAX,                       /* midpoint data: 4 per row */
    GV_P = GV_D + 4 * GBS_KMAX,                    /* dense coefficients: 8 */
    GV_COUNT = GV_P + 8
};

long f2bp_gbs_work_size(long n)
{
    return GW_HDR + (long)GV_COUNT * n;
}

int f2bp_gbs_init(double *work, long n, double t0, const double *y0)
{
    memset(work, 0, (size_t)f2bp_gbs_work_size(n) * sizeof(double));
    work[GW_T] = t0;
    work[GW_TOLD] = t0;
    work[GW_SEQ] = F2BP_GBS_SEQ_ROMBERG;
    memcpy(work + GW_HDR + GV_Y * n, y0, (size_t)n * sizeof(double));
    return F2BP_STATUS_SUCCESS;
}

int f2bp_gbs_set_sequence(double *work, int seq)
{
    if (seq < 0 || seq > 2 || (work[GW_STARTED] != 0.0 && (double)seq != work[GW_SEQ])) {
        return F2BP_STATUS_BAD_INPUT;
    }
    work[GW_SEQ] = (double)seq;
    return F2BP_STATUS_SUCCESS;
}

void f2bp_gbs_current(const double *work, long n, double *t, double *y)
{
    *t = work[GW_T];
    memcpy(y, work + GW_HDR + GV_Y * n, (size_t)n * sizeof(double));
}

/* scratch of one row */
typedef struct gbs_chain {
    double *za, *zb, *zalo, *zblo, *arg, *t1, *t1lo;
} gbs_chain;

/* row with nj substeps: the midpoint chain in increments, carried as hi + lo pairs (TwoSum,
 * fma), T_j1 = t1 + t1lo; and the midpoint data, m = nj / 2:
 * D[0] = z_m, D[1] = f_m, D[2] = f_{m+1} - f_{m-1}, D[3] = f_{m+2} - 2 f_m + f_{m-2} */
static void gbs_row(f2bp_rhs_fn f, const double *p, long n, const double *y, const double *ylo,
                    const double *f0, double H, int nj, const gbs_chain *c, double *D,
                    long *nfev)
{
    const int m = nj / 2;
    const double h = H / (double)nj, h2 = 2.0 * h;
    double *za = c->za, *zb = c->zb, *zalo = c->zalo, *zblo = c->zblo, *fq = c->t1;
    double *D0 = D, *D1 = D + n, *D2 = D + 2 * n, *D3 = D + 3 * n;
    long i;
    int q;
    for (i = 0; i < n; ++i) {
        za[i] = 0.0;
        zalo[i] = 0.0;
        zb[i] = h * f0[i];
        zblo[i] = fma(h, f0[i], -zb[i]);
        D2[i] = 0.0;
        D3[i] = 0.0;
    }
    if (m - 2 == 0) {
        memcpy(D3, f0, (size_t)n * sizeof(double));
    } else if (m - 1 == 0) {
        for (i = 0; i < n; ++i) {
            D2[i] = -f0[i];
        }
    }
    for (q = 1; q < nj; ++q) {
        if (q == m) {
            memcpy(D0, zb, (size_t)n * sizeof(double));
        }
        for (i = 0; i < n; ++i) {
            c->arg[i] = y[i] + (ylo[i] + zb[i]);
        }
        f(c->arg, p, fq);
        if (q >= m - 2 && q <= m + 2) {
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
            const double s = two_sum(za[i], pr, &e);
            lo = zalo[i] + (e + pe);
            za[i] = zb[i];
            zalo[i] = zblo[i];
            zb[i] = two_sum(s, lo, &zblo[i]);
        }
    }
    *nfev += nj - 1;
    memcpy(c->t1, zb, (size_t)n * sizeof(double));
    memcpy(c->t1lo, zblo, (size_t)n * sizeof(double));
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
            v = two_sum(v, d / (r * r - 1.0), &e);
            vl += e;
        }
        T[(j - 1) * n + i] = two_sum(v, vl, &TL[(j - 1) * n + i]);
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
static int gbs_dense(long n, const double *D, int kc, const int *seq, double H,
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
                const double raw = D[((jj - 1) * 4 + s) * n + i];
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
        for (r = 0; r < 4; ++r) {
            P[r * n + i] = B[r];
            P[(4 + r) * n + i] = Mi[r][0] * rhs[0] + Mi[r][1] * rhs[1] + Mi[r][2] * rhs[2] +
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
                const double cc = ((P[(7) * n + i] * u + P[6 * n + i]) * u + P[5 * n + i]) * u +
                                  P[4 * n + i];
                const double cl = ((Cl[3] * u + Cl[2]) * u + Cl[1]) * u + Cl[0];
                const double d = (b + pow(u, q) * cc) - (bl + pow(u, S) * cl);
                dmax = fmax(dmax, fabs(d));
            }
            esum += (dmax / scal[i]) * (dmax / scal[i]);
        }
    }
    *errint = sqrt(esum / (double)n);
    return S;
}

/* the dense output at te in the last step [t_old, t_old + h_old] */
static void gbs_dense_eval(const double *P, int S, long n, const double *yold,
                           const double *yoldlo, double t_old, double tolo, double h_old,
                           double te, double *out)
{
    const double u = ((te - t_old) - tolo) / h_old - 0.5;
    double uq = 1.0;
    long i;
    int s;
    for (s = 0; s <= S; ++s) {
        uq *= u;
    }
    for (i = 0; i < n; ++i) {
        const double b = ((P[3 * n + i] * u + P[2 * n + i]) * u + P[n + i]) * u + P[i];
        const double c = ((P[7 * n + i] * u + P[6 * n + i]) * u + P[5 * n + i]) * u + P[4 * n + i];
        out[i] = yold[i] + (yoldlo[i] + (b + uq * c));
    }
}

static int gbs_output(const double *w, long n, double te, double *row)
{
    const double *V = w + GW_HDR;
    const double t = w[GW_T], tlo = w[GW_TLO], t_old = w[GW_TOLD];
    const int dense = w[GW_DENSE] != 0.0;
    if (te == t && tlo == 0.0) {
        memcpy(row, V + GV_Y * n, (size_t)n * sizeof(double));
    } else if (dense && te >= t_old) {
        gbs_dense_eval(V + GV_P * n, (int)w[GW_DS], n, V + GV_YOLD * n, V + GV_YOLDLO * n,
                       t_old, w[GW_TOLDLO], w[GW_HOLD], te, row);
    } else if (te == t) {
        memcpy(row, V + GV_Y * n, (size_t)n * sizeof(double));
    } else {
        return 0;
    }
    return 1;
}

int f2bp_gbs_run(double *work, f2bp_rhs_fn f, const double *p, long n,
                 const double *t_eval, long nout, double *yout,
                 const f2bp_options *opt, f2bp_stats *stats)
{
    double *V = work + GW_HDR;
    double *y = V + GV_Y * n, *ylo = V + GV_YLO * n, *f0 = V + GV_F0 * n;
    double *ynew = V + GV_YNEW * n, *ynewlo = V + GV_YNEWLO * n, *fnew = V + GV_FNEW * n;
    double *yold = V + GV_YOLD * n, *yoldlo = V + GV_YOLDLO * n, *T = V + GV_T * n;
    double *TL = V + GV_TL * n, *D = V + GV_D * n, *P = V + GV_P * n;
    const int sq = (int)work[GW_SEQ], *seq = GBS_SEQ[sq], kmax = GBS_ROWS[sq];
    double A[GBS_KMAX + 1];
    gbs_chain ch;
    double t = work[GW_T], tlo = work[GW_TLO], H = work[GW_H];
    int k = (int)work[GW_K];
    int reject = work[GW_REJECT] != 0.0, nonfin = work[GW_NONFIN] != 0.0;
    const double hmax = opt->hmax > 0.0 ? opt->hmax : HUGE_VAL, t_end = opt->t_end;
    const double rtol = opt->rtol, atol = opt->atol, *atol_vec = opt->atol_vec;
    int status = F2BP_STATUS_SUCCESS, j;
    long i, c;

    ch.za = V + GV_ZA * n;
    ch.zb = V + GV_ZB * n;
    ch.zalo = V + GV_ZALO * n;
    ch.zblo = V + GV_ZBLO * n;
    ch.arg = V + GV_ARG * n;
    ch.t1 = V + GV_SCAL * n;
    ch.t1lo = V + GV_T1LO * n;
    /* A_j: right-hand side evaluations for rows 1..j, f at the new point included */
    A[0] = 1.0;
    for (j = 1; j <= kmax; ++j) {
        A[j] = A[j - 1] + (double)(seq[j - 1] - 1);
    }
    if (n <= 0 || nout < 0 || !(rtol > 0.0) || !(atol >= 0.0) ||
        (opt->sep_index >= 0 && opt->sep_index + 3 > n) ||
        !check_times(t_eval, nout, work[GW_DENSE] != 0.0 ? work[GW_TOLD] : t) ||
        (nout > 0 && t_eval[nout - 1] > t_end)) {
        status = F2BP_STATUS_BAD_INPUT;
        goto done;
    }
    if (!valid_atol(atol_vec, n)) {
        status = F2BP_STATUS_BAD_INPUT;
        goto done;
    }
    if (work[GW_STARTED] == 0.0) {
        f(y, p, f0);
        stats->nfev += 1;
        if (!all_finite(y, n) || !all_finite(f0, n)) {
            status = F2BP_STATUS_NONFINITE;
            goto done;
        }
        if (below_floor(y, opt)) {
            status = F2BP_STATUS_COLLISION;
            goto done;
        }
        if (opt->h > 0.0) {
            H = fmin(opt->h, hmax);
        } else {
            H = dop_hinit(f, p, n, y, f0, hmax, rtol, atol, atol_vec, ch.arg, fnew,
                          &stats->nfev);
        }
        k = (int)(-log10(rtol) * 0.6 + 1.5);
        k = k < 2 ? 2 : (k > kmax - 1 ? kmax - 1 : k);
        work[GW_STARTED] = 1.0;
        work[GW_DENSE] = 0.0;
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
            if (0.1 * fabs(H) <= fabs(t) * DBL_EPSILON || !(H > 0.0)) {
                status = nonfin ? F2BP_STATUS_NONFINITE : F2BP_STATUS_STEP_TOO_SMALL;
                goto done;
            }
            if (t + 1.01 * H >= t_end) {
                H = (t_end - t) - tlo;
                last = 1;
            }
            if (te < t + H && work[GW_HINT] > 0.0) {
                /* an output inside the step: keep the dense output accurate (its error
                 * estimate, scaled from the last step that built it like H^(S+4)) */
                const double ex = work[GW_SINT] + 4.0;
                const double pred = work[GW_EINT] * pow(H / work[GW_HINT], ex) / GBS_DTOL;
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
                gbs_row(f, p, n, y, ylo, f0, H, seq[j - 1], &ch, D + (long)(j - 1) * 4 * n,
                        &stats->nfev);
                gbs_extrapolate(n, T, TL, j, seq, ch.t1, ch.t1lo);
                if (j == 1) {
                    continue;
                }
                for (c = 0; c < n; ++c) {
                    const double tj = T[(j - 1) * n + c];
                    const double d = (tj - T[(j - 2) * n + c]) +
                                     (TL[(j - 1) * n + c] - TL[(j - 2) * n + c]);
                    const double sk = (atol_vec ? atol_vec[c] : atol) +
                                      rtol * fmax(fabs(y[c]), fabs(y[c] + tj));
                    err += (d / sk) * (d / sk);
                }
                err = sqrt(err / (double)n);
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
                    v = two_sum(y[c], dy[c], &ve);
                    ynew[c] = two_sum(v, ve + (ylo[c] + dylo[c]), &ynewlo[c]);
                }
            }
            if (last) {
                t_new = t_end;
            } else if (land) {
                t_new = te;
            } else {
                double e;
                t_new = two_sum(t, H, &e);
                t_new = two_sum(t_new, e + tlo, &t_newlo);
            }
            f(ynew, p, fnew);
            stats->nfev += 1;
            if (!all_finite(ynew, n) || !all_finite(fnew, n)) {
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
            /* dense output only when an output time falls inside this step; if its error
             * estimate is above the tolerance, the step is redone shorter (or landing on te) */
            if (te <= t_new) {
                double eint, *scal = ch.arg;
                for (c = 0; c < n; ++c) {
                    scal[c] = (atol_vec ? atol_vec[c] : atol) +
                              fmax(rtol, GBS_DEPS) * fmax(fabs(y[c]), fabs(ynew[c]));
                }
                work[GW_DS] = (double)gbs_dense(n, D, kc, seq, H, f0, fnew,
                                                T + (long)(kc - 1) * n, P, scal, &eint);
                work[GW_EINT] = eint;
                work[GW_HINT] = H;
                work[GW_SINT] = work[GW_DS];
                if (te < t_new && eint > GBS_DTOL) {
                    const double ex = work[GW_DS] + 4.0;
                    H = H * GBS_DSAFE * pow(eint / GBS_DTOL, -1.0 / ex);
                    k = knew;
                    reject = 1;
                    stats->nreject += 1;
                    work[GW_DENSE] = 0.0;
                    continue;
                }
                work[GW_DENSE] = 1.0;
            } else {
                work[GW_DENSE] = 0.0;
            }
            stats->naccept += 1;
            memcpy(yold, y, (size_t)n * sizeof(double));
            memcpy(yoldlo, ylo, (size_t)n * sizeof(double));
            memcpy(y, ynew, (size_t)n * sizeof(double));
            memcpy(ylo, ynewlo, (size_t)n * sizeof(double));
            memcpy(f0, fnew, (size_t)n * sizeof(double));
            work[GW_TOLD] = t;
            work[GW_TOLDLO] = tlo;
            work[GW_HOLD] = H;
            t = t_new;
            tlo = t_newlo;
            work[GW_T] = t;
            work[GW_TLO] = tlo;
            k = knew;
            H = Hn;
            reject = 0;
            nonfin = 0;
            if (below_floor(y, opt)) {
                /* outputs inside this step, as long as the interpolant is above the floor */
                if (work[GW_DENSE] != 0.0) {
                    for (; i < nout && t_eval[i] <= t; ++i) {
                        double *row = yout + i * n;
                        gbs_output(work, n, t_eval[i], row);
                        if (below_floor(row, opt)) {
                            break;
                        }
                        stats->nout += 1;
                    }
                }
                status = F2BP_STATUS_COLLISION;
                goto done;
            }
        }
        work[GW_T] = t;
        work[GW_TLO] = tlo;
        if (!gbs_output(work, n, te, yout + i * n)) {
            status = F2BP_STATUS_BAD_INPUT; /* cannot happen for sorted t_eval */
            goto done;
        }
        stats->nout += 1;
    }

done:
    work[GW_T] = t;
    work[GW_TLO] = tlo;
    work[GW_H] = H;
    work[GW_K] = (double)k;
    work[GW_REJECT] = reject;
    work[GW_NONFIN] = nonfin;
    stats->t = t;
    stats->status = status;
    return status;
}
