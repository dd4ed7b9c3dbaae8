/* SPDX-License-Identifier: MIT */
/*
 * Row distribution of the interior problem over the ranks and the
 * communication the distributed products need.
 *
 * Rank q owns the contiguous rows [starts[q], starts[q+1]) of K_II and
 * M_II in the interior dof order: whole interior nodes, the counts of
 * nodes differing by at most one. Its
 * rows are copied from the context's CSC (symmetric with both triangles,
 * so column j is row j) with the columns renumbered: own rows first, then
 * the ghosts, the off-block columns of the own rows of K_II or M_II in
 * increasing global order. The exchange plan is built once per compute: each
 * rank tells the owners which of their rows it needs (MPI_Alltoall of the
 * counts, MPI_Alltoallv of the indices); a product then exchanges only
 * those entries (one MPI_Alltoallv per block of vectors).
 *
 * Reductions of small matrices go through flexinv_i_mpi_sum: each rank's
 * double-double partial sums are gathered to every rank and added in rank
 * order (mpi_xprec.c), so every rank gets the same bits, and the sum does
 * not depend on the partition beyond the double-double rounding (about
 * 1e-32 relative), far below what the reported doubles resolve.
 *
 * Workspace: the rows (the rank's share of nnz(K_II) + nnz(M_II)), one byte
 * per interior dof while the ghosts are collected, and exchange buffers of
 * (ghosts + rows sent) x (vectors per product) doubles.
 */
#include "mpi_internal.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

flexinv_status flexinv_i_mpi_fail(flexinv_info *info, int mpi_code, const char *what)
{
    char buf[MPI_MAX_ERROR_STRING];
    int  len = 0;
    if (MPI_Error_string(mpi_code, buf, &len) != MPI_SUCCESS) {
        snprintf(buf, sizeof buf, "MPI error %d", mpi_code);
    }
    info->backend_code = mpi_code;
    return flexinv_i_fail(info, FLEXINV_E_BACKEND_FAILED, "%s failed: %s", what, buf);
}

#define MPI_TRY(call, what)                                                                        \
    do {                                                                                           \
        int rc_ = (call);                                                                          \
        if (rc_ != MPI_SUCCESS) {                                                                  \
            return flexinv_i_mpi_fail(info, rc_, what);                                            \
        }                                                                                          \
    } while (0)

flexinv_status flexinv_i_mpi_agree(MPI_Comm comm, flexinv_status st, flexinv_info *info)
{
    int mine = (int)st, worst = 0, rank = 0;
    MPI_Comm_rank(comm, &rank);
    MPI_TRY(MPI_Allreduce(&mine, &worst, 1, MPI_INT, MPI_MAX, comm), "MPI_Allreduce");
    if (worst == FLEXINV_OK) {
        return FLEXINV_OK;
    }
    /* The message and backend code of the lowest rank with that status. */
    int who = mine == worst ? rank : INT_MAX, first = 0;
    MPI_TRY(MPI_Allreduce(&who, &first, 1, MPI_INT, MPI_MIN, comm), "MPI_Allreduce");
    long long code = (long long)info->backend_code;
    MPI_TRY(MPI_Bcast(info->message, (int)sizeof info->message, MPI_CHAR, first, comm),
            "MPI_Bcast");
    MPI_TRY(MPI_Bcast(&code, 1, MPI_LONG_LONG, first, comm), "MPI_Bcast");
    info->message[sizeof info->message - 1] = '\0';
    info->backend_code = (flexinv_int)code;
    info->status = worst;
    return (flexinv_status)worst;
}

void flexinv_i_mpi_dist_free(flexinv_i_mpi_dist *d)
{
    flexinv_i_mem *mem = d->mem;
    if (!mem) {
        return;
    }
    flexinv_i_mpi_rows *rows[2] = {&d->K, &d->M};
    for (int a = 0; a < 2; a++) {
        flexinv_i_free(mem, rows[a]->ptr);
        flexinv_i_free(mem, rows[a]->col);
        flexinv_i_free(mem, rows[a]->val);
    }
    flexinv_i_free(mem, d->starts);
    flexinv_i_free(mem, d->ghost);
    flexinv_i_free(mem, d->rcount);
    flexinv_i_free(mem, d->sidx);
    flexinv_i_free(mem, d->gbuf);
    flexinv_i_free(mem, d->sbuf);
    memset(d, 0, sizeof *d);
}

/* Index of g in the sorted ghost list (g is known to be there). */
static flexinv_int ghost_index(const flexinv_i_mpi_dist *d, flexinv_int g)
{
    flexinv_int a = 0, b = d->nghost - 1;
    while (a < b) {
        flexinv_int c = a + (b - a) / 2;
        if (d->ghost[c] < g) {
            a = c + 1;
        } else {
            b = c;
        }
    }
    return a;
}

/* The own rows of A with renumbered columns. */
static flexinv_status copy_rows(flexinv_i_mpi_dist *d, const flexinv_i_csc *A,
                                flexinv_i_mpi_rows *out)
{
    const flexinv_int lo = d->lo, hi = d->lo + d->nloc;
    const flexinv_int base = A->colptr[lo], nnz = A->colptr[hi] - base;
    out->ptr = (flexinv_int *)flexinv_i_alloc(d->mem, sizeof(flexinv_int) * (size_t)(d->nloc + 1));
    out->col =
        (flexinv_int *)flexinv_i_alloc(d->mem, sizeof(flexinv_int) * (size_t)(nnz ? nnz : 1));
    out->val = flexinv_i_alloc_mat(d->mem, nnz ? nnz : 1, 1);
    if (!out->ptr || !out->col || !out->val) {
        return FLEXINV_E_NOMEM;
    }
    for (flexinv_int i = 0; i <= d->nloc; i++) {
        out->ptr[i] = A->colptr[lo + i] - base;
    }
    for (flexinv_int p = 0; p < nnz; p++) {
        flexinv_int g = A->rowind[base + p];
        out->col[p] = (g >= lo && g < hi) ? g - lo : d->nloc + ghost_index(d, g);
        out->val[p] = A->val[base + p];
    }
    return FLEXINV_OK;
}

flexinv_status flexinv_i_mpi_dist_setup(flexinv_ctx *ctx, MPI_Comm comm, flexinv_i_mpi_dist *d,
                                        flexinv_info *info)
{
    memset(d, 0, sizeof *d);
    d->comm = comm;
    d->mem = &ctx->mem;
    MPI_Comm_rank(comm, &d->rank);
    MPI_Comm_size(comm, &d->size);
    const flexinv_int n = ctx->n_i, P = d->size;
    d->n = n;
    flexinv_status st = FLEXINV_OK;
    unsigned char *mark = NULL;
    d->starts = (flexinv_int *)flexinv_i_alloc(d->mem, sizeof(flexinv_int) * (size_t)(P + 1));
    d->rcount = (int *)flexinv_i_alloc(d->mem, sizeof(int) * 8 * (size_t)P);
    if (!d->starts || !d->rcount) {
        st = FLEXINV_E_NOMEM;
        goto out;
    }
    /* rcount, rdispl, scount, sdispl, then four scratch arrays for the
     * counts of a block of vectors. */
    d->rdispl = d->rcount + P;
    d->scount = d->rdispl + P;
    d->sdispl = d->scount + P;
    /* Whole nodes per rank (the interior holds all dofs of its nodes), so
     * that the PETSc matrices carry the node block size. */
    const flexinv_int bs = ctx->ndpn, nodes = n / bs;
    for (flexinv_int q = 0; q <= P; q++) {
        d->starts[q] = bs * ((nodes / P) * q + (q < nodes % P ? q : nodes % P));
    }
    d->lo = d->starts[d->rank];
    d->nloc = d->starts[d->rank + 1] - d->lo;

    /* Ghosts: one pass over the own columns of both matrices. */
    const flexinv_int lo = d->lo, hi = lo + d->nloc;
    mark = (unsigned char *)flexinv_i_calloc(d->mem, (size_t)(n ? n : 1), 1);
    if (!mark) {
        st = FLEXINV_E_NOMEM;
        goto out;
    }
    const flexinv_i_csc *mats[2] = {&ctx->Kii, &ctx->Mii};
    for (int a = 0; a < 2; a++) {
        for (flexinv_int p = mats[a]->colptr[lo]; p < mats[a]->colptr[hi]; p++) {
            flexinv_int g = mats[a]->rowind[p];
            if (g < lo || g >= hi) {
                mark[g] = 1;
            }
        }
    }
    for (flexinv_int g = 0; g < n; g++) {
        d->nghost += mark[g];
    }
    d->ghost = (flexinv_int *)flexinv_i_alloc(d->mem, sizeof(flexinv_int) *
                                                          (size_t)(d->nghost ? d->nghost : 1));
    if (!d->ghost) {
        st = FLEXINV_E_NOMEM;
        goto out;
    }
    d->nghost = 0;
    for (flexinv_int g = 0; g < n; g++) {
        if (mark[g]) {
            d->ghost[d->nghost++] = g;
        }
    }
    flexinv_i_free(d->mem, mark);
    mark = NULL;
    if (d->nghost > INT_MAX) {
        st = flexinv_i_fail(info, FLEXINV_E_OVERFLOW, "%lld ghost rows exceed MPI's counts",
                            (long long)d->nghost);
        goto out;
    }
    if ((st = copy_rows(d, &ctx->Kii, &d->K)) != FLEXINV_OK ||
        (st = copy_rows(d, &ctx->Mii, &d->M)) != FLEXINV_OK) {
        goto out;
    }

    /* The plan: the ghosts are sorted, so those of each owner are one
     * segment of the list. */
    {
        flexinv_int g = 0;
        for (int q = 0; q < P; q++) {
            flexinv_int c = 0;
            while (g < d->nghost && d->ghost[g] < d->starts[q + 1]) {
                g++;
                c++;
            }
            d->rcount[q] = (int)c;
            d->rdispl[q] = q ? d->rdispl[q - 1] + d->rcount[q - 1] : 0;
        }
    }
out:
    flexinv_i_free(d->mem, mark);
    if (st == FLEXINV_E_NOMEM) {
        st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the row distribution");
    }
    /* The exchange below is collective: agree first. */
    st = flexinv_i_mpi_agree(comm, st, info);
    if (st != FLEXINV_OK) {
        return st;
    }
    MPI_TRY(MPI_Alltoall(d->rcount, 1, MPI_INT, d->scount, 1, MPI_INT, comm), "MPI_Alltoall");
    long long total = 0;
    for (int q = 0; q < P; q++) {
        d->sdispl[q] = (int)total;
        total += d->scount[q];
    }
    if (total > INT_MAX) {
        st = flexinv_i_fail(info, FLEXINV_E_OVERFLOW, "%lld rows to send exceed MPI's counts",
                            total);
    }
    d->nsend = (flexinv_int)total;
    if (st == FLEXINV_OK) {
        d->sidx = (flexinv_int *)flexinv_i_alloc(d->mem,
                                                 sizeof(flexinv_int) * (size_t)(total ? total : 1));
        if (!d->sidx) {
            st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the exchange plan");
        }
    }
    st = flexinv_i_mpi_agree(comm, st, info);
    if (st != FLEXINV_OK) {
        return st;
    }
    MPI_TRY(MPI_Alltoallv(d->ghost, d->rcount, d->rdispl, MPI_INT64_T, d->sidx, d->scount,
                          d->sdispl, MPI_INT64_T, comm),
            "MPI_Alltoallv");
    for (flexinv_int i = 0; i < d->nsend; i++) {
        d->sidx[i] -= d->lo;
    }
    return FLEXINV_OK;
}

/* Exchange buffers for k vectors. */
static flexinv_status ensure_buffers(flexinv_i_mpi_dist *d, flexinv_int k, flexinv_info *info)
{
    if (k <= d->gcap) {
        return FLEXINV_OK;
    }
    flexinv_i_free(d->mem, d->gbuf);
    flexinv_i_free(d->mem, d->sbuf);
    d->gbuf = flexinv_i_alloc_mat(d->mem, d->nghost ? d->nghost : 1, k);
    d->sbuf = flexinv_i_alloc_mat(d->mem, d->nsend ? d->nsend : 1, k);
    d->gcap = (d->gbuf && d->sbuf) ? k : 0;
    return d->gcap ? FLEXINV_OK
                   : flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for the ghost exchange");
}

flexinv_status flexinv_i_mpi_matvec_dd(flexinv_i_mpi_dist *d, const flexinv_i_mpi_rows *A,
                                       const double *X, flexinv_int k, double *Yhi, double *Ylo,
                                       flexinv_info *info)
{
    const int P = d->size;
    /* Vectors per exchange so that every count fits an int. */
    flexinv_int big = d->nghost > d->nsend ? d->nghost : d->nsend;
    flexinv_int chunk = big > 0 ? INT_MAX / big : k;
    if (chunk > k) {
        chunk = k;
    }
    if (chunk < 1) {
        chunk = 1;
    }
    flexinv_status st = ensure_buffers(d, chunk, info);
    st = flexinv_i_mpi_agree(d->comm, st, info);
    if (st != FLEXINV_OK) {
        return st;
    }
    int *sc = d->sdispl + P, *sd = sc + P, *rc = sd + P, *rd = rc + P;
    for (flexinv_int c0 = 0; c0 < k; c0 += chunk) {
        const flexinv_int kc = k - c0 < chunk ? k - c0 : chunk;
        const double     *Xc = X + (size_t)c0 * (size_t)d->nloc;
        for (flexinv_int i = 0; i < d->nsend; i++) {
            for (flexinv_int c = 0; c < kc; c++) {
                d->sbuf[(size_t)i * (size_t)kc + (size_t)c] = Xc[d->sidx[i] + c * d->nloc];
            }
        }
        for (int q = 0; q < P; q++) {
            sc[q] = d->scount[q] * (int)kc;
            sd[q] = d->sdispl[q] * (int)kc;
            rc[q] = d->rcount[q] * (int)kc;
            rd[q] = d->rdispl[q] * (int)kc;
        }
        MPI_TRY(MPI_Alltoallv(d->sbuf, sc, sd, MPI_DOUBLE, d->gbuf, rc, rd, MPI_DOUBLE, d->comm),
                "MPI_Alltoallv");
        flexinv_i_mpi_rows_dd(A, d->nloc, Xc, d->gbuf, kc, Yhi + (size_t)c0 * (size_t)d->nloc,
                              Ylo + (size_t)c0 * (size_t)d->nloc);
    }
    return FLEXINV_OK;
}

flexinv_status flexinv_i_mpi_sum(flexinv_i_mpi_dist *d, const flexinv_i_dd *part, flexinv_int count,
                                 double *out_hi, double *out_lo, flexinv_info *info)
{
    if (count == 0) {
        return FLEXINV_OK;
    }
    flexinv_status st = FLEXINV_OK;
    double        *mine = NULL, *all = NULL;
    if (2 * count > INT_MAX / d->size) {
        st = flexinv_i_fail(info, FLEXINV_E_OVERFLOW, "reduction of %lld values too large",
                            (long long)count);
    } else {
        mine = flexinv_i_alloc_mat(d->mem, 2 * count, 1);
        all = flexinv_i_alloc_mat(d->mem, 2 * count, d->size);
        if (!mine || !all) {
            st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory for a reduction");
        }
    }
    st = flexinv_i_mpi_agree(d->comm, st, info);
    if (st == FLEXINV_OK) {
        for (flexinv_int i = 0; i < count; i++) {
            flexinv_i_mpi_dd_split(&part[i], &mine[2 * i], &mine[2 * i + 1]);
        }
        int rc = MPI_Allgather(mine, (int)(2 * count), MPI_DOUBLE, all, (int)(2 * count),
                               MPI_DOUBLE, d->comm);
        if (rc != MPI_SUCCESS) {
            st = flexinv_i_mpi_fail(info, rc, "MPI_Allgather");
        } else {
            flexinv_i_mpi_dd_add(all, d->size, count, out_hi, out_lo);
        }
    }
    flexinv_i_free(d->mem, mine);
    flexinv_i_free(d->mem, all);
    return st;
}

flexinv_status flexinv_i_mpi_allgather(flexinv_i_mpi_dist *d, const double *Xloc, flexinv_int k,
                                       double *Xfull, flexinv_info *info)
{
    if (d->n > INT_MAX) {
        return flexinv_i_fail(info, FLEXINV_E_OVERFLOW, "%lld rows exceed MPI's counts",
                              (long long)d->n);
    }
    const int P = d->size;
    int      *cnt = d->sdispl + P, *dsp = cnt + P;
    for (int q = 0; q < P; q++) {
        cnt[q] = (int)(d->starts[q + 1] - d->starts[q]);
        dsp[q] = (int)d->starts[q];
    }
    for (flexinv_int c = 0; c < k; c++) {
        MPI_TRY(MPI_Allgatherv(Xloc + (size_t)c * (size_t)d->nloc, (int)d->nloc, MPI_DOUBLE,
                               Xfull + (size_t)c * (size_t)d->n, cnt, dsp, MPI_DOUBLE, d->comm),
                "MPI_Allgatherv");
    }
    return FLEXINV_OK;
}

flexinv_status flexinv_i_mpi_max_index(flexinv_i_mpi_dist *d, const double *X, flexinv_int m,
                                       flexinv_int *idx, double *val, flexinv_info *info)
{
    /* invariants.c's max_index over the distributed rows: the largest
     * |x_i| (a maximum is exact in any order), then the lowest index within
     * a relative 1e-8 of it, then that entry (added to exact zeros). */
    const flexinv_int n = d->nloc;
    flexinv_status    st = FLEXINV_OK;
    double           *a = flexinv_i_alloc_mat(d->mem, m ? m : 1, 2);
    long long        *ix =
        (long long *)flexinv_i_alloc(d->mem, sizeof(long long) * 2 * (size_t)(m ? m : 1));
    if (!a || !ix) {
        st = flexinv_i_fail(info, FLEXINV_E_NOMEM, "no memory");
    }
    st = flexinv_i_mpi_agree(d->comm, st, info);
    if (st != FLEXINV_OK || m == 0) {
        goto out;
    }
    for (flexinv_int j = 0; j < m; j++) {
        double s = 0.0;
        for (flexinv_int i = 0; i < n; i++) {
            s = s > fabs(X[i + j * n]) ? s : fabs(X[i + j * n]);
        }
        a[j] = s;
    }
    int rc = MPI_Allreduce(a, a + m, (int)m, MPI_DOUBLE, MPI_MAX, d->comm);
    for (flexinv_int j = 0; j < m && rc == MPI_SUCCESS; j++) {
        ix[j] = (long long)d->n;
        for (flexinv_int i = 0; i < n; i++) {
            if (fabs(X[i + j * n]) >= (1.0 - 1e-8) * a[m + j]) {
                ix[j] = (long long)(d->lo + i);
                break;
            }
        }
    }
    if (rc == MPI_SUCCESS) {
        rc = MPI_Allreduce(ix, ix + m, (int)m, MPI_LONG_LONG, MPI_MIN, d->comm);
    }
    for (flexinv_int j = 0; j < m && rc == MPI_SUCCESS; j++) {
        idx[j] = ix[m + j] < (long long)d->n ? (flexinv_int)ix[m + j] : 0;
        a[j] = (idx[j] >= d->lo && idx[j] < d->lo + n) ? X[idx[j] - d->lo + j * n] : 0.0;
    }
    if (rc == MPI_SUCCESS && val) {
        rc = MPI_Allreduce(a, val, (int)m, MPI_DOUBLE, MPI_SUM, d->comm);
    }
    if (rc != MPI_SUCCESS) {
        st = flexinv_i_mpi_fail(info, rc, "MPI_Allreduce");
    }
out:
    flexinv_i_free(d->mem, a);
    flexinv_i_free(d->mem, ix);
    return st;
}
