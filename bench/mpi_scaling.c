/* SPDX-License-Identifier: MIT */
/*
 * Scaling benchmark of the distributed backend: time and memory per rank.
 *
 *   mpirun -np P mpi_scaling brick NX NY NZ M [iterative]
 *   mpirun -np P mpi_scaling rod N M
 *   mpi_scaling single brick NX NY NZ M | single rod N M
 *
 * brick: a 4 x 1 x 1 block of NX x NY x NZ trilinear bricks (bench/
 * hex_element.h, E = 1, nu = 0.3, rho = 1, consistent mass), clamped at
 * x = 0, nodes numbered x-major so that the ranks' row blocks are slabs
 * along x. rod: the axial rod of N linear elements. M modes. The model is
 * assembled directly as CSC on rank 0 only and reaches the other ranks
 * through flexinv_create_mpi; flexinv_compute_mpi then runs with MUMPS
 * (default) or CG + GAMG (iterative). `single` runs flexinv_compute on one
 * process instead (the library's own backends, AUTO), for comparison.
 *
 * Memory: the peak resident set (VmHWM of /proc/self/status) of each rank,
 * for the create phase (model broadcast, contexts) and, after resetting
 * the peak (/proc/self/clear_refs), for the compute phase; rank 0 frees its
 * generated model before the compute. Times: wall clock per phase. One
 * line per rank, then a summary line.
 */
#include "flexinv_mpi.h"
#include "hex_element.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct model {
    int64_t     n_nodes, N;
    const char *layout;
    double     *xyz;
    int64_t    *kp, *ki, *mp, *mi;
    double     *kv, *mv;
    int64_t     nb;
    int64_t    *bnd;
} model;

static void model_free(model *g)
{
    free(g->xyz);
    free(g->kp);
    free(g->ki);
    free(g->kv);
    free(g->mp);
    free(g->mi);
    free(g->mv);
    free(g->bnd);
    memset(g, 0, sizeof *g);
}

static void *xmalloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p) {
        fprintf(stderr, "mpi_scaling: out of memory (%zu bytes)\n", n);
        exit(1);
    }
    return p;
}

/* Valid neighbour offsets of index i in 0..p-1: first offset and count. */
static void span(int64_t i, int64_t p, int *d0, int *cnt)
{
    *d0 = i > 0 ? -1 : 0;
    *cnt = (i > 0) + 1 + (i + 1 < p);
}

/* Brick block as CSC with both triangles: K with the 3 x 3 blocks of all
 * 27 neighbour nodes, M (M_s kron I3) with the diagonal blocks only. */
static void gen_brick(int nx, int ny, int nz, model *g)
{
    const int64_t px = nx + 1, py = ny + 1, pz = nz + 1, nn = px * py * pz, N = 3 * nn;
    const double  hx = 4.0 / nx, hy = 1.0 / ny, hz = 1.0 / nz;
    double        Ke[24][24], Me[8][8];
    hex_box(hx, hy, hz, Ke, Me);
    memset(g, 0, sizeof *g);
    g->n_nodes = nn;
    g->N = N;
    g->layout = "ux,uy,uz";
    g->xyz = (double *)xmalloc(sizeof(double) * 3 * (size_t)nn);
    g->kp = (int64_t *)xmalloc(sizeof(int64_t) * (size_t)(N + 1));
    g->mp = (int64_t *)xmalloc(sizeof(int64_t) * (size_t)(N + 1));
    /* Column pattern: node a's columns hold 3 nb(a) (K) and nb(a) (M) rows. */
    g->kp[0] = g->mp[0] = 0;
    for (int64_t X = 0; X < px; X++) {
        for (int64_t Y = 0; Y < py; Y++) {
            for (int64_t Z = 0; Z < pz; Z++) {
                int64_t a = X * py * pz + Y * pz + Z;
                int     dx, cx, dy, cy, dz, cz;
                span(X, px, &dx, &cx);
                span(Y, py, &dy, &cy);
                span(Z, pz, &dz, &cz);
                int64_t nb = (int64_t)cx * cy * cz;
                for (int c = 0; c < 3; c++) {
                    g->kp[3 * a + c + 1] = g->kp[3 * a + c] + 3 * nb;
                    g->mp[3 * a + c + 1] = g->mp[3 * a + c] + nb;
                }
                g->xyz[3 * a] = (double)X * hx;
                g->xyz[3 * a + 1] = (double)Y * hy;
                g->xyz[3 * a + 2] = (double)Z * hz;
            }
        }
    }
    g->ki = (int64_t *)xmalloc(sizeof(int64_t) * (size_t)g->kp[N]);
    g->kv = (double *)calloc((size_t)g->kp[N], sizeof(double));
    g->mi = (int64_t *)xmalloc(sizeof(int64_t) * (size_t)g->mp[N]);
    g->mv = (double *)calloc((size_t)g->mp[N], sizeof(double));
    if (!g->kv || !g->mv) {
        fprintf(stderr, "mpi_scaling: out of memory\n");
        exit(1);
    }
    /* Row indices: neighbours in increasing node id (lexicographic offsets). */
    for (int64_t X = 0; X < px; X++) {
        for (int64_t Y = 0; Y < py; Y++) {
            for (int64_t Z = 0; Z < pz; Z++) {
                int64_t a = X * py * pz + Y * pz + Z;
                int     dx, cx, dy, cy, dz, cz;
                span(X, px, &dx, &cx);
                span(Y, py, &dy, &cy);
                span(Z, pz, &dz, &cz);
                for (int c = 0; c < 3; c++) {
                    int64_t q = g->kp[3 * a + c], r = g->mp[3 * a + c];
                    for (int i = 0; i < cx; i++) {
                        for (int j = 0; j < cy; j++) {
                            for (int k = 0; k < cz; k++) {
                                int64_t b =
                                    (X + dx + i) * py * pz + (Y + dy + j) * pz + (Z + dz + k);
                                for (int d = 0; d < 3; d++) {
                                    g->ki[q++] = 3 * b + d;
                                }
                                g->mi[r++] = 3 * b + c;
                            }
                        }
                    }
                }
            }
        }
    }
    static const int ox[8] = {0, 1, 1, 0, 0, 1, 1, 0}, oy[8] = {0, 0, 1, 1, 0, 0, 1, 1},
                     oz[8] = {0, 0, 0, 0, 1, 1, 1, 1};
    for (int64_t k = 0; k < nz; k++) {
        for (int64_t j = 0; j < ny; j++) {
            for (int64_t i = 0; i < nx; i++) {
                int64_t P[8][3];
                for (int a = 0; a < 8; a++) {
                    P[a][0] = i + ox[a];
                    P[a][1] = j + oy[a];
                    P[a][2] = k + oz[a];
                }
                for (int a = 0; a < 8; a++) {
                    int64_t na = P[a][0] * py * pz + P[a][1] * pz + P[a][2];
                    int     dx, cx, dy, cy, dz, cz;
                    span(P[a][0], px, &dx, &cx);
                    span(P[a][1], py, &dy, &cy);
                    span(P[a][2], pz, &dz, &cz);
                    for (int b = 0; b < 8; b++) {
                        /* Slot of node b among a's neighbours. */
                        int64_t sx = P[b][0] - P[a][0] - dx, sy = P[b][1] - P[a][1] - dy,
                                sz = P[b][2] - P[a][2] - dz;
                        int64_t slot = (sx * cy + sy) * cz + sz;
                        for (int c = 0; c < 3; c++) {
                            int64_t col = 3 * na + c;
                            for (int d = 0; d < 3; d++) {
                                g->kv[g->kp[col] + 3 * slot + d] += Ke[3 * b + d][3 * a + c];
                            }
                            g->mv[g->mp[col] + slot] += Me[b][a];
                        }
                    }
                }
            }
        }
    }
    g->nb = py * pz;
    g->bnd = (int64_t *)xmalloc(sizeof(int64_t) * (size_t)g->nb);
    for (int64_t b = 0; b < g->nb; b++) {
        g->bnd[b] = b;
    }
}

static void gen_rod(int64_t ne, model *g)
{
    const int64_t N = ne + 1;
    const double  l = 1.0 / (double)ne;
    memset(g, 0, sizeof *g);
    g->n_nodes = N;
    g->N = N;
    g->layout = "ux";
    g->xyz = (double *)calloc(3 * (size_t)N, sizeof(double));
    g->kp = (int64_t *)xmalloc(sizeof(int64_t) * (size_t)(N + 1));
    g->ki = (int64_t *)xmalloc(sizeof(int64_t) * (size_t)(3 * N));
    g->kv = (double *)xmalloc(sizeof(double) * (size_t)(3 * N));
    g->mv = (double *)xmalloc(sizeof(double) * (size_t)(3 * N));
    if (!g->xyz) {
        exit(1);
    }
    int64_t q = 0;
    for (int64_t j = 0; j < N; j++) {
        g->kp[j] = q;
        g->xyz[3 * j] = (double)j * l;
        double nk = (j > 0) + (j < ne);
        if (j > 0) {
            g->ki[q] = j - 1;
            g->kv[q] = -1.0 / l;
            g->mv[q++] = l / 6.0;
        }
        g->ki[q] = j;
        g->kv[q] = nk / l;
        g->mv[q++] = nk * l / 3.0;
        if (j < ne) {
            g->ki[q] = j + 1;
            g->kv[q] = -1.0 / l;
            g->mv[q++] = l / 6.0;
        }
    }
    g->kp[N] = q;
    /* M shares K's pattern. */
    g->mp = (int64_t *)xmalloc(sizeof(int64_t) * (size_t)(N + 1));
    g->mi = (int64_t *)xmalloc(sizeof(int64_t) * (size_t)q);
    memcpy(g->mp, g->kp, sizeof(int64_t) * (size_t)(N + 1));
    memcpy(g->mi, g->ki, sizeof(int64_t) * (size_t)q);
    g->nb = 1;
    g->bnd = (int64_t *)calloc(1, sizeof(int64_t));
}

static void to_model(const model *g, flexinv_model *mdl)
{
    memset(mdl, 0, sizeof *mdl);
    mdl->n_nodes = g->n_nodes;
    mdl->coords = g->xyz;
    mdl->layout = g->layout;
    flexinv_matrix K = {FLEXINV_MATRIX_CSC, g->N, g->kv, g->kp, g->ki, FLEXINV_TRI_BOTH};
    flexinv_matrix M = {FLEXINV_MATRIX_CSC, g->N, g->mv, g->mp, g->mi, FLEXINV_TRI_BOTH};
    mdl->stiffness = K;
    mdl->mass = M;
    mdl->n_boundary = g->nb;
    mdl->boundary = g->bnd;
}

/* Peak resident set in MB (VmHWM), and its reset. */
static double hwm_mb(void)
{
    FILE  *f = fopen("/proc/self/status", "r");
    char   line[256];
    double kb = -1.0;
    while (f && fgets(line, sizeof line, f)) {
        if (strncmp(line, "VmHWM:", 6) == 0) {
            kb = atof(line + 6);
        }
    }
    if (f) {
        fclose(f);
    }
    return kb / 1024.0;
}

static void hwm_reset(void)
{
    FILE *f = fopen("/proc/self/clear_refs", "w");
    if (f) {
        fputs("5", f);
        fclose(f);
    }
}

static int usage(void)
{
    fprintf(stderr, "usage: mpi_scaling brick NX NY NZ M [iterative] | rod N M |\n"
                    "       single brick NX NY NZ M | single rod N M\n");
    return 2;
}

int main(int argc, char **argv)
{
    int    single = argc > 1 && strcmp(argv[1], "single") == 0;
    char **a = argv + single;
    int    na = argc - single;
    if (na < 4) {
        return usage();
    }
    int brick = strcmp(a[1], "brick") == 0;
    if ((brick && na < 6) || (!brick && strcmp(a[1], "rod") != 0)) {
        return usage();
    }
    int m = atoi(brick ? a[5] : a[3]);
    int iterative = na > (brick ? 6 : 4) && strcmp(a[brick ? 6 : 4], "iterative") == 0;
    int rank = 0, size = 1;
    if (!single) {
        MPI_Init(&argc, &argv);
        MPI_Comm_rank(MPI_COMM_WORLD, &rank);
        MPI_Comm_size(MPI_COMM_WORLD, &size);
    }
    model g;
    memset(&g, 0, sizeof g);
    flexinv_model mdl;
    memset(&mdl, 0, sizeof mdl);
    if (rank == 0) {
        if (brick) {
            gen_brick(atoi(a[2]), atoi(a[3]), atoi(a[4]), &g);
        } else {
            gen_rod(atoll(a[2]), &g);
        }
        to_model(&g, &mdl);
    }
    flexinv_settings s;
    flexinv_settings_default(&s);
    s.n_modes = m;
    flexinv_ctx *ctx = NULL;
    flexinv_info ic, info;
    int          st;
    if (single) {
        double tc = now();
        st = flexinv_create(&ctx, &mdl, &s, &ic);
        double t_create = now() - tc;
        model_free(&g);
        double hwm_create = hwm_mb();
        hwm_reset();
        double tq = now();
        if (st == FLEXINV_OK) {
            st = flexinv_compute(ctx, &info);
        }
        double t_compute = now() - tq;
        if (st != FLEXINV_OK) {
            fprintf(stderr, "mpi_scaling: %s\n", st == FLEXINV_OK ? "" : info.message);
            return 1;
        }
        const flexinv_result *r = flexinv_get_result(ctx);
        printf("single n %lld backend %s create_s %.2f compute_s %.2f factor_s %.2f eigen_s %.2f "
               "hwm_create_mb %.0f hwm_compute_mb %.0f factor_nnz %lld factor_mb %.0f solves %lld "
               "omega1 %.15g\n",
               (long long)info.n_interior, flexinv_backend_name(info.backend_used), t_create,
               t_compute, info.t_factor, info.t_eigen, hwm_create, hwm_mb(),
               (long long)info.factor_nnz, info.factor_bytes / 1e6, (long long)info.n_solves,
               r->omega[0]);
        flexinv_destroy(ctx);
        return 0;
    }
    MPI_Barrier(MPI_COMM_WORLD);
    double tc = MPI_Wtime();
    st = flexinv_create_mpi(&ctx, rank == 0 ? &mdl : NULL, &s, 0, MPI_COMM_WORLD, &ic);
    MPI_Barrier(MPI_COMM_WORLD);
    double t_create = MPI_Wtime() - tc;
    model_free(&g);
    double hwm_create = hwm_mb();
    hwm_reset();
    flexinv_mpi_settings ms;
    flexinv_mpi_settings_default(&ms);
    if (iterative) {
        ms.inner = FLEXINV_MPI_INNER_ITERATIVE;
    }
    MPI_Barrier(MPI_COMM_WORLD);
    double tq = MPI_Wtime();
    if (st == FLEXINV_OK) {
        st = flexinv_compute_mpi(ctx, MPI_COMM_WORLD, &ms, &info);
    }
    double t_compute = MPI_Wtime() - tq;
    if (st != FLEXINV_OK) {
        if (rank == 0) {
            fprintf(stderr, "mpi_scaling: %s: %s\n", flexinv_strerror(st),
                    st == FLEXINV_OK ? "" : (ctx ? info.message : ic.message));
        }
        MPI_Finalize();
        return 1;
    }
    double  mine[6] = {t_create, t_compute, info.t_factor, info.t_eigen, hwm_create, hwm_mb()};
    double *all = (double *)xmalloc(sizeof mine * (size_t)size);
    MPI_Gather(mine, 6, MPI_DOUBLE, all, 6, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    if (rank == 0) {
        const flexinv_result *r = flexinv_get_result(ctx);
        for (int q = 0; q < size; q++) {
            const double *v = all + 6 * q;
            printf("rank %d/%d n %lld create_s %.2f compute_s %.2f factor_s %.2f eigen_s %.2f "
                   "hwm_create_mb %.0f hwm_compute_mb %.0f\n",
                   q, size, (long long)info.n_interior, v[0], v[1], v[2], v[3], v[4], v[5]);
        }
        printf("summary np %d n %lld inner %s factor_nnz %lld factor_mb_total %.0f solves %lld "
               "refine %d restarts %d max_lambda_bound %.2g omega1 %.15g\n",
               size, (long long)info.n_interior, iterative ? "cg+gamg" : "mumps",
               (long long)info.factor_nnz, info.factor_bytes / 1e6, (long long)info.n_solves,
               info.refine_steps, info.lanczos_steps, info.max_rel_lambda_bound, r->omega[0]);
    }
    free(all);
    flexinv_destroy(ctx);
    MPI_Finalize();
    return 0;
}
