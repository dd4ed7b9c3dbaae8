/* SPDX-License-Identifier: MIT */
/*
 * Dense (LAPACK) fixed-interface eigensolver with refinement and error
 * bounds.
 *
 * Robust method (default). With S = diag(K_II)^-1/2 the scaled pencil
 * (S K S, S M S) has the same eigenvalues. Its stiffness is factored,
 * S K S = L L^T (dpotrf; never M, which may be singular), and the largest
 * eigenvalues mu = 1/lambda of the standard problem C = L^-1 S M S L^-T
 * come from an index-range driver (dsygst + dsyevr, RANGE='I'), so only
 * the k = m + p wanted pairs (p guard vectors) are computed and massless
 * dofs (mu = 0) are simply never among them. The vectors are then refined
 * by subspace iteration in correction form, X <- X - K^-1 (K X - M X Theta),
 * with each step's residuals, Rayleigh-Ritz projections and Rayleigh
 * quotients accumulated in double-double (xprec.c), until the residual
 * stops falling. The correction is small, so the limited accuracy of the
 * solve with an ill-conditioned K only touches the correction; the
 * converged vectors and Rayleigh quotients are accurate to what the stored
 * matrices determine.
 *
 * Plain method: dsygvx on (K_II, M_II) (Cholesky of M_II), no refinement,
 * for comparison.
 *
 * Bounds (both methods). For the symmetric C and y = L^T S^-1 x the
 * residual is C y - mu y = -mu L^-1 S r with r = K x - lambda M x, so
 * rho = ||r||_{K^-1} / ||x||_K is the relative residual in C's metric.
 * Then |mu - mu*| <= mu rho (Weyl), |mu - mu*| <= (mu rho)^2 / gap
 * (Kato-Temple), and sin angle <= mu rho / gap (Davis-Kahan), with the gap
 * taken from the neighbouring Ritz values less their own residuals, over
 * clusters of nearly equal eigenvalues. See Parlett, The Symmetric
 * Eigenvalue Problem, ch. 10-11.
 *
 * Workspace: three n x n arrays (factor, C, a K_II copy for the plain
 * method), and about 12 n x k arrays for the refinement.
 */
#include "internal.h"
#include "lapack_decl.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

struct flexinv_i_dense_solver {
    flexinv_int n;
    double *L; /* n x n, lower Cholesky factor of S K_II S */
    double *S; /* n */
};

/* Relative spacing below which neighbouring eigenvalues form a cluster. */
#define CLUSTER_RTOL 1e-6

void flexinv_i_dense_free(flexinv_ctx *ctx, flexinv_i_dense_solver *sv)
{
    if (!sv) {
        return;
    }
    flexinv_i_free(&ctx->mem, sv->L);
    flexinv_i_free(&ctx->mem, sv->S);
    flexinv_i_free(&ctx->mem, sv);
}

/* V <- L^-1 S V (k columns). */
static void half_solve(const flexinv_i_dense_solver *sv, double *V, flexinv_int k)
{
    const flexinv_int n = sv->n;
    for (flexinv_int c = 0; c < k; c++) {
        for (flexinv_int i = 0; i < n; i++) {
            V[i + c * n] *= sv->S[i];
        }
    }
    cblas_dtrsm(CblasColMajor, CblasLeft, CblasLower, CblasNoTrans, CblasNonUnit, (int)n, (int)k,
                1.0, sv->L, (int)n, V, (int)n);
}

/* V <- S L^-T V (k columns), the second half of K^-1. */
static void half_solve_t(const flexinv_i_dense_solver *sv, double *V, flexinv_int k)
{
    const flexinv_int n = sv->n;
    cblas_dtrsm(CblasColMajor, CblasLeft, CblasLower, CblasTrans, CblasNonUnit, (int)n, (int)k,
                1.0, sv->L, (int)n, V, (int)n);
    for (flexinv_int c = 0; c < k; c++) {
        for (flexinv_int i = 0; i < n; i++) {
            V[i + c * n] *= sv->S[i];
        }
    }
}

flexinv_status flexinv_i_dense_kinv_quad(flexinv_ctx *ctx, flexinv_i_dense_solver *sv,
                                         const double *V, flexinv_int k, double *out)
{
    double *W = flexinv_i_alloc_mat(&ctx->mem, sv->n, k);
    if (!W) {
        return FLEXINV_E_NOMEM;
    }
    memcpy(W, V, sizeof(double) * (size_t)sv->n * (size_t)k);
    half_solve(sv, W, k);
    double s = 0.0;
    for (size_t i = 0; i < (size_t)sv->n * (size_t)k; i++) {
        s += W[i] * W[i];
    }
    *out = s;
    flexinv_i_free(&ctx->mem, W);
    return FLEXINV_OK;
}

flexinv_status flexinv_i_dense_kinv_diag(flexinv_ctx *ctx, flexinv_i_dense_solver *sv,
                                         flexinv_int t, double *out)
{
    double *e = flexinv_i_alloc_mat(&ctx->mem, sv->n, 1);
    if (!e) {
        return FLEXINV_E_NOMEM;
    }
    memset(e, 0, sizeof(double) * (size_t)sv->n);
    e[t] = 1.0;
    flexinv_status st = flexinv_i_dense_kinv_quad(ctx, sv, e, 1, out);
    flexinv_i_free(&ctx->mem, e);
    return st;
}

static void describe_dof(const flexinv_ctx *ctx, flexinv_int i, char *buf, size_t len)
{
    flexinv_int g = ctx->interior[i];
    snprintf(buf, len, "dof %lld = %s of node %lld", (long long)g,
             flexinv_component_name(ctx->comp[g % ctx->ndpn], 0), (long long)(g / ctx->ndpn));
}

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
static void residual_norms(const flexinv_i_dense_solver *sv, refine_ws *w)
{
    const flexinv_int n = w->n;
    half_solve(sv, w->Rs, w->k);
    for (flexinv_int j = 0; j < w->k; j++) {
        double s = 0.0;
        for (flexinv_int i = 0; i < n; i++) {
            s += w->Rs[i + j * n] * w->Rs[i + j * n];
        }
        double xkx = flexinv_i_dot_dd(n, w->X + j * n, w->KXh + j * n, w->KXl + j * n);
        w->rho[j] = xkx > 0.0 ? sqrt(s / xkx) : INFINITY;
    }
}

flexinv_status flexinv_i_dense_modes(flexinv_ctx *ctx, const flexinv_i_csc *Kc,
                                     const flexinv_i_csc *Mc, flexinv_int m, flexinv_i_modes *out,
                                     flexinv_i_dense_solver **solver, flexinv_info *info)
{
    const flexinv_int n = ctx->n_i;
    const int plain = ctx->set.method == FLEXINV_METHOD_PLAIN;
    flexinv_i_mem *mem = &ctx->mem;
    flexinv_status st = FLEXINV_OK;
    char where[96];
    *solver = NULL;
    if (n > INT32_MAX || !FLEXINV_LAPACK_INT_OK(n)) {
        return flexinv_i_fail(info, FLEXINV_E_OVERFLOW,
                              "n_interior = %lld exceeds the LAPACK/BLAS integer", (long long)n);
    }
    /* k = m + p: guard vectors speed the refinement (rate lambda_m /
     * lambda_{k+1}) and give every wanted mode a computed neighbour for its
     * gap. The plain driver gets one neighbour only. */
    flexinv_int p = plain ? 1 : (m < 5 ? 5 : m);
    flexinv_int k = m + p < n ? m + p : n;

    lapack_int ln = (lapack_int)n, linfo = 0;
    flexinv_i_dense_solver *sv = (flexinv_i_dense_solver *)flexinv_i_calloc(mem, 1, sizeof *sv);
    double *C = NULL, *Z = NULL, *w = NULL, *work = NULL, *A = NULL, *Xbest = NULL;
    lapack_int *iwork = NULL;
    refine_ws ws = {0};
    if (!sv) {
        return flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the dense solver");
    }
    sv->n = n;
    sv->L = flexinv_i_alloc_mat(mem, n, n);
    sv->S = flexinv_i_alloc_mat(mem, n, 1);
    C = flexinv_i_alloc_mat(mem, n, n);
    Z = flexinv_i_alloc_mat(mem, n, k);
    w = flexinv_i_alloc_mat(mem, 3 * n, 1); /* also dpocon's 3n workspace */
    iwork = (lapack_int *)flexinv_i_alloc(mem, sizeof(lapack_int) * (10 * (size_t)n + 10));
    if (!sv->L || !sv->S || !C || !Z || !w || !iwork) {
        st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the dense eigensolver (n = %lld)",
                            (long long)n);
        goto done;
    }

    /* Scaled stiffness. A non-positive diagonal already proves K_II is not
     * positive definite. */
    for (flexinv_int i = 0; i < n; i++) {
        double kii = ctx->K[ctx->interior[i] * (ctx->n + 1)];
        if (!(kii > 0.0)) {
            describe_dof(ctx, i, where, sizeof where);
            st = flexinv_i_fail(info, FLEXINV_E_UNDERCONSTRAINED,
                                "K_II(%lld,%lld) = %.3g at %s: no stiffness holds this dof; clamp "
                                "more dofs",
                                (long long)i, (long long)i, kii, where);
            goto done;
        }
        sv->S[i] = 1.0 / sqrt(kii);
    }
    for (flexinv_int j = 0; j < n; j++) {
        const double *col = ctx->K + ctx->interior[j] * ctx->n;
        for (flexinv_int i = 0; i < n; i++) {
            sv->L[i + j * n] = sv->S[i] * col[ctx->interior[i]] * sv->S[j];
        }
    }
    double anorm = LAPACK_dlansy("1", "L", &ln, sv->L, &ln, w);
    LAPACK_dpotrf("L", &ln, sv->L, &ln, &linfo);
    if (linfo > 0) {
        describe_dof(ctx, linfo - 1, where, sizeof where);
        st = flexinv_i_fail(info, FLEXINV_E_UNDERCONSTRAINED,
                            "K_II not positive definite (pivot %d, %s): the boundary does not fix "
                            "the rigid motion; clamp more dofs",
                            (int)linfo, where);
        info->backend_code = linfo;
        goto done;
    }
    double rcond = 0.0;
    LAPACK_dpocon("L", &ln, sv->L, &ln, &anorm, &rcond, w, iwork, &linfo);
    out->cond_K = rcond > 0.0 ? 1.0 / rcond : INFINITY;

    /* Condition of the unscaled M_II (Inf when massless dofs make it singular). */
    for (flexinv_int j = 0; j < n; j++) {
        const double *col = ctx->M + ctx->interior[j] * ctx->n;
        for (flexinv_int i = 0; i < n; i++) {
            C[i + j * n] = col[ctx->interior[i]];
        }
    }
    double mnorm = LAPACK_dlansy("1", "L", &ln, C, &ln, w);
    LAPACK_dpotrf("L", &ln, C, &ln, &linfo);
    if (linfo == 0) {
        LAPACK_dpocon("L", &ln, C, &ln, &mnorm, &rcond, w, iwork, &linfo);
        out->cond_M = rcond > 0.0 ? 1.0 / rcond : INFINITY;
    } else {
        out->cond_M = INFINITY;
    }
    if (plain && out->cond_M == INFINITY) {
        st = flexinv_i_fail(info, FLEXINV_E_NOT_POSDEF,
                            "M_II is singular (massless dofs): the plain method needs a Cholesky "
                            "of M_II; use FLEXINV_METHOD_ROBUST");
        goto done;
    }
    if (flexinv_i_cancelled(ctx)) {
        st = flexinv_i_fail(info, FLEXINV_E_CANCELLED, "cancelled after the factorization");
        goto done;
    }

    lapack_int lk = (lapack_int)k, mfound = 0, il, iu, lwork = -1, liwork = -1, one = 1;
    double wq = 0.0, vl = 0.0, vu = 0.0;
    double abstol = 2.0 * LAPACK_dlamch("S");
    if (!plain) {
        for (flexinv_int j = 0; j < n; j++) {
            const double *col = ctx->M + ctx->interior[j] * ctx->n;
            for (flexinv_int i = 0; i < n; i++) {
                C[i + j * n] = sv->S[i] * col[ctx->interior[i]] * sv->S[j];
            }
        }
        LAPACK_dsygst(&one, "L", &ln, C, &ln, sv->L, &ln, &linfo);
        il = ln - lk + 1;
        iu = ln;
        LAPACK_dsyevr("V", "I", "L", &ln, C, &ln, &vl, &vu, &il, &iu, &abstol, &mfound, w, Z, &ln,
                      iwork, &wq, &lwork, iwork + 2 * n, &liwork, &linfo);
        lwork = (lapack_int)wq + 1;
        liwork = iwork[2 * n];
        work = flexinv_i_alloc_mat(mem, lwork, 1);
        lapack_int *iw2 =
            (lapack_int *)flexinv_i_alloc(mem, sizeof(lapack_int) * ((size_t)liwork + 2 * n));
        if (!work || !iw2) {
            flexinv_i_free(mem, iw2);
            st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for dsyevr workspace");
            goto done;
        }
        LAPACK_dsyevr("V", "I", "L", &ln, C, &ln, &vl, &vu, &il, &iu, &abstol, &mfound, w, Z, &ln,
                      iw2, work, &lwork, iw2 + 2 * n, &liwork, &linfo);
        flexinv_i_free(mem, iw2);
        if (linfo != 0 || mfound != lk) {
            info->backend_code = linfo;
            st = flexinv_i_fail(info, FLEXINV_E_NO_CONVERGENCE, "dsyevr INFO = %d (%d of %d found)",
                                (int)linfo, (int)mfound, (int)lk);
            goto done;
        }
        /* Largest mu first = lowest lambda first. mu at rounding level is an
         * infinite-frequency (massless) mode, never wanted. */
        double mu_max = w[k - 1];
        double mu_floor = mu_max * (double)n * 8.0 * DBL_EPSILON;
        flexinv_int finite = 0;
        for (flexinv_int j = 0; j < k && w[k - 1 - j] > mu_floor; j++) {
            finite++;
        }
        if (mu_max <= 0.0 || finite < m) {
            st = flexinv_i_fail(info, FLEXINV_E_TOO_MANY_MODES,
                                "only %lld finite-frequency modes among the lowest %lld (M_II "
                                "singular): ask for fewer modes",
                                (long long)finite, (long long)k);
            goto done;
        }
        /* Reverse to ascending lambda; the finite ones come first. */
        for (flexinv_int j = 0; j < k / 2; j++) {
            for (flexinv_int i = 0; i < n; i++) {
                double t = Z[i + j * n];
                Z[i + j * n] = Z[i + (k - 1 - j) * n];
                Z[i + (k - 1 - j) * n] = t;
            }
        }
        k = finite;
        half_solve_t(sv, Z, k);
    } else {
        /* Plain: dsygvx on the unscaled pencil, lowest m (+1 neighbour). */
        A = flexinv_i_alloc_mat(mem, n, n);
        if (!A) {
            st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the plain driver");
            goto done;
        }
        for (flexinv_int j = 0; j < n; j++) {
            const double *kc = ctx->K + ctx->interior[j] * ctx->n;
            const double *mc = ctx->M + ctx->interior[j] * ctx->n;
            for (flexinv_int i = 0; i < n; i++) {
                A[i + j * n] = kc[ctx->interior[i]];
                C[i + j * n] = mc[ctx->interior[i]];
            }
        }
        il = 1;
        iu = lk;
        LAPACK_dsygvx(&one, "V", "I", "L", &ln, A, &ln, C, &ln, &vl, &vu, &il, &iu, &abstol,
                      &mfound, w, Z, &ln, &wq, &lwork, iwork, iwork + 5 * n, &linfo);
        lwork = (lapack_int)wq + 1;
        work = flexinv_i_alloc_mat(mem, lwork, 1);
        if (!work) {
            st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for dsygvx workspace");
            goto done;
        }
        LAPACK_dsygvx(&one, "V", "I", "L", &ln, A, &ln, C, &ln, &vl, &vu, &il, &iu, &abstol,
                      &mfound, w, Z, &ln, work, &lwork, iwork, iwork + 5 * n, &linfo);
        if (linfo > n) {
            st = flexinv_i_fail(info, FLEXINV_E_NOT_POSDEF,
                                "dsygvx: M_II not positive definite (INFO = %d)", (int)linfo);
            info->backend_code = linfo;
            goto done;
        }
        if (linfo != 0 || mfound != lk) {
            info->backend_code = linfo;
            st = flexinv_i_fail(info, FLEXINV_E_NO_CONVERGENCE, "dsygvx INFO = %d", (int)linfo);
            goto done;
        }
    }
    flexinv_i_free(mem, work);
    work = NULL;

    /* Refinement working set. */
    ws.n = n;
    ws.k = k;
    ws.X = Z;
    Z = NULL;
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
        residual_norms(sv, &ws);
    } else {
        if ((st = ritz(Kc, Mc, &ws, info)) != FLEXINV_OK) {
            goto done;
        }
        residual_norms(sv, &ws);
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
                    residual_norms(sv, &ws);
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
            half_solve_t(sv, ws.Rs, k);
            for (size_t i = 0; i < (size_t)n * (size_t)k; i++) {
                ws.X[i] -= ws.Rs[i];
            }
            if ((st = ritz(Kc, Mc, &ws, info)) != FLEXINV_OK) {
                goto done;
            }
            residual_norms(sv, &ws);
            steps++;
        }
        out->steps = steps;
    }

    /* Bounds and reported values for the m wanted modes. */
    out->mu_max = 1.0 / ws.theta[0];
    for (flexinv_int j = 0; j < m; j++) {
        double lam = plain ? w[j] : ws.theta[j];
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
    if (out->cond_K > 1e14) {
        out->warnings |= FLEXINV_W_ILL_CONDITIONED;
    }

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
    flexinv_i_free(mem, work);
    flexinv_i_free(mem, A);
    flexinv_i_free(mem, C);
    flexinv_i_free(mem, Z);
    flexinv_i_free(mem, w);
    flexinv_i_free(mem, iwork);
    if (st == FLEXINV_OK) {
        *solver = sv;
    } else {
        flexinv_i_dense_free(ctx, sv);
    }
    return st;
}
