/* SPDX-License-Identifier: MIT */
/*
 * Bodies for the distributed tests, as CSC (both triangles, rows sorted):
 *
 * - mm_rod: the paper's axial rod, n linear elements, consistent mass,
 *   EA = rho A = L = 1, layout "ux", clamped at node 0.
 * - mm_rod2: the same rod with the tip half EA_tip times stiffer (the
 *   stiffness contrast of the stability suite: cond(K_II) ~ EA_tip n^2).
 * - mm_cantilever: Euler-Bernoulli cantilever "uy,rz", cubic Hermite
 *   elements, EI = rho A = L = 1, consistent mass (cond(K_II) ~ n^4).
 * - mm_solid: a block of 8-node bricks (tests/bodies_model.h), three dofs
 *   per node, clamped on its x = 0 face; dense there, compressed here.
 *
 * The builders allocate with malloc; mm_body_free releases.
 */
#ifndef FLEXINV_MPI_MODELS_H
#define FLEXINV_MPI_MODELS_H

#include "bodies_model.h"
#include "flexinv.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct mm_body {
    char        name[32];
    const char *layout;
    int64_t     n_nodes, N;
    double     *xyz;
    int64_t    *kp, *ki, *mp, *mi; /* CSC of K and M */
    double     *kv, *mv;
    int64_t     n_boundary;
    int64_t    *boundary;
} mm_body;

static inline void mm_body_free(mm_body *b)
{
    free(b->xyz);
    free(b->kp);
    free(b->ki);
    free(b->kv);
    free(b->mp);
    free(b->mi);
    free(b->mv);
    free(b->boundary);
    memset(b, 0, sizeof *b);
}

/* CSC of a dense N x N column-major matrix, exact zeros dropped. */
static inline int mm_from_dense(int64_t N, const double *A, int64_t **p, int64_t **ri, double **v)
{
    int64_t nnz = 0;
    for (int64_t i = 0; i < N * N; i++) {
        nnz += A[i] != 0.0;
    }
    *p = (int64_t *)malloc(sizeof(int64_t) * (size_t)(N + 1));
    *ri = (int64_t *)malloc(sizeof(int64_t) * (size_t)(nnz ? nnz : 1));
    *v = (double *)malloc(sizeof(double) * (size_t)(nnz ? nnz : 1));
    if (!*p || !*ri || !*v) {
        return -1;
    }
    int64_t q = 0;
    for (int64_t j = 0; j < N; j++) {
        (*p)[j] = q;
        for (int64_t i = 0; i < N; i++) {
            double a = A[i + j * N];
            if (a != 0.0) {
                (*ri)[q] = i;
                (*v)[q++] = a;
            }
        }
    }
    (*p)[N] = q;
    return 0;
}

/* Assembly of banded element matrices into CSC: element e couples dofs
 * [e s, e s + w) (w = element dofs, s = shift between elements). */
static inline int mm_chain(mm_body *b, int64_t ne, int s, int w, const double *Ke_all,
                           const double *Me_all, int per_element)
{
    const int64_t N = b->N;
    /* Dense band storage: row i, column j within |i - j| < w. */
    const int64_t bw = w;
    double       *K = (double *)calloc((size_t)N * (size_t)(2 * bw + 1), sizeof(double));
    double       *M = (double *)calloc((size_t)N * (size_t)(2 * bw + 1), sizeof(double));
    if (!K || !M) {
        free(K);
        free(M);
        return -1;
    }
#define MM_AT(A, i, j) (A)[(size_t)(j) * (size_t)(2 * bw + 1) + (size_t)((i) - (j) + bw)]
    for (int64_t e = 0; e < ne; e++) {
        const double *Ke = Ke_all + (per_element ? e * w * w : 0);
        const double *Me = Me_all + (per_element ? e * w * w : 0);
        for (int a = 0; a < w; a++) {
            for (int c = 0; c < w; c++) {
                MM_AT(K, e * s + a, e * s + c) += Ke[a + c * w];
                MM_AT(M, e * s + a, e * s + c) += Me[a + c * w];
            }
        }
    }
    int64_t nnz = 0;
    for (int64_t j = 0; j < N; j++) {
        for (int64_t i = j - bw; i <= j + bw; i++) {
            if (i >= 0 && i < N && (MM_AT(K, i, j) != 0.0 || MM_AT(M, i, j) != 0.0)) {
                nnz++;
            }
        }
    }
    b->kp = (int64_t *)malloc(sizeof(int64_t) * (size_t)(N + 1));
    b->mp = (int64_t *)malloc(sizeof(int64_t) * (size_t)(N + 1));
    b->ki = (int64_t *)malloc(sizeof(int64_t) * (size_t)nnz);
    b->mi = (int64_t *)malloc(sizeof(int64_t) * (size_t)nnz);
    b->kv = (double *)malloc(sizeof(double) * (size_t)nnz);
    b->mv = (double *)malloc(sizeof(double) * (size_t)nnz);
    if (!b->kp || !b->mp || !b->ki || !b->mi || !b->kv || !b->mv) {
        free(K);
        free(M);
        return -1;
    }
    int64_t q = 0;
    for (int64_t j = 0; j < N; j++) {
        b->kp[j] = b->mp[j] = q;
        for (int64_t i = j - bw; i <= j + bw; i++) {
            if (i >= 0 && i < N && (MM_AT(K, i, j) != 0.0 || MM_AT(M, i, j) != 0.0)) {
                b->ki[q] = b->mi[q] = i;
                b->kv[q] = MM_AT(K, i, j);
                b->mv[q] = MM_AT(M, i, j);
                q++;
            }
        }
    }
    b->kp[N] = b->mp[N] = q;
#undef MM_AT
    free(K);
    free(M);
    return 0;
}

static inline int mm_clamp_node0(mm_body *b)
{
    b->n_boundary = 1;
    b->boundary = (int64_t *)calloc(1, sizeof(int64_t));
    return b->boundary ? 0 : -1;
}

/* Rod of ne elements, EA of the tip half multiplied by contrast. */
static inline int mm_rod2(mm_body *b, int64_t ne, double contrast)
{
    memset(b, 0, sizeof *b);
    strcpy(b->name, contrast == 1.0 ? "rod" : "stiff_rod");
    b->layout = "ux";
    b->n_nodes = ne + 1;
    b->N = ne + 1;
    b->xyz = (double *)calloc(3 * (size_t)b->N, sizeof(double));
    double *Ke = (double *)malloc(sizeof(double) * 4 * (size_t)ne);
    double *Me = (double *)malloc(sizeof(double) * 4 * (size_t)ne);
    if (!b->xyz || !Ke || !Me) {
        free(Ke);
        free(Me);
        return -1;
    }
    const double l = 1.0 / (double)ne;
    for (int64_t i = 0; i <= ne; i++) {
        b->xyz[3 * i] = (double)i * l;
    }
    for (int64_t e = 0; e < ne; e++) {
        double  ea = 2 * e >= ne ? contrast : 1.0, k = ea / l, m = l;
        double *K = Ke + 4 * e, *M = Me + 4 * e;
        K[0] = K[3] = k;
        K[1] = K[2] = -k;
        M[0] = M[3] = m / 3.0;
        M[1] = M[2] = m / 6.0;
    }
    int rc = mm_chain(b, ne, 1, 2, Ke, Me, 1);
    free(Ke);
    free(Me);
    return rc ? rc : mm_clamp_node0(b);
}

static inline int mm_rod(mm_body *b, int64_t ne)
{
    return mm_rod2(b, ne, 1.0);
}

/* Cantilever of ne cubic Hermite elements, "uy,rz". */
static inline int mm_cantilever(mm_body *b, int64_t ne)
{
    memset(b, 0, sizeof *b);
    strcpy(b->name, "cantilever");
    b->layout = "uy,rz";
    b->n_nodes = ne + 1;
    b->N = 2 * (ne + 1);
    b->xyz = (double *)calloc(3 * (size_t)b->n_nodes, sizeof(double));
    if (!b->xyz) {
        return -1;
    }
    const double l = 1.0 / (double)ne;
    for (int64_t i = 0; i <= ne; i++) {
        b->xyz[3 * i] = (double)i * l;
    }
    const double k = 1.0 / (l * l * l), m = l / 420.0;
    const double Ke[16] = {12 * k,    6 * l * k,     -12 * k,    6 * l * k,
                           6 * l * k, 4 * l * l * k, -6 * l * k, 2 * l * l * k,
                           -12 * k,   -6 * l * k,    12 * k,     -6 * l * k,
                           6 * l * k, 2 * l * l * k, -6 * l * k, 4 * l * l * k};
    const double Me[16] = {156 * m,     22 * l * m,     54 * m,      -13 * l * m,
                           22 * l * m,  4 * l * l * m,  13 * l * m,  -3 * l * l * m,
                           54 * m,      13 * l * m,     156 * m,     -22 * l * m,
                           -13 * l * m, -3 * l * l * m, -22 * l * m, 4 * l * l * m};
    int          rc = mm_chain(b, ne, 2, 4, Ke, Me, 0);
    return rc ? rc : mm_clamp_node0(b);
}

/* Block of nx x ny x nz bricks of size 2 x 1 x 0.7 (E = 1000, nu = 0.3,
 * rho = 1), clamped at x = 0; nodes numbered x fastest (bm_hex_connect).
 * The section is not square, so no two of the low frequencies coincide and
 * every mode is determined up to its sign. */
static inline int mm_solid(mm_body *b, int nx, int ny, int nz)
{
    memset(b, 0, sizeof *b);
    strcpy(b->name, "solid");
    b->layout = "ux,uy,uz";
    const int nn = (nx + 1) * (ny + 1) * (nz + 1);
    double   *xyz = (double *)malloc(sizeof(double) * 3 * (size_t)nn);
    if (!xyz) {
        return -1;
    }
    for (int k = 0; k <= nz; k++) {
        for (int j = 0; j <= ny; j++) {
            for (int i = 0; i <= nx; i++) {
                int id = i + (nx + 1) * (j + (ny + 1) * k);
                xyz[3 * id] = 2.0 * i / nx;
                xyz[3 * id + 1] = 1.0 * j / ny;
                xyz[3 * id + 2] = 0.7 * k / nz;
            }
        }
    }
    bm_body hb;
    int     rc = bm_hex(nx, ny, nz, xyz, 1000.0, 0.3, 1.0, &hb);
    free(xyz);
    if (rc) {
        return -1;
    }
    b->n_nodes = hb.n_nodes;
    b->N = hb.N;
    b->xyz = hb.xyz;
    hb.xyz = NULL;
    rc = mm_from_dense(b->N, hb.K, &b->kp, &b->ki, &b->kv) ||
         mm_from_dense(b->N, hb.M, &b->mp, &b->mi, &b->mv);
    bm_body_free(&hb);
    if (rc) {
        return -1;
    }
    /* The x = 0 face: i = 0. */
    b->n_boundary = (int64_t)(ny + 1) * (nz + 1);
    b->boundary = (int64_t *)malloc(sizeof(int64_t) * (size_t)b->n_boundary);
    if (!b->boundary) {
        return -1;
    }
    int64_t q = 0;
    for (int k = 0; k <= nz; k++) {
        for (int j = 0; j <= ny; j++) {
            b->boundary[q++] = (int64_t)(nx + 1) * (j + (int64_t)(ny + 1) * k);
        }
    }
    return 0;
}

static inline void mm_model(const mm_body *b, flexinv_model *mdl)
{
    memset(mdl, 0, sizeof *mdl);
    mdl->n_nodes = b->n_nodes;
    mdl->coords = b->xyz;
    mdl->layout = b->layout;
    flexinv_matrix K = {FLEXINV_MATRIX_CSC, b->N, b->kv, b->kp, b->ki, FLEXINV_TRI_BOTH};
    flexinv_matrix M = {FLEXINV_MATRIX_CSC, b->N, b->mv, b->mp, b->mi, FLEXINV_TRI_BOTH};
    mdl->stiffness = K;
    mdl->mass = M;
    mdl->n_boundary = b->n_boundary;
    mdl->boundary = b->boundary;
}

#endif
