/* SPDX-License-Identifier: MIT */
/*
 * Internal declarations shared by the library's translation units: the
 * context, the tracked allocator, status/message helpers, the compressed
 * symmetric operator used for extended-precision products, and the
 * double-double kernels. Nothing here is part of the public API.
 */
#ifndef FLEXINV_INTERNAL_H
#define FLEXINV_INTERNAL_H

#include "flexinv.h"

#include <stdarg.h>
#include <stddef.h>

#if defined(__GNUC__) && __GNUC__ >= 4
#define FLEXINV_HIDDEN __attribute__((visibility("hidden")))
#define FLEXINV_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define FLEXINV_HIDDEN
#define FLEXINV_PRINTF(a, b)
#endif

/* ---- memory ------------------------------------------------------------ */

/* Every allocation of a context goes through one of these, so the caller's
 * hooks see all of it and peak_bytes is exact. */
typedef struct flexinv_i_mem {
    flexinv_allocator al;
    size_t now;
    size_t peak;
} flexinv_i_mem;

FLEXINV_HIDDEN void *flexinv_i_alloc(flexinv_i_mem *mem, size_t bytes);
FLEXINV_HIDDEN void *flexinv_i_calloc(flexinv_i_mem *mem, size_t count, size_t size);
FLEXINV_HIDDEN void flexinv_i_free(flexinv_i_mem *mem, void *ptr);
/* a*b without overflow; returns 0 and leaves *out alone on overflow. */
FLEXINV_HIDDEN int flexinv_i_mul_size(size_t a, size_t b, size_t *out);
/* Checked count*sizeof(double) allocation of an (a x b) array. */
FLEXINV_HIDDEN double *flexinv_i_alloc_mat(flexinv_i_mem *mem, flexinv_int a, flexinv_int b);

/* ---- status and messages ----------------------------------------------- */

/* Sets info->status and a formatted message; returns the status. */
FLEXINV_HIDDEN flexinv_status flexinv_i_fail(flexinv_info *info, flexinv_status st,
                                             const char *fmt, ...) FLEXINV_PRINTF(3, 4);
FLEXINV_HIDDEN double flexinv_i_now(void);

/* ---- compressed symmetric operator (both triangles, zeros dropped) ------ */

typedef struct flexinv_i_csc {
    flexinv_int n;
    flexinv_int *colptr; /* n + 1 */
    flexinv_int *rowind; /* nnz */
    double *val;         /* nnz */
    double fro;          /* Frobenius norm */
} flexinv_i_csc;

/* Submatrix A(idx, idx) of a dense symmetric column-major N x N array. */
FLEXINV_HIDDEN flexinv_status flexinv_i_csc_from_dense(flexinv_i_mem *mem, const double *A,
                                                       flexinv_int N, const flexinv_int *idx,
                                                       flexinv_int n, flexinv_i_csc *out);
FLEXINV_HIDDEN void flexinv_i_csc_free(flexinv_i_mem *mem, flexinv_i_csc *a);

/* ---- double-double kernels (xprec.c) ------------------------------------ */

/* Y = A X for k columns, each result entry accumulated in double-double
 * (Ogita-Rump-Oishi Dot2): hi and lo parts. */
FLEXINV_HIDDEN void flexinv_i_matvec_dd(const flexinv_i_csc *A, const double *X, flexinv_int k,
                                        double *Yhi, double *Ylo);
/* x^T (yhi + ylo) in double-double, rounded to double. */
FLEXINV_HIDDEN double flexinv_i_dot_dd(flexinv_int n, const double *x, const double *yhi,
                                       const double *ylo);
/* r = (ahi + alo) - t (bhi + blo), evaluated in double-double, rounded. */
FLEXINV_HIDDEN void flexinv_i_residual_dd(flexinv_int n, const double *ahi, const double *alo,
                                          double t, const double *bhi, const double *blo,
                                          double *r);

/* ---- the context -------------------------------------------------------- */

struct flexinv_ctx {
    flexinv_i_mem mem;
    flexinv_settings set;

    flexinv_int n_nodes;
    int ndpn;           /* dofs per node */
    int comp[6];        /* component of each dof slot in a node */
    int slot[6];        /* slot of each component in a node, -1 if absent */
    flexinv_int n;      /* total dofs */
    flexinv_int n_i;    /* interior dofs */
    flexinv_int r;      /* rigid components */
    int rigid[6];       /* flexinv_component of each rigid column */

    double *M, *K;          /* symmetric parts, N x N */
    double *coords;         /* 3 * n_nodes */
    double origin[3];
    unsigned char *is_bnode; /* n_nodes */
    flexinv_int *interior;  /* n_i global dofs */
    double *R;              /* N x r */
    double *MR_i;           /* (M R)(I, :), n_i x r */
    double *I_o;            /* r x r */
    double *basis;          /* caller basis, n_i x n_basis, or NULL */
    flexinv_int n_basis;

    double rigid_check;
    double t_setup;
    unsigned setup_warnings;

    /* Current result: one block owns all arrays. */
    flexinv_result res;
    void *res_block;
    int have_result;
};

FLEXINV_HIDDEN flexinv_status flexinv_i_check_settings(const flexinv_settings *s,
                                                       flexinv_info *info);
FLEXINV_HIDDEN flexinv_status flexinv_i_model_setup(flexinv_ctx *ctx, const flexinv_model *mdl,
                                                    flexinv_info *info);
FLEXINV_HIDDEN flexinv_status flexinv_i_check_modes(const flexinv_ctx *ctx,
                                                    const flexinv_settings *s,
                                                    flexinv_info *info);
FLEXINV_HIDDEN flexinv_status flexinv_i_rigid_setup(flexinv_ctx *ctx, flexinv_info *info);
FLEXINV_HIDDEN flexinv_status flexinv_i_check_boundary(const flexinv_ctx *ctx,
                                                        flexinv_info *info);
FLEXINV_HIDDEN void flexinv_i_log(const flexinv_ctx *ctx, int level, const char *fmt, ...)
    FLEXINV_PRINTF(3, 4);
FLEXINV_HIDDEN int flexinv_i_cancelled(const flexinv_ctx *ctx);

/* ---- eigen backends ------------------------------------------------------ */

/* What a mode solver returns: m modes, mass-normalised, ascending lambda,
 * with scale-invariant accuracy figures. Arrays sized by the caller. */
typedef struct flexinv_i_modes {
    flexinv_int m;
    double *X;            /* n_i x m */
    double *lambda;       /* m, reported eigenvalues */
    double *KXhi, *KXlo;  /* n_i x m, K_II X in double-double */
    double *MXhi, *MXlo;  /* n_i x m, M_II X in double-double */
    double *rel_residual; /* m */
    double *lambda_bound; /* m */
    double *angle_bound;  /* m */
    double *ynorm_sq;     /* m, x^T K x for the mass-normalised x */
    double mu_max;        /* 1 / lambda_1 */
    int steps;
    double cond_K, cond_M;
    unsigned warnings;
} flexinv_i_modes;

typedef struct flexinv_i_dense_solver flexinv_i_dense_solver;

/* Factor the scaled K_II and find m modes by the chosen method. On success
 * *solver holds the factor for flexinv_i_dense_kinv_*; free it with
 * flexinv_i_dense_free. */
FLEXINV_HIDDEN flexinv_status flexinv_i_dense_modes(flexinv_ctx *ctx, const flexinv_i_csc *Kc,
                                                    const flexinv_i_csc *Mc, flexinv_int m,
                                                    flexinv_i_modes *out,
                                                    flexinv_i_dense_solver **solver,
                                                    flexinv_info *info);
/* ||L^-1 S V||_F^2 for an n_i x k block V: sum of v^T K_II^-1 v. */
FLEXINV_HIDDEN flexinv_status flexinv_i_dense_kinv_quad(flexinv_ctx *ctx,
                                                        flexinv_i_dense_solver *sv,
                                                        const double *V, flexinv_int k,
                                                        double *out);
/* (K_II^-1)_tt. */
FLEXINV_HIDDEN flexinv_status flexinv_i_dense_kinv_diag(flexinv_ctx *ctx,
                                                        flexinv_i_dense_solver *sv,
                                                        flexinv_int t, double *out);
FLEXINV_HIDDEN void flexinv_i_dense_free(flexinv_ctx *ctx, flexinv_i_dense_solver *sv);

/* ---- invariants.c -------------------------------------------------------- */

FLEXINV_HIDDEN flexinv_status flexinv_i_normalize(const flexinv_ctx *ctx, flexinv_i_modes *md,
                                                  double *c, flexinv_int *t, flexinv_info *info);
FLEXINV_HIDDEN void flexinv_i_scale_modes(flexinv_int n, flexinv_i_modes *md, const double *c);
FLEXINV_HIDDEN void flexinv_i_project(flexinv_int n, flexinv_int m, const double *X,
                                      const double *Yhi, const double *Ylo, double *P);
FLEXINV_HIDDEN void flexinv_i_coupling(const flexinv_ctx *ctx, const double *X, flexinv_int m,
                                       double *Mof);
FLEXINV_HIDDEN flexinv_status flexinv_i_bounds(flexinv_ctx *ctx, flexinv_i_dense_solver *sv,
                                               const flexinv_i_modes *md, const flexinv_int *t,
                                               const double *Mof, const double *Mff,
                                               double *Mof_b, double *Mff_b);

#endif
