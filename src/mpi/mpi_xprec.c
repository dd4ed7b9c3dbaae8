/* SPDX-License-Identifier: MIT */
/*
 * Double-double kernels of the distributed path: the product of a rank's
 * rows of K_II or M_II with its own and ghost vector entries, and the
 * rank-ordered sum of double-double partial sums that makes every
 * reduction reproducible.
 *
 * The row products follow flexinv_i_matvec_dd (xprec.c) exactly: the
 * entries of a row in the order of the CSC, each product split exactly
 * (FMA TwoProduct) and added by TwoSum (Dot2 of Ogita, Rump and Oishi,
 * SIAM J. Sci. Comput. 26, 2005). Given the same vector entries a rank's
 * rows are therefore the bits that the single-process product gives,
 * whatever the number of ranks.
 *
 * This file must be compiled without floating-point contraction (the
 * CMake build sets -ffp-contract=off for it, as for xprec.c).
 */
#include "mpi_internal.h"

#include <math.h>

static inline void two_sum(double a, double b, double *s, double *e)
{
    double x = a + b;
    double z = x - a;
    *e = (a - (x - z)) + (b - z);
    *s = x;
}

/* As in xprec.c: on x86-64 the row kernel is also built for FMA hardware
 * and chosen at load time. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) &&                             \
    !defined(__SANITIZE_ADDRESS__)
#define HOT __attribute__((target_clones("fma", "default")))
#else
#define HOT
#endif

static inline void two_prod(double a, double b, double *p, double *e)
{
    double x = a * b;
    *e = fma(a, b, -x);
    *p = x;
}

HOT void flexinv_i_mpi_rows_dd(const flexinv_i_mpi_rows *A, flexinv_int nloc, const double *X,
                               const double *G, flexinv_int k, double *Yhi, double *Ylo)
{
    for (flexinv_int c = 0; c < k; c++) {
        const double *x = X + (size_t)c * (size_t)nloc;
        double       *yh = Yhi + (size_t)c * (size_t)nloc;
        double       *yl = Ylo + (size_t)c * (size_t)nloc;
        for (flexinv_int i = 0; i < nloc; i++) {
            double s = 0.0, t = 0.0;
            for (flexinv_int p = A->ptr[i]; p < A->ptr[i + 1]; p++) {
                const flexinv_int j = A->col[p];
                const double xj = j < nloc ? x[j] : G[(size_t)(j - nloc) * (size_t)k + (size_t)c];
                double       h, r, q;
                two_prod(A->val[p], xj, &h, &r);
                two_sum(s, h, &s, &q);
                t += q + r;
            }
            two_sum(s, t, &yh[i], &yl[i]);
        }
    }
}

void flexinv_i_mpi_dd_add(const double *parts, int nranks, flexinv_int count, double *hi,
                          double *lo)
{
    /* parts[q] holds rank q's 2 count doubles (hi, lo per entry). The
     * ranks are added in increasing order, so every rank computes the same
     * bits from the same gathered array. */
    for (flexinv_int i = 0; i < count; i++) {
        double s = 0.0, t = 0.0;
        for (int q = 0; q < nranks; q++) {
            const double *p = parts + 2 * ((size_t)q * (size_t)count + (size_t)i);
            double        e;
            two_sum(s, p[0], &s, &e);
            t += e + p[1];
        }
        double h, l;
        two_sum(s, t, &h, &l);
        hi[i] = h;
        if (lo) {
            lo[i] = l;
        }
    }
}

void flexinv_i_mpi_dd_split(const flexinv_i_dd *a, double *hi, double *lo)
{
    two_sum(a->s, a->t, hi, lo);
}
