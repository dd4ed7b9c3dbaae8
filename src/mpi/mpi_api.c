/* SPDX-License-Identifier: MIT */
/*
 * Public entry points of the distributed path (flexinv_mpi.h): settings,
 * the broadcast create and the distributed compute.
 *
 * flexinv_compute_mpi follows flexinv_compute (api.c) step by step on the
 * rows each rank owns: eigensolve and refinement (mpi_slepc.c,
 * mpi_refine.c), normalisation, the products M_of = (M R)_I^T Phi,
 * M_ff = Phi^T M_II Phi and K_ff = Phi^T K_II Phi as double-double partial
 * sums over the own rows reduced once in rank order, then the
 * diagnostics and bounds, which need only those reduced numbers and the
 * per-mode figures. Every rank installs the same result in its context.
 *
 * Collective discipline: a rank never leaves early on its own. Every
 * failure that one rank can meet alone (allocation, a message about its
 * rows) is agreed on before the next collective call
 * (flexinv_i_mpi_agree); failures decided by reduced numbers are the same
 * on every rank by construction.
 */
#include "mpi_internal.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <string.h>

unsigned flexinv_mpi_capabilities(void)
{
    return flexinv_i_mpi_petsc_caps();
}

const char *flexinv_mpi_version(void)
{
    return flexinv_i_mpi_petsc_version();
}

void flexinv_mpi_settings_default(flexinv_mpi_settings *s)
{
    if (!s) {
        return;
    }
    memset(s, 0, sizeof *s);
    s->inner = FLEXINV_MPI_INNER_DIRECT;
    s->inner_rtol = FLEXINV_MPI_DEFAULT_INNER_RTOL;
    s->inner_max_iter = FLEXINV_MPI_DEFAULT_INNER_MAX_ITER;
    s->eigen_tol = FLEXINV_MPI_DEFAULT_EIGEN_TOL;
    s->eigen_max_iter = FLEXINV_MPI_DEFAULT_EIGEN_MAX_ITER;
    s->parallel_analysis = 0;
}

static flexinv_status check_mpi_settings(const flexinv_mpi_settings *s, flexinv_info *info)
{
    if (s->inner != FLEXINV_MPI_INNER_DIRECT && s->inner != FLEXINV_MPI_INNER_ITERATIVE) {
        return flexinv_i_fail(info, FLEXINV_E_SETTINGS, "mpi inner = %d is not a flexinv_mpi_inner",
                              s->inner);
    }
    if (!(s->inner_rtol > 0.0 && s->inner_rtol <= 1e-4)) {
        return flexinv_i_fail(info, FLEXINV_E_SETTINGS, "mpi inner_rtol must be in (0, 1e-4]");
    }
    if (s->inner_max_iter < 1) {
        return flexinv_i_fail(info, FLEXINV_E_SETTINGS, "mpi inner_max_iter must be >= 1");
    }
    if (!(s->eigen_tol > 0.0 && s->eigen_tol <= 1e-4)) {
        return flexinv_i_fail(info, FLEXINV_E_SETTINGS, "mpi eigen_tol must be in (0, 1e-4]");
    }
    if (s->eigen_max_iter < 1) {
        return flexinv_i_fail(info, FLEXINV_E_SETTINGS, "mpi eigen_max_iter must be >= 1");
    }
    return FLEXINV_OK;
}

static void info_begin(flexinv_info *info)
{
    memset(info, 0, sizeof *info);
    info->method_used = -1;
}

static flexinv_status mpi_ready(MPI_Comm comm, int root, flexinv_info *info)
{
    int up = 0, down = 0, size = 0;
    MPI_Initialized(&up);
    MPI_Finalized(&down);
    if (!up || down) {
        return flexinv_i_fail(info, FLEXINV_E_SETTINGS, "MPI is not initialized (or finalized)");
    }
    if (comm == MPI_COMM_NULL) {
        return flexinv_i_fail(info, FLEXINV_E_NULL, "comm is MPI_COMM_NULL");
    }
    MPI_Comm_size(comm, &size);
    if (root < 0 || root >= size) {
        return flexinv_i_fail(info, FLEXINV_E_SETTINGS, "root = %d is not a rank of comm (size %d)",
                              root, size);
    }
    return FLEXINV_OK;
}

/* ---- create: broadcast the model ------------------------------------------ */

/* MPI_Bcast of any number of bytes, in chunks that fit an int count. */
static flexinv_status bcast_bytes(void *buf, size_t bytes, int root, MPI_Comm comm,
                                  flexinv_info *info)
{
    const size_t chunk = (size_t)1 << 30;
    for (size_t off = 0; off < bytes; off += chunk) {
        size_t len = bytes - off < chunk ? bytes - off : chunk;
        int    rc = MPI_Bcast((char *)buf + off, (int)len, MPI_BYTE, root, comm);
        if (rc != MPI_SUCCESS) {
            return flexinv_i_mpi_fail(info, rc, "MPI_Bcast");
        }
    }
    return FLEXINV_OK;
}

/* Sizes of a matrix description: values, and for CSC the column pointers
 * and row indices (0 for an array that is NULL). */
typedef struct mat_head {
    long long kind, n, triangle, nval, ncol, nrow;
} mat_head;

static void head_of(const flexinv_matrix *a, mat_head *h)
{
    memset(h, 0, sizeof *h);
    h->kind = a->kind;
    h->n = a->n;
    h->triangle = a->triangle;
    if (a->n <= 0) {
        return;
    }
    if (a->kind == FLEXINV_MATRIX_CSC) {
        h->ncol = a->colptr ? a->n + 1 : 0;
        long long nnz = a->colptr && a->colptr[a->n] > 0 ? (long long)a->colptr[a->n] : 0;
        h->nrow = a->rowind ? nnz : 0;
        h->nval = a->values ? nnz : 0;
    } else {
        h->nval = a->values && a->n <= (long long)(INT64_MAX / 8) / a->n ? a->n * a->n : 0;
    }
}

/* The received model on a non-root rank: arrays from the local allocator. */
typedef struct model_copy {
    flexinv_i_mem mem;
    flexinv_model m;
    void         *blk[12];
    int           nblk;
} model_copy;

static void *take_blk(model_copy *c, size_t bytes)
{
    void *p = flexinv_i_alloc(&c->mem, bytes ? bytes : 1);
    if (p) {
        c->blk[c->nblk++] = p;
    }
    return p;
}

static void copy_free(model_copy *c)
{
    for (int i = 0; i < c->nblk; i++) {
        flexinv_i_free(&c->mem, c->blk[i]);
    }
    c->nblk = 0;
}

flexinv_status flexinv_create_mpi(flexinv_ctx **out, const flexinv_model *model,
                                  const flexinv_settings *settings, int root, MPI_Comm comm,
                                  flexinv_info *info)
{
    flexinv_info local;
    if (!info) {
        info = &local;
    }
    info_begin(info);
    if (!out) {
        return flexinv_i_fail(info, FLEXINV_E_NULL, "ctx (output pointer) is NULL");
    }
    *out = NULL;
    flexinv_status st = mpi_ready(comm, root, info);
    if (st != FLEXINV_OK) {
        return st;
    }
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    const int is_root = rank == root;

    /* Header: sizes of everything the root's model holds. */
    long long head[16] = {0};
    mat_head  hm, hk;
    memset(&hm, 0, sizeof hm);
    memset(&hk, 0, sizeof hk);
    if (is_root) {
        if (!model) {
            head[0] = -1;
        } else {
            head[0] = 1;
            head[1] = model->n_nodes;
            head[2] = model->coords && model->n_nodes > 0 ? 3 * model->n_nodes : 0;
            head[3] = model->layout ? (long long)strlen(model->layout) + 1 : 0;
            head[4] = model->n_boundary;
            head[5] = model->boundary && model->n_boundary > 0 ? model->n_boundary : 0;
            head[6] = model->origin ? 3 : 0;
            head[7] = model->n_basis;
            /* The basis has n_interior rows; the layout fixes the dofs per node. */
            long long d = 0, nb = model->n_boundary > 0 ? model->n_boundary : 1;
            if (model->layout) {
                d = 1;
                for (const char *p = model->layout; *p; p++) {
                    d += *p == ',';
                }
            }
            long long rows = (model->n_nodes - nb) * d;
            head[8] = model->basis && model->n_basis > 0 && rows > 0 ? rows * model->n_basis : 0;
            head_of(&model->mass, &hm);
            head_of(&model->stiffness, &hk);
        }
    }
    int rc = MPI_Bcast(head, 16, MPI_LONG_LONG, root, comm);
    if (rc == MPI_SUCCESS) {
        rc = MPI_Bcast(&hm, 6, MPI_LONG_LONG, root, comm);
    }
    if (rc == MPI_SUCCESS) {
        rc = MPI_Bcast(&hk, 6, MPI_LONG_LONG, root, comm);
    }
    if (rc != MPI_SUCCESS) {
        return flexinv_i_mpi_fail(info, rc, "MPI_Bcast");
    }
    if (head[0] < 0) {
        return flexinv_i_fail(info, FLEXINV_E_NULL, "model is NULL on the root rank %d", root);
    }

    /* Settings: the root's numbers, this rank's hooks. */
    flexinv_settings s;
    if (is_root && settings) {
        s = *settings;
    } else {
        flexinv_settings_default(&s);
    }
    if ((st = bcast_bytes(&s, sizeof s, root, comm, info)) != FLEXINV_OK) {
        return st;
    }
    flexinv_settings mine;
    if (settings) {
        mine = *settings;
    } else {
        flexinv_settings_default(&mine);
    }
    s.allocator = mine.allocator;
    s.log_fn = mine.log_fn;
    s.log_level = mine.log_level;
    s.cancel_fn = mine.cancel_fn;
    s.user = mine.user;
    const int check_psd = s.check_psd;
    if (!is_root) {
        s.check_psd = 0; /* the root alone tests M */
    }

    /* The arrays. */
    model_copy cp;
    memset(&cp, 0, sizeof cp);
    cp.mem.al = s.allocator;
    flexinv_model mdl;
    if (is_root) {
        mdl = *model;
    } else {
        memset(&mdl, 0, sizeof mdl);
        mdl.n_nodes = (flexinv_int)head[1];
        mdl.n_boundary = (flexinv_int)head[4];
        mdl.n_basis = (flexinv_int)head[7];
        mat_head       *hh[2] = {&hm, &hk};
        flexinv_matrix *mm[2] = {&mdl.mass, &mdl.stiffness};
        int             ok = 1;
        ok &= !head[2] || (mdl.coords = take_blk(&cp, sizeof(double) * (size_t)head[2])) != NULL;
        ok &= !head[3] || (mdl.layout = take_blk(&cp, (size_t)head[3])) != NULL;
        ok &= !head[5] ||
              (mdl.boundary = take_blk(&cp, sizeof(flexinv_int) * (size_t)head[5])) != NULL;
        ok &= !head[6] || (mdl.origin = take_blk(&cp, 3 * sizeof(double))) != NULL;
        ok &= !head[8] || (mdl.basis = take_blk(&cp, sizeof(double) * (size_t)head[8])) != NULL;
        for (int a = 0; a < 2; a++) {
            mm[a]->kind = (int)hh[a]->kind;
            mm[a]->n = (flexinv_int)hh[a]->n;
            mm[a]->triangle = (int)hh[a]->triangle;
            ok &= !hh[a]->nval ||
                  (mm[a]->values = take_blk(&cp, sizeof(double) * (size_t)hh[a]->nval)) != NULL;
            ok &=
                !hh[a]->ncol ||
                (mm[a]->colptr = take_blk(&cp, sizeof(flexinv_int) * (size_t)hh[a]->ncol)) != NULL;
            ok &=
                !hh[a]->nrow ||
                (mm[a]->rowind = take_blk(&cp, sizeof(flexinv_int) * (size_t)hh[a]->nrow)) != NULL;
        }
        if (!ok) {
            st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the broadcast model");
        }
    }
    st = flexinv_i_mpi_agree(comm, st, info);
    if (st == FLEXINV_OK) {
        struct {
            const void *p;
            size_t      bytes;
        } arr[] = {
            {mdl.coords, sizeof(double) * (size_t)head[2]},
            {mdl.layout, (size_t)head[3]},
            {mdl.boundary, sizeof(flexinv_int) * (size_t)head[5]},
            {mdl.origin, sizeof(double) * (size_t)head[6]},
            {mdl.basis, sizeof(double) * (size_t)head[8]},
            {mdl.mass.values, sizeof(double) * (size_t)hm.nval},
            {mdl.mass.colptr, sizeof(flexinv_int) * (size_t)hm.ncol},
            {mdl.mass.rowind, sizeof(flexinv_int) * (size_t)hm.nrow},
            {mdl.stiffness.values, sizeof(double) * (size_t)hk.nval},
            {mdl.stiffness.colptr, sizeof(flexinv_int) * (size_t)hk.ncol},
            {mdl.stiffness.rowind, sizeof(flexinv_int) * (size_t)hk.nrow},
        };
        for (size_t i = 0; i < sizeof arr / sizeof arr[0] && st == FLEXINV_OK; i++) {
            if (arr[i].bytes) {
                /* The root's arrays are only read: MPI_Bcast does not write the
                 * root's buffer. */
                st = bcast_bytes((void *)(size_t)arr[i].p, arr[i].bytes, root, comm, info);
            }
        }
    }
    flexinv_ctx *ctx = NULL;
    if (st == FLEXINV_OK) {
        st = flexinv_create(&ctx, &mdl, &s, info);
        if (ctx) {
            ctx->set.check_psd = check_psd; /* as the caller asked, on every rank */
        }
    }
    copy_free(&cp);
    st = flexinv_i_mpi_agree(comm, st, info);
    if (st != FLEXINV_OK) {
        flexinv_destroy(ctx);
        return st;
    }
    *out = ctx;
    return FLEXINV_OK;
}

/* ---- compute ------------------------------------------------------------------ */

/* The contexts of all ranks describe the same problem. */
static flexinv_status check_same(const flexinv_ctx *ctx, MPI_Comm comm, flexinv_info *info)
{
    const flexinv_settings *s = &ctx->set;
    const long long entries = (long long)(ctx->Kii.colptr[ctx->n_i] + ctx->Mii.colptr[ctx->n_i]);
    long long       v[14] = {ctx->n,
                             ctx->n_i,
                             ctx->r,
                             ctx->ndpn,
                             s->n_modes,
                             (long long)flexinv_i_level_outputs(s),
                             s->level,
                             s->normalization,
                             s->norm_node,
                             s->norm_component,
                             s->method,
                             s->max_refine,
                       ctx->basis ? ctx->n_basis : -1,
                             entries};
    long long       lo[14], hi[14];
    int             rc = MPI_Allreduce(v, lo, 14, MPI_LONG_LONG, MPI_MIN, comm);
    if (rc == MPI_SUCCESS) {
        rc = MPI_Allreduce(v, hi, 14, MPI_LONG_LONG, MPI_MAX, comm);
    }
    if (rc != MPI_SUCCESS) {
        return flexinv_i_mpi_fail(info, rc, "MPI_Allreduce");
    }
    static const char *const what[14] = {"dofs",
                                         "interior dofs",
                                         "rigid components",
                                         "dofs per node",
                                         "n_modes",
                                         "outputs",
                                         "level",
                                         "normalization",
                                         "norm_node",
                                         "norm_component",
                                         "method",
                                         "max_refine",
                                         "caller basis",
                                         "entries of K_II and M_II"};
    for (int i = 0; i < 14; i++) {
        if (lo[i] != hi[i]) {
            return flexinv_i_fail(info, FLEXINV_E_DIM,
                                  "the ranks' contexts differ: %s from %lld to %lld", what[i],
                                  lo[i], hi[i]);
        }
    }
    return FLEXINV_OK;
}

/* Scale factors c_j of the modes and the normalisation dof t_j (global
 * interior index, -1 for mass normalisation), invariants.c's rules. */
static flexinv_status normalize(const flexinv_ctx *ctx, flexinv_i_mpi_dist *d,
                                flexinv_i_mpi_modes *md, double *c, flexinv_int *t,
                                flexinv_info *info)
{
    const flexinv_int m = md->m, n = d->nloc;
    flexinv_i_mem    *mem = d->mem;
    flexinv_status    st = FLEXINV_OK;
    flexinv_int      *imax = (flexinv_int *)flexinv_i_alloc(mem, sizeof(flexinv_int) * (size_t)m);
    double           *xmax = flexinv_i_alloc_mat(mem, m, 3);
    flexinv_i_dd *acc = (flexinv_i_dd *)flexinv_i_alloc(mem, sizeof(flexinv_i_dd) * 2 * (size_t)m);
    if (!imax || !xmax || !acc) {
        st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the normalisation");
    }
    if ((st = flexinv_i_mpi_agree(d->comm, st, info)) != FLEXINV_OK ||
        (st = flexinv_i_mpi_max_index(d, md->X, m, imax, xmax, info)) != FLEXINV_OK) {
        goto out;
    }
    double     *xmx = xmax + m, *xt = xmx + m;
    flexinv_int tdof = -1;
    if (ctx->set.normalization == FLEXINV_NORM_DOF) {
        flexinv_int g = ctx->set.norm_node * ctx->ndpn + ctx->slot[ctx->set.norm_component];
        flexinv_int a = 0, b = ctx->n_i - 1;
        while (a <= b) {
            flexinv_int h = a + (b - a) / 2;
            if (ctx->interior[h] == g) {
                tdof = h;
                break;
            }
            if (ctx->interior[h] < g) {
                a = h + 1;
            } else {
                b = h - 1;
            }
        }
    }
    const int own_t = tdof >= d->lo && tdof < d->lo + n;
    for (flexinv_int j = 0; j < m; j++) {
        acc[j].s = acc[j].t = 0.0;
        flexinv_i_dd_acc(&acc[j], n, 1.0, md->X + j * n, 1, md->MXhi + j * n, md->MXlo + j * n, 1);
        acc[m + j].s = own_t ? md->X[tdof - d->lo + j * n] : 0.0;
        acc[m + j].t = 0.0;
    }
    double *red = flexinv_i_alloc_mat(mem, 2 * m, 1);
    st = red ? FLEXINV_OK : flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory");
    if ((st = flexinv_i_mpi_agree(d->comm, st, info)) != FLEXINV_OK ||
        (st = flexinv_i_mpi_sum(d, acc, 2 * m, red, NULL, info)) != FLEXINV_OK) {
        flexinv_i_free(mem, red);
        goto out;
    }
    memcpy(xmx, red, sizeof(double) * (size_t)m);
    memcpy(xt, red + m, sizeof(double) * (size_t)m);
    flexinv_i_free(mem, red);
    for (flexinv_int j = 0; j < m; j++) {
        switch (ctx->set.normalization) {
        case FLEXINV_NORM_DOF:
            if (!(fabs(xt[j]) > 1e-8 * fabs(xmax[j]))) {
                st = flexinv_i_fail(info, FLEXINV_E_NORMALIZATION,
                                    "mode %lld is zero at node %lld %s (|value| %.2g of its max): "
                                    "normalise at another dof",
                                    (long long)j, (long long)ctx->set.norm_node,
                                    flexinv_component_name(ctx->set.norm_component, 0),
                                    fabs(xt[j]) / fabs(xmax[j]));
                goto out;
            }
            t[j] = tdof;
            c[j] = 1.0 / xt[j];
            break;
        case FLEXINV_NORM_MAX:
            t[j] = imax[j];
            c[j] = 1.0 / xmax[j];
            break;
        default:
            t[j] = -1;
            c[j] = (xmax[j] < 0.0 ? -1.0 : 1.0) / sqrt(xmx[j]);
            break;
        }
    }
out:
    flexinv_i_free(mem, imax);
    flexinv_i_free(mem, xmax);
    flexinv_i_free(mem, acc);
    return st;
}

/* invariants.c's flexinv_i_scale_modes on the own rows: the rounding
 * e = fl(c x) - c x of the scaled vector, exactly by FMA, enters the angle
 * bound through its K-norm; then X and its products are scaled. */
static flexinv_status scale_modes(flexinv_i_mpi_dist *d, flexinv_i_mpi_modes *md, const double *c,
                                  flexinv_info *info)
{
    const flexinv_int m = md->m, n = d->nloc;
    flexinv_i_mem    *mem = d->mem;
    flexinv_status    st = FLEXINV_OK;
    double *E = flexinv_i_alloc_mat(mem, n ? n : 1, 3 * m), *red = flexinv_i_alloc_mat(mem, m, 1);
    flexinv_i_dd *acc = (flexinv_i_dd *)flexinv_i_alloc(mem, sizeof(flexinv_i_dd) * (size_t)m);
    if (!E || !red || !acc) {
        st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the normalisation");
    }
    if ((st = flexinv_i_mpi_agree(d->comm, st, info)) != FLEXINV_OK) {
        goto out;
    }
    double *KEh = E + (size_t)n * (size_t)m, *KEl = KEh + (size_t)n * (size_t)m;
    for (flexinv_int j = 0; j < m; j++) {
        for (flexinv_int i = 0; i < n; i++) {
            double p = c[j] * md->X[i + j * n];
            E[i + j * n] = -fma(c[j], md->X[i + j * n], -p);
        }
    }
    if ((st = flexinv_i_mpi_matvec_dd(d, &d->K, E, m, KEh, KEl, info)) != FLEXINV_OK) {
        goto out;
    }
    for (flexinv_int j = 0; j < m; j++) {
        double s = 0.0;
        for (flexinv_int i = 0; i < n; i++) {
            s += E[i + j * n] * KEh[i + j * n];
        }
        acc[j].s = s;
        acc[j].t = 0.0;
    }
    if ((st = flexinv_i_mpi_sum(d, acc, m, red, NULL, info)) != FLEXINV_OK) {
        goto out;
    }
    for (flexinv_int j = 0; j < m; j++) {
        double xkx = c[j] * c[j] * md->ynorm_sq[j];
        if (xkx > 0.0) {
            md->angle_bound[j] = fmin(1.0, md->angle_bound[j] + sqrt(fmax(red[j], 0.0) / xkx));
        }
    }
    double *arr[5] = {md->X, md->KXhi, md->KXlo, md->MXhi, md->MXlo};
    for (flexinv_int j = 0; j < m; j++) {
        for (int a = 0; a < 5; a++) {
            for (flexinv_int i = 0; i < n; i++) {
                arr[a][i + j * n] *= c[j];
            }
        }
    }
out:
    flexinv_i_free(mem, E);
    flexinv_i_free(mem, red);
    flexinv_i_free(mem, acc);
    return st;
}

/* M_ff, K_ff (m x m) and M_of (r x m) in one reduction: each entry a
 * double-double sum over the own rows, added in rank order. */
static flexinv_status products(const flexinv_ctx *ctx, flexinv_i_mpi_dist *d,
                               const flexinv_i_mpi_modes *md, double *Mff, double *Kff, double *Mof,
                               flexinv_info *info)
{
    const flexinv_int m = md->m, n = d->nloc, r = ctx->r, N = ctx->n_i, lo = d->lo;
    const flexinv_int tri = m * (m + 1) / 2, count = 2 * tri + r * m;
    flexinv_i_mem    *mem = d->mem;
    flexinv_status    st = FLEXINV_OK;
    flexinv_i_dd *acc = (flexinv_i_dd *)flexinv_i_alloc(mem, sizeof(flexinv_i_dd) * (size_t)count);
    double       *red = flexinv_i_alloc_mat(mem, count, 1);
    if (!acc || !red) {
        st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the products");
    }
    if ((st = flexinv_i_mpi_agree(d->comm, st, info)) != FLEXINV_OK) {
        goto out;
    }
    flexinv_int p = 0;
    for (int pass = 0; pass < 2; pass++) {
        const double *Yh = pass ? md->KXhi : md->MXhi, *Yl = pass ? md->KXlo : md->MXlo;
        for (flexinv_int j = 0; j < m; j++) {
            for (flexinv_int i = 0; i <= j; i++) {
                acc[p].s = acc[p].t = 0.0;
                flexinv_i_dd_acc(&acc[p++], n, 1.0, md->X + i * n, 1, Yh + j * n, Yl + j * n, 1);
            }
        }
    }
    for (flexinv_int j = 0; j < m; j++) {
        for (flexinv_int a = 0; a < r; a++) {
            acc[p].s = acc[p].t = 0.0;
            flexinv_i_dd_acc(&acc[p++], n, 1.0, md->X + j * n, 1, ctx->MR_i + lo + a * N,
                             ctx->MR_i_lo + lo + a * N, 1);
        }
    }
    if ((st = flexinv_i_mpi_sum(d, acc, count, red, NULL, info)) != FLEXINV_OK) {
        goto out;
    }
    p = 0;
    for (int pass = 0; pass < 2; pass++) {
        double *P = pass ? Kff : Mff;
        for (flexinv_int j = 0; j < m; j++) {
            for (flexinv_int i = 0; i <= j; i++) {
                P[i + j * m] = P[j + i * m] = red[p++];
            }
        }
    }
    memcpy(Mof, red + p, sizeof(double) * (size_t)(r * m));
out:
    flexinv_i_free(mem, acc);
    flexinv_i_free(mem, red);
    return st;
}

/* invariants.c's flexinv_i_bounds, with the normalisation entries xt[j]
 * (|x_t| after scaling) passed in instead of read from the whole vector. */
static void bounds(const flexinv_i_mpi_modes *md, const flexinv_int *t, const double *xt,
                   flexinv_int r, const double *Mof, const double *Mff, double *Mof_b,
                   double *Mff_b, const double *cscale)
{
    for (flexinv_int j = 0; j < md->m; j++) {
        double ynorm = sqrt(fmax(md->ynorm_sq[j], 0.0));
        double dy = md->angle_bound[j] * ynorm;
        double c = fabs(cscale[j]);
        double zdy = md->zperp * dy, kdy = dy;
        if (md->first_order) {
            zdy = c * (md->mof_delta[j] + md->zperp * md->rest_knorm[j]);
            kdy = c * md->rest_knorm[j];
        }
        double scale = 0.0;
        if (t[j] >= 0) {
            double dt = sqrt(fmax(md->kperp_tt[j], 0.0)) * kdy;
            if (md->first_order) {
                dt += c * md->tip_delta[j];
            }
            scale = dt / fabs(xt[j]);
        }
        double mff = Mff[j + j * md->m];
        if (Mof) {
            double colnorm = 0.0;
            for (flexinv_int i = 0; i < r; i++) {
                colnorm += Mof[i + j * r] * Mof[i + j * r];
            }
            colnorm = sqrt(colnorm);
            Mof_b[j] = zdy + colnorm * scale + c * md->mof_round[j] + 4.0 * DBL_EPSILON * colnorm;
        }
        Mff_b[j] = 2.0 * mff * scale + dy * dy / md->lambda_floor + 4.0 * DBL_EPSILON * mff;
    }
}

flexinv_status flexinv_compute_mpi(flexinv_ctx *ctx, MPI_Comm comm,
                                   const flexinv_mpi_settings *mpi_settings, flexinv_info *info)
{
    flexinv_info local;
    if (!info) {
        info = &local;
    }
    info_begin(info);
    flexinv_status st = mpi_ready(comm, 0, info);
    if (st != FLEXINV_OK) {
        return st;
    }
    const double         t0 = flexinv_i_now();
    flexinv_mpi_settings ms;
    if (mpi_settings) {
        ms = *mpi_settings;
    } else {
        flexinv_mpi_settings_default(&ms);
    }
    if (!ctx) {
        st = flexinv_i_fail(info, FLEXINV_E_NULL, "ctx is NULL");
    } else {
        st = check_mpi_settings(&ms, info);
    }
    if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK ||
        (st = flexinv_i_mpi_agree(comm, check_same(ctx, comm, info), info)) != FLEXINV_OK) {
        return st;
    }
    const unsigned o = flexinv_i_level_outputs(&ctx->set);
    const unsigned mode_outputs = FLEXINV_OUT_M_OF | FLEXINV_OUT_M_FF | FLEXINV_OUT_K_FF |
                                  FLEXINV_OUT_OMEGA | FLEXINV_OUT_PHI | FLEXINV_OUT_HIGHER;
    const int         need_modes = (o & mode_outputs) != 0;
    const flexinv_int n = ctx->n_i, r = ctx->r;
    const flexinv_int m = !need_modes ? 0 : ctx->basis ? ctx->n_basis : ctx->set.n_modes;
    const int         eigen = need_modes && !ctx->basis && m > 0;
    if (m == 0) {
        /* Nothing to distribute: I_o, R and empty mode blocks. */
        return flexinv_i_mpi_agree(comm, flexinv_compute(ctx, info), info);
    }
    flexinv_i_mem *mem = &ctx->mem;
    int            hstruct = -1;
    st = flexinv_i_check_modes(ctx, &ctx->set, info);
    if (st == FLEXINV_OK && (o & FLEXINV_OUT_HIGHER)) {
        st = flexinv_i_higher_structure(ctx, &hstruct, info);
    }
    if (st == FLEXINV_OK && eigen) {
        st = flexinv_i_check_boundary(ctx, info);
    }
    if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK) {
        return st;
    }
    info->n_dofs = ctx->n;
    info->n_interior = n;
    info->n_rigid = r;
    info->n_modes = m;
    info->rigid_check = ctx->rigid_check;
    info->t_setup = ctx->t_setup;
    info->warnings = ctx->setup_warnings;

    flexinv_i_mpi_dist d;
    memset(&d, 0, sizeof d);
    flexinv_i_mpi_eig *eig = NULL;
    flexinv_result     res;
    memset(&res, 0, sizeof res);
    flexinv_i_mpi_modes md;
    memset(&md, 0, sizeof md);
    double      *block = NULL, *scratch = NULL, *full = NULL, *X0 = NULL, *lam0 = NULL;
    flexinv_int *tdof = NULL;
    size_t       count = flexinv_i_layout_result(ctx, &res, NULL, m, eigen);
    block = flexinv_i_alloc_mat(mem, (flexinv_int)count, 1);
    if (!block) {
        st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the result (%zu doubles)", count);
    }
    if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK ||
        (st = flexinv_i_mpi_dist_setup(ctx, comm, &d, info)) != FLEXINV_OK) {
        goto done;
    }
    flexinv_i_layout_result(ctx, &res, block, m, eigen);
    const flexinv_int nl = d.nloc ? d.nloc : 1;
    {
        /* Own rows of X and its four products, 13 per-mode arrays,
         * M_ff, K_ff, M_of, the |x_t| of the bounds. */
        size_t nm = (size_t)nl * (size_t)m;
        scratch =
            flexinv_i_alloc_mat(mem,
                                (flexinv_int)(5 * nm + 14 * (size_t)m + 2 * (size_t)m * (size_t)m +
                                              (size_t)r * (size_t)m),
                                1);
        tdof = (flexinv_int *)flexinv_i_alloc(mem, sizeof(flexinv_int) * (size_t)m);
        if (!scratch || !tdof) {
            st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for %lld modes of %lld rows",
                                (long long)m, (long long)d.nloc);
        }
    }
    if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK) {
        goto done;
    }
    size_t nm = (size_t)nl * (size_t)m;
    md.X = scratch;
    md.KXhi = md.X + nm;
    md.KXlo = md.KXhi + nm;
    md.MXhi = md.KXlo + nm;
    md.MXlo = md.MXhi + nm;
    md.lambda = md.MXlo + nm;
    md.rel_residual = md.lambda + m;
    md.lambda_bound = md.rel_residual + m;
    md.angle_bound = md.lambda_bound + m;
    md.ynorm_sq = md.angle_bound + m;
    md.kperp_tt = md.ynorm_sq + m;
    md.mof_round = md.kperp_tt + m;
    md.mof_delta = md.mof_round + m;
    md.tip_delta = md.mof_delta + m;
    md.rest_knorm = md.tip_delta + m;
    double *cscale = md.rest_knorm + m;
    double *xt = cscale + m;
    double *Mff = xt + m;
    double *Kff = Mff + (size_t)m * m;
    double *Mof = Kff + (size_t)m * m;

    double te = flexinv_i_now();
    if (eigen) {
        const int plain = ctx->set.method == FLEXINV_METHOD_PLAIN;
        /* Guard vectors as on the single-process Lanczos backends. */
        flexinv_int p = m / 2 < 5 ? 5 : (m / 2 > 16 ? 16 : m / 2);
        if (plain) {
            p = 0;
        }
        flexinv_int k = m + p < n ? m + p : n;
        info->backend_used = FLEXINV_BACKEND_SLEPC;
        info->method_used = ctx->set.method;
        flexinv_i_log(ctx, FLEXINV_LOG_INFO,
                      "backend slepc on %d ranks: n_interior %lld (%lld on this rank, %lld "
                      "ghosts), %lld modes, %lld vectors",
                      d.size, (long long)n, (long long)d.nloc, (long long)d.nghost, (long long)m,
                      (long long)k);
        st = flexinv_i_mpi_eig_create(ctx, &d, &ms, &eig, &info->t_factor, info);
        if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK) {
            goto done;
        }
        X0 = flexinv_i_alloc_mat(mem, nl, k);
        lam0 = flexinv_i_alloc_mat(mem, k, 1);
        st = (X0 && lam0) ? FLEXINV_OK : flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory");
        if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK) {
            goto done;
        }
        int its = 0;
        st = flexinv_i_mpi_eig_solve(eig, k, X0, lam0, &its, info);
        info->lanczos_steps = its;
        if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK) {
            goto done;
        }
        st = flexinv_i_mpi_refine(ctx, &d, eig, m, k, X0, lam0, plain, &md, info);
        X0 = NULL; /* taken over */
        if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK) {
            goto done;
        }
        info->refine_steps = md.steps;
        info->warnings |= md.warnings;
        flexinv_i_mpi_eig_stats(eig, &info->factor_nnz, &info->factor_bytes, &info->n_solves);
        if ((st = normalize(ctx, &d, &md, cscale, tdof, info)) != FLEXINV_OK ||
            (st = scale_modes(&d, &md, cscale, info)) != FLEXINV_OK) {
            goto done;
        }
        for (flexinv_int j = 0; j < m; j++) {
            md.ynorm_sq[j] *= cscale[j] * cscale[j];
            /* |x_t| of the scaled vector: 1 up to the rounding of c x_t. */
            xt[j] = 1.0;
        }
        if (ctx->set.normalization != FLEXINV_NORM_MASS) {
            /* The scaled entries themselves, for the bounds' 1 / |x_t|. */
            for (flexinv_int j = 0; j < m; j++) {
                flexinv_int g = tdof[j];
                xt[j] = (g >= d.lo && g < d.lo + d.nloc) ? md.X[g - d.lo + j * d.nloc] : 0.0;
            }
            double *tmp = flexinv_i_alloc_mat(mem, m, 1);
            int rc = tmp ? MPI_Allreduce(xt, tmp, (int)m, MPI_DOUBLE, MPI_SUM, comm) : MPI_SUCCESS;
            st = !tmp                ? flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory")
                 : rc != MPI_SUCCESS ? flexinv_i_mpi_fail(info, rc, "MPI_Allreduce")
                                     : FLEXINV_OK;
            if (tmp) {
                memcpy(xt, tmp, sizeof(double) * (size_t)m);
            }
            flexinv_i_free(mem, tmp);
            if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK) {
                goto done;
            }
        }
    } else {
        /* A caller basis: its own rows, and the products. */
        md.m = m;
        for (flexinv_int j = 0; j < m; j++) {
            memcpy(md.X + j * d.nloc, ctx->basis + (size_t)j * (size_t)n + (size_t)d.lo,
                   sizeof(double) * (size_t)d.nloc);
        }
        if ((st = flexinv_i_mpi_matvec_dd(&d, &d.K, md.X, m, md.KXhi, md.KXlo, info)) !=
                FLEXINV_OK ||
            (st = flexinv_i_mpi_matvec_dd(&d, &d.M, md.X, m, md.MXhi, md.MXlo, info)) !=
                FLEXINV_OK) {
            goto done;
        }
    }
    info->t_eigen = flexinv_i_now() - te;
    {
        int mine = flexinv_i_cancelled(ctx), any = 0;
        MPI_Allreduce(&mine, &any, 1, MPI_INT, MPI_MAX, comm);
        if (any) {
            st = flexinv_i_fail(info, FLEXINV_E_CANCELLED, "cancelled after the eigensolve");
            goto done;
        }
    }

    /* ---- products: one reduction of the small blocks ---- */
    double tp = flexinv_i_now();
    if ((st = products(ctx, &d, &md, Mff, Kff, Mof, info)) != FLEXINV_OK) {
        goto done;
    }
    if (res.M_of) {
        memcpy((double *)res.M_of, Mof, sizeof(double) * (size_t)(r * m));
    }
    if (res.M_ff) {
        memcpy((double *)res.M_ff, Mff, sizeof(double) * (size_t)m * m);
    }
    if (res.K_ff) {
        memcpy((double *)res.K_ff, Kff, sizeof(double) * (size_t)m * m);
    }
    if (res.omega) {
        for (flexinv_int j = 0; j < m; j++) {
            double mjj = Mff[j + j * m], kjj = Kff[j + j * m];
            if (!eigen && !(mjj > 0.0)) {
                st = flexinv_i_fail(info, FLEXINV_E_DIM,
                                    "basis column %lld has no mass (x^T M_II x = %.3g): no "
                                    "frequency",
                                    (long long)j, mjj);
                goto done;
            }
            ((double *)res.omega)[j] = sqrt(fmax(eigen ? md.lambda[j] : kjj / mjj, 0.0));
        }
    }
    /* Phi and the higher-order invariants need whole columns: gathered. */
    if (res.Phi || (o & FLEXINV_OUT_HIGHER)) {
        const int higher = (o & FLEXINV_OUT_HIGHER) != 0;
        full = flexinv_i_alloc_mat(mem, n, (higher ? 3 : 1) * m);
        st = full ? FLEXINV_OK : flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory to gather Phi");
        if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK ||
            (st = flexinv_i_mpi_allgather(&d, md.X, m, full, info)) != FLEXINV_OK) {
            goto done;
        }
        if (res.Phi) {
            memcpy((double *)res.Phi, full, sizeof(double) * (size_t)n * (size_t)m);
        }
        if (higher) {
            flexinv_i_modes whole;
            memset(&whole, 0, sizeof whole);
            whole.m = m;
            whole.X = full;
            whole.MXhi = full + (size_t)n * (size_t)m;
            whole.MXlo = whole.MXhi + (size_t)n * (size_t)m;
            if ((st = flexinv_i_mpi_allgather(&d, md.MXhi, m, whole.MXhi, info)) != FLEXINV_OK ||
                (st = flexinv_i_mpi_allgather(&d, md.MXlo, m, whole.MXlo, info)) != FLEXINV_OK) {
                goto done;
            }
            st = flexinv_i_higher(ctx, &whole, hstruct, (double *)res.I5, (double *)res.I8,
                                  (double *)res.I9, info);
            if ((st = flexinv_i_mpi_agree(comm, st, info)) != FLEXINV_OK) {
                goto done;
            }
        }
    }
    info->t_products = flexinv_i_now() - tp;

    /* ---- diagnostics ---- */
    double td = flexinv_i_now();
    flexinv_i_mode_diagnostics(&md, Mff, m, eigen, &res, info);
    if (eigen) {
        bounds(&md, tdof, xt, r, res.M_of, Mff, (double *)res.M_of_bound, (double *)res.M_ff_bound,
               cscale);
    }
    info->t_diagnostics = flexinv_i_now() - td;

done:
    flexinv_i_mpi_eig_destroy(eig);
    flexinv_i_mpi_dist_free(&d);
    flexinv_i_free(mem, X0);
    flexinv_i_free(mem, lam0);
    flexinv_i_free(mem, full);
    flexinv_i_free(mem, scratch);
    flexinv_i_free(mem, tdof);
    st = flexinv_i_mpi_agree(comm, st, info);
    if (st != FLEXINV_OK) {
        flexinv_i_free(mem, block);
        info->peak_bytes = mem->peak;
        return st;
    }
    flexinv_i_mpi_install(ctx, &res, block, m, hstruct);
    info->status = FLEXINV_OK;
    info->message[0] = '\0';
    info->t_compute = flexinv_i_now() - t0;
    info->t_total = info->t_setup + info->t_compute;
    info->peak_bytes = mem->peak;
    return FLEXINV_OK;
}
