/* SPDX-License-Identifier: MIT */
/*
 * Allocation-failure injection through settings.allocator.
 *
 * A counting allocator tracks live blocks and bytes (a header holds each
 * block's size and a magic word, so frees of foreign or already freed
 * pointers are caught) and fails exactly its k-th call. For each
 * configuration (a rod of 8 elements clamped at node 0, FLEXINV_OUT_ALL,
 * m = 3):
 *
 *  1. a clean run counts the allocations of create (n_create) and of
 *     create + compute (n_total), and checks peak_bytes and that the
 *     allocator holds blocks while the context exists;
 *  2. for k = 1..n_total, create (+ compute) with the k-th call failing:
 *     the call in which it fails returns FLEXINV_E_NOMEM (info.status and
 *     message too), a failed create leaves *ctx NULL and nothing live, a
 *     failed compute frees everything it took and installs no result, and
 *     a retry without failures succeeds with the clean run's values;
 *  3. on a context holding a result, each allocation of a second compute
 *     is failed in turn: FLEXINV_E_NOMEM, the result bitwise unchanged, no
 *     block leaked;
 *  after every destroy the live block count and bytes are zero.
 *
 * Configurations: the default method (mass- and tip-normalised), the
 * plain method, a caller basis, and a consistent M with a massless node
 * (singular M: the PSD check's path for it).
 */
#include "flexinv.h"
#include "harness.h"
#include "rod_model.h"

#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define NE 8
#define NN (NE + 1)
#define NMODES 3

static max_align_t sentinel_obj;
#define SENTINEL ((flexinv_ctx *)(void *)&sentinel_obj)

/* ------------------------------------------------------------------------ */
/* The counting allocator. */

#define HDR sizeof(max_align_t) /* keeps the payload aligned like malloc's */
#define MAGIC ((size_t)0x5eed1e55u)

typedef struct counting {
    long calls;   /* alloc calls so far */
    long fail_at; /* the call that returns NULL; 0: none */
    long failures;
    long live_blocks;
    size_t live_bytes, peak_bytes;
    long bad_frees;
} counting;

static void *count_alloc(void *user, size_t size)
{
    counting *c = (counting *)user;
    c->calls++;
    if (c->fail_at > 0 && c->calls == c->fail_at) {
        c->failures++;
        return NULL;
    }
    if (size > SIZE_MAX - HDR) {
        return NULL;
    }
    unsigned char *p = (unsigned char *)malloc(size + HDR);
    if (!p) {
        return NULL;
    }
    size_t h[2] = {size, MAGIC};
    memcpy(p, h, sizeof h);
    c->live_blocks++;
    c->live_bytes += size;
    if (c->live_bytes > c->peak_bytes) {
        c->peak_bytes = c->live_bytes;
    }
    return p + HDR;
}

static void count_free(void *user, void *ptr)
{
    counting *c = (counting *)user;
    if (!ptr) {
        return;
    }
    unsigned char *p = (unsigned char *)ptr - HDR;
    size_t h[2];
    memcpy(h, p, sizeof h);
    if (h[1] != MAGIC) {
        c->bad_frees++;
        return;
    }
    h[1] = 0;
    memcpy(p, h, sizeof h);
    c->live_blocks--;
    c->live_bytes -= h[0];
    free(p);
}

static void counting_reset(counting *c, long fail_at)
{
    memset(c, 0, sizeof *c);
    c->fail_at = fail_at;
}

static void check_released(const counting *c, const char *what)
{
    CHECK(c->live_blocks == 0 && c->live_bytes == 0, "%s: %ld blocks, %zu bytes still live", what,
          c->live_blocks, c->live_bytes);
    CHECK(c->bad_frees == 0, "%s: %ld frees of pointers the allocator did not hand out", what,
          c->bad_frees);
}

/* ------------------------------------------------------------------------ */
/* Result snapshot (bitwise) and comparison (tolerance). */

#define SNAP_ARRAYS 12
#define SNAP_MAX 512

typedef struct snap {
    flexinv_result r;
    size_t len[SNAP_ARRAYS];
    double v[SNAP_ARRAYS][SNAP_MAX];
    flexinv_int idofs[SNAP_MAX];
} snap;

static const char *const array_name[SNAP_ARRAYS] = {
    "I_o", "M_of", "M_ff", "K_ff", "omega", "Phi", "R",
    "rel_residual", "lambda_bound", "angle_bound", "M_of_bound", "M_ff_bound"};

static void result_arrays(const flexinv_result *r, const double *a[SNAP_ARRAYS],
                          size_t len[SNAP_ARRAYS])
{
    const size_t R = (size_t)r->n_rigid, m = (size_t)r->n_modes, ni = (size_t)r->n_interior,
                 n = (size_t)r->n_dofs;
    const double *arr[SNAP_ARRAYS] = {r->I_o,          r->M_of,         r->M_ff,
                                      r->K_ff,         r->omega,        r->Phi,
                                      r->R,            r->rel_residual, r->lambda_bound,
                                      r->angle_bound,  r->M_of_bound,   r->M_ff_bound};
    const size_t l[SNAP_ARRAYS] = {R * R, R * m, m * m, m * m, m, ni * m, n * R, m, m, m, m, m};
    for (int k = 0; k < SNAP_ARRAYS; k++) {
        a[k] = arr[k];
        len[k] = arr[k] ? l[k] : 0;
    }
}

static int snap_take(snap *s, const flexinv_result *r)
{
    const double *a[SNAP_ARRAYS];
    if (!r) {
        return 0;
    }
    s->r = *r;
    result_arrays(r, a, s->len);
    for (int k = 0; k < SNAP_ARRAYS; k++) {
        if (s->len[k] > SNAP_MAX) {
            return 0;
        }
        if (s->len[k]) {
            memcpy(s->v[k], a[k], sizeof(double) * s->len[k]);
        }
    }
    if ((size_t)r->n_interior > SNAP_MAX) {
        return 0;
    }
    memcpy(s->idofs, r->interior_dofs, sizeof(flexinv_int) * (size_t)r->n_interior);
    return 1;
}

static int same_shape(const snap *s, const flexinv_result *r)
{
    return r->n_dofs == s->r.n_dofs && r->n_interior == s->r.n_interior &&
           r->n_rigid == s->r.n_rigid && r->n_modes == s->r.n_modes &&
           memcmp(r->rigid_components, s->r.rigid_components, sizeof r->rigid_components) == 0 &&
           memcmp(r->interior_dofs, s->idofs, sizeof(flexinv_int) * (size_t)r->n_interior) == 0;
}

/* A failed compute must leave the installed result exactly as it was. */
static void snap_check_same(const snap *s, const flexinv_result *r, const char *what)
{
    CHECK(r != NULL, "%s: result gone after a failed compute", what);
    if (!r) {
        return;
    }
    CHECK(same_shape(s, r), "%s: result sizes or index maps changed", what);
    const double *a[SNAP_ARRAYS], *a0[SNAP_ARRAYS];
    size_t len[SNAP_ARRAYS], len0[SNAP_ARRAYS];
    result_arrays(r, a, len);
    result_arrays(&s->r, a0, len0);
    for (int k = 0; k < SNAP_ARRAYS; k++) {
        CHECK(a[k] == a0[k] && len[k] == s->len[k] &&
                  (len[k] == 0 || memcmp(a[k], s->v[k], sizeof(double) * len[k]) == 0),
              "%s: %s moved or changed", what, array_name[k]);
    }
}

/* A retry after failures must reproduce the clean run. Any legitimate
 * difference comes from summation order inside BLAS kernels, O(n eps)
 * relative for this small, well-separated problem (about 1e-15); 1e-10 of
 * each array's largest entry only catches state corrupted by a failed
 * call. The accuracy arrays are themselves rounding-level estimates and
 * are compared for presence only. */
static void snap_check_close(const snap *s, const flexinv_result *r, const char *what)
{
    CHECK(r != NULL, "%s: no result", what);
    if (!r) {
        return;
    }
    CHECK(same_shape(s, r), "%s: result sizes or index maps differ from the clean run", what);
    const double *a[SNAP_ARRAYS];
    size_t len[SNAP_ARRAYS];
    result_arrays(r, a, len);
    for (int k = 0; k < SNAP_ARRAYS; k++) {
        CHECK(len[k] == s->len[k], "%s: %s present/absent unlike the clean run", what,
              array_name[k]);
        if (len[k] != s->len[k] || k >= 7) {
            continue;
        }
        double amax = 0.0, dmax = 0.0;
        for (size_t i = 0; i < len[k]; i++) {
            amax = fmax(amax, fabs(s->v[k][i]));
            dmax = fmax(dmax, fabs(a[k][i] - s->v[k][i]));
        }
        CHECK(dmax <= 1e-10 * amax, "%s: %s differs from the clean run by %.3g (max %.3g)", what,
              array_name[k], dmax, amax);
    }
}

/* ------------------------------------------------------------------------ */
/* Configurations. */

typedef struct config {
    const char *name;
    int method;
    int normalization;
    int basis;   /* caller basis instead of modes */
    int massless_node; /* consistent M with a massless interior node */
} config;

typedef struct problem {
    double K[NN * NN], M[NN * NN], xyz[3 * NN];
    double basis[NE * NMODES];
    flexinv_model mdl;
    flexinv_settings s;
} problem;

static const double PI = 3.14159265358979323846;

static void problem_setup(problem *p, const config *cf, counting *c)
{
    rod_model(NE, 1.0, 1.0, 1.0, 0, p->K, p->M, p->xyz);
    if (cf->massless_node) {
        /* Consistent M without the mass of elements 2 and 3: node 3 has an
         * exactly zero row, so a plain Cholesky of M breaks down; this
         * reaches whatever the PSD check does for singular M (at 9dc56ab,
         * an LDL^T fallback with its own workspace). */
        const double me = 1.0 / NE;
        memset(p->M, 0, sizeof p->M);
        for (int e = 0; e < NE; e++) {
            if (e == 2 || e == 3) {
                continue;
            }
            p->M[e + e * NN] += me / 3;
            p->M[(e + 1) + (e + 1) * NN] += me / 3;
            p->M[e + (e + 1) * NN] += me / 6;
            p->M[(e + 1) + e * NN] += me / 6;
        }
    }
    memset(&p->mdl, 0, sizeof p->mdl);
    p->mdl.n_nodes = NN;
    p->mdl.coords = p->xyz;
    p->mdl.layout = "ux";
    p->mdl.mass = flexinv_matrix_dense(NN, p->M);
    p->mdl.stiffness = flexinv_matrix_dense(NN, p->K);
    if (cf->basis) {
        /* The fixed-free continuum shapes sin((2j+1) pi x / 2) at nodes 1..NE. */
        for (int j = 0; j < NMODES; j++) {
            for (int i = 0; i < NE; i++) {
                p->basis[i + j * NE] = sin((2 * j + 1) * PI * (i + 1.0) / NE / 2.0);
            }
        }
        p->mdl.basis = p->basis;
        p->mdl.n_basis = NMODES;
    }
    flexinv_settings_default(&p->s);
    p->s.n_modes = NMODES;
    p->s.outputs = FLEXINV_OUT_ALL;
    p->s.method = cf->method;
    p->s.normalization = cf->normalization;
    if (cf->normalization == FLEXINV_NORM_DOF) {
        p->s.norm_node = NE;
        p->s.norm_component = FLEXINV_UX;
    }
    p->s.allocator.alloc = count_alloc;
    p->s.allocator.free = count_free;
    p->s.allocator.user = c;
}

static void check_nomem(const flexinv_info *info, flexinv_status st, const char *what)
{
    CHECK(st == FLEXINV_E_NOMEM, "%s: returned %d (%s), want FLEXINV_E_NOMEM; message \"%s\"",
          what, (int)st, flexinv_strerror(st), info->message);
    CHECK(info->status == FLEXINV_E_NOMEM, "%s: info.status = %d", what, info->status);
    CHECK(strstr(info->message, "no memory") != NULL, "%s: message \"%s\" does not say \"no memory\"",
          what, info->message);
}

static void run_config(const config *cf)
{
    static problem p;
    static snap ref, held;
    counting c;
    flexinv_info info;
    char what[128];
    problem_setup(&p, cf, &c);

    /* 1. Clean run. */
    counting_reset(&c, 0);
    flexinv_ctx *ctx = SENTINEL;
    flexinv_status st = flexinv_create(&ctx, &p.mdl, &p.s, &info);
    CHECK(st == FLEXINV_OK, "%s: clean create returned %d: %s", cf->name, (int)st, info.message);
    if (st != FLEXINV_OK) {
        return;
    }
    const long n_create = c.calls;
    const size_t peak_create = info.peak_bytes;
    CHECK(n_create > 0 && c.live_blocks > 0,
          "%s: allocator holds %ld blocks after create (%ld calls)", cf->name, c.live_blocks,
          n_create);
    CHECK(info.peak_bytes > 0, "%s: create peak_bytes = %zu", cf->name, info.peak_bytes);
    CHECK(info.peak_bytes <= c.peak_bytes,
          "%s: peak_bytes %zu exceeds what the allocator handed out (%zu)", cf->name,
          info.peak_bytes, c.peak_bytes);
    st = flexinv_compute(ctx, &info);
    CHECK(st == FLEXINV_OK, "%s: clean compute returned %d: %s", cf->name, (int)st, info.message);
    if (st != FLEXINV_OK) {
        flexinv_destroy(ctx);
        return;
    }
    const long n_total = c.calls;
    CHECK(n_total > n_create, "%s: compute made no allocation through the allocator", cf->name);
    CHECK(c.live_blocks > 0, "%s: no live block while the context exists", cf->name);
    CHECK(info.peak_bytes >= peak_create && info.peak_bytes <= c.peak_bytes,
          "%s: compute peak_bytes %zu (create %zu, allocator peak %zu)", cf->name,
          info.peak_bytes, peak_create, c.peak_bytes);
    CHECK(snap_take(&ref, flexinv_get_result(ctx)), "%s: snapshot fits", cf->name);
    CHECK(ref.r.n_modes == NMODES, "%s: n_modes = %lld", cf->name, (long long)ref.r.n_modes);
    /* A second compute, to count its allocations for part 3. */
    long before = c.calls;
    CHECK_OK(flexinv_compute(ctx, NULL));
    const long n_second = c.calls - before;
    CHECK(c.live_blocks > 0, "%s: no live block after the second compute", cf->name);
    flexinv_destroy(ctx);
    check_released(&c, cf->name);

    /* 2. Fail the k-th allocation of create + compute. */
    for (long k = 1; k <= n_total; k++) {
        snprintf(what, sizeof what, "%s: allocation %ld of %ld fails", cf->name, k, n_total);
        counting_reset(&c, k);
        ctx = SENTINEL;
        memset(&info, 0x5a, sizeof info);
        info.message[sizeof info.message - 1] = '\0';
        st = flexinv_create(&ctx, &p.mdl, &p.s, &info);
        if (c.failures > 0) {
            check_nomem(&info, st, what);
            CHECK(ctx == NULL, "%s: *ctx not NULL after a failed create", what);
            check_released(&c, what);
            CHECK(k <= n_create, "%s: create failed at a call past its clean count %ld", what,
                  n_create);
            if (ctx && ctx != SENTINEL) {
                flexinv_destroy(ctx);
            }
            continue;
        }
        CHECK(st == FLEXINV_OK, "%s: create without an injected failure returned %d: %s", what,
              (int)st, info.message);
        CHECK(k > n_create, "%s: create made fewer allocations than the clean run", what);
        if (st != FLEXINV_OK) {
            continue;
        }
        const long blocks = c.live_blocks;
        const size_t bytes = c.live_bytes;
        st = flexinv_compute(ctx, &info);
        CHECK(c.failures == 1, "%s: the sweep did not reach the failing call", what);
        if (c.failures > 0) {
            check_nomem(&info, st, what);
            CHECK(flexinv_get_result(ctx) == NULL, "%s: a failed first compute installed a result",
                  what);
            CHECK(c.live_blocks == blocks && c.live_bytes == bytes,
                  "%s: compute leaked %ld blocks, %zu bytes", what, c.live_blocks - blocks,
                  c.live_bytes - bytes);
            /* The context is still usable. */
            c.fail_at = 0;
            st = flexinv_compute(ctx, &info);
            CHECK(st == FLEXINV_OK, "%s: retry returned %d: %s", what, (int)st, info.message);
            if (st == FLEXINV_OK) {
                snap_check_close(&ref, flexinv_get_result(ctx), what);
            }
        } else {
            CHECK(st == FLEXINV_OK, "%s: compute returned %d: %s", what, (int)st, info.message);
        }
        CHECK(c.live_blocks > 0, "%s: no live block while the context exists", what);
        flexinv_destroy(ctx);
        check_released(&c, what);
    }

    /* 3. A context with a result: fail each allocation of the next compute. */
    counting_reset(&c, 0);
    ctx = NULL;
    st = flexinv_create(&ctx, &p.mdl, &p.s, NULL);
    CHECK(st == FLEXINV_OK, "%s: part 3 create", cf->name);
    if (st != FLEXINV_OK) {
        return;
    }
    CHECK_OK(flexinv_compute(ctx, NULL));
    CHECK(snap_take(&held, flexinv_get_result(ctx)), "%s: part 3 snapshot", cf->name);
    for (long k = 1; k <= n_second; k++) {
        snprintf(what, sizeof what, "%s: allocation %ld of %ld of a second compute fails",
                 cf->name, k, n_second);
        const long blocks = c.live_blocks, failures = c.failures;
        const size_t bytes = c.live_bytes;
        c.fail_at = c.calls + k;
        st = flexinv_compute(ctx, &info);
        CHECK(c.failures == failures + 1, "%s: the failing call was not reached", what);
        check_nomem(&info, st, what);
        snap_check_same(&held, flexinv_get_result(ctx), what);
        CHECK(c.live_blocks == blocks && c.live_bytes == bytes,
              "%s: compute leaked %ld blocks, %zu bytes", what, c.live_blocks - blocks,
              c.live_bytes - bytes);
    }
    c.fail_at = 0;
    st = flexinv_compute(ctx, &info);
    CHECK(st == FLEXINV_OK, "%s: compute after the failures returned %d: %s", cf->name, (int)st,
          info.message);
    if (st == FLEXINV_OK) {
        snap_check_close(&ref, flexinv_get_result(ctx), cf->name);
    }
    flexinv_destroy(ctx);
    check_released(&c, cf->name);
    printf("%s: %ld allocations in create, %ld in compute\n", cf->name, n_create,
           n_total - n_create);
}

int main(void)
{
    static const config configs[] = {
        {"default method, mass-normalised", FLEXINV_METHOD_ROBUST, FLEXINV_NORM_MASS, 0, 0},
        {"default method, tip-normalised", FLEXINV_METHOD_ROBUST, FLEXINV_NORM_DOF, 0, 0},
        {"plain method", FLEXINV_METHOD_PLAIN, FLEXINV_NORM_MAX, 0, 0},
        {"caller basis", FLEXINV_METHOD_ROBUST, FLEXINV_NORM_MASS, 1, 0},
        {"consistent M, massless node", FLEXINV_METHOD_ROBUST, FLEXINV_NORM_MASS, 0, 1},
    };
    for (size_t i = 0; i < sizeof configs / sizeof configs[0]; i++) {
        run_config(&configs[i]);
    }
    return harness_summary("test_alloc");
}
