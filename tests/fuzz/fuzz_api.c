/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target for the library entry points: the bytes choose a small
 * model (nodes, layout, boundary, origin, settings) and the raw values of
 * M, K and the coordinates (NaN, Inf, asymmetry and indefiniteness
 * included). Any status is fine; crashes, sanitizer reports, leaks and a
 * failed create that returns a context are not.
 */
#include "flexinv.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct reader {
    const uint8_t *p;
    size_t n;
} reader;

static unsigned byte(reader *r)
{
    if (r->n == 0) {
        return 0;
    }
    r->n--;
    return *r->p++;
}

static double value(reader *r)
{
    unsigned kind = byte(r);
    if (kind < 8) { /* a raw double, any bit pattern */
        uint64_t u = 0;
        for (int i = 0; i < 8; i++) {
            u = (u << 8) | byte(r);
        }
        double d;
        memcpy(&d, &u, sizeof d);
        return d;
    }
    return ((double)kind - 128.0) / 16.0; /* small, mostly finite values */
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *layouts[] = {"ux", "ux,uy", "uy,rz", "ux,uy,uz", "ux,uy,uz,rx,ry,rz",
                                    "rz", "ux,foo", "uy,uy"};
    reader r = {data, size};
    const int nn = 1 + (int)(byte(&r) % 5);
    const char *layout = layouts[byte(&r) % 8];
    int d = 1;
    for (const char *c = layout; *c; c++) {
        d += *c == ',';
    }
    const int n = nn * d;
    const int sym = byte(&r) & 1;
    double *M = calloc((size_t)n * (size_t)n, sizeof(double));
    double *K = calloc((size_t)n * (size_t)n, sizeof(double));
    double *xyz = calloc(3 * (size_t)nn, sizeof(double));
    if (!M || !K || !xyz) {
        free(M), free(K), free(xyz);
        return 0;
    }
    for (int j = 0; j < n; j++) {
        for (int i = 0; i <= j; i++) {
            double m = value(&r), k = value(&r);
            M[i + j * n] = m;
            K[i + j * n] = k;
            M[j + i * n] = sym ? m : value(&r);
            K[j + i * n] = sym ? k : value(&r);
        }
    }
    for (int i = 0; i < 3 * nn; i++) {
        xyz[i] = value(&r);
    }
    flexinv_int bnd[3];
    int nb = (int)(byte(&r) % 3);
    for (int b = 0; b < nb; b++) {
        bnd[b] = (flexinv_int)(byte(&r) % (unsigned)(nn + 1)) - (byte(&r) & 1);
    }
    flexinv_settings s;
    flexinv_settings_default(&s);
    s.n_modes = (flexinv_int)(byte(&r) % 6);
    s.method = (int)(byte(&r) % 2);
    s.backend = (int)(byte(&r) % 4);
    s.normalization = (int)(byte(&r) % 3);
    s.norm_node = (flexinv_int)(byte(&r) % (unsigned)nn);
    s.norm_component = (int)(byte(&r) % 6);
    s.level = (int)(byte(&r) % 4) - 1;
    s.outputs = (unsigned)byte(&r) | ((unsigned)(byte(&r) & 3) << 8);
    flexinv_model mdl;
    memset(&mdl, 0, sizeof mdl);
    mdl.n_nodes = nn;
    mdl.coords = xyz;
    mdl.layout = layout;
    mdl.mass = flexinv_matrix_dense(n, M);
    mdl.stiffness = flexinv_matrix_dense(n, K);
    mdl.n_boundary = nb;
    mdl.boundary = nb ? bnd : NULL;
    flexinv_ctx *ctx = (flexinv_ctx *)1;
    flexinv_info info;
    flexinv_status st = flexinv_create(&ctx, &mdl, &s, &info);
    if (st != FLEXINV_OK && ctx != NULL) {
        abort(); /* a failed create must not hand out a context */
    }
    if (st == FLEXINV_OK) {
        if (flexinv_compute(ctx, &info) == FLEXINV_OK && !flexinv_get_result(ctx)) {
            abort();
        }
        flexinv_destroy(ctx);
    }
    free(M), free(K), free(xyz);
    return 0;
}
