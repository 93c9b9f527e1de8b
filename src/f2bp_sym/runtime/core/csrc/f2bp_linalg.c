/*
 * f2bp_linalg.c -- symmetric 3x3 eigen-decomposition (see f2bp_integrators.h).
 *
 * C99, C standard library only.
 */
#include "f2bp_internal.h"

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
            f2bp_mtm3(J, a, tmp); /* J^T a */
            f2bp_mm3(tmp, J, a);  /* J^T a J */
            a[3 * pp + qq] = a[3 * qq + pp] = 0.0;
            f2bp_mm3(v, J, tmp);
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

