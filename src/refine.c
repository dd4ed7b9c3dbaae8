/* SPDX-License-Identifier: MIT */
/*
 * Refinement of approximate fixed-interface modes and their error bounds,
 * for every backend (the factor of the scaled K_II comes through the
 * flexinv_i_factor interface).
 *
 * Subspace iteration in correction form, X <- X - K^-1 (K X - M X Theta),
 * with each step's residuals, Rayleigh-Ritz projections and Rayleigh
 * quotients accumulated in double-double (xprec.c), until the residual
 * stops falling. The correction is small, so the limited accuracy of a
 * solve with an ill-conditioned K only touches the correction; the
 * converged vectors and Rayleigh quotients are accurate to what the stored
 * matrices determine. Guard vectors (k > m) speed it up (rate
 * lambda_m / lambda_{k+1}) and give each wanted mode a computed neighbour.
 *
 * Bounds. For the symmetric C = L^-1 P S M S P^T L^-T and
 * y = L^T P S^-1 x the residual is C y - mu y = -mu L^-1 P S r with
 * r = K x - lambda M x, so rho = ||r||_{K^-1} / ||x||_K is the relative
 * residual in C's metric. Then |mu - mu*| <= mu rho (Weyl),
 * |mu - mu*| <= (mu rho)^2 / gap (Kato-Temple) and sin angle <= mu rho / gap
 * (Davis-Kahan), the gap taken from the neighbouring Ritz values less their
 * own residuals, over clusters of nearly equal eigenvalues. See Parlett,
 * The Symmetric Eigenvalue Problem, ch. 10-11.
 *
 * Workspace: about ten n x k arrays.
 */
#include "internal.h"
#include "lapack_decl.h"

#include <float.h>
#include <math.h>
#include <string.h>

/* Relative spacing below which neighbouring eigenvalues form a cluster. */
#define CLUSTER_RTOL 1e-6

/* Working set of the refinement: k vectors and their dd products. */
typedef struct refine_ws {
    flexinv_int n, k;
    double *X, *T;              /* vectors, scratch n x k */
    double *KXh, *KXl, *MXh, *MXl;
    double *Rs;                 /* residuals, then corrections, n x k */
    double *Ar, *Br, *w;        /* k x k projections, k eigenvalues */
    double *theta, *rho;        /* k */
    double *work;
    lapack_int lwork;
} refine_ws;

/* Rayleigh-Ritz on span(X) with dd projections; on return X holds the
 * M-orthonormal Ritz vectors with fresh dd products, theta their dd
 * Rayleigh quotients and Rs the dd residuals K x - theta M x. */
static flexinv_status ritz(const flexinv_i_csc *Kc, const flexinv_i_csc *Mc, refine_ws *w,
                           flexinv_info *info)
{
    const flexinv_int n = w->n, k = w->k;
    flexinv_i_matvec_dd(Kc, w->X, k, w->KXh, w->KXl);
    flexinv_i_matvec_dd(Mc, w->X, k, w->MXh, w->MXl);
    for (flexinv_int j = 0; j < k; j++) {
        for (flexinv_int i = j; i < k; i++) {
            w->Ar[i + j * k] = flexinv_i_dot_dd(n, w->X + i * n, w->KXh + j * n, w->KXl + j * n);
            w->Br[i + j * k] = flexinv_i_dot_dd(n, w->X + i * n, w->MXh + j * n, w->MXl + j * n);
        }
    }
    lapack_int one = 1, lk = (lapack_int)k, linfo = 0;
    LAPACK_dsygv(&one, "V", "L", &lk, w->Ar, &lk, w->Br, &lk, w->w, w->work, &w->lwork, &linfo);
    if (linfo != 0) {
        info->backend_code = linfo;
        return linfo > k ? flexinv_i_fail(info, FLEXINV_E_NO_CONVERGENCE,
                                          "refinement basis lost M-rank (dsygv INFO = %d)",
                                          (int)linfo)
                         : flexinv_i_fail(info, FLEXINV_E_NO_CONVERGENCE,
                                          "Rayleigh-Ritz step failed (dsygv INFO = %d)", (int)linfo);
    }
    cblas_dgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, (int)n, (int)k, (int)k, 1.0, w->X,
                (int)n, w->Ar, (int)k, 0.0, w->T, (int)n);
    memcpy(w->X, w->T, sizeof(double) * (size_t)n * (size_t)k);
    /* Fresh products of the rounded vectors: (K X) Q would carry the
     * rounding of X Q at the level of eps |K| |X|. */
    flexinv_i_matvec_dd(Kc, w->X, k, w->KXh, w->KXl);
    flexinv_i_matvec_dd(Mc, w->X, k, w->MXh, w->MXl);
    for (flexinv_int j = 0; j < k; j++) {
        double xkx = flexinv_i_dot_dd(n, w->X + j * n, w->KXh + j * n, w->KXl + j * n);
        double xmx = flexinv_i_dot_dd(n, w->X + j * n, w->MXh + j * n, w->MXl + j * n);
        w->theta[j] = xkx / xmx;
        flexinv_i_residual_dd(n, w->KXh + j * n, w->KXl + j * n, w->theta[j], w->MXh + j * n,
                              w->MXl + j * n, w->Rs + j * n);
    }
    return FLEXINV_OK;
}

/* rho_j = ||r_j||_{K^-1} / ||x_j||_K; leaves L^-1 S r_j in Rs. */
static flexinv_status residual_norms(flexinv_i_factor *f, refine_ws *w)
{
    const flexinv_int n = w->n;
    flexinv_status st = f->ops->half(f, w->Rs, w->k);
    for (flexinv_int j = 0; j < w->k; j++) {
        double s = 0.0;
        for (flexinv_int i = 0; i < n; i++) {
            s += w->Rs[i + j * n] * w->Rs[i + j * n];
        }
        double xkx = flexinv_i_dot_dd(n, w->X + j * n, w->KXh + j * n, w->KXl + j * n);
        w->rho[j] = xkx > 0.0 ? sqrt(s / xkx) : INFINITY;
    }
    return st;
}

flexinv_status flexinv_i_refine(flexinv_ctx *ctx, flexinv_i_factor *f, flexinv_int m,
                                flexinv_int k, double *X0, const double *plain_lambda,
                                flexinv_i_modes *out, flexinv_info *info)
{
    const flexinv_int n = f->n;
    const int plain = plain_lambda != NULL;
    const flexinv_i_csc *Kc = &ctx->Kii, *Mc = &ctx->Mii;
    flexinv_i_mem *mem = &ctx->mem;
    flexinv_status st = FLEXINV_OK;
    double *Xbest = NULL;
    refine_ws ws = {0};
    if (k > INT32_MAX / 64) {
        flexinv_i_free(mem, X0);
        return flexinv_i_fail(info, FLEXINV_E_OVERFLOW, "too many vectors (%lld)", (long long)k);
    }
    /* Refinement working set. */
    ws.n = n;
    ws.k = k;
    ws.X = X0;
    ws.T = flexinv_i_alloc_mat(mem, n, k);
    ws.KXh = flexinv_i_alloc_mat(mem, n, k);
    ws.KXl = flexinv_i_alloc_mat(mem, n, k);
    ws.MXh = flexinv_i_alloc_mat(mem, n, k);
    ws.MXl = flexinv_i_alloc_mat(mem, n, k);
    ws.Rs = flexinv_i_alloc_mat(mem, n, k);
    ws.Ar = flexinv_i_alloc_mat(mem, k, k);
    ws.Br = flexinv_i_alloc_mat(mem, k, k);
    ws.w = flexinv_i_alloc_mat(mem, k, 1);
    ws.theta = flexinv_i_alloc_mat(mem, k, 1);
    ws.rho = flexinv_i_alloc_mat(mem, k, 1);
    ws.lwork = (lapack_int)(3 * k + 64 * k);
    ws.work = flexinv_i_alloc_mat(mem, ws.lwork, 1);
    Xbest = flexinv_i_alloc_mat(mem, n, k);
    if (!ws.T || !ws.KXh || !ws.KXl || !ws.MXh || !ws.MXl || !ws.Rs || !ws.Ar || !ws.Br ||
        !ws.w || !ws.theta || !ws.rho || !ws.work || !Xbest) {
        st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the refinement (%lld x %lld)",
                            (long long)n, (long long)k);
        goto done;
    }

    if (plain) {
        /* Keep dsygvx's vectors: products and residuals only. */
        flexinv_i_matvec_dd(Kc, ws.X, k, ws.KXh, ws.KXl);
        flexinv_i_matvec_dd(Mc, ws.X, k, ws.MXh, ws.MXl);
        for (flexinv_int j = 0; j < k; j++) {
            double xkx = flexinv_i_dot_dd(n, ws.X + j * n, ws.KXh + j * n, ws.KXl + j * n);
            double xmx = flexinv_i_dot_dd(n, ws.X + j * n, ws.MXh + j * n, ws.MXl + j * n);
            ws.theta[j] = xkx / xmx;
            flexinv_i_residual_dd(n, ws.KXh + j * n, ws.KXl + j * n, ws.theta[j],
                                  ws.MXh + j * n, ws.MXl + j * n, ws.Rs + j * n);
        }
        if ((st = residual_norms(f, &ws)) != FLEXINV_OK) {
            goto done;
        }
    } else {
        if ((st = ritz(Kc, Mc, &ws, info)) != FLEXINV_OK) {
            goto done;
        }
        if ((st = residual_norms(f, &ws)) != FLEXINV_OK) {
            goto done;
        }
        double prev = INFINITY;
        int steps = 0;
        for (;;) {
            double cur = 0.0;
            for (flexinv_int j = 0; j < m; j++) {
                cur = fmax(cur, ws.rho[j]);
            }
            flexinv_i_log(ctx, FLEXINV_LOG_DEBUG, "refinement step %d: max rho = %.3e", steps,
                          cur);
            if (!(cur < 0.5 * prev)) {
                /* Stagnated: the previous iterate was at least as good. */
                if (cur > prev) {
                    memcpy(ws.X, Xbest, sizeof(double) * (size_t)n * (size_t)k);
                    if ((st = ritz(Kc, Mc, &ws, info)) != FLEXINV_OK) {
                        goto done;
                    }
                    if ((st = residual_norms(f, &ws)) != FLEXINV_OK) {
            goto done;
        }
                }
                break;
            }
            if (m == 0 || cur <= 4.0 * DBL_EPSILON * DBL_EPSILON) {
                break;
            }
            if (steps >= ctx->set.max_refine) {
                out->warnings |= FLEXINV_W_NOT_REFINED;
                break;
            }
            if (flexinv_i_cancelled(ctx)) {
                st = flexinv_i_fail(info, FLEXINV_E_CANCELLED, "cancelled during refinement");
                goto done;
            }
            prev = cur;
            memcpy(Xbest, ws.X, sizeof(double) * (size_t)n * (size_t)k);
            /* Rs holds L^-1 S r; finish the solve and correct. */
            if ((st = f->ops->half_t(f, ws.Rs, k)) != FLEXINV_OK) {
                goto done;
            }
            for (size_t i = 0; i < (size_t)n * (size_t)k; i++) {
                ws.X[i] -= ws.Rs[i];
            }
            if ((st = ritz(Kc, Mc, &ws, info)) != FLEXINV_OK) {
                goto done;
            }
            if ((st = residual_norms(f, &ws)) != FLEXINV_OK) {
            goto done;
        }
            steps++;
        }
        out->steps = steps;
    }

    /* Bounds and reported values for the m wanted modes. */
    out->mu_max = 1.0 / ws.theta[0];
    for (flexinv_int j = 0; j < m; j++) {
        double lam = plain ? plain_lambda[j] : ws.theta[j];
        double theta = ws.theta[j], mu = 1.0 / theta, eta = mu * ws.rho[j];
        if (!(theta > 0.0)) {
            st = flexinv_i_fail(info, FLEXINV_E_UNDERCONSTRAINED,
                                "eigenvalue %lld is %.3g <= 0: K_II is singular; clamp more dofs",
                                (long long)j, theta);
            goto done;
        }
        /* Cluster of j: neighbours within CLUSTER_RTOL. */
        flexinv_int lo = j, hi = j;
        while (lo > 0 && fabs(ws.theta[lo - 1] - ws.theta[lo]) <= CLUSTER_RTOL * ws.theta[lo]) {
            lo--;
        }
        while (hi + 1 < k && fabs(ws.theta[hi + 1] - ws.theta[hi]) <= CLUSTER_RTOL * ws.theta[hi]) {
            hi++;
        }
        double gap = INFINITY;
        if (lo > 0) {
            gap = fmin(gap, 1.0 / ws.theta[lo - 1] - mu - ws.rho[lo - 1] / ws.theta[lo - 1]);
        }
        if (hi + 1 < k) {
            gap = fmin(gap, mu - 1.0 / ws.theta[hi + 1] - ws.rho[hi + 1] / ws.theta[hi + 1]);
        } else if (k < n) {
            gap = 0.0; /* nothing known below the cluster */
        }
        double lb = ws.rho[j];
        double ab = 1.0;
        if (gap > eta) {
            lb = fmin(lb, eta * eta / (gap * mu));
            ab = fmin(1.0, eta / gap);
        }
        lb = lb / (1.0 - fmin(lb, 0.5)) + fabs(lam - theta) / theta + 2.0 * DBL_EPSILON;
        out->lambda[j] = lam;
        out->lambda_bound[j] = lb;
        out->angle_bound[j] = fmax(ab, DBL_EPSILON);
        out->ynorm_sq[j] = flexinv_i_dot_dd(n, ws.X + j * n, ws.KXh + j * n, ws.KXl + j * n);
        /* Relative residual of the reported value, Frobenius matrix norms. */
        double *r = ws.T;
        flexinv_i_residual_dd(n, ws.KXh + j * n, ws.KXl + j * n, lam, ws.MXh + j * n,
                              ws.MXl + j * n, r);
        double rn = 0.0, xn = 0.0;
        for (flexinv_int i = 0; i < n; i++) {
            rn += r[i] * r[i];
            xn += ws.X[i + j * n] * ws.X[i + j * n];
        }
        out->rel_residual[j] = sqrt(rn) / ((Kc->fro + fabs(lam) * Mc->fro) * sqrt(xn));
    }
    memcpy(out->X, ws.X, sizeof(double) * (size_t)n * (size_t)m);
    memcpy(out->KXhi, ws.KXh, sizeof(double) * (size_t)n * (size_t)m);
    memcpy(out->KXlo, ws.KXl, sizeof(double) * (size_t)n * (size_t)m);
    memcpy(out->MXhi, ws.MXh, sizeof(double) * (size_t)n * (size_t)m);
    memcpy(out->MXlo, ws.MXl, sizeof(double) * (size_t)n * (size_t)m);
    out->m = m;

done:
    flexinv_i_free(mem, Xbest);
    flexinv_i_free(mem, ws.X);
    flexinv_i_free(mem, ws.T);
    flexinv_i_free(mem, ws.KXh);
    flexinv_i_free(mem, ws.KXl);
    flexinv_i_free(mem, ws.MXh);
    flexinv_i_free(mem, ws.MXl);
    flexinv_i_free(mem, ws.Rs);
    flexinv_i_free(mem, ws.Ar);
    flexinv_i_free(mem, ws.Br);
    flexinv_i_free(mem, ws.w);
    flexinv_i_free(mem, ws.theta);
    flexinv_i_free(mem, ws.rho);
    flexinv_i_free(mem, ws.work);
    return st;
}
