/* SPDX-License-Identifier: MIT */
/*
 * The result of a distributed compute, stored as flexinv_compute stores
 * its own: one block owned by the context, the arrays laid out in the
 * same order, so that flexinv_get_result and flexinv_destroy need not
 * know where a result came from.
 * The layout is api.c's (flexinv_i_layout_result).
 */
#include "mpi_internal.h"

#include <string.h>

size_t flexinv_i_mpi_layout(const flexinv_ctx *ctx, flexinv_result *res, double *base,
                            flexinv_int m, int eigen)
{
    return flexinv_i_layout_result(ctx, res, base, m, eigen);
}

void flexinv_i_mpi_install(flexinv_ctx *ctx, flexinv_result *res, double *block, flexinv_int m,
                           int hstruct)
{
    const unsigned o = flexinv_i_level_outputs(&ctx->set);
    memcpy((flexinv_int *)res->interior_dofs, ctx->interior,
           sizeof(flexinv_int) * (size_t)ctx->n_i);
    if (res->I_o) {
        memcpy((double *)res->I_o, ctx->I_o, sizeof(double) * (size_t)(ctx->r * ctx->r));
    }
    if (res->R) {
        memcpy((double *)res->R, ctx->R, sizeof(double) * (size_t)(ctx->n * ctx->r));
    }
    res->n_dofs = ctx->n;
    res->n_interior = ctx->n_i;
    res->n_rigid = ctx->r;
    res->n_modes = m;
    res->mass_structure = (o & FLEXINV_OUT_HIGHER) ? hstruct : -1;
    for (int j = 0; j < 6; j++) {
        res->rigid_components[j] = j < ctx->r ? ctx->rigid[j] : -1;
    }
    flexinv_i_free(&ctx->mem, ctx->res_block);
    ctx->res_block = block;
    ctx->res = *res;
    ctx->have_result = 1;
}
