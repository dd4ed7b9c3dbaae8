/* SPDX-License-Identifier: MIT */
/*
 * Model validation and setup: dof layout, sizes, finiteness, symmetry,
 * positive semidefiniteness of M, the boundary/interior index maps, and
 * the copies the context keeps (symmetric parts of M and K, coordinates,
 * the caller's basis). All checks run before anything large is allocated
 * where possible, and every failure names the offending input.
 *
 * PSD test: Cholesky first (the usual consistent-mass case, n^3/3 flops);
 * if it fails, the inertia of a Bunch-Kaufman LDL^T factorization (LAPACK
 * dsytrf) decides, with pivots down to -psd_tol ||M||_1 taken as rounding.
 * Workspace: one N x N array, freed before return.
 */
#include "internal.h"
#include "lapack_decl.h"

#include <math.h>
#include <string.h>

static flexinv_status parse_layout(flexinv_ctx *ctx, const char *layout, flexinv_info *info)
{
    static const char *const names[6] = {"ux", "uy", "uz", "rx", "ry", "rz"};
    for (int c = 0; c < 6; c++) {
        ctx->slot[c] = -1;
    }
    ctx->ndpn = 0;
    const char *p = layout;
    for (;;) {
        while (*p == ' ') {
            p++;
        }
        const char *q = p;
        while (*q && *q != ',' && *q != ' ') {
            q++;
        }
        size_t len = (size_t)(q - p);
        int found = -1;
        for (int c = 0; c < 6 && len == 2; c++) {
            if ((p[0] | 0x20) == names[c][0] && (p[1] | 0x20) == names[c][1]) {
                found = c;
            }
        }
        if (found < 0) {
            return flexinv_i_fail(info, FLEXINV_E_LAYOUT,
                                  "layout \"%.40s\": unknown component \"%.*s\" (use "
                                  "ux,uy,uz,rx,ry,rz)",
                                  layout, (int)(len < 20 ? len : 20), p);
        }
        if (ctx->slot[found] >= 0) {
            return flexinv_i_fail(info, FLEXINV_E_LAYOUT, "layout \"%.40s\": component %s repeated",
                                  layout, names[found]);
        }
        ctx->slot[found] = ctx->ndpn;
        ctx->comp[ctx->ndpn++] = found;
        while (*q == ' ') {
            q++;
        }
        if (*q == '\0') {
            break;
        }
        p = q + 1; /* skip the comma */
    }
    return FLEXINV_OK;
}

static flexinv_status check_finite(const double *a, size_t n, const char *what, flexinv_info *info)
{
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(a[i])) {
            return flexinv_i_fail(info, FLEXINV_E_NOT_FINITE, "%s[%zu] is %s", what, i,
                                  isnan(a[i]) ? "NaN" : "Inf");
        }
    }
    return FLEXINV_OK;
}

/* Checks symmetry within tol*max|A| and stores the symmetric part in out. */
static flexinv_status copy_symmetric(const flexinv_matrix *A, const char *name, double tol,
                                     double *out, flexinv_info *info)
{
    const flexinv_int n = A->n;
    const double *a = A->values;
    double amax = 0.0;
    for (size_t i = 0; i < (size_t)n * (size_t)n; i++) {
        double v = fabs(a[i]);
        amax = v > amax ? v : amax;
    }
    /* Tiled so that both a(i,j) and a(j,i) stream through the cache. */
    const flexinv_int B = 64;
    for (flexinv_int jb = 0; jb < n; jb += B) {
        for (flexinv_int ib = jb; ib < n; ib += B) {
            flexinv_int jend = jb + B < n ? jb + B : n, iend = ib + B < n ? ib + B : n;
            for (flexinv_int j = jb; j < jend; j++) {
                for (flexinv_int i = ib > j ? ib : j; i < iend; i++) {
                    double aij = a[i + j * n], aji = a[j + i * n];
                    if (fabs(aij - aji) > tol * amax) {
                        return flexinv_i_fail(
                            info, FLEXINV_E_NOT_SYMMETRIC,
                            "%s not symmetric: %s(%lld,%lld) = %.6g but %s(%lld,%lld) = %.6g "
                            "(sym_tol %.2g)",
                            name, name, (long long)i, (long long)j, aij, name, (long long)j,
                            (long long)i, aji, tol);
                    }
                    double s = 0.5 * (aij + aji);
                    out[i + j * n] = s;
                    out[j + i * n] = s;
                }
            }
        }
    }
    return FLEXINV_OK;
}

static flexinv_status check_psd(flexinv_ctx *ctx, flexinv_info *info)
{
    const flexinv_int n = ctx->n;
    const double *M = ctx->M;
    int diagonal = 1;
    double dmax = 0.0;
    for (flexinv_int j = 0; j < n && diagonal; j++) {
        for (flexinv_int i = 0; i < n; i++) {
            if (i != j && M[i + j * n] != 0.0) {
                diagonal = 0;
                break;
            }
        }
        dmax = fmax(dmax, fabs(M[j + j * n]));
    }
    if (diagonal) {
        for (flexinv_int j = 0; j < n; j++) {
            if (M[j + j * n] < -ctx->set.psd_tol * dmax) {
                return flexinv_i_fail(info, FLEXINV_E_NOT_PSD,
                                      "M not positive semidefinite: diagonal M(%lld,%lld) = %.6g",
                                      (long long)j, (long long)j, M[j + j * n]);
            }
        }
        return FLEXINV_OK;
    }
    if (!FLEXINV_LAPACK_INT_OK(n)) {
        return flexinv_i_fail(info, FLEXINV_E_OVERFLOW, "N = %lld exceeds the LAPACK integer",
                              (long long)n);
    }
    double *W = flexinv_i_alloc_mat(&ctx->mem, n, n);
    if (!W) {
        return flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the PSD check of M (%lld^2)",
                              (long long)n);
    }
    memcpy(W, M, sizeof(double) * (size_t)n * (size_t)n);
    lapack_int ln = (lapack_int)n, linfo = 0;
    LAPACK_dpotrf("L", &ln, W, &ln, &linfo);
    flexinv_status st = FLEXINV_OK;
    if (linfo != 0) {
        /* ||M||_1 of a symmetric M is its largest column sum. */
        double mnorm = 0.0;
        for (flexinv_int j = 0; j < n; j++) {
            double s = 0.0;
            for (flexinv_int i = 0; i < n; i++) {
                s += fabs(M[i + j * n]);
            }
            mnorm = fmax(mnorm, s);
        }
        memcpy(W, M, sizeof(double) * (size_t)n * (size_t)n);
        lapack_int *ipiv = (lapack_int *)flexinv_i_alloc(&ctx->mem, sizeof(lapack_int) * (size_t)n);
        double wq = 0.0;
        lapack_int lw = -1;
        if (ipiv) {
            LAPACK_dsytrf("L", &ln, W, &ln, ipiv, &wq, &lw, &linfo);
        }
        lw = (lapack_int)wq;
        double *work = ipiv ? flexinv_i_alloc_mat(&ctx->mem, lw > 1 ? lw : 1, 1) : NULL;
        if (!work) {
            st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the PSD check of M");
        } else {
            LAPACK_dsytrf("L", &ln, W, &ln, ipiv, work, &lw, &linfo);
            if (linfo < 0) {
                st = flexinv_i_fail(info, FLEXINV_E_BACKEND_FAILED, "dsytrf INFO = %d",
                                    (int)linfo);
                info->backend_code = linfo;
            }
            /* Smallest eigenvalue of each 1x1 or 2x2 pivot block of D. */
            for (flexinv_int k = 0; k < n && st == FLEXINV_OK;) {
                double lmin;
                flexinv_int step;
                if (ipiv[k] > 0 || k + 1 == n) {
                    lmin = W[k + k * n];
                    step = 1;
                } else {
                    double a = W[k + k * n], b = W[k + 1 + k * n], c = W[k + 1 + (k + 1) * n];
                    lmin = 0.5 * (a + c) - sqrt(0.25 * (a - c) * (a - c) + b * b);
                    step = 2;
                }
                if (lmin < -ctx->set.psd_tol * mnorm) {
                    st = flexinv_i_fail(info, FLEXINV_E_NOT_PSD,
                                        "M not positive semidefinite: LDL^T pivot %lld is %.6g "
                                        "(||M||_1 = %.6g)",
                                        (long long)k, lmin, mnorm);
                }
                k += step;
            }
        }
        flexinv_i_free(&ctx->mem, work);
        flexinv_i_free(&ctx->mem, ipiv);
    }
    flexinv_i_free(&ctx->mem, W);
    return st;
}

flexinv_status flexinv_i_model_setup(flexinv_ctx *ctx, const flexinv_model *mdl,
                                     flexinv_info *info)
{
    flexinv_status st;
    if (!mdl->coords) {
        return flexinv_i_fail(info, FLEXINV_E_NULL, "model.coords is NULL");
    }
    if (!mdl->layout) {
        return flexinv_i_fail(info, FLEXINV_E_NULL, "model.layout is NULL");
    }
    if (!mdl->mass.values) {
        return flexinv_i_fail(info, FLEXINV_E_NULL, "model.mass.values is NULL");
    }
    if (!mdl->stiffness.values) {
        return flexinv_i_fail(info, FLEXINV_E_NULL, "model.stiffness.values is NULL");
    }
    if (mdl->n_boundary > 0 && !mdl->boundary) {
        return flexinv_i_fail(info, FLEXINV_E_NULL, "model.boundary is NULL but n_boundary = %lld",
                              (long long)mdl->n_boundary);
    }
    if (mdl->n_nodes <= 0) {
        return flexinv_i_fail(info, FLEXINV_E_DIM, "model.n_nodes must be >= 1 (got %lld)",
                              (long long)mdl->n_nodes);
    }
    if ((st = parse_layout(ctx, mdl->layout, info)) != FLEXINV_OK) {
        return st;
    }
    const flexinv_matrix *mats[2] = {&mdl->mass, &mdl->stiffness};
    const char *mname[2] = {"M", "K"};
    for (int k = 0; k < 2; k++) {
        if (mats[k]->kind == FLEXINV_MATRIX_CSC) {
            return flexinv_i_fail(info, FLEXINV_E_BACKEND_UNAVAILABLE,
                                  "%s is CSC: sparse input needs the sparse backend, not in this "
                                  "build",
                                  mname[k]);
        }
        if (mats[k]->kind != FLEXINV_MATRIX_DENSE) {
            return flexinv_i_fail(info, FLEXINV_E_DIM, "%s.kind %d is not a flexinv_matrix_kind",
                                  mname[k], mats[k]->kind);
        }
    }
    size_t n;
    if (!flexinv_i_mul_size((size_t)mdl->n_nodes, (size_t)ctx->ndpn, &n) || n > INT64_MAX / 2) {
        return flexinv_i_fail(info, FLEXINV_E_OVERFLOW, "n_nodes * dofs per node overflows");
    }
    for (int k = 0; k < 2; k++) {
        if (mats[k]->n != (flexinv_int)n) {
            return flexinv_i_fail(info, FLEXINV_E_DIM,
                                  "%s is %lld x %lld but n_nodes (%lld) x layout (%d dofs) = %zu",
                                  mname[k], (long long)mats[k]->n, (long long)mats[k]->n,
                                  (long long)mdl->n_nodes, ctx->ndpn, n);
        }
    }
    size_t nn, three_n;
    if (!flexinv_i_mul_size(n, n, &nn) || !flexinv_i_mul_size(nn, sizeof(double), &nn) ||
        !flexinv_i_mul_size((size_t)mdl->n_nodes, 3, &three_n)) {
        return flexinv_i_fail(info, FLEXINV_E_OVERFLOW, "N^2 doubles overflow size_t (N = %zu)", n);
    }
    ctx->n_nodes = mdl->n_nodes;
    ctx->n = (flexinv_int)n;

    /* Finiteness before anything large is allocated. */
    if ((st = check_finite(mdl->coords, three_n, "coords", info)) != FLEXINV_OK ||
        (st = check_finite(mdl->mass.values, n * n, "M", info)) != FLEXINV_OK ||
        (st = check_finite(mdl->stiffness.values, n * n, "K", info)) != FLEXINV_OK) {
        return st;
    }
    if (mdl->origin && (st = check_finite(mdl->origin, 3, "origin", info)) != FLEXINV_OK) {
        return st;
    }

    /* Boundary and interior maps. */
    ctx->is_bnode = (unsigned char *)flexinv_i_calloc(&ctx->mem, (size_t)mdl->n_nodes, 1);
    if (!ctx->is_bnode) {
        return flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the boundary map");
    }
    flexinv_int nb = mdl->n_boundary > 0 ? mdl->n_boundary : 1;
    for (flexinv_int b = 0; b < nb; b++) {
        flexinv_int node = mdl->n_boundary > 0 ? mdl->boundary[b] : 0;
        if (node < 0 || node >= mdl->n_nodes) {
            return flexinv_i_fail(info, FLEXINV_E_BOUNDARY,
                                  "boundary[%lld] = %lld is not a node index (0..%lld)",
                                  (long long)b, (long long)node, (long long)mdl->n_nodes - 1);
        }
        if (ctx->is_bnode[node]) {
            return flexinv_i_fail(info, FLEXINV_E_BOUNDARY, "boundary[%lld] = %lld is repeated",
                                  (long long)b, (long long)node);
        }
        ctx->is_bnode[node] = 1;
    }
    ctx->n_i = (mdl->n_nodes - nb) * ctx->ndpn;
    ctx->interior = (flexinv_int *)flexinv_i_alloc(
        &ctx->mem, sizeof(flexinv_int) * (size_t)(ctx->n_i > 0 ? ctx->n_i : 1));
    if (!ctx->interior) {
        return flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the interior map");
    }
    flexinv_int k = 0;
    for (flexinv_int node = 0; node < mdl->n_nodes; node++) {
        for (int s = 0; s < ctx->ndpn && !ctx->is_bnode[node]; s++) {
            ctx->interior[k++] = node * ctx->ndpn + s;
        }
    }
    flexinv_int first_b = mdl->n_boundary > 0 ? mdl->boundary[0] : 0;
    const double *o = mdl->origin ? mdl->origin : mdl->coords + 3 * first_b;
    memcpy(ctx->origin, o, sizeof ctx->origin);

    /* Caller basis: interior rows, any number of columns up to n_i. */
    if (mdl->basis) {
        if (mdl->n_basis < 0 || mdl->n_basis > ctx->n_i) {
            return flexinv_i_fail(info, FLEXINV_E_DIM,
                                  "model.n_basis = %lld must be in 0..n_interior (%lld)",
                                  (long long)mdl->n_basis, (long long)ctx->n_i);
        }
        size_t cnt = (size_t)ctx->n_i * (size_t)mdl->n_basis;
        if ((st = check_finite(mdl->basis, cnt, "basis", info)) != FLEXINV_OK) {
            return st;
        }
        ctx->basis = flexinv_i_alloc_mat(&ctx->mem, ctx->n_i, mdl->n_basis);
        if (!ctx->basis) {
            return flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the basis copy");
        }
        memcpy(ctx->basis, mdl->basis, sizeof(double) * cnt);
        ctx->n_basis = mdl->n_basis;
    }

    ctx->coords = flexinv_i_alloc_mat(&ctx->mem, mdl->n_nodes, 3);
    ctx->M = flexinv_i_alloc_mat(&ctx->mem, ctx->n, ctx->n);
    ctx->K = ctx->M ? flexinv_i_alloc_mat(&ctx->mem, ctx->n, ctx->n) : NULL;
    if (!ctx->coords || !ctx->K) {
        return flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the copies of M and K (%zu bytes each)",
                              nn);
    }
    memcpy(ctx->coords, mdl->coords, sizeof(double) * three_n);
    if ((st = copy_symmetric(&mdl->mass, "M", ctx->set.sym_tol, ctx->M, info)) != FLEXINV_OK ||
        (st = copy_symmetric(&mdl->stiffness, "K", ctx->set.sym_tol, ctx->K, info)) !=
            FLEXINV_OK) {
        return st;
    }
    if (ctx->set.check_psd && (st = check_psd(ctx, info)) != FLEXINV_OK) {
        return st;
    }
    return FLEXINV_OK;
}

flexinv_status flexinv_i_check_modes(const flexinv_ctx *ctx, const flexinv_settings *s,
                                     flexinv_info *info)
{
    if (!ctx->basis && s->n_modes > ctx->n_i) {
        return flexinv_i_fail(info, FLEXINV_E_TOO_MANY_MODES,
                              "n_modes = %lld exceeds the %lld interior dofs", (long long)s->n_modes,
                              (long long)ctx->n_i);
    }
    if (s->normalization == FLEXINV_NORM_DOF && !ctx->basis) {
        if (s->norm_node < 0 || s->norm_node >= ctx->n_nodes) {
            return flexinv_i_fail(info, FLEXINV_E_SETTINGS, "norm_node = %lld is not a node index",
                                  (long long)s->norm_node);
        }
        if (ctx->is_bnode[s->norm_node]) {
            return flexinv_i_fail(info, FLEXINV_E_SETTINGS,
                                  "norm_node = %lld is a boundary node (modes vanish there)",
                                  (long long)s->norm_node);
        }
        if (ctx->slot[s->norm_component] < 0) {
            return flexinv_i_fail(info, FLEXINV_E_SETTINGS,
                                  "norm_component %s is not in the layout",
                                  flexinv_component_name(s->norm_component, 0));
        }
    }
    return FLEXINV_OK;
}
